"""Wheel odometry: encoder ticks to poses, and its calibration.

:class:`MecanumOdometry` integrates the wheel encoders of a mecanum base
(the thesis's ground truth); :func:`calibrate_odometry` fits its wheel
matrix to ground-truth motion.

Examples
--------
>>> from seq2seq_pose.odometry import MecanumOdometry
>>> MecanumOdometry().ticks_per_rev
27592
"""

from ._calibration import calibrate_odometry
from ._kinematics import MecanumOdometry

__all__ = ["MecanumOdometry", "calibrate_odometry"]
