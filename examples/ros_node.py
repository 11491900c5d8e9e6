"""A ROS 1 node publishing the poses of a fitted model: the package's own node.

The node is part of the package, :mod:`seq2seq_pose.ros` (run it as
``seq2seq-pose ros --model m.zip`` or ``python -m seq2seq_pose.ros --model
m.zip``); this file is all a catkin package's ``scripts/`` entry needs to
start it with ``rosrun``::

    rosrun <your_package> ros_node.py --model m.zip _scan_topic:=/base_scan

It subscribes to the model's ``sensor_msgs/LaserScan`` and
``nav_msgs/Odometry`` topics, streams them through
:class:`~seq2seq_pose.StreamingPoseEstimator` (the recommended
``make_model(preset="best")`` model and the thesis networks alike) and
publishes ``~pose`` (``geometry_msgs/PoseWithCovarianceStamped``) and
``map -> odom`` on ``/tf`` per scan. Fit and save the model offline first,
in the safe model format (``seq2seq-pose fit ... --model m.zip``, or
:func:`~seq2seq_pose.save_model`). The commands, topics, parameters and what
the node does with bad messages: "On the robot" in the documentation.
"""

import sys

if __name__ == "__main__":
    from seq2seq_pose.ros import main

    sys.exit(main())
