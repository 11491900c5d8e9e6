"""Read ROS 1 and ROS 2 bags as recordings, through ``rosbags``.

The message types read, and the frames they become, are listed in
:func:`read_bag`; :mod:`._bag_write` writes recordings back with the same
types.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import shutil
import tempfile
import warnings
from collections import Counter
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from .._angles import quat_to_yaw
from .._robot import TICKS_PER_REV
from .._warnings import external_stacklevel
from ..exceptions import DataWarning, ReaderError
from ..recording import (
    ENCODER_FIELDS,
    LASER_ATTRS,
    ODOM_FIELDS,
    check_recording,
)
from ._files import file_problem
from ._frames import (
    check_laser_geometry,
    check_stamps,
    check_unit_quaternions,
    encoder_frame,
    laser_frame,
    negative_ranges_to_nan,
    odom_frame,
    pose_frame,
    reader_error,
    ros_topic,
    stamps_from_ns,
    topic_key,
)

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COV_STAMPED = "geometry_msgs/msg/PoseWithCovarianceStamped"
OMNI_DELTA = "monarch_msgs/msg/FourWheelOmniDelta"

# monarch_msgs/FourWheelOmniDelta.msg, verbatim (the MOnarCH robot's message package).
OMNI_DELTA_MSG = """\
#use standard header
Header header

#one float for each wheel. measurements in radians
float64 dtheta1
float64 dtheta2
float64 dtheta3
float64 dtheta4
"""

_ROS2_SUFFIXES = (".mcap", ".db3")
_TWO_PI = 2.0 * np.pi


@functools.cache
def _typestore(version: int):
    """The rosbags typestore of ROS 1 Noetic or the latest ROS 2 LTS, with
    ``FourWheelOmniDelta`` registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if version == 1 else Stores.LATEST)
    store.register(get_types_from_msg(OMNI_DELTA_MSG, OMNI_DELTA))
    return store


# --------------------------------------------------------------------------- reading
class _Topic:
    """Collects the messages of one topic as plain rows; builds its frame once."""

    n_values: int

    def __init__(self, topic: str):
        self.topic = topic
        self.rows: list[tuple] = []

    def fail(self, message: str) -> ReaderError:
        return ReaderError(f"topic {self.topic!r}, message {len(self.rows)}: {message}")

    def table(self) -> tuple[np.ndarray, np.ndarray]:
        """Stamps (s) and the ``(n, n_values)`` value block; header stamps no
        robot produces are a ReaderError naming the message."""
        data = np.array(self.rows, dtype=np.float64).reshape(-1, 2 + self.n_values)
        check_stamps(data[:, 0], data[:, 1], self.topic)
        return stamps_from_ns(data[:, 0], data[:, 1]), data[:, 2:]


class _Odometry(_Topic):
    n_values = len(ODOM_FIELDS)

    def add(self, msg):
        s, pose, twist = msg.header.stamp, msg.pose.pose, msg.twist.twist
        p, q, v, w = pose.position, pose.orientation, twist.linear, twist.angular
        self.rows.append(
            (s.sec, s.nanosec, p.x, p.y, q.x, q.y, q.z, q.w, v.x, v.y, w.z)
        )

    def frame(self, ticks_per_rev):
        stamps, values = self.table()
        check_unit_quaternions(values[:, 2:6], self.topic)
        return odom_frame(stamps, values)


class _Pose(_Topic):
    n_values = 6  # x, y, qx, qy, qz, qw

    def pose(self, msg):
        return msg.pose

    def add(self, msg):
        s, pose = msg.header.stamp, self.pose(msg)
        p, q = pose.position, pose.orientation
        self.rows.append((s.sec, s.nanosec, p.x, p.y, q.x, q.y, q.z, q.w))

    def frame(self, ticks_per_rev):
        stamps, v = self.table()
        zero = np.flatnonzero(~np.any(v[:, 2:], axis=1))
        if zero.size:
            raise ReaderError(
                f"topic {self.topic!r}: message {zero[0]} has an all-zero quaternion "
                f"({zero.size} such message(s)); its yaw is undefined"
            )
        check_unit_quaternions(v[:, 2:6], self.topic)
        yaw = quat_to_yaw(v[:, 2], v[:, 3], v[:, 4], v[:, 5])
        return pose_frame(stamps, np.column_stack([v[:, 0], v[:, 1], yaw]))


