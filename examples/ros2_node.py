"""A ROS 2 node publishing the poses of a fitted model online (a sketch).

The ROS 2 (``rclpy``) twin of the package's ROS 1 node
(:mod:`seq2seq_pose.ros`), on the same core: :class:`seq2seq_pose.ros.PoseNode`
checks and converts the messages and streams them through
:class:`~seq2seq_pose.StreamingPoseEstimator`; this file only wires it to
rclpy. It subscribes to the model's ``sensor_msgs/msg/LaserScan`` and
``nav_msgs/msg/Odometry`` topics (each model topic ``T`` from the parameter
``T_topic``, default ``T``) and publishes, per scan, ``~/pose``
(``geometry_msgs/msg/PoseWithCovarianceStamped``) and ``map -> odom`` on
``/tf``. rclpy is not installable on the machines this package is tested on,
so this sketch is tested with stand-in rclpy modules only.

Fit and save the model offline first, in the safe model format
(``seq2seq-pose fit ... --model model.zip``), then, in a sourced ROS 2
environment (e.g. ``source /opt/ros/humble/setup.bash``) with the robot or
``ros2 bag play`` publishing ``/scan`` and ``/odom``::

    python examples/ros2_node.py --ros-args -p model:=model.zip

The default executor is single-threaded, so the callbacks never run at once.
"""


def main() -> None:
    import rclpy
    from geometry_msgs.msg import PoseWithCovarianceStamped, TransformStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import LaserScan
    from tf2_msgs.msg import TFMessage

    from seq2seq_pose import load_model
    from seq2seq_pose.ros import NODE_NAME, PoseNode, pose_message, transform_message

    def ros2_stamp(seconds):
        msg = PoseWithCovarianceStamped().header.stamp
        msg.sec, msg.nanosec = divmod(int(round(seconds * 1e9)), 10**9)
        return msg

    class PoseNode2(Node):
        def __init__(self):
            super().__init__(NODE_NAME)
            model = load_model(self.declare_parameter("model", "model.zip").value)
            self.frames = (
                self.declare_parameter("global_frame", "map").value,
                self.declare_parameter("odom_frame", "odom").value,
            )
            self.pose_pub = self.create_publisher(
                PoseWithCovarianceStamped, "~/pose", 10
            )
            self.tf_pub = self.create_publisher(TFMessage, "/tf", 100)
            logger = self.get_logger()
            self.core = PoseNode(model, self.publish, logger.warning)
            for topic in self.core.estimator.topics_:
                name = self.declare_parameter(f"{topic}_topic", topic).value
                if topic in self.core.lasers:
                    kind, callback = LaserScan, self.core.on_scan
                else:
                    kind, callback = Odometry, self.core.on_odometry
                self.create_subscription(
                    kind, name, lambda m, t=topic, n=name, c=callback: c(t, n, m), 200
                )
            self.create_subscription(
                PoseWithCovarianceStamped, "/initialpose", self.core.on_initial_pose, 1
            )
            logger.info(f"streaming {list(self.core.estimator.topics_)}")

        def publish(self, pose, ros_stamp):
            stamp = ros2_stamp(pose.stamp) if ros_stamp is None else ros_stamp
            global_frame, odom_frame = self.frames
            msg = PoseWithCovarianceStamped()
            self.pose_pub.publish(pose_message(msg, pose, stamp, global_frame))
            if pose.odometry is not None:
                tf = transform_message(
                    TransformStamped(), pose, stamp, global_frame, odom_frame
                )
                self.tf_pub.publish(TFMessage(transforms=[tf]))

    rclpy.init()
    node = PoseNode2()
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
            "sensor_msgs, tf2_msgs): source your ROS 2 environment (e.g. "
            "/opt/ros/humble/setup.bash) and run it again"
        ) from None
    main()
