"""QuatToYaw: yaw values and placement, bad quaternions, the estimator contract."""

import joblib
import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils._param_validation import InvalidParameterError

from seq2seq_pose import QuatToYaw, RecordingError, SyncTopics
from seq2seq_pose._angles import quat_to_yaw, yaw_to_quat


def frame_of(yaw_deg, topic="odom", scale=1.0):
    qx, qy, qz, qw = yaw_to_quat(np.radians(yaw_deg))
    X = pd.DataFrame(
        {
            "stamp": np.arange(len(yaw_deg)) / 10.0,
            f"{topic}.x": 1.0,
            f"{topic}.qx": qx * scale,
            f"{topic}.qy": qy * scale,
            f"{topic}.qz": qz * scale,
            f"{topic}.qw": qw * scale,
            f"{topic}.vx": 0.3,
        }
    )
    X.attrs["sync"] = {"n_kept": len(yaw_deg)}
    return X


YAWS = [0.0, 45.0, 90.0, 179.9, 180.0, -179.9, -90.0, -45.0]


def test_yaw_replaces_the_quaternion_at_qx():
    X = frame_of(YAWS)
    out = QuatToYaw().fit_transform(X)
    assert list(out.columns) == ["stamp", "odom.x", "odom.yaw", "odom.vx"]
    assert_allclose(out["odom.yaw"], YAWS, atol=1e-9)
    assert out.index.equals(X.index)
    assert out.attrs == X.attrs
    pd.testing.assert_frame_equal(
        out[["stamp", "odom.x", "odom.vx"]], X[["stamp", "odom.x", "odom.vx"]]
    )


def test_degrees_in_half_open_interval():
    yaw = np.linspace(-720, 720, 97)
    out = QuatToYaw().fit_transform(frame_of(yaw))["odom.yaw"]
    assert ((out > -180) & (out <= 180)).all()
    assert_allclose(np.exp(1j * np.radians(out)), np.exp(1j * np.radians(yaw)))
    assert QuatToYaw().fit_transform(frame_of([-180.0]))["odom.yaw"].item() == 180.0


def test_radians():
    out = QuatToYaw(degrees=False).fit_transform(frame_of(YAWS))
    assert_allclose(out["odom.yaw"], np.radians(YAWS), atol=1e-9)


def test_thesis_equation_on_a_general_quaternion():
    # eq. 3.1 (the yaw of a ZYX decomposition), also for roll/pitch != 0
    q = np.array([0.1, -0.2, 0.3, 0.9])
    q /= np.linalg.norm(q)
    qx, qy, qz, qw = q
    X = pd.DataFrame(
        {"odom.qx": [qx], "odom.qy": [qy], "odom.qz": [qz], "odom.qw": [qw]}
    )
    expected = np.degrees(np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy**2 + qz**2)))
    assert_allclose(QuatToYaw().fit_transform(X)["odom.yaw"], [expected])


def test_non_unit_quaternions_are_normalized():
    out = QuatToYaw().fit_transform(frame_of(YAWS, scale=3.7))
    assert_allclose(out["odom.yaw"], YAWS, atol=1e-9)


@pytest.mark.parametrize("scale", [1e-200, 1e-300, 1e200, 1e300])
def test_quaternions_of_extreme_norm(scale):
    out = QuatToYaw().fit_transform(frame_of(YAWS, scale=scale))
    assert_allclose(out["odom.yaw"], YAWS, atol=1e-9)


def test_quat_to_yaw_matches_the_thesis_form_for_unit_quaternions():
    q = np.random.default_rng(0).normal(size=(4, 1000))
    x, y, z, w = q / np.linalg.norm(q, axis=0)
    thesis = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    diff = np.angle(np.exp(1j * (quat_to_yaw(*q) - thesis)))
    assert np.abs(diff).max() < 1e-12


def test_several_topics():
    X = pd.concat(
        [
            frame_of([10.0, 20.0]),
            frame_of([-30.0, 40.0], "tracker").drop(columns="stamp"),
        ],
        axis=1,
    )
    out = QuatToYaw(topics=("odom", "tracker")).fit_transform(X)
    assert list(out.columns) == [
        "stamp",
        "odom.x",
        "odom.yaw",
        "odom.vx",
        "tracker.x",
        "tracker.yaw",
        "tracker.vx",
    ]
    assert_allclose(out["tracker.yaw"], [-30.0, 40.0])


