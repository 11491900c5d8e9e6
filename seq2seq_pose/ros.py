"""The ROS 1 node of a fitted model: ``seq2seq-pose ros --model m.zip``.

The node ``seq2seq_pose`` subscribes to a model's laser topics
(``sensor_msgs/LaserScan``) and odometry topic (``nav_msgs/Odometry``),
streams them through :class:`~seq2seq_pose.StreamingPoseEstimator` (the
recommended ``make_model(preset="best")`` model and the thesis networks
alike) and publishes, per scan, ``~pose``
(``geometry_msgs/PoseWithCovarianceStamped``) and the ``map -> odom``
transform on ``/tf``, as ROS localizers do. ``/initialpose`` (RViz's "2D
Pose Estimate") sets the start pose and restarts the stream.

This layer only converts messages to rows and poses to messages: the
checks of :class:`PoseNode` skip a bad message with one ``rospy.logwarn``
per kind (naming the topic and field) instead of stopping the node.

Debian's ROS 1 packages install rospy for the system Python
(``/usr/lib/python3/dist-packages``); when the running Python has no rospy,
:func:`import_ros` appends that folder *after* its own packages, so the
virtual environment's numpy and friends still win. See "On the robot" in the
documentation for the commands.

Examples
--------
>>> from types import SimpleNamespace as Msg
>>> stamp_seconds(Msg(secs=12, nsecs=500_000_000))
12.5
>>> transform_to_odom(pose=(1.0, 0.0, 0.0), odometry=(0.5, 0.0, 0.0)).tolist()
[0.5, 0.0, 0.0]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

from . import geometry
from ._angles import quat_to_yaw, yaw_to_quat
from ._atomic import write_text
from .exceptions import Seq2SeqPoseError
from .io._frames import stamps_from_ns
from .recording import is_range_field

__all__ = [
    "NODE_NAME",
    "PoseNode",
    "RosUnavailable",
    "import_ros",
    "main",
    "pose_message",
    "stamp_seconds",
    "transform_message",
    "transform_to_odom",
]

NODE_NAME = "seq2seq_pose"
# Where Debian's python3-rospy & co. put ROS 1 (for /usr/bin/python3).
DEBIAN_DIST_PACKAGES = "/usr/lib/python3/dist-packages"
# |q| this far from 1 is not a rotation a driver meant (float32 rounding of a
# unit quaternion is ~1e-7).
QUATERNION_TOLERANCE = 1e-3
ROS_PACKAGES = (
    "ros-core python3-rospy python3-sensor-msgs python3-nav-msgs "
    "python3-geometry-msgs python3-rosbag python3-tf2-ros"
)


class RosUnavailable(ImportError):
    """ROS 1 (rospy and the message packages) cannot be imported."""


def import_ros():
    """Import rospy and the message classes the node uses.

    From the running Python's own packages when it has them (a sourced ROS
    environment), else from Debian's ``/usr/lib/python3/dist-packages``,
    appended after every other entry of ``sys.path`` so that nothing there
    replaces a package of the virtual environment.

    Returns
    -------
    ros : types.SimpleNamespace
        ``rospy``, ``LaserScan``, ``Odometry``, ``PoseWithCovarianceStamped``,
        ``TransformStamped``, ``TFMessage``.

    Raises
    ------
    RosUnavailable
        With the packages to install.
    """
    from types import SimpleNamespace

    def load():
        import rospy
        from geometry_msgs.msg import PoseWithCovarianceStamped, TransformStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import LaserScan
        from tf2_msgs.msg import TFMessage

        return SimpleNamespace(
            rospy=rospy,
            LaserScan=LaserScan,
            Odometry=Odometry,
            PoseWithCovarianceStamped=PoseWithCovarianceStamped,
            TransformStamped=TransformStamped,
            TFMessage=TFMessage,
        )

    try:
        return load()
    except ImportError:
        pass
    if os.path.isdir(DEBIAN_DIST_PACKAGES) and DEBIAN_DIST_PACKAGES not in sys.path:
        sys.path.append(DEBIAN_DIST_PACKAGES)
    try:
        return load()
    except ImportError as exc:
        raise RosUnavailable(
            f"the ROS 1 node needs rospy and the sensor_msgs, nav_msgs, "
            f"geometry_msgs and tf2_msgs messages ({exc}); source a ROS 1 "
            f"environment, or on Debian: apt-get install {ROS_PACKAGES}"
        ) from None


def stamp_seconds(stamp) -> float:
    """A ROS 1 ``Time`` (``secs``, ``nsecs``) or ROS 2 one (``sec``,
    ``nanosec``) in float seconds, rounded as the bag reader rounds them."""
    if hasattr(stamp, "secs"):
        sec, nsec = stamp.secs, stamp.nsecs
    else:
        sec, nsec = stamp.sec, stamp.nanosec
    return float(stamps_from_ns(sec, nsec))


def transform_to_odom(pose, odometry) -> np.ndarray:
    """``map -> odom`` (x, y, yaw) from the robot's pose in the map and in the
    odometry frame: ``pose * odometry^-1``, so that ``map -> odom -> base``
    gives ``pose``."""
    odometry = np.asarray(odometry, np.float64)
    inverse = geometry.relative(odometry, np.zeros(3))
    return geometry.compose(np.asarray(pose, np.float64), inverse)


def _covariance_6x6(covariance) -> list[float]:
    """The (3, 3) covariance of x, y, yaw as ROS's row-major 6x6 of x, y, z and
    the rotations about x, y, z; zeros where the model gives none."""
    out = np.zeros((6, 6))
    if covariance is not None:
        index = np.array([0, 1, 5])
        out[np.ix_(index, index)] = covariance
    return out.reshape(-1).tolist()


class PoseNode:
    """The node's callbacks, without rospy: messages in, messages out.

    Parameters
    ----------
    model : PoseModel
        Fitted; streamed by :class:`~seq2seq_pose.StreamingPoseEstimator`.
    publish : callable
        ``publish(pose, header_stamp)``, called per released pose (a
        :class:`~seq2seq_pose._streaming.StreamedPose`, and the ROS stamp
        of its scan).
    warn : callable
        ``warn(text)``: a bad message (once per topic and kind).
    start : array-like of shape (3,) or None
        Start pose ``x, y, yaw`` for a model that integrates motion; None:
        the odometry's first pose.
    accept_inf : bool, default=True
        Pass ``+inf`` ranges (REP 117's "no return", which real lasers and
        the simulator report) to the model, which treats readings beyond
        ``range_max`` as invalid exactly as offline; False skips such a scan
        as bad. NaN and ``-inf`` ranges always make a scan bad.
    clock : callable, default=time.perf_counter
        For the receipt-to-publish latency.
    """

    def __init__(self, model, publish, warn, start=None, accept_inf=True, clock=None):
        from ._streaming import StreamingPoseEstimator

        self.estimator = StreamingPoseEstimator(model)
        self.publish, self.warn = publish, warn
        self.accept_inf = accept_inf
        self.clock = time.perf_counter if clock is None else clock
        self.absolute = self.estimator._tracker is None
        if start is not None and not self.absolute:
            self.estimator.reset(start=start)
        self.lock = threading.Lock()
        self.lasers = [t for t in self.estimator.topics_ if t in self.estimator._laser]
        self.beams = {
            t: sum(map(is_range_field, self.estimator.fields_[t])) for t in self.lasers
        }
        self.geometry = dict.fromkeys(self.lasers)
        tracker = getattr(model, "pose_", None)
        trained = getattr(getattr(tracker, "matcher_", None), "geometry_", None)
        scan = getattr(getattr(tracker, "matcher_", None), "scan_", None)
        if trained and scan in self.geometry:
            self.geometry[scan] = tuple(float(trained[k]) for k in _GEOMETRY)
        self.last_stamp: dict[str, float] = {}
        self.waiting: dict[float, tuple] = {}  # scan stamp -> (ROS stamp, receipt)
        self.warned: set = set()
        self.n_rejected: dict[str, int] = {}
        self.n_scans = 0
        self.n_poses = 0
        self.latencies: list[float] = []

    # -- checks ---------------------------------------------------------------
    def _reject(self, topic: str, kind: str, text: str) -> None:
        key = f"{topic}: {kind}"
        self.n_rejected[key] = self.n_rejected.get(key, 0) + 1
        if key not in self.warned:
            self.warned.add(key)
            self.warn(
                f"{NODE_NAME}: skipped a message of {topic}: {text} (further "
                f"messages with this problem are skipped and only counted)"
            )

    def _in_order(self, topic: str, ros_topic: str, stamp: float) -> bool:
        last = self.last_stamp.get(topic)
        if last is not None and stamp <= last:
            self._reject(
                ros_topic,
                "stamp",
                f"header.stamp {stamp:.6f} is not after the last one ({last:.6f}): "
                "out of order or from the past",
            )
            return False
        return True

    def _scan_values(self, topic: str, ros_topic: str, msg):
        ranges = np.asarray(msg.ranges, dtype=np.float64)
        if ranges.size != self.beams[topic]:
            self._reject(
                ros_topic,
                "beams",
                f"ranges has {ranges.size} beams, the model reads {self.beams[topic]}",
            )
            return None
        geometry_ = tuple(float(getattr(msg, k)) for k in _GEOMETRY)
        expected = self.geometry[topic]
        if expected is not None and not np.allclose(
            geometry_, expected, rtol=1e-6, atol=1e-9
        ):
            differ = [
                f"{k} {v:g} (expected {e:g})"
                for k, v, e in zip(_GEOMETRY, geometry_, expected, strict=True)
                if not math.isclose(v, e, rel_tol=1e-6, abs_tol=1e-9)
            ]
            self._reject(
                ros_topic, "geometry", f"another geometry: {', '.join(differ)}"
            )
            return None
        bad = np.isnan(ranges) | (np.isinf(ranges) & ~(self.accept_inf & (ranges > 0)))
        if bad.any():
            what = "NaN or -inf" if self.accept_inf else "NaN or inf"
            self._reject(
                ros_topic,
                "ranges",
                f"ranges has {int(bad.sum())} {what} value(s), first at beam "
                f"{int(np.flatnonzero(bad)[0])}",
            )
            return None
        if expected is None:
            self.geometry[topic] = geometry_
        return ranges, dict(zip(_GEOMETRY, geometry_, strict=True))

    def _odometry_values(self, topic: str, ros_topic: str, msg):
        pose, twist = msg.pose.pose, msg.twist.twist
        q = pose.orientation
        values = {
            "x": pose.position.x,
            "y": pose.position.y,
            "qx": q.x,
            "qy": q.y,
            "qz": q.z,
            "qw": q.w,
            "vx": twist.linear.x,
            "vy": twist.linear.y,
            "wz": twist.angular.z,
        }
        names = {
            "x": "pose.pose.position.x",
            "y": "pose.pose.position.y",
            "vx": "twist.twist.linear.x",
            "vy": "twist.twist.linear.y",
            "wz": "twist.twist.angular.z",
        }
        for field, value in values.items():
            if not math.isfinite(value):
                where = names.get(field) or f"pose.pose.orientation.{field[1:]}"
                self._reject(ros_topic, "not finite", f"{where} is {value}")
                return None
        norm = math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2)
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            self._reject(
                ros_topic,
                "quaternion",
                f"pose.pose.orientation has norm {norm:.6g}, not a unit quaternion",
            )
            return None
        fields = self.estimator.fields_[topic]
        missing = [f for f in fields if f not in values]
        if missing:  # a model fitted on other fields than a nav_msgs/Odometry's
            self._reject(ros_topic, "fields", f"the model reads {missing} too")
            return None
        return [values[f] for f in fields]

    # -- callbacks ------------------------------------------------------------
    def on_scan(self, topic: str, ros_topic: str, msg) -> None:
        """A ``sensor_msgs/LaserScan`` of model topic ``topic``."""
        receipt = self.clock()
        stamp = stamp_seconds(msg.header.stamp)
        with self.lock:
            self.n_scans += 1
            if not self._in_order(topic, ros_topic, stamp):
                return
            checked = self._scan_values(topic, ros_topic, msg)
            if checked is None:
                return
            ranges, geometry_ = checked
            names = filter(is_range_field, self.estimator.fields_[topic])
            fields = dict(zip(names, ranges, strict=True))
            fields.update(geometry_)
            if topic == self.estimator.reference_:
                self.waiting[stamp] = (msg.header.stamp, receipt)
            self._push(topic, ros_topic, stamp, fields)

    def on_odometry(self, topic: str, ros_topic: str, msg) -> None:
        """A ``nav_msgs/Odometry`` of model topic ``topic``."""
        stamp = stamp_seconds(msg.header.stamp)
        with self.lock:
            if not self._in_order(topic, ros_topic, stamp):
                return
            values = self._odometry_values(topic, ros_topic, msg)
            if values is not None:
                self._push(topic, ros_topic, stamp, values)

    def on_initial_pose(self, msg) -> None:
        """A ``geometry_msgs/PoseWithCovarianceStamped``: restart from it."""
        pose = msg.pose.pose
        q = pose.orientation
        norm = math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2)
        values = (pose.position.x, pose.position.y, norm)
        if not all(math.isfinite(v) for v in values) or abs(norm - 1.0) > 1e-3:
            self._reject(
                "/initialpose",
                "pose",
                "pose.pose is not finite or its orientation not a unit quaternion",
            )
            return
        yaw = float(quat_to_yaw(q.x, q.y, q.z, q.w))
        with self.lock:
            if self.absolute:
                self._reject(
                    "/initialpose",
                    "absolute",
                    "this model predicts absolute poses: the stream restarts, "
                    "the pose given is not used",
                )
                self.estimator.reset()
            else:
                self.estimator.reset(start=(pose.position.x, pose.position.y, yaw))
            self.last_stamp.clear()
            self.waiting.clear()

    def _push(self, topic, ros_topic, stamp, fields) -> None:
        try:
            poses = self.estimator.update(topic, stamp, fields)
        except Seq2SeqPoseError as exc:  # a message the checks above let through
            self._reject(ros_topic, "model", str(exc))
            return
        self.last_stamp[topic] = stamp
        for pose in poses:
            ros_stamp, receipt = self.waiting.pop(pose.stamp, (None, None))
            self.publish(pose, ros_stamp)
            self.n_poses += 1
            if receipt is not None:
                self.latencies.append(self.clock() - receipt)
        # Scans that never get a pose (skipped by the synchronization): forget.
        if len(self.waiting) > 2 * _MAX_WAITING:
            for old in sorted(self.waiting)[:-_MAX_WAITING]:
                del self.waiting[old]

    def stats(self) -> dict:
        """Counts and receipt-to-publish latencies (ms) so far."""
        latency = np.asarray(self.latencies) * 1e3
        return {
            "scans": self.n_scans,
            "poses": self.n_poses,
            "rejected": dict(self.n_rejected),
            "skipped_by_sync": dict(self.estimator.n_skipped_),
            "latency_ms": {
                "n": int(latency.size),
                "p50": float(np.percentile(latency, 50)) if latency.size else None,
                "p99": float(np.percentile(latency, 99)) if latency.size else None,
            },
        }


_GEOMETRY = ("angle_min", "angle_increment", "range_min", "range_max")
_MAX_WAITING = 100


def pose_message(out, pose, stamp, frame_id: str):
    """Fill ``out``, a ``geometry_msgs/PoseWithCovarianceStamped`` (ROS 1 or 2),
    with a :class:`~seq2seq_pose.StreamedPose` stamped ``stamp``."""
    out.header.stamp, out.header.frame_id = stamp, frame_id
    p = out.pose.pose
    p.position.x, p.position.y = float(pose.x), float(pose.y)
    q = [float(v) for v in yaw_to_quat(pose.yaw)]
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = q
    out.pose.covariance = _covariance_6x6(pose.covariance)
    return out


def transform_message(out, pose, stamp, parent: str, child: str):
    """Fill ``out``, a ``geometry_msgs/TransformStamped``, with the ``parent ->
    child`` (map -> odom) transform of a pose that has its odometry pose."""
    x, y, yaw = transform_to_odom((pose.x, pose.y, pose.yaw), pose.odometry)
    out.header.stamp, out.header.frame_id = stamp, parent
    out.child_frame_id = child
    out.transform.translation.x, out.transform.translation.y = float(x), float(y)
    r = out.transform.rotation
    r.x, r.y, r.z, r.w = (float(v) for v in yaw_to_quat(yaw))
    return out


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="seq2seq-pose ros",
        description=f"The ROS 1 node {NODE_NAME!r}: poses of a fitted model on "
        "~pose and map -> odom on /tf. ROS parameters (_name:=value) and "
        "remappings (from:=to) are passed to ROS.",
    )
    parser.add_argument("--model", required=True, help="a model file (save_model)")
    parser.add_argument(
        "--start-pose",
        nargs=3,
        type=float,
        metavar=("X", "Y", "YAW"),
        help="the first scan's pose in the map (m, m, rad); default: the "
        "odometry's first pose, or ~start_pose, until /initialpose",
    )
    return parser


def _param(rospy, name, default):
    return rospy.get_param(f"~{name}", default)


def main(argv=None) -> int:
    """Run the node until shutdown; the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # ROS's own arguments (remappings, _param:=value, __name:=...) are ROS's.
    args = _parser().parse_args([a for a in argv if ":=" not in a])
    # Spinning OpenMP threads slow torch down on a robot's small CPU.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from .persistence import load_model

    try:
        model = load_model(args.model)
    except (Seq2SeqPoseError, OSError, ValueError) as exc:
        print(
            f"seq2seq-pose ros: error: cannot load {args.model}: {exc}", file=sys.stderr
        )
        return 1
    try:
        ros = import_ros()
    except RosUnavailable as exc:
        print(f"seq2seq-pose ros: error: {exc}", file=sys.stderr)
        return 1
    rospy = ros.rospy
    rospy.init_node(NODE_NAME, argv=[sys.argv[0], *argv])
    start = args.start_pose or _param(rospy, "start_pose", None)
    frames = {
        "global": _param(rospy, "global_frame", "map"),
        "odom": _param(rospy, "odom_frame", "odom"),
    }
    tolerance = float(_param(rospy, "transform_tolerance", 0.0))
    pose_pub = rospy.Publisher("~pose", ros.PoseWithCovarianceStamped, queue_size=10)
    tf_pub = rospy.Publisher("/tf", ros.TFMessage, queue_size=100)

    def publish(pose, ros_stamp):
        stamp = rospy.Time.from_sec(pose.stamp) if ros_stamp is None else ros_stamp
        pose_pub.publish(
            pose_message(ros.PoseWithCovarianceStamped(), pose, stamp, frames["global"])
        )
        if pose.odometry is not None:
            later = stamp + rospy.Duration.from_sec(tolerance)
            tf = transform_message(
                ros.TransformStamped(), pose, later, frames["global"], frames["odom"]
            )
            tf_pub.publish(ros.TFMessage(transforms=[tf]))

    try:
        node = PoseNode(
            model,
            publish,
            rospy.logwarn,
            start=start,
            accept_inf=bool(_param(rospy, "accept_inf", True)),
        )
    except Seq2SeqPoseError as exc:
        rospy.logfatal(f"{NODE_NAME}: {exc}")
        print(f"seq2seq-pose ros: error: {exc}", file=sys.stderr)
        return 1
    if start is not None and node.absolute:
        rospy.logwarn(
            f"{NODE_NAME}: this model predicts absolute poses; the start pose "
            "is not used"
        )
    subscribers = []
    for topic in node.estimator.topics_:
        ros_topic = rospy.resolve_name(_param(rospy, f"{topic}_topic", topic))
        if topic in node.lasers:
            kind, callback = ros.LaserScan, node.on_scan
        else:
            kind, callback = ros.Odometry, node.on_odometry
        subscribers.append(
            rospy.Subscriber(
                ros_topic,
                kind,
                lambda msg, t=topic, r=ros_topic, cb=callback: cb(t, r, msg),
                queue_size=200,
            )
        )
        rospy.loginfo(f"{NODE_NAME}: model topic {topic!r} <- {ros_topic}")
    rospy.Subscriber(
        "/initialpose", ros.PoseWithCovarianceStamped, node.on_initial_pose
    )
    stats = _param(rospy, "stats_file", "")
    if stats:

        def write_stats():
            write_text(Path(stats), json.dumps(node.stats(), indent=2), overwrite=True)

        rospy.on_shutdown(write_stats)
    rospy.loginfo(
        f"{NODE_NAME}: streaming {list(node.estimator.topics_)} of {args.model}; "
        f"poses on {rospy.resolve_name('~pose')}"
    )
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
