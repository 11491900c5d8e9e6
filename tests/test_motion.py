"""Motion targets and consecutive-scan features for the networks."""

import numpy as np
import pytest

from seq2seq_pose import PoseTracker, RecordingError, SyncTopics, geometry
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.motion import MotionFeatures, motion_targets
from seq2seq_pose.pipelines import make_motion_pipeline

TRUTH = ["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]


@pytest.fixture(scope="module")
def frame():
    run = make_monarch_run(duration=20.0, trajectory="train", random_state=5)
    topics = {t: run[t] for t in ("scan", "odom", "ground_truth")}
    return SyncTopics(reference="scan", method="linear").fit_transform(topics)


def test_motion_targets_integrate_back_to_the_poses(frame):
    truth = frame[TRUTH].to_numpy()
    back = geometry.integrate(truth[0], motion_targets(truth))
    np.testing.assert_allclose(back[:, :2], truth[:, :2], atol=1e-9)


def test_motion_targets_against_odometry_are_its_corrections(frame):
    truth = frame[TRUTH].to_numpy()
    odom = truth.copy()
    odom[:, :2] *= 1.1  # a scale error of the odometry
    corrections = motion_targets(truth, odom)
    np.testing.assert_allclose(
        geometry.increments(odom) + corrections, geometry.increments(truth), atol=1e-9
    )


def test_motion_features_difference_and_pair(frame):
    diff = MotionFeatures().fit(frame)
    out = diff.transform(frame)
    assert list(out.columns) == list(diff.get_feature_names_out())
    assert out.shape == (len(frame), 689 + 3)
    assert (out.iloc[0] == 0).all()  # row 0: no change yet
    assert out.filter(like="delta_").abs().to_numpy().max() <= 1.0  # clipped
    np.testing.assert_allclose(
        out["scan.delta_0100"].iloc[1:],
        np.clip(np.diff(frame["scan.range_0100"]), -1, 1),
    )
    pair = MotionFeatures(mode="pair").fit_transform(frame)
    assert pair.shape[1] == 2 * 689 + 3
    np.testing.assert_array_equal(
        pair["scan.previous_0005"].iloc[1:], frame["scan.range_0005"].iloc[:-1]
    )


def test_motion_features_need_a_laser_and_odometry(frame):
    with pytest.raises(RecordingError, match="no laser columns"):
        MotionFeatures().fit(frame[["stamp", "odom.x", "odom.y"]])
    with pytest.raises(RecordingError, match="missing column"):
        MotionFeatures(odometry="wheels").fit(frame)


@pytest.mark.parametrize("network", ["lstm", "seq2seq"])
def test_thesis_networks_learn_motion_inside_pose_tracker(frame, network):
    epochs = (
        {"model__estimator__max_epochs": 1}
        if network == "lstm"
        else {
            "model__max_epochs": 1,
            "model__hidden_size": 8,
            "model__embedding_dim": 4,
        }
    )
    pipe = make_motion_pipeline(network, decimate__steps={"scan": 23}, **epochs)
    y = frame[TRUTH].to_numpy()
    tracker = PoseTracker(
        network=pipe, candidates=["odometry", "network"], n_splits=1, horizons=(1.0,)
    ).fit(frame, y)
    assert set(tracker.cv_results_) == {"odometry", "network"}
    poses = tracker.predict(frame, start=y[0])
    assert poses.shape == (len(frame), 3) and np.isfinite(poses).all()


def test_make_motion_pipeline_rejects_unknown_networks():
    from seq2seq_pose import ConfigError

    with pytest.raises(ConfigError, match="'lstm' or 'seq2seq'"):
        make_motion_pipeline("transformer")
