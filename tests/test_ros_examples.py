"""The ROS example nodes: ``ros_node.py`` starts the package's ROS 1 node
(tested under a real master in test_ros.py), ``ros2_node.py`` wires the same
core (:class:`seq2seq_pose.ros.PoseNode`) to rclpy, which is not installable
here: stand-in ``rclpy`` and message modules record what it does."""

import runpy
import subprocess
import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

import seq2seq_pose
import seq2seq_pose.ros
from seq2seq_pose import DataWarning, make_model
from seq2seq_pose.datasets import make_monarch_run

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


class Msg:
    """A message of any type: attributes made on first use."""

    def __init__(self, **fields):
        self.__dict__.update(fields)

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        value = Msg()
        setattr(self, name, value)
        return value


def test_the_ros1_example_runs_the_package_node(monkeypatch):
    called = []
    monkeypatch.setattr(seq2seq_pose.ros, "main", lambda: called.append(1) or 0)
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(EXAMPLES / "ros_node.py"), run_name="__main__")
    assert exit_.value.code == 0 and called == [1]


@pytest.fixture(scope="module")
def best():
    run = make_monarch_run(duration=20.0, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        model = make_model(run, preset="best").set_params(pose__candidates=["odometry"])
        return model.fit(run), run


def message_modules(monkeypatch):
    for name, classes in (
        ("geometry_msgs", ("PoseWithCovarianceStamped", "TransformStamped")),
        ("nav_msgs", ("Odometry",)),
        ("sensor_msgs", ("LaserScan",)),
        ("tf2_msgs", ("TFMessage",)),
    ):
        package, msg = types.ModuleType(name), types.ModuleType(f"{name}.msg")
        for cls in classes:
            setattr(msg, cls, type(cls, (Msg,), {}))
        package.msg = msg
        monkeypatch.setitem(sys.modules, name, package)
        monkeypatch.setitem(sys.modules, f"{name}.msg", msg)


def test_the_ros2_sketch_streams_through_the_same_core(best, monkeypatch):
    model, run = best
    monkeypatch.setattr(seq2seq_pose, "load_model", lambda path: model)
    published, subscriptions = [], {}

    class Node:
        def __init__(self, name):
            self.name = name

        def declare_parameter(self, name, default):
            return types.SimpleNamespace(value=default)

        def create_publisher(self, kind, topic, depth):
            return types.SimpleNamespace(
                publish=lambda msg: published.append((topic, msg))
            )

        def create_subscription(self, kind, topic, callback, depth):
            subscriptions[topic] = callback

        def get_logger(self):
            return types.SimpleNamespace(info=print, warning=print)

        def destroy_node(self):
            pass

    scan, odom = run["scan"], run["odom"]

    def stamp(t):
        sec, nanosec = divmod(int(round(t * 1e9)), 10**9)
        return types.SimpleNamespace(sec=sec, nanosec=nanosec)

    def spin(node):
        for k in range(3):
            row = odom.iloc[k]
            orientation = Msg(x=row.qx, y=row.qy, z=row.qz, w=row.qw)
            subscriptions["odom"](
                Msg(
                    header=Msg(stamp=stamp(row.stamp)),
                    pose=Msg(pose=Msg(position=Msg(x=row.x, y=row.y),
                                      orientation=orientation)),
                    twist=Msg(twist=Msg(linear=Msg(x=row.vx, y=row.vy),
                                        angular=Msg(z=row.wz))),
                )
            )  # fmt: skip
            ranges = scan.filter(like="range_").iloc[k].tolist()
            geometry = {k: scan.attrs[k] for k in seq2seq_pose.ros._GEOMETRY}
            subscriptions["scan"](
                Msg(header=Msg(stamp=stamp(scan["stamp"].iloc[k])), ranges=ranges,
                    **geometry)
            )  # fmt: skip
        raise KeyboardInterrupt

    rclpy = types.ModuleType("rclpy")
    rclpy.init = rclpy.try_shutdown = lambda: None
    rclpy.spin = spin
    rclpy_node = types.ModuleType("rclpy.node")
    rclpy_node.Node = Node
    rclpy.node = rclpy_node
    monkeypatch.setitem(sys.modules, "rclpy", rclpy)
    monkeypatch.setitem(sys.modules, "rclpy.node", rclpy_node)
    message_modules(monkeypatch)
    monkeypatch.syspath_prepend(str(EXAMPLES))
    import ros2_node

    ros2_node.main()
    assert sorted(subscriptions) == ["/initialpose", "odom", "scan"]
    poses = [m for topic, m in published if topic == "~/pose"]
    tfs = [m for topic, m in published if topic == "/tf"]
    assert len(poses) == len(tfs) >= 2
    assert poses[0].header.frame_id == "map"
    assert (poses[0].header.stamp.sec, poses[0].header.stamp.nanosec) == (
        0, round(scan["stamp"].iloc[0] * 1e9))  # fmt: skip
    (tf,) = tfs[0].transforms
    assert (tf.header.frame_id, tf.child_frame_id) == ("map", "odom")
    assert len(poses[0].pose.covariance) == 36
    assert np.isfinite(poses[-1].pose.pose.position.x)


def test_without_rclpy_the_ros2_sketch_says_what_it_needs():
    try:
        __import__("rclpy")
    except ImportError:
        pass
    else:  # pragma: no cover - a machine with ROS 2
        pytest.skip("rclpy is installed")
    result = subprocess.run(
        [sys.executable, str(EXAMPLES / "ros2_node.py")], capture_output=True,
        text=True, cwd=EXAMPLES, timeout=120,
    )  # fmt: skip
    assert result.returncode != 0
    assert "source your ROS 2" in result.stderr and "Traceback" not in result.stderr
