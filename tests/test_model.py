"""PoseModel (recording in, poses out), its chunked predict, and the demo
experiment around it."""

import re
import warnings

import joblib
import numpy as np
import pytest
from conftest import make_toy_recording, tiny_joint
from sklearn.base import clone
from sklearn.utils._param_validation import InvalidParameterError

from seq2seq_pose import (
    DataWarning,
    MecanumOdometry,
    OdometryRelative,
    PoseModel,
    RecordingError,
)
from seq2seq_pose.experiment import run_experiment
from seq2seq_pose.pipelines import (
    make_orientation_pipeline,
    make_position_pipeline,
)
from seq2seq_pose.report import format_table, write_report

# The tiny networks' tokenizer clips far readings and maps unseen values to
# UNK_ID, each with a DataWarning: expected here (and tested below).
pytestmark = pytest.mark.filterwarnings("ignore::seq2seq_pose.DataWarning")


def tiny_model(**params):
    return PoseModel(
        orientation=make_orientation_pipeline(model__estimator__max_epochs=1),
        position=make_position_pipeline(
            model__estimator__max_epochs=1,
            model__estimator__hidden_size=8,
            model__estimator__embedding_dim=4,
        ),
        **params,
    )


@pytest.fixture(scope="module")
def runs():
    """A training and a test recording (the test one long enough for chunks)."""
    return make_toy_recording(12.0, seed=0), make_toy_recording(20.0, seed=1)


@pytest.fixture(scope="module")
def fitted(runs):
    return tiny_model().fit(runs[0])


@pytest.fixture(scope="module")
def whole(fitted, runs):
    """The test recording's poses predicted in one pass."""
    return fitted.predict(runs[1], chunk_size=None)


def test_predicts_one_pose_per_reference_stamp(fitted, runs):
    poses = fitted.predict(runs[1])
    assert list(poses.columns) == ["stamp", "x", "y", "yaw"]
    scan2 = runs[1]["scan2"]["stamp"].to_numpy()
    assert set(poses["stamp"]).issubset(set(scan2))
    assert len(poses) >= len(scan2) - 2  # "next" drops the unmatched last rows
    assert np.isfinite(poses[["x", "y", "yaw"]].to_numpy()).all()
    assert np.all(np.abs(poses["yaw"]) <= np.pi)
    assert set(fitted.fit_seconds_) == {"orientation", "position"}


def test_inputs_never_include_the_targets(fitted):
    assert fitted.inputs_ == ["odom", "scan", "scan2"]
    names = fitted.sync_.get_feature_names_out()
    assert not any(n.startswith(("encoders.", "ground_truth.")) for n in names)


def test_encoder_targets_are_the_wheel_odometry(runs):
    model = tiny_model()
    _, targets = model.synchronize(runs[0])
    odometry = MecanumOdometry().fit_transform(runs[0]["encoders"])
    # every target row is a wheel-odometry pose ("next" match)
    assert np.isin(targets["x"].to_numpy(), odometry["x"].to_numpy()).all()


def test_ground_truth_topic_as_target(runs):
    _, targets = tiny_model(ground_truth="ground_truth").synchronize(runs[0])
    assert np.isin(targets["x"], runs[0]["ground_truth"]["x"]).all()


def test_predict_needs_no_targets(fitted, runs):
    topics = {k: v for k, v in runs[1].items() if k in ("odom", "scan", "scan2")}
    assert len(fitted.predict(topics)) > 0


def test_joblib_round_trip_and_clone(fitted, runs, tmp_path):
    path = tmp_path / "model.joblib"
    joblib.dump(fitted, path)
    again = joblib.load(path)
    np.testing.assert_array_equal(
        again.predict(runs[1]).to_numpy(), fitted.predict(runs[1]).to_numpy()
    )
    assert not hasattr(clone(fitted), "orientation_")