class _PoseCov(_Pose):
    def pose(self, msg):
        return msg.pose.pose


class _JointState(_Topic):
    n_values = len(ENCODER_FIELDS)

    def __init__(self, topic):
        super().__init__(topic)
        self.names = None

    def add(self, msg):
        position = msg.position
        if len(position) != self.n_values:
            raise self.fail(
                f"JointState with {len(position)} positions; read_bag reads "
                f"JointState as the {self.n_values} wheel angles of a 4-wheel base"
            )
        if self.names is None:
            self.names = list(msg.name)
        elif msg.name != self.names:
            raise self.fail(f"joint names {list(msg.name)} differ from {self.names}")
        s = msg.header.stamp
        self.rows.append((s.sec, s.nanosec, *position))

    def frame(self, ticks_per_rev):
        stamps, angles = self.table()
        frame = encoder_frame(stamps, angles * (ticks_per_rev / _TWO_PI))
        frame.attrs["joint_names"] = list(self.names or [])
        return frame


class _OmniDelta(_Topic):
    n_values = len(ENCODER_FIELDS)

    def add(self, msg):
        s = msg.header.stamp
        row = (s.sec, s.nanosec, msg.dtheta1, msg.dtheta2, msg.dtheta3, msg.dtheta4)
        self.rows.append(row)

    def frame(self, ticks_per_rev):
        # Deltas are increments between consecutive messages in publication
        # order; their running sum is the cumulative wheel angle.
        stamps, deltas = self.table()
        ticks = np.cumsum(deltas, axis=0) * (ticks_per_rev / _TWO_PI)
        return encoder_frame(stamps, ticks)


class _LaserScan(_Topic):
    def __init__(self, topic):
        super().__init__(topic)
        self.ranges: list[np.ndarray] = []
        self.geometry: tuple | None = None
        self.n_changed = 0
        self.other: dict[int, tuple] = {}  # message -> (angle_min, increment)

    def add(self, msg):
        ranges = msg.ranges
        geometry = (msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max)
        if self.geometry is None:
            self.geometry = geometry
        elif len(ranges) != len(self.ranges[0]):
            self.other[len(self.rows)] = (msg.angle_min, msg.angle_increment)
        elif geometry != self.geometry:
            self.n_changed += 1
        s = msg.header.stamp
        self.rows.append((s.sec, s.nanosec))
        self.ranges.append(ranges)

    def _resampled(self) -> np.ndarray:
        """Every message on the beams of the first (nearest beam at each angle;
        NaN where a message has no beam), with one warning naming the counts."""
        n0 = len(self.ranges[0])
        angle_min, increment = self.geometry[:2]
        angles = angle_min + increment * np.arange(n0)
        out = np.full((len(self.ranges), n0), np.nan)
        for i, ranges in enumerate(self.ranges):
            ranges = np.asarray(ranges, np.float64)
            if i not in self.other:
                out[i] = ranges
                continue
            a_min, inc = self.other[i]
            if inc > 0 and np.isfinite(inc):
                index = np.rint((angles - a_min) / inc).astype(np.int64)
            else:  # no usable geometry: beam by beam
                index = np.arange(n0)
            ok = (index >= 0) & (index < len(ranges))
            out[i, ok] = ranges[index[ok]]
        counts = Counter(len(r) for r in self.ranges)
        listing = ", ".join(f"{n} beams in {k}" for n, k in counts.items())
        warnings.warn(
            f"topic {self.topic!r}: the beam count varies ({listing} message(s)); "
            f"resampled every message to the {n0} beams of the first (the nearest "
            "beam at each of its angles; NaN, read as no return, where a message "
            "has none)",
            DataWarning,
            stacklevel=external_stacklevel(),
        )
        return out

    def frame(self, ticks_per_rev):
        if self.n_changed:
            warnings.warn(
                f"topic {self.topic!r}: the scan geometry changes in "
                f"{self.n_changed} message(s); kept that of the first",
                DataWarning,
                stacklevel=external_stacklevel(),
            )
        data = np.array(self.rows, dtype=np.float64).reshape(-1, 2)
        check_stamps(data[:, 0], data[:, 1], self.topic)
        geometry = dict(zip(LASER_ATTRS, self.geometry))
        check_laser_geometry(geometry, len(self.ranges[0]), self.topic)
        ranges = self._resampled() if self.other else np.stack(self.ranges)
        ranges = negative_ranges_to_nan(ranges, self.topic)
        return laser_frame(stamps_from_ns(data[:, 0], data[:, 1]), ranges, geometry)


