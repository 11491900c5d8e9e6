"""What every reader shares: ROS stamps and topic names, errors naming the file,
and the data model's frame constructors.

Each reader collects plain arrays (stamps and values) and hands them to the
constructors of the data model (:mod:`seq2seq_pose.recording`, re-exported
here), so that every frame is built once, with float64 columns named as the
data model says, whatever the file format.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

from .._warnings import external_stacklevel
from ..exceptions import DataWarning, ReaderError
from ..recording import (
    encoder_frame,
    frame_layout,
    laser_frame,
    odom_frame,
    planar_odom_frame,
    pose_frame,
)

__all__ = [
    "NS_PER_S",
    "QUAT_NORM_TOL",
    "STAMP_WINDOW_S",
    "check_laser_geometry",
    "check_stamps",
    "check_unit_quaternions",
    "negative_ranges_to_nan",
    "encoder_frame",
    "frame_layout",
    "laser_frame",
    "odom_frame",
    "planar_odom_frame",
    "pose_frame",
    "reader_error",
    "ros_topic",
    "split_stamps",
    "stamps_from_ns",
    "topic_key",
]

NS_PER_S = 1_000_000_000
# A recording spans hours: a stamp a week from its topic's median is a
# corrupt header (a flipped bit of the seconds), not a message.
STAMP_WINDOW_S = 7 * 86_400.0
# A rotation's quaternion has norm 1; drivers round it to float32 (1e-7).
QUAT_NORM_TOL = 1e-2


def stamps_from_ns(sec, nanosec) -> np.ndarray:
    """Float64 seconds from ROS ``(sec, nanosec)`` pairs, rounded once.

    Adding the sub-second part last keeps the full float64 resolution (about
    0.1 microsecond for epoch stamps, better near zero).

    Examples
    --------
    >>> stamps_from_ns([976052857], [337283969]).tolist()
    [976052857.337284]
    """
    return np.asarray(sec, np.float64) + np.asarray(nanosec, np.float64) * 1e-9


def split_stamps(stamps) -> tuple[np.ndarray, np.ndarray]:
    """ROS ``(sec, nanosec)`` int64 pairs of float seconds, nearest nanosecond.

    Inverse of :func:`stamps_from_ns` up to the nanosecond resolution of ROS
    time: for epoch stamps (float64 resolution coarser than 1 ns) the round
    trip is bit-exact.

    Examples
    --------
    >>> [a.tolist() for a in split_stamps([1.5, 976052857.337283969])]
    [[1, 976052857], [500000000, 337283969]]
    """
    stamps = np.asarray(stamps, np.float64)
    sec = np.floor(stamps)
    nanosec = np.rint((stamps - sec) * 1e9).astype(np.int64)  # stamps - sec is exact
    sec = sec.astype(np.int64)
    carry = nanosec >= NS_PER_S
    return sec + carry, np.where(carry, nanosec - NS_PER_S, nanosec)


def ros_topic(name: str) -> str:
    """``name`` with exactly one leading ``/`` (``"scan"`` -> ``"/scan"``)."""
    return "/" + str(name).lstrip("/")


def topic_key(topic: str, rename: Mapping[str, str] | None = None) -> str:
    """Frame key of a ROS topic: ``rename[topic]`` or the topic without its
    leading ``/`` and with ``/`` replaced by ``_``.

    Examples
    --------
    >>> topic_key("/front/scan"), topic_key("/scan", {"/scan": "scan2"})
    ('front_scan', 'scan2')
    """
    if rename:
        for name, key in rename.items():
            if ros_topic(name) == ros_topic(topic):
                return str(key)
    return ros_topic(topic)[1:].replace("/", "_")


def reader_error(path, message: str) -> ReaderError:
    """A :class:`ReaderError` whose message starts with the file name."""
    return ReaderError(f"{path}: {message}")


def _where(topic: str | None, sep: str = ",") -> str:
    """``"topic '/scan', "`` (or ``:``), or nothing where the caller names it."""
    return f"topic {topic!r}{sep} " if topic else ""


def check_stamps(sec, nanosec, topic: str) -> None:
    """Refuse header stamps no robot produces, naming the topic and message.

    A ROS time has ``sec >= 0`` (ROS 1 stores an unsigned 32-bit count, so
    ``0xFFFFFFFF`` read as a signed one is -1) and ``0 <= nanosec < 1e9``;
    and no stamp of a topic lies more than ``STAMP_WINDOW_S`` (a week) from
    the topic's median stamp.

    Examples
    --------
    >>> check_stamps([10, 11], [0, 5], "/scan")
    >>> check_stamps([10, -1], [0, 0], "/scan")
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.ReaderError: topic '/scan', message 1: header stamp ...
    """
    sec = np.asarray(sec, np.float64)
    nanosec = np.asarray(nanosec, np.float64)
    bad = np.flatnonzero((sec < 0) | (nanosec < 0) | (nanosec >= NS_PER_S))
    if bad.size:
        i = int(bad[0])
        raise ReaderError(
            f"topic {topic!r}, message {i}: header stamp sec={sec[i]:.0f}, "
            f"nanosec={nanosec[i]:.0f} is not a ROS time (sec >= 0, nanosec < "
            f"1e9; a ROS 1 sec of 0xFFFFFFFF reads as -1); {bad.size} message(s)"
        )
    if sec.size == 0:
        return
    stamps = stamps_from_ns(sec, nanosec)
    median = float(np.median(stamps))
    far = np.flatnonzero(np.abs(stamps - median) > STAMP_WINDOW_S)
    if far.size:
        i = int(far[0])
        days = abs(stamps[i] - median) / 86_400.0
        raise ReaderError(
            f"topic {topic!r}, message {i}: header stamp {stamps[i]:.3f} s lies "
            f"{days:.0f} days from the topic's median stamp {median:.3f} s (a "
            f"corrupt header?); {far.size} message(s) over "
            f"{STAMP_WINDOW_S / 86_400:.0f} days away"
        )


def check_unit_quaternions(quaternions, topic: str) -> None:
    """Refuse orientations whose quaternion ``(qx, qy, qz, qw)`` is not of
    unit norm within ``QUAT_NORM_TOL`` (e.g. a component of -5.5e303 from a
    corrupt message), naming the topic and the first such message.

    Examples
    --------
    >>> check_unit_quaternions([[0.0, 0.0, 0.6, 0.8]], "/odom")
    >>> check_unit_quaternions([[0.0, 0.0, 0.0, 2.0]], "/odom")
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.ReaderError: topic '/odom', message 0: orientation ...
    """
    q = np.asarray(quaternions, np.float64).reshape(-1, 4)
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.sqrt(np.sum(q * q, axis=1))
        bad = np.flatnonzero(~(np.abs(norm - 1.0) <= QUAT_NORM_TOL))
    if bad.size:
        i = int(bad[0])
        values = ", ".join(f"{v:.6g}" for v in q[i])
        raise ReaderError(
            f"{_where(topic)}message {i}: orientation quaternion ({values}) has "
            f"norm {norm[i]:.6g}, not 1 (within {QUAT_NORM_TOL:g}); no rotation "
            f"has that (a corrupt message?); {bad.size} message(s)"
        )


def check_laser_geometry(geometry: Mapping[str, float], n_beams: int, topic: str):
    """Refuse an ``angle_increment`` of 0 for a laser of several beams (every
    beam at one angle: no scan). A negative one is a laser scanning clockwise.

    Examples
    --------
    >>> check_laser_geometry({"angle_increment": 0.0}, 181, "/scan")
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.ReaderError: topic '/scan': angle_increment is 0 ...
    """
    if n_beams > 1 and float(geometry["angle_increment"]) == 0.0:
        raise ReaderError(
            f"{_where(topic, ':')}angle_increment is 0 for {n_beams} beams (every "
            "beam at one angle; a LaserScan needs the angle between its beams)"
        )


def negative_ranges_to_nan(
    ranges: np.ndarray, topic: str | None, label: str | None = None
) -> np.ndarray:
    """``ranges`` (float64, 2D) with negative readings as NaN, with one
    :class:`~seq2seq_pose.DataWarning` naming their count and first message
    (and ``topic``, or ``label`` if given: e.g. the file and topic).

    No laser measures a negative distance (-0.518 m or -2e38 are corrupt
    messages); NaN is what :class:`~seq2seq_pose.LidarDecimator` and the scan
    matcher read as no return, as they read readings beyond ``range_max``
    (which stay as they are: drivers write no return so, e.g. 81.9 m).

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     negative_ranges_to_nan(np.array([[1.0, -0.5]]), "/scan").tolist()
    [[1.0, nan]]
    >>> "1 negative range reading" in str(w[0].message)
    True
    """
    ranges = np.asarray(ranges, np.float64)
    with np.errstate(invalid="ignore"):
        negative = ranges < 0
    if not negative.any():
        return ranges
    rows = np.flatnonzero(negative.any(axis=1))
    first = float(ranges[rows[0]][negative[rows[0]]][0])
    prefix = f"{label}: " if label else _where(topic, ":")
    warnings.warn(
        f"{prefix}{int(negative.sum())} negative range reading(s) in "
        f"{rows.size} message(s), first in message {int(rows[0])} ({first:.6g} "
        "m); no laser measures a negative distance: read as NaN (no return)",
        DataWarning,
        stacklevel=external_stacklevel(),
    )
    ranges = ranges.copy()
    ranges[negative] = np.nan
    return ranges
