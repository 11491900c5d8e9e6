"""Writing recordings as ROS 1 bags or ROS 2 bag folders (rosbags' writers).

The message types and the type store are those of :mod:`._bag`, the reader,
so a written bag reads back to the same frames.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .._angles import yaw_to_quat
from .._robot import TICKS_PER_REV
from ..exceptions import RecordingError
from ..recording import (
    ENCODER_FIELDS,
    GROUND_TRUTH_FIELDS,
    LASER_ATTRS,
    ODOM_FIELDS,
    STAMP,
    check_recording,
    range_field,
)
from ._bag import (
    _TWO_PI,
    JOINT_STATE,
    LASER_SCAN,
    ODOMETRY,
    OMNI_DELTA,
    POSE_STAMPED,
    _typestore,
)
from ._frames import (
    frame_layout,
    ros_topic,
    split_stamps,
)


class _Messages:
    """Builds the ROS messages of one topic frame, row by row."""

    def __init__(self, store, version, topic, frame, ticks_per_rev, encoders):
        self.types = store.types
        self.version = version
        self.topic = topic
        self.frame = frame
        self.sec, self.nanosec = split_stamps(frame[STAMP].to_numpy())
        if self.sec.size and (self.sec.min() < 0 or self.sec.max() >= 2**31):
            raise RecordingError(
                f"topic {topic!r}: stamps must lie in [0, 2**31) s to be ROS times"
            )
        layout = frame_layout(frame)
        if layout is None:
            raise RecordingError(
                f"topic {topic!r}: columns {list(frame.columns)[:8]} match no message "
                f"layout: odometry {ODOM_FIELDS}, laser range_0000..., encoders "
                f"{ENCODER_FIELDS} or pose {GROUND_TRUTH_FIELDS}"
            )
        if layout == "encoders" and encoders == "omni_delta":
            self.msgtype, self.make = OMNI_DELTA, self._omni_delta
        else:
            self.msgtype, self.make = {
                "laser": (LASER_SCAN, self._laser),
                "odom": (ODOMETRY, self._odometry),
                "pose": (POSE_STAMPED, self._pose),
                "encoders": (JOINT_STATE, self._joints),
            }[layout]
        self.values = self._values(layout, ticks_per_rev, encoders)

    def _values(self, layout, ticks_per_rev, encoders):
        frame = self.frame
        if layout == "laser":
            missing = [k for k in LASER_ATTRS if k not in frame.attrs]
            if missing:
                raise RecordingError(
                    f"topic {self.topic!r}: laser frame without {missing} in "
                    "frame.attrs, needed for a LaserScan"
                )
            self.geometry = {k: float(frame.attrs[k]) for k in LASER_ATTRS}
            n_beams = frame.shape[1] - 1
            columns = [range_field(i) for i in range(n_beams)]
            # C order: each row is serialized as one contiguous float32 array.
            return np.ascontiguousarray(frame[columns].to_numpy(np.float32))
        if layout == "odom":
            return frame[list(ODOM_FIELDS)].to_numpy(np.float64)
        if layout == "pose":
            x, y, yaw = frame[list(GROUND_TRUTH_FIELDS)].to_numpy(np.float64).T
            return np.column_stack([x, y, *yaw_to_quat(yaw)])
        angles = frame[list(ENCODER_FIELDS)].to_numpy(np.float64) * (
            _TWO_PI / ticks_per_rev
        )
        if encoders == "joint_state":
            return np.ascontiguousarray(angles)
        return np.diff(angles, axis=0, prepend=np.zeros((1, 4)))

    def header(self, i, frame_id):
        t = self.types
        stamp = t["builtin_interfaces/msg/Time"](
            sec=int(self.sec[i]), nanosec=int(self.nanosec[i])
        )
        if self.version == 1:
            return t["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id=frame_id)
        return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def _pose_msg(self, x, y, qx, qy, qz, qw):
        t = self.types
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def _laser(self, i):
        g = self.geometry
        ranges = self.values[i]
        return self.types[LASER_SCAN](
            header=self.header(i, self.topic),
            angle_min=g["angle_min"],
            angle_max=g["angle_min"] + (len(ranges) - 1) * g["angle_increment"],
            angle_increment=g["angle_increment"],
            time_increment=0.0,
            scan_time=0.0,
            range_min=g["range_min"],
            range_max=g["range_max"],
            ranges=ranges,
            intensities=np.empty(0, np.float32),
        )

    def _odometry(self, i):
        t = self.types
        x, y, qx, qy, qz, qw, vx, vy, wz = self.values[i].tolist()
        vector = t["geometry_msgs/msg/Vector3"]
        return t[ODOMETRY](
            header=self.header(i, "odom"),
            child_frame_id="base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=self._pose_msg(x, y, qx, qy, qz, qw), covariance=np.zeros(36)
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=t["geometry_msgs/msg/Twist"](
                    linear=vector(x=vx, y=vy, z=0.0), angular=vector(x=0.0, y=0.0, z=wz)
                ),
                covariance=np.zeros(36),
            ),
        )

    def _pose(self, i):
        pose = self._pose_msg(*self.values[i].tolist())
        return self.types[POSE_STAMPED](header=self.header(i, "map"), pose=pose)

    def _joints(self, i):
        empty = np.empty(0, np.float64)
        return self.types[JOINT_STATE](
            header=self.header(i, "base_link"),
            name=[f"wheel_{k}" for k in range(1, 5)],
            position=self.values[i].copy(),
            velocity=empty,
            effort=empty,
        )

    def _omni_delta(self, i):
        d1, d2, d3, d4 = self.values[i].tolist()
        return self.types[OMNI_DELTA](
            header=self.header(i, "base_link"), dtheta1=d1, dtheta2=d2, dtheta3=d3,
            dtheta4=d4,
        )  # fmt: skip


def write_bag(
    recording,
    path,
    version=1,
    *,
    storage="mcap",
    encoders="joint_state",
    ticks_per_rev=TICKS_PER_REV,
):
    """Write a recording as a ROS 1 or ROS 2 bag that :func:`read_bag` reads back.

    Each topic ``key`` becomes the ROS topic ``/key``; its message type
    follows from its columns:

    - laser frames -> ``sensor_msgs/LaserScan`` (ranges as float32, as ROS
      stores them; geometry from ``frame.attrs``, float32 too);
    - odometry frames -> ``nav_msgs/Odometry``;
    - ``x, y, yaw`` frames (``ground_truth``) -> ``geometry_msgs/PoseStamped``
      (yaw as a quaternion about z; read back wrapped into (-pi, pi]);
    - encoder frames -> ``sensor_msgs/JointState`` with the cumulative wheel
      angles ``ticks * 2 pi / ticks_per_rev`` (rad) of joints ``wheel_1`` ...
      ``wheel_4``, or, with ``encoders="omni_delta"``, the MOnarCH
      ``monarch_msgs/FourWheelOmniDelta`` with the per-message increments
      (the first one from zero).

    Header stamps and bag times are the frame stamps, rounded to the
    nanosecond. The round trip ``read_bag(write_bag(rec))`` gives the same
    topics, stamps (to the nanosecond; bit-exact for epoch stamps) and values:
    bit-exact for odometry and x, y; float32 for ranges and laser geometry;
    to one rounding for yaw and encoder counts (relative 1e-15; integer counts
    come back as float64; the running sum of ``omni_delta`` adds up to one
    rounding per message).

    Parameters
    ----------
    recording : dict of str to pandas.DataFrame
    path : str or path-like
        The ``.bag`` file (``version=1``) or the bag folder (``version=2``) to
        create; it must not exist. Written in a temporary sibling and moved in
        place at the end, so a failure leaves nothing behind.
    version : {1, 2}, default=1
    storage : {"mcap", "sqlite3"}, default="mcap"
        ROS 2 storage plugin (``version=2`` only).
    encoders : {"joint_state", "omni_delta"}, default="joint_state"
        Message type of encoder topics.
    ticks_per_rev : float, default=27592
        Encoder counts per wheel turn.

    Returns
    -------
    path : pathlib.Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from seq2seq_pose.io import read_bag
    >>> import pandas as pd
    >>> rec = {"ground_truth": pd.DataFrame(
    ...     {"stamp": [1.0, 2.0], "x": [0.0, 1.0], "y": [0.0, 0.5], "yaw": [0.0, 0.1]})}
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     bag = write_bag(rec, pathlib.Path(tmp) / "run.bag")
    ...     read_bag(bag)["ground_truth"].round(6)
       stamp    x    y  yaw
    0    1.0  0.0  0.0  0.0
    1    2.0  1.0  0.5  0.1
    """
    if version not in (1, 2):
        raise ValueError(f"version must be 1 or 2, got {version!r}")
    if storage not in ("mcap", "sqlite3"):
        raise ValueError(f"storage must be 'mcap' or 'sqlite3', got {storage!r}")
    if encoders not in ("joint_state", "omni_delta"):
        raise ValueError(
            f"encoders must be 'joint_state' or 'omni_delta', got {encoders!r}"
        )
    path = Path(os.fspath(path))
    if path.exists():
        raise FileExistsError(f"{path} exists already; write_bag does not overwrite")
    store = _typestore(version)
    recording = check_recording(recording)
    topics = [
        _Messages(store, version, t, f, ticks_per_rev, encoders)
        for t, f in recording.items()
    ]
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        _write(topics, tmp / path.name, version, storage, store)
        os.replace(tmp / path.name, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


def _write(topics, path, version, storage, store) -> None:
    """Write the messages of all topics in time order."""
    if version == 1:
        from rosbags.rosbag1 import Writer

        writer, serialize = Writer(path), store.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer(path, version=Writer.VERSION_LATEST, storage_plugin=plugin)
        serialize = store.serialize_cdr
    ns = [m.sec * 1_000_000_000 + m.nanosec for m in topics]
    which = np.concatenate([np.full(len(t), k) for k, t in enumerate(ns)])
    rows = np.concatenate([np.arange(len(t)) for t in ns])
    order = np.lexsort((which, np.concatenate(ns)))  # by time, then topic
    with writer:
        connections = [
            writer.add_connection(ros_topic(m.topic), m.msgtype, typestore=store)
            for m in topics
        ]
        for k, i in zip(which[order].tolist(), rows[order].tolist()):
            m = topics[k]
            writer.write(connections[k], int(ns[k][i]), serialize(m.make(i), m.msgtype))