_READERS = {
    LASER_SCAN: _LaserScan,
    ODOMETRY: _Odometry,
    JOINT_STATE: _JointState,
    POSE_STAMPED: _Pose,
    POSE_COV_STAMPED: _PoseCov,
    OMNI_DELTA: _OmniDelta,
}


def _reader_class(msgtype: str | None):
    """The collector of a message type; ``FourWheelOmniDelta`` of any package."""
    if msgtype and msgtype.endswith("/FourWheelOmniDelta"):
        return _OmniDelta
    return _READERS.get(msgtype)


def _ros2_metadata(path: Path) -> dict:
    """A ``metadata.yaml`` for a bare ``.mcap`` or ``.db3`` file of a ROS 2 bag."""
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

    mcap = path.suffix == ".mcap"
    storage = (McapReader if mcap else Sqlite3Reader)(path)
    storage.open()
    try:
        connections, meta = list(storage.connections), storage.metadata
    finally:
        storage.close()
    return {
        "rosbag2_bagfile_information": {
            "version": 8,
            "storage_identifier": "mcap" if mcap else "sqlite3",
            "relative_file_paths": [path.name],
            "duration": {"nanoseconds": int(meta.duration)},
            "starting_time": {
                "nanoseconds_since_epoch": int(
                    meta.start_time if meta.message_count else 0
                )
            },
            "message_count": int(meta.message_count),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": c.topic,
                        "type": c.msgtype,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": "",
                    },
                    "message_count": int(c.msgcount),
                }
                for c in connections
            ],
        }
    }


@contextlib.contextmanager
def _bag_location(path: Path):
    """What ``AnyReader`` opens for ``path``: the ``.bag`` file, the ROS 2 bag
    folder, or (for a bare ``.mcap`` / ``.db3`` file) a temporary folder with
    the file and a written ``metadata.yaml``."""
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise ReaderError("a folder, but not a ROS 2 bag (no metadata.yaml)")
        yield path
        return
    if path.stat().st_size == 0:
        raise ReaderError("the file is empty")
    if path.suffix == ".bag":
        yield path
    elif path.suffix in _ROS2_SUFFIXES:
        if (path.parent / "metadata.yaml").is_file():
            yield path.parent  # a file of a ROS 2 bag folder: read the bag
            return
        with tempfile.TemporaryDirectory(prefix="seq2seq_pose_bag_") as tmp:
            folder = Path(tmp) / path.stem
            folder.mkdir()
            _link_or_copy(path, folder / path.name)
            text = json.dumps(_ros2_metadata(path))  # JSON is valid YAML
            (folder / "metadata.yaml").write_text(text, encoding="utf-8")
            yield folder
    else:
        raise ReaderError(
            "not a bag: expected a .bag file, a ROS 2 bag folder, .mcap or .db3"
        )


def _link_or_copy(source: Path, target: Path) -> None:
    try:
        target.symlink_to(source.resolve())
    except OSError:  # e.g. Windows without symlink rights
        shutil.copyfile(source, target)