def test_bad_input(runs):
    no_encoders = {k: v for k, v in runs[0].items() if k != "encoders"}
    with pytest.raises(RecordingError, match="encoders"):
        tiny_model().fit(no_encoders)
    with pytest.raises(RecordingError, match="no such topic"):
        tiny_model(ground_truth="mocap").fit(runs[0])
    with pytest.raises(RecordingError, match="lidar"):
        tiny_model(inputs=["lidar"]).fit(runs[0])


# -- one estimator for the whole pose (the joint network) ------------------------
def test_one_pose_estimator_replaces_both_pipelines(runs):
    model = PoseModel(pose=tiny_joint()).fit(runs[0])
    assert set(model.fit_seconds_) == {"pose"} and set(model.estimators_) == {"pose_"}
    assert not hasattr(model, "orientation_")
    whole = model.predict(runs[1], chunk_size=None)
    assert list(whole.columns) == ["stamp", "x", "y", "yaw"]
    assert np.isfinite(whole[["x", "y", "yaw"]].to_numpy()).all()
    assert np.all(np.abs(whole["yaw"]) <= np.pi)
    # the yaw is the joint network's, in radians, about the odometry's
    net = model.pose_.estimator_
    frame, _ = model.synchronize(runs[1], with_targets=False)
    degrees = model.pose_.predict(frame)[:, 2]
    np.testing.assert_allclose(whole["yaw"], np.radians(degrees), atol=1e-12)
    assert net.named_steps["model"].estimator_.n_outputs_ == 3
    chunked = model.predict(runs[1], chunk_size=60)
    np.testing.assert_allclose(chunked.to_numpy(), whole.to_numpy(), atol=1e-9)


def test_pose_and_the_two_pipelines_are_exclusive(runs):
    with pytest.raises(InvalidParameterError, match="either pose"):
        tiny_model(pose=tiny_joint()).fit(runs[0])
    # a refit without pose forgets the pose estimator of an earlier fit
    model = PoseModel(pose=tiny_joint()).fit(runs[0])
    params = tiny_model().get_params()
    model.set_params(
        pose=None, orientation=params["orientation"], position=params["position"]
    ).fit(runs[0])
    assert set(model.estimators_) == {"orientation_", "position_"}
    assert not hasattr(model, "pose_")


# -- predict in chunks: bounded memory, the same poses --------------------------
@pytest.mark.parametrize("chunk_size", [7, 60, 199, 10_000])
def test_chunks_give_the_poses_of_one_pass(fitted, runs, whole, chunk_size):
    chunked = fitted.predict(runs[1], chunk_size=chunk_size)
    assert len(whole) > 150
    # the slope filter's sums start at each buffer's first row: equal to rounding
    np.testing.assert_allclose(chunked.to_numpy(), whole.to_numpy(), rtol=0, atol=1e-9)
    if chunk_size >= len(whole):
        np.testing.assert_array_equal(chunked.to_numpy(), whole.to_numpy())
    assert list(chunked.columns) == list(whole.columns)
    assert chunked.index.equals(whole.index)


def test_causal_filters_and_long_windows(runs):
    model = tiny_model(ground_truth="ground_truth").set_params(
        orientation=make_orientation_pipeline(
            model__estimator__max_epochs=1,
            model__estimator__window=20,
            model__causal=True,
        ),
        position=make_position_pipeline(
            model__estimator__max_epochs=1,
            model__estimator__hidden_size=8,
            model__estimator__embedding_dim=4,
            model__causal=True,
        ),
    )
    model.fit(runs[0])
    np.testing.assert_allclose(
        model.predict(runs[1], chunk_size=13).to_numpy(),
        model.predict(runs[1], chunk_size=None).to_numpy(),
        rtol=0,
        atol=1e-9,
    )


def test_progress_bar(fitted, runs, capsys):
    poses = fitted.predict(runs[1], chunk_size=50, progress=True)
    assert len(poses) > 0
    assert "PoseModel.predict" in capsys.readouterr().err


