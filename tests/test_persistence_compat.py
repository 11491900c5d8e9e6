"""A model file written before the subpackage layout still loads and predicts
the same: its class paths (``seq2seq_pose._sync.SyncTopics``, ...) are mapped
to today's by the table in :mod:`seq2seq_pose.persistence`."""

from pathlib import Path

import numpy as np
import pytest

from seq2seq_pose import PoseModel, load_model
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.persistence import read_metadata

DATA = Path(__file__).parent / "data"

pytestmark = pytest.mark.filterwarnings("ignore::seq2seq_pose.DataWarning")


def test_the_saved_file_names_the_flat_class_paths():
    classes = read_metadata(DATA / "model_v1.zip")["classes"]
    assert read_metadata(DATA / "model_v1.zip")["format_version"] == 1
    assert "seq2seq_pose._sync.SyncTopics" in classes


def test_a_version_1_model_file_predicts_bit_identically():
    model = load_model(DATA / "model_v1.zip")
    assert isinstance(model, PoseModel)
    poses = model.predict(make_monarch_run(duration=20.0, random_state=0))
    expected = np.load(DATA / "model_v1_poses.npy")
    # stamp, x and y bit-identical; yaw to the last bits, which the numpy of
    # the day's degrees-to-radians and wrapping may round otherwise
    # (1.3e-15 rad on numpy 2.4 against the numpy the file was written with).
    np.testing.assert_array_equal(poses.to_numpy()[:, :3], expected[:, :3])
    np.testing.assert_allclose(
        poses.to_numpy()[:, 3], expected[:, 3], rtol=0, atol=1e-12
    )


def test_a_pose_fusion_saved_before_the_frame_face_filters_bit_identically():
    # written by the array-only PoseFusion (fit(odometry, measurements, truth)),
    # which had no topic parameters: they load with their defaults
    fusion = load_model(DATA / "fusion_v1.zip")
    saved = np.load(DATA / "fusion_v1_poses.npz")
    assert fusion.get_params()["odometry"] == "odom"
    assert fusion.get_params()["measurements"] == "network"
    odom, meas = saved["odometry"], saved["measurements"]
    np.testing.assert_array_equal(fusion.filter(odom, meas), saved["poses"])
    # ... and so does its frame face, on the same poses as topics
    import pandas as pd

    X = pd.DataFrame(
        np.hstack([odom, meas]),
        columns=[f"{t}.{f}" for t in ("odom", "network") for f in ("x", "y", "yaw")],
    )
    np.testing.assert_array_equal(fusion.predict(X), saved["poses"])


# -- a clone and a save/load round trip for every trusted type --------------
def _unfitted():
    from sklearn.linear_model import LinearRegression

    import seq2seq_pose as s2p

    return {
        "SelectColumns": s2p.SelectColumns(features=["odom.x"]),
        "WeightColumns": s2p.WeightColumns(weights={"odom.*": 0.5}),
        "MedianSlopeFilter": s2p.MedianSlopeFilter(LinearRegression(), causal=True),
        "PoseFusion": s2p.PoseFusion(mode="filter"),
        "MecanumOdometry": s2p.MecanumOdometry(wheel_radius=0.06),
        "LidarDecimator": s2p.LidarDecimator(steps={"scan": 3}),
        "PoseModel": s2p.PoseModel(ground_truth="ground_truth"),
        "LSTMOrientationRegressor": s2p.LSTMOrientationRegressor(window=3),
        "Seq2SeqPositionTranslator": s2p.Seq2SeqPositionTranslator(hidden_size=8),
        "QuatToYaw": s2p.QuatToYaw(degrees=False),
        "OdometryRelative": s2p.OdometryRelative(LinearRegression(), base=("a",)),
        "SyncTopics": s2p.SyncTopics(method="previous"),
        "CmTokenizer": s2p.CmTokenizer(clip=500),
        "PoseTracker": s2p.PoseTracker(candidates=["odometry"]),
        "ScanMatcher": s2p.ScanMatcher(max_range=20.0),
        "MotionFeatures": s2p.motion.MotionFeatures(mode="pair"),
        "RegistrationTrust": s2p.localization.RegistrationTrust(C=0.5),
    }


# Trusted types that are parts of a fitted network, not estimators of their own.
NETWORK_PARTS = {"StackedLSTM", "Seq2SeqNet", "SequenceCrossEntropy"}
# ... and of a fitted PoseTracker (its selected method).
NETWORK_PARTS |= {"_Method", "GraphCandidate"}


def test_every_trusted_type_has_a_round_trip():
    from seq2seq_pose.persistence import TRUSTED_TYPES

    ours = {t.rsplit(".", 1)[1] for t in TRUSTED_TYPES if t.startswith("seq2seq_pose.")}
    assert ours == set(_unfitted()) | NETWORK_PARTS


@pytest.mark.parametrize("name", sorted(_unfitted()))
def test_clone_and_save_load_round_trip(name, tmp_path):
    from sklearn.base import clone

    from seq2seq_pose import save_model

    estimator = _unfitted()[name]
    cloned = clone(estimator)
    assert type(cloned) is type(estimator)
    assert repr(cloned.get_params()) == repr(estimator.get_params())
    save_model(estimator, tmp_path / "model.zip")
    loaded = load_model(tmp_path / "model.zip")
    assert type(loaded) is type(estimator)
    assert repr(loaded.get_params()) == repr(estimator.get_params())


@pytest.mark.usefixtures("one_torch_thread")
def test_the_network_parts_round_trip_in_a_fitted_network(tmp_path):
    from sklearn.base import clone

    from seq2seq_pose import (
        LSTMOrientationRegressor,
        Seq2SeqPositionTranslator,
        save_model,
    )

    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, 3))
    tokens = rng.integers(0, 40, size=(40, 4))
    y = rng.normal(size=(40, 2))
    for net, X_fit in (
        (LSTMOrientationRegressor(window=3, hidden_sizes=(4, 1), max_epochs=1), X),
        (
            Seq2SeqPositionTranslator(hidden_size=8, embedding_dim=4, max_epochs=1),
            tokens,
        ),
    ):
        target = y[:, 0] if isinstance(net, LSTMOrientationRegressor) else y
        fitted = clone(net).set_params(random_state=0).fit(X_fit, target)
        save_model(fitted, tmp_path / "net.zip", overwrite=True)
        loaded = load_model(tmp_path / "net.zip")
        np.testing.assert_array_equal(loaded.predict(X_fit), fitted.predict(X_fit))