def _select(available: Mapping[str, str | None], topics) -> list[str]:
    """The topics to read: all supported ones, or the requested ones (checked)."""
    listing = ", ".join(f"{t} ({m})" for t, m in sorted(available.items()))
    if topics is None:
        chosen = [t for t, m in available.items() if _reader_class(m)]
        if not chosen:
            raise ReaderError(
                f"no topic of a supported message type; the bag has {listing}"
            )
        return sorted(chosen)
    if isinstance(topics, str):
        topics = [topics]
    chosen = []
    for name in topics:
        topic = ros_topic(name)
        if topic not in available:
            raise ReaderError(
                f"no topic {topic!r}; the bag has {listing or 'no topics'}"
            )
        if not _reader_class(available[topic]):
            raise ReaderError(
                f"topic {topic!r} has message type {available[topic]!r}, which "
                f"read_bag does not read; supported: {sorted(_READERS)}"
            )
        chosen.append(topic)
    return list(dict.fromkeys(chosen))


def _frame_keys(chosen: Iterable[str], available, rename) -> dict[str, str]:
    if rename:
        unknown = [t for t in rename if ros_topic(t) not in available]
        if unknown:
            raise ReaderError(f"rename names topic(s) {unknown} that the bag lacks")
    keys: dict[str, str] = {}
    for topic in chosen:
        key = topic_key(topic, rename)
        clash = [t for t, k in keys.items() if k == key]
        if clash:
            raise ReaderError(
                f"topics {clash[0]!r} and {topic!r} both become frame {key!r}; "
                "give one another name with rename="
            )
        keys[topic] = key
    return keys


