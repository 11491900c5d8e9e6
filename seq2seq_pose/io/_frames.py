"""What every reader shares: ROS stamps and topic names, errors naming the file,
and the data model's frame constructors.

Each reader collects plain arrays (stamps and values) and hands them to the
constructors of the data model (:mod:`seq2seq_pose.recording`, re-exported
here), so that every frame is built once, with float64 columns named as the
data model says, whatever the file format.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..exceptions import ReaderError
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
