"""The ROS 1 and ROS 2 example nodes (issue 13, item 7): both load the safe
model format with ``load_model`` and publish the estimator's poses. ROS is
not needed: stand-in ``rospy`` / ``rclpy`` modules record what the nodes do."""

import subprocess
import sys
import types
from pathlib import Path

import pytest

import seq2seq_pose

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


class Msg:
    """A message of any type: attributes made on first use."""

    def __init__(self, **fields):
        self.__dict__.update(fields)

    def __getattr__(self, name):
        value = Msg()
        setattr(self, name, value)
        return value


def laser_msg(stamp):
    return Msg(
        header=Msg(stamp=stamp), ranges=[1.0, 2.0], angle_min=-1.0,
        angle_increment=2.0, range_min=0.1, range_max=30.0,
    )  # fmt: skip


class FakeEstimator:
    topics_ = ("scan", "odom")

    def __init__(self, model):
        self.model, self.pushed = model, []

    def push(self, topic, stamp, fields):
        self.pushed.append((topic, stamp, fields))
        return (stamp, 1.0, 2.0, 0.5) if topic == "scan" else None


@pytest.fixture
def safe_loading(monkeypatch):
    loaded = []

    def load_model(path, **kwargs):
        loaded.append(str(path))
        return "the model"

    monkeypatch.setattr(seq2seq_pose, "load_model", load_model)
    monkeypatch.setattr(seq2seq_pose, "StreamingPoseEstimator", FakeEstimator)
    monkeypatch.syspath_prepend(str(EXAMPLES))
    return loaded


def message_modules(monkeypatch):
    for name, cls in (
        ("geometry_msgs", "PoseStamped"),
        ("nav_msgs", "Odometry"),
        ("sensor_msgs", "LaserScan"),
    ):
        package, msg = types.ModuleType(name), types.ModuleType(f"{name}.msg")
        setattr(msg, cls, type(cls, (Msg,), {}))
        package.msg = msg
        monkeypatch.setitem(sys.modules, name, package)
        monkeypatch.setitem(sys.modules, f"{name}.msg", msg)


def test_ros1_node_loads_the_safe_format_and_publishes(safe_loading, monkeypatch):
    published, subscribers = [], {}
    rospy = types.ModuleType("rospy")
    rospy.init_node = lambda name: None
    rospy.get_param = lambda name, default=None: default
    rospy.loginfo = lambda *args: None
    rospy.Time = types.SimpleNamespace(from_sec=lambda t: t)
    rospy.Publisher = lambda *a, **k: types.SimpleNamespace(publish=published.append)
    rospy.Subscriber = lambda topic, kind, cb, **k: subscribers.setdefault(topic, cb)

    def spin():
        subscribers["/scan"](laser_msg(Msg(to_sec=lambda: 12.5)))

    rospy.spin = spin
    monkeypatch.setitem(sys.modules, "rospy", rospy)
    message_modules(monkeypatch)
    import ros_node

    ros_node.main()
    assert safe_loading == ["model.zip"]
    assert sorted(subscribers) == ["/odom", "/scan"]
    (pose,) = published
    assert (pose.header.stamp, pose.pose.position.x, pose.pose.position.y) == (
        12.5, 1.0, 2.0)  # fmt: skip


def test_ros2_node_loads_the_safe_format_and_publishes(safe_loading, monkeypatch):
    published, subscriptions = [], {}

    class Node:
        def __init__(self, name):
            self.name = name

        def declare_parameter(self, name, default):
            return types.SimpleNamespace(value=default)

        def create_publisher(self, kind, topic, depth):
            return types.SimpleNamespace(publish=published.append)

        def create_subscription(self, kind, topic, callback, depth):
            subscriptions[topic] = callback

        def get_logger(self):
            return types.SimpleNamespace(info=lambda text: None)

        def destroy_node(self):
            pass

    rclpy = types.ModuleType("rclpy")
    rclpy.init = lambda: None
    rclpy.try_shutdown = lambda: None

    def spin(node):
        subscriptions["/scan"](laser_msg(Msg(sec=12, nanosec=500_000_000)))
        raise KeyboardInterrupt

    rclpy.spin = spin
    rclpy_node = types.ModuleType("rclpy.node")
    rclpy_node.Node = Node
    rclpy.node = rclpy_node
    monkeypatch.setitem(sys.modules, "rclpy", rclpy)
    monkeypatch.setitem(sys.modules, "rclpy.node", rclpy_node)
    message_modules(monkeypatch)
    import ros2_node

    ros2_node.main()
    assert safe_loading == ["model.zip"]
    assert sorted(subscriptions) == ["/odom", "/scan"]
    (pose,) = published
    assert (pose.header.stamp.sec, pose.header.stamp.nanosec) == (12, 500_000_000)
    assert pose.pose.orientation.w == pytest.approx(0.9689, abs=1e-4)


@pytest.mark.parametrize(
    "script, ros", [("ros_node.py", "rospy"), ("ros2_node.py", "rclpy")]
)
def test_without_ros_the_nodes_say_what_they_need(script, ros):
    try:
        __import__(ros)
    except ImportError:
        pass
    else:  # pragma: no cover - a machine with ROS
        pytest.skip(f"{ros} is installed")
    result = subprocess.run(
        [sys.executable, str(EXAMPLES / script)], capture_output=True, text=True,
        cwd=EXAMPLES, timeout=120,
    )  # fmt: skip
    assert result.returncode != 0
    assert "source your ROS" in result.stderr and "Traceback" not in result.stderr