def test_on_synchronized_toy_recording(toy_recording):
    synced = SyncTopics().fit_transform(toy_recording)
    out = QuatToYaw().fit_transform(synced)
    assert out.shape[1] == synced.shape[1] - 3
    assert list(out.columns).index("odom.yaw") == list(synced.columns).index("odom.qx")
    odom = toy_recording["odom"]
    i = np.searchsorted(odom["stamp"], out["stamp"])
    expected = np.degrees(2 * np.arctan2(odom["qz"], odom["qw"]).to_numpy()[i])
    assert_allclose(
        np.exp(1j * np.radians(out["odom.yaw"])), np.exp(1j * np.radians(expected))
    )


# --- bad input ------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_quaternion_names_topic_and_rows(bad):
    X = frame_of(YAWS)
    X.loc[[2, 5], "odom.qz"] = bad
    qtoy = QuatToYaw().fit(X)
    with pytest.raises(RecordingError, match=r"'odom' has 2 row.*rows \[2, 5\]"):
        qtoy.transform(X)


def test_all_zero_quaternion():
    X = frame_of(YAWS)
    X.loc[3, ["odom.qx", "odom.qy", "odom.qz", "odom.qw"]] = 0.0
    with pytest.raises(RecordingError, match=r"all-zero quaternion, at rows \[3\]"):
        QuatToYaw().fit_transform(X)


@pytest.mark.parametrize("kind", ["text", "bool"])
def test_quaternion_columns_that_are_not_numbers_are_named(kind):
    X = frame_of(YAWS)
    if kind == "text":
        X["odom.qw"] = X["odom.qw"].astype(str)
        X.loc[1, "odom.qw"] = "one"
        match = r"column 'odom.qw' must be numeric \(.*'one'"
    else:
        X["odom.qw"] = X["odom.qw"] > 0
        match = r"column 'odom.qw' must be real numbers, got dtype bool"
    with pytest.raises(RecordingError, match=match):
        QuatToYaw().fit_transform(X)


def test_numeric_text_quaternions_are_read():
    X = frame_of(YAWS)
    expected = QuatToYaw().fit_transform(X)
    X["odom.qz"] = X["odom.qz"].astype(str)
    pd.testing.assert_frame_equal(QuatToYaw().fit_transform(X), expected)


def test_missing_quaternion_columns_are_named():
    X = frame_of(YAWS).drop(columns=["odom.qw", "odom.qy"])
    with pytest.raises(RecordingError, match=r"'odom'.*\['odom.qy', 'odom.qw'\]"):
        QuatToYaw().fit(X)
    with pytest.raises(RecordingError, match=r"\['ground_truth.qx'"):
        QuatToYaw(topics=("ground_truth",)).fit(frame_of(YAWS))


def test_existing_yaw_column():
    X = frame_of(YAWS).assign(**{"odom.yaw": 0.0})
    with pytest.raises(RecordingError, match="already has a column 'odom.yaw'"):
        QuatToYaw().fit(X)


def test_other_columns_than_in_fit():
    qtoy = QuatToYaw().fit(frame_of(YAWS))
    with pytest.raises(RecordingError, match="odom.vx"):
        qtoy.transform(frame_of(YAWS).drop(columns="odom.vx"))


@pytest.mark.parametrize("topics", [("odom", "odom"), (1,), "odom"])
def test_bad_topics(topics):
    with pytest.raises(InvalidParameterError):
        QuatToYaw(topics=topics).fit(frame_of(YAWS))


def test_array_input_needs_empty_topics():
    with pytest.raises(RecordingError, match="needs a synchronized frame"):
        QuatToYaw().fit(np.zeros((3, 4)))
    X = np.arange(6.0).reshape(3, 2)
    assert_allclose(QuatToYaw(topics=()).fit_transform(X), X)


# --- estimator contract ---------------------------------------------------


def test_not_fitted():
    with pytest.raises(NotFittedError):
        QuatToYaw().transform(frame_of(YAWS))


def test_clone_pickle_set_output(tmp_path):
    X = frame_of(YAWS)
    qtoy = QuatToYaw(degrees=False)
    assert clone(qtoy).get_params() == {"topics": ("odom",), "degrees": False}
    qtoy.set_output(transform="pandas").fit(X)
    joblib.dump(qtoy, tmp_path / "q.joblib")
    loaded = joblib.load(tmp_path / "q.joblib")
    out = loaded.transform(X)
    assert isinstance(out, pd.DataFrame)
    pd.testing.assert_frame_equal(out, qtoy.transform(X))
    assert list(loaded.get_feature_names_out()) == list(out.columns)
    assert isinstance(QuatToYaw().fit_transform(X), pd.DataFrame)  # default output
