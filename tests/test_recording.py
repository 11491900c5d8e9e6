"""The data model's pose helpers: one reading of a topic's poses, one
interpolation, one body-frame motion."""

import numpy as np
import pandas as pd
import pytest

from seq2seq_pose import RecordingError
from seq2seq_pose.io import pose_frame_of
from seq2seq_pose.recording import (
    motion_between,
    planar_odom_frame,
    pose_frame,
    poses_at,
    synced_poses,
    topic_poses,
    yaw_of,
)


def _odom():
    yaw = np.array([0.0, 1.5, 3.0, -3.0, -1.5])  # crosses +-pi between 2 and 3
    return planar_odom_frame(np.arange(5.0), np.arange(5.0), 0.0, yaw)


def test_topic_poses_reads_yaw_or_quaternion_alike():
    odom = _odom()
    from_quaternion = topic_poses(odom, "odom")
    as_poses = pose_frame(odom["stamp"], from_quaternion[["x", "y", "yaw"]])
    np.testing.assert_allclose(from_quaternion["yaw"], [0.0, 1.5, 3.0, -3.0, -1.5])
    pd.testing.assert_frame_equal(topic_poses(as_poses, "poses"), as_poses)
    pd.testing.assert_frame_equal(pose_frame_of(odom, "odom"), from_quaternion)


def test_topic_poses_names_the_topic_in_its_errors():
    with pytest.raises(RecordingError, match="odom: needs a 'yaw' column"):
        topic_poses(_odom().drop(columns="qw"), "odom")
    bad = pose_frame([0.0, 1.0], [[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    with pytest.raises(RecordingError, match="gt: 1 non-finite pose"):
        topic_poses(bad, "gt")


def test_synced_poses_read_a_topic_of_a_synchronized_frame():
    odom = _odom()
    X = odom.drop(columns="stamp").add_prefix("odom.")
    poses = synced_poses(X, "odom")
    np.testing.assert_allclose(poses, topic_poses(odom)[["x", "y", "yaw"]])
    assert yaw_of(X) is None  # no bare yaw or quaternion columns
    with pytest.raises(RecordingError, match="'odom.yaw' column or the quaternion"):
        synced_poses(X[["odom.x", "odom.y"]], "odom")


def test_poses_at_interpolates_yaw_the_short_way_round():
    poses = topic_poses(_odom())
    at = poses_at(poses, [2.5, -1.0, 9.0])
    # halfway between 3.0 and -3.0 is +-pi, not 0
    assert abs(abs(at["yaw"].iloc[0]) - np.pi) < 1e-12
    np.testing.assert_allclose(at["x"], [2.5, 0.0, 4.0])  # held at the ends
    unwrapped = poses_at(poses, [3.0], wrap=False)["yaw"].iloc[0]
    np.testing.assert_allclose(unwrapped, 2 * np.pi - 3.0)


def test_poses_at_on_a_frame_of_other_stamps_matches_the_topic_on_its_own():
    poses = topic_poses(_odom())
    pd.testing.assert_frame_equal(poses_at(poses, poses["stamp"]), poses)


def test_motion_between_is_the_body_frame_motion():
    odom = planar_odom_frame([0.0, 1.0], [0.0, 0.0], [0.0, 1.0], [np.pi / 2] * 2)
    np.testing.assert_allclose(motion_between(odom, 0, 0.5), [0.5, 0, 0], atol=1e-12)
    np.testing.assert_allclose(motion_between(odom, 1, 0), [-1, 0, 0], atol=1e-12)