@pytest.mark.parametrize("bad", [0, -5, 2.5, True, "100"])
def test_bad_chunk_size(fitted, runs, bad):
    with pytest.raises(ValueError, match="chunk_size must be a positive int"):
        fitted.predict(runs[1], chunk_size=bad)


def _caught(call) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        call()
    return [str(w.message) for w in caught if issubclass(w.category, DataWarning)]


def test_a_warning_of_every_chunk_is_shown_once(fitted, runs):
    # 50 m beyond the training odometry: the tokenizer clips odom.x (±9.99 m)
    # in every chunk, with that chunk's counts.
    test = runs[1]
    far = {**test, "odom": test["odom"].assign(x=test["odom"]["x"] + 50.0)}
    once = _caught(lambda: fitted.predict(far, chunk_size=None))
    chunked = _caught(lambda: fitted.predict(far, chunk_size=20))
    clipped = [m for m in chunked if "clipped" in m]
    assert len(clipped) == 1
    assert "more warning(s) like this one from later chunks" in clipped[0]
    # the same warnings as one pass, each once
    assert len(chunked) == len(once) == len(set(chunked))
    kind = [re.split(r"\d", m, maxsplit=1)[0] for m in chunked]  # counts aside
    assert kind == [re.split(r"\d", m, maxsplit=1)[0] for m in once]
    # the caller's filters still apply to them
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        with pytest.raises(DataWarning, match="clipped"):
            fitted.predict(far, chunk_size=20)


def test_run_experiment_and_report(tmp_path):
    result = run_experiment("sim", model=tiny_model(), durations=(12.0, 8.0), seed=3)
    table = result.table
    assert set(table["reference"]) == {"target", "true pose"}
    assert {"raw", "median", "filtered"} <= set(table.columns)
    # Pearson r is NaN for a constant prediction (one epoch may give one).
    errors = table[~table.metric.str.contains("Pearson")]
    assert np.isfinite(errors[["raw", "median", "filtered"]].to_numpy()).all()
    x_row = table[(table.metric == "x RMSE (m)") & (table.reference == "target")]
    assert x_row["thesis"].item() == pytest.approx(0.31688)
    # the spread of the predictions against the target's (collapse shows as ~0)
    spread = table[(table.metric == "x std / target's") & (table.reference == "target")]
    assert spread["odometry"].item() == pytest.approx(1.0, abs=0.2)
    assert (spread[["raw", "median", "filtered"]].to_numpy() >= 0).all()
    assert "| metric |" in format_table(table)
    report = write_report(result, tmp_path / "out")
    assert report.read_text().count("![") == 5
    for name in ("yaw", "x", "y", "error", "trajectory"):
        assert (tmp_path / "out" / f"{name}.png").stat().st_size > 1000


def test_run_experiment_relative_to_odometry():

    model = tiny_model()
    model.set_params(
        orientation=OdometryRelative(
            model.orientation, base=("odom.yaw",), angular="degrees"
        ),
        position=OdometryRelative(model.position),
    )
    result = run_experiment("sim", model=model, durations=(12.0, 8.0), seed=3)
    ate = result.table.query("metric == 'ATE (m)' and reference == 'target'")
    # the correction starts from odometry: a barely trained network stays near it
    assert ate["filtered"].item() < 0.5


def test_run_experiment_with_the_joint_network(tmp_path):
    from seq2seq_pose.experiment import make_demo_model

    model = make_demo_model("sim", fast=True, joint=True)
    assert model.orientation is None and model.position is None
    translator = model.pose.estimator.named_steps["model"].estimator
    assert (translator.front_end_stride, translator.target_clip) == (8, None)
    model.set_params(pose__estimator__model__estimator__max_epochs=1)
    result = run_experiment("sim", model=model, durations=(12.0, 8.0), seed=3)
    assert set(result.timings) >= {"fit pose", "predict"}
    ate = result.table.query("metric == 'ATE (m)' and reference == 'target'")
    assert ate["filtered"].item() < 0.5  # starts from the odometry, as above
    assert write_report(result, tmp_path).name == "report.md"