def read_bag(path, topics=None, rename=None, *, ticks_per_rev=TICKS_PER_REV):
    """Read a ROS 1 or ROS 2 bag into a recording.

    Parameters
    ----------
    path : str or path-like
        A ROS 1 ``.bag`` file, a ROS 2 bag folder (with ``metadata.yaml``), or
        one ``.mcap`` / ``.db3`` file (inside a bag folder: the whole bag is
        read; alone: read with the topics it declares).
    topics : list of str, default=None
        Topics to read (``"/scan"`` or ``"scan"``). ``None`` reads every topic
        of a supported message type and skips the others (``/tf`` ...); a
        requested topic that is missing or of an unsupported type is an error.
    rename : dict of str to str, default=None
        Topic -> frame key. By default the key is the topic without its
        leading ``/``, with ``/`` replaced by ``_`` (``/front/scan`` ->
        ``front_scan``).
    ticks_per_rev : float, default=27592
        Encoder counts per wheel turn, to turn wheel angles (JointState,
        FourWheelOmniDelta) into the ``ticks_*`` counts of the data model.

    Returns
    -------
    recording : dict of str to pandas.DataFrame
        One float64 frame per topic, stamped by the message headers (not the
        receive times); stamps out of order are sorted and duplicates dropped,
        each with a :class:`~seq2seq_pose.DataWarning`. By message type:

        - ``sensor_msgs/LaserScan``: ``range_0000 ...``, geometry
          (``angle_min, angle_increment, range_min, range_max``) in
          ``frame.attrs``. Ranges are float32 in ROS: they come back as the
          float64 of those values (``1.07`` reads as ``1.0700000524520874``).
        - ``nav_msgs/Odometry``: ``x, y, qx, qy, qz, qw`` (pose) and ``vx, vy,
          wz`` (twist linear x, y and angular z).
        - ``sensor_msgs/JointState`` (4 joints, in message order; names in
          ``attrs["joint_names"]``): ``ticks_1 ... ticks_4``, the wheel angles
          in encoder counts, ``radians * ticks_per_rev / (2 pi)``.
        - ``FourWheelOmniDelta`` (MOnarCH, ``monarch_msgs``; any package):
          ``ticks_1 ... ticks_4``, the running sum of the per-message wheel
          deltas (the first one included), in encoder counts.
        - ``geometry_msgs/PoseStamped``, ``PoseWithCovarianceStamped``:
          ``x, y, yaw`` (planar pose, the ground-truth layout; z, roll and
          pitch dropped).

    Raises
    ------
    ReaderError
        Missing, empty, truncated or corrupt file; a requested topic missing
        (the message lists the topics the bag has) or of an unsupported type
        (named); values no robot produces, naming the topic and message: a
        header stamp with negative seconds (a ROS 1 ``0xFFFFFFFF`` read as
        -1) or more than a week from its topic's median stamp, an orientation
        quaternion whose norm is not 1 (within 0.01), a laser
        ``angle_increment`` of 0.

    Warns
    -----
    DataWarning
        A laser topic whose beam count varies (real drivers alternate 180
        and 181 beams): every message is resampled to the geometry of the
        first (the nearest beam at each of its angles; NaN, which
        :class:`~seq2seq_pose.LidarDecimator` reads as no return, where a
        message has no beam there), with one warning naming the counts.
        Negative range readings (no laser measures them: corrupt messages)
        become NaN, with one warning naming their count and first message;
        readings beyond ``range_max`` are kept (the no-return convention of
        many drivers, e.g. 81.9 m; read downstream as no return).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from seq2seq_pose.io import write_bag
    >>> import pandas as pd
    >>> scan = pd.DataFrame({"stamp": [0.5], "range_0000": [1.5], "range_0001": [2.0]})
    >>> scan.attrs.update(angle_min=-0.5, angle_increment=1.0, range_min=0.1,
    ...                   range_max=30.0)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     bag = write_bag({"scan": scan}, pathlib.Path(tmp) / "run.bag")
    ...     rec = read_bag(bag, topics=["/scan"], rename={"/scan": "front"})
    >>> rec["front"]
       stamp  range_0000  range_0001
    0    0.5         1.5         2.0
    >>> rec["front"].attrs["range_max"]
    30.0

    The Intel Research Lab bag shipped with the package (a few seconds):

    >>> from importlib.resources import files
    >>> bag = files("seq2seq_pose.datasets") / "data/intel/intel.orig.bag"
    >>> {k: f.shape for k, f in read_bag(bag).items()}  # doctest: +SKIP
    {'odom': (26915, 10), 'scan': (13631, 181)}
    """
    from rosbags.highlevel import AnyReader

    path = Path(os.fspath(path))
    problem = file_problem(path, folder_ok=True)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        raise reader_error(path, problem)
    try:
        with (
            _bag_location(path) as location,
            AnyReader([location], default_typestore=_typestore(2)) as reader,
        ):
            available = {t: info.msgtype for t, info in reader.topics.items()}
            chosen = _select(available, topics)
            keys = _frame_keys(chosen, available, rename)
            frames = _read_messages(reader, chosen, ticks_per_rev)
    except ReaderError as exc:
        raise reader_error(path, str(exc)) from exc.__cause__
    except Exception as exc:  # any failure of the decoder means a bad file
        raise reader_error(
            path, f"cannot read the bag; truncated or corrupt? ({_describe(exc)})"
        ) from exc
    missing = [t for t in chosen if t not in frames]
    if missing and (topics is not None or not frames):
        raise reader_error(path, f"topic(s) {missing} have no messages")
    return check_recording({keys[t]: f for t, f in frames.items()})


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


def _read_messages(reader, chosen, ticks_per_rev) -> dict:
    """Deserialize the messages of ``chosen`` topics; one frame per topic."""
    store = reader.typestore
    deserialize = store.deserialize_cdr if reader.is2 else store.deserialize_ros1
    connections = [c for c in reader.connections if c.topic in chosen]
    collectors = {}
    for c in connections:
        cls = _reader_class(c.msgtype)
        known = collectors.get(c.topic)
        if known is not None and type(known) is not cls:
            raise ReaderError(f"topic {c.topic!r} mixes message types")
        collectors[c.topic] = known or cls(c.topic)
    adders = {t: c.add for t, c in collectors.items()}
    done = 0
    try:
        for connection, _, raw in reader.messages(connections=connections):
            adders[connection.topic](deserialize(raw, connection.msgtype))
            done += 1
    except ReaderError:
        raise
    except Exception as exc:
        raise ReaderError(
            f"cannot read past message {done} of the bag; truncated or corrupt? "
            f"({_describe(exc)})"
        ) from exc
    return {t: c.frame(ticks_per_rev) for t, c in collectors.items() if c.rows}
