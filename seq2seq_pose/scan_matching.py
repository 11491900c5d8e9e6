"""Scan matching: the front end of :mod:`seq2seq_pose.localization`, kept here
under its first name (imports and model files that name it keep working)."""

from .localization._front_end import (
    INCREMENT_FIELDS,
    MATCH_TOPIC,
    ScanMatcher,
    odometry_poses,
)
from .localization._registration import map_points

__all__ = [
    "INCREMENT_FIELDS",
    "MATCH_TOPIC",
    "ScanMatcher",
    "map_points",
    "odometry_poses",
]
