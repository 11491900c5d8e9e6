"""A ROS 2 node publishing the poses of a fitted model online (a sketch).

The ROS 2 (``rclpy``) twin of ``ros_node.py``: it subscribes to the input
topics of a :class:`~seq2seq_pose.PoseModel` fitted with
``SyncTopics(method="previous")`` and causal filters (see
:class:`~seq2seq_pose.StreamingPoseEstimator`), pushes every message into a
:class:`~seq2seq_pose.StreamingPoseEstimator`, and publishes one
``geometry_msgs/msg/PoseStamped`` per message of the reference topic on
``~/pose``.

Fit and save the model offline first, in the safe model format (a zip that
:func:`~seq2seq_pose.load_model` reads without running pickled code)::

    model = PoseModel(sync=SyncTopics(method="previous"),
                      orientation=make_orientation_pipeline(model__causal=True),
                      position=make_position_pipeline(model__causal=True)).fit(run)
    save_model(model, "model.zip", overwrite=True)

(``seq2seq-pose fit ... --model model.zip`` writes the same format), then, in
a sourced ROS 2 environment (e.g. ``source /opt/ros/humble/setup.bash``) with
the robot or ``ros2 bag play`` publishing ``/scan``, ``/scan2`` and ``/odom``::

    python examples/ros2_node.py --ros-args -p model:=model.zip -p frame_id:=odom

``ros_node.py`` must sit beside this file (the message conversions are
shared). Model topics map to ROS topics by ``TOPICS`` of ``ros_node.py``;
remap them as usual (``-r scan2:=/rear_laser/scan``). The default executor
is single-threaded, so the callbacks never run at once.
"""

from ros_node import TOPICS, odom_fields, scan_fields


def stamp_seconds(stamp) -> float:
    """A ``builtin_interfaces/msg/Time`` in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def main() -> None:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import LaserScan

    from seq2seq_pose import StreamingPoseEstimator, load_model
    from seq2seq_pose._angles import yaw_to_quat

    class PoseNode(Node):
        def __init__(self):
            super().__init__("seq2seq_pose")
            model_path = self.declare_parameter("model", "model.zip").value
            self.frame_id = self.declare_parameter("frame_id", "odom").value
            self.estimator = StreamingPoseEstimator(load_model(model_path))
            self.publisher = self.create_publisher(PoseStamped, "~/pose", 10)
            for topic in self.estimator.topics_:
                kind, to_fields = (
                    (LaserScan, scan_fields)
                    if topic.startswith("scan")
                    else (Odometry, odom_fields)
                )
                self.create_subscription(
                    kind, TOPICS[topic], self.callback(topic, to_fields), 50
                )
            self.get_logger().info(f"streaming {list(self.estimator.topics_)}")

        def callback(self, topic, to_fields):
            def on_message(msg):
                stamp = stamp_seconds(msg.header.stamp)
                pose = self.estimator.push(topic, stamp, to_fields(msg))
                if pose is None:  # not the reference topic, or warming up
                    return
                t, x, y, yaw = pose
                out = PoseStamped()
                sec, nanosec = divmod(int(round(t * 1e9)), 10**9)
                out.header.stamp.sec, out.header.stamp.nanosec = sec, nanosec
                out.header.frame_id = self.frame_id
                out.pose.position.x, out.pose.position.y = float(x), float(y)
                qx, qy, qz, qw = (float(v) for v in yaw_to_quat(yaw))
                out.pose.orientation.x, out.pose.orientation.y = qx, qy
                out.pose.orientation.z, out.pose.orientation.w = qz, qw
                self.publisher.publish(out)

            return on_message

    rclpy.init()
    node = PoseNode()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    try:
        import rclpy  # noqa: F401
    except ImportError:
        raise SystemExit(
            "examples/ros2_node.py needs ROS 2 (rclpy, geometry_msgs, nav_msgs, "
            "sensor_msgs): source your ROS 2 environment (e.g. "
            "/opt/ros/humble/setup.bash) and run it again"
        ) from None
    main()
