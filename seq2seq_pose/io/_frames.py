"""Builders of data-model topic frames, shared by every reader.

Each reader collects plain arrays (stamps and values) and hands them here, so
that every frame is built once, with float64 columns named as the data model
says (:mod:`seq2seq_pose._validation`), whatever the file format.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from .._angles import yaw_to_quat
from .._validation import (
    ENCODER_FIELDS,
    GROUND_TRUTH_FIELDS,
    LASER_ATTRS,
    ODOM_FIELDS,
    STAMP,
    range_field,
)
from ..exceptions import ReaderError

NS_PER_S = 1_000_000_000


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


def _frame(stamps, values, fields) -> pd.DataFrame:
    """One float64 frame ``stamp, *fields`` built from a single 2D block."""
    stamps = np.asarray(stamps, np.float64)
    values = np.asarray(values, np.float64).reshape(len(stamps), len(fields))
    data = np.empty((len(stamps), len(fields) + 1))
    data[:, 0] = stamps
    data[:, 1:] = values
    return pd.DataFrame(data, columns=[STAMP, *fields])


def laser_frame(stamps, ranges, geometry: Mapping[str, float]) -> pd.DataFrame:
    """Laser frame: ``stamp, range_0000 ...`` with ``geometry`` in ``attrs``.

    Parameters
    ----------
    stamps : array-like of shape (n,)
    ranges : array-like of shape (n, n_beams)
    geometry : mapping
        ``angle_min, angle_increment, range_min, range_max`` (floats).
    """
    bad = {k: geometry[k] for k in LASER_ATTRS if not np.isfinite(geometry[k])}
    if bad:  # NaN geometry would make every beam angle NaN downstream
        name, value = next(iter(bad.items()))
        raise ReaderError(
            f"laser geometry {name} = {float(value)} is not finite "
            f"({len(bad)} of {', '.join(LASER_ATTRS)})"
        )
    ranges = np.asarray(ranges)
    n_beams = ranges.shape[1] if ranges.ndim == 2 else 0
    frame = _frame(stamps, ranges, [range_field(i) for i in range(n_beams)])
    frame.attrs.update({k: float(geometry[k]) for k in LASER_ATTRS})
    return frame


def odom_frame(stamps, values) -> pd.DataFrame:
    """Odometry frame ``stamp, x, y, qx, qy, qz, qw, vx, vy, wz``."""
    return _frame(stamps, values, ODOM_FIELDS)


def planar_odom_frame(stamps, x, y, yaw, vx=0.0, vy=0.0, wz=0.0) -> pd.DataFrame:
    """Odometry frame of planar poses (yaw -> quaternion about z)."""
    n = len(stamps)
    qx, qy, qz, qw = yaw_to_quat(np.asarray(yaw, np.float64))
    columns = [x, y, qx, qy, qz, qw, vx, vy, wz]
    return odom_frame(stamps, np.column_stack([np.broadcast_to(c, n) for c in columns]))


def pose_frame(stamps, values) -> pd.DataFrame:
    """Planar pose frame ``stamp, x, y, yaw`` (the ground-truth layout)."""
    return _frame(stamps, values, GROUND_TRUTH_FIELDS)


def encoder_frame(stamps, ticks) -> pd.DataFrame:
    """Encoder frame ``stamp, ticks_1 ... ticks_4`` (cumulative counts)."""
    return _frame(stamps, ticks, ENCODER_FIELDS)


def frame_layout(frame: pd.DataFrame) -> str | None:
    """Which message layout a topic frame has: ``"laser"``, ``"odom"``,
    ``"encoders"``, ``"pose"`` or ``None``."""
    fields = [str(c) for c in frame.columns if c != STAMP]
    if fields and fields == [range_field(i) for i in range(len(fields))]:
        return "laser"
    for layout, expected in (
        ("odom", ODOM_FIELDS),
        ("encoders", ENCODER_FIELDS),
        ("pose", GROUND_TRUTH_FIELDS),
    ):
        if sorted(fields) == sorted(expected):
            return layout
    return None


def reader_error(path, message: str) -> ReaderError:
    """A :class:`ReaderError` whose message starts with the file name."""
    return ReaderError(f"{path}: {message}")
