"""A ROS 1 node publishing the poses of a fitted model online (a sketch).

It subscribes to the input topics of a :class:`~seq2seq_pose.PoseModel`
fitted with ``SyncTopics(method="previous")`` and causal filters (see
:class:`~seq2seq_pose.StreamingPoseEstimator`), pushes every message into a
:class:`~seq2seq_pose.StreamingPoseEstimator`, and publishes one
``geometry_msgs/PoseStamped`` per message of the reference topic (``scan2``)
on ``~pose``.

Fit and save the model offline first, in the safe model format (a zip that
:func:`~seq2seq_pose.load_model` reads without running pickled code), e.g.::

    model = PoseModel(sync=SyncTopics(method="previous"),
                      orientation=make_orientation_pipeline(model__causal=True),
                      position=make_position_pipeline(model__causal=True)).fit(run)
    save_model(model, "model.zip", overwrite=True)

then, with a ROS 1 master running (``roscore``) and the robot (or
``rosbag play``) publishing ``/scan``, ``/scan2`` and ``/odom``::

    rosrun <your_package> ros_node.py _model:=model.zip _frame_id:=odom

or ``python examples/ros_node.py _model:=model.zip`` in a sourced ROS
environment. The topic names of the model (``scan``, ``scan2``, ``odom``)
are mapped to ROS topics by ``TOPICS`` below; remap them as usual
(``scan2:=/rear_laser/scan``). Callbacks run in rospy's threads, one per
subscriber, so ``push`` is serialized with a lock.
"""

import threading

TOPICS = {"scan": "/scan", "scan2": "/scan2", "odom": "/odom"}  # model -> ROS


def scan_fields(msg) -> dict:
    """A sensor_msgs/LaserScan as the fields of a laser topic (with geometry)."""
    fields = {f"range_{i:04d}": r for i, r in enumerate(msg.ranges)}
    fields.update(
        angle_min=msg.angle_min,
        angle_increment=msg.angle_increment,
        range_min=msg.range_min,
        range_max=msg.range_max,
    )
    return fields


def odom_fields(msg) -> dict:
    """A nav_msgs/Odometry as the fields of the odom topic."""
    pose, twist = msg.pose.pose, msg.twist.twist
    q = pose.orientation
    return {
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


def main() -> None:
    import rospy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    from seq2seq_pose import StreamingPoseEstimator, load_model
    from seq2seq_pose._angles import yaw_to_quat

    rospy.init_node("seq2seq_pose")
    model = load_model(rospy.get_param("~model", "model.zip"))
    frame_id = rospy.get_param("~frame_id", "odom")
    estimator = StreamingPoseEstimator(model)
    publisher = rospy.Publisher("~pose", PoseStamped, queue_size=10)
    lock = threading.Lock()

    def callback(topic, to_fields):
        def on_message(msg):
            with lock:
                pose = estimator.push(topic, msg.header.stamp.to_sec(), to_fields(msg))
            if pose is None:  # not the reference topic, or warming up
                return
            stamp, x, y, yaw = pose
            out = PoseStamped()
            out.header.stamp = rospy.Time.from_sec(stamp)
            out.header.frame_id = frame_id
            out.pose.position.x, out.pose.position.y = x, y
            qx, qy, qz, qw = (float(v) for v in yaw_to_quat(yaw))
            out.pose.orientation.x, out.pose.orientation.y = qx, qy
            out.pose.orientation.z, out.pose.orientation.w = qz, qw
            publisher.publish(out)

        return on_message

    for topic in estimator.topics_:
        kind, to_fields = (
            (LaserScan, scan_fields)
            if topic.startswith("scan")
            else (Odometry, odom_fields)
        )
        rospy.Subscriber(TOPICS[topic], kind, callback(topic, to_fields), queue_size=50)
    rospy.loginfo("seq2seq_pose: streaming %s", list(estimator.topics_))
    rospy.spin()


if __name__ == "__main__":
    try:
        import rospy  # noqa: F401
    except ImportError:
        raise SystemExit(
            "examples/ros_node.py needs ROS 1 (rospy, geometry_msgs, nav_msgs, "
            "sensor_msgs): source your ROS environment (e.g. "
            "/opt/ros/noetic/setup.bash) and run it again"
        ) from None
    main()
