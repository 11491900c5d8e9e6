"""The demo tells the truth (issue 15, items 3 and 4): a smoke-test note, the
odometry baseline beside the networks, a warning line for constant
predictions, and ``results.json`` beside ``report.md``."""

import json
import os

import numpy as np
import pandas as pd
import pytest

from seq2seq_pose import cli, experiment
from seq2seq_pose.experiment import (
    ExperimentResult,
    _score,
    odometry_baseline,
    run_experiment,
)
from seq2seq_pose.geometry import increments, integrate
from seq2seq_pose.pipelines import make_orientation_pipeline, make_position_pipeline
from seq2seq_pose.report import (
    constant_warnings,
    results_rows,
    smoke_test_note,
    write_report,
)

pytestmark = pytest.mark.filterwarnings("ignore::seq2seq_pose.DataWarning")

KEYS = {
    "method",
    "reference",
    "stage",
    "x_rmse_m",
    "y_rmse_m",
    "yaw_rmse_deg",
    "ate_m",
    "fit_s",
    "predict_s",
}


def _truth(n=60):
    t = np.linspace(0.0, 2 * np.pi, n)
    return pd.DataFrame({"x": np.cos(t), "y": np.sin(t), "yaw": t - np.pi})


def made_result(constant: bool, fast: bool = False) -> ExperimentResult:
    """A result as run_experiment builds it, without training anything."""
    truth = _truth()
    poses = truth.to_numpy()
    if constant:
        poses = np.tile([0.5, 0.2, 0.1], (len(truth), 1))
    xy = dict.fromkeys(experiment.STAGES, poses[:, :2] + 0.01)
    yaw = {s: np.degrees(poses[:, 2]) for s in experiment.STAGES}
    rows = []
    _score(rows, "target", truth, yaw, xy, odometry=truth.to_numpy() + 0.02)
    return ExperimentResult(
        dataset="sim",
        table=pd.DataFrame(rows),
        stamps=np.arange(len(truth)) * 0.1,
        truth={"target": truth},
        yaw_stages=yaw,
        xy_stages=xy,
        timings={
            "data": 0.1,
            "fit orientation": 1.0,
            "fit position": 2.0,
            "predict": 0.5,
            "odometry": 0.01,
        },  # fmt: skip
        fast=fast,
        smoke_test=experiment._smoke_test("sim", "thesis", None) if fast else "",
    )


def test_a_constant_prediction_gets_a_warning_line_in_the_report(tmp_path):
    result = made_result(constant=True)
    lines = constant_warnings(result)
    assert len(lines) == 1  # one line for the stages that are equally flat
    assert "nearly constant" in lines[0]
    assert "(raw, median, filtered)" in lines[0]
    report = write_report(result, tmp_path).read_text()
    assert any(
        line.startswith("**Warning:") and "nearly constant" in line
        for line in report.splitlines()
    )
    stored = json.loads((tmp_path / "results.json").read_text())
    assert stored["warnings"] == lines


def test_a_moving_prediction_gets_no_warning(tmp_path):
    result = made_result(constant=False)
    assert constant_warnings(result) == []
    assert "Warning" not in write_report(result, tmp_path).read_text()


def test_the_fast_demo_says_it_is_a_smoke_test(tmp_path):
    assert smoke_test_note(made_result(False)) is None
    result = made_result(False, fast=True)
    note = smoke_test_note(result)
    epochs = experiment.FAST_EPOCHS
    expected = f"{epochs['orientation']} orientation and {epochs['position']} position"
    assert "Smoke test" in note and expected in note
    assert note in write_report(result, tmp_path).read_text()
    assert json.loads((tmp_path / "results.json").read_text())["smoke_test"]


def test_results_json_has_one_row_per_method_reference_and_stage(tmp_path):
    result = made_result(False)
    write_report(result, tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == {
        "report.md", "results.json", "yaw.png", "x.png", "y.png", "error.png",
        "trajectory.png",
    }  # fmt: skip
    rows = json.loads((tmp_path / "results.json").read_text())["rows"]
    assert all(set(r) == KEYS for r in rows)
    got = {(r["method"], r["reference"], r["stage"]) for r in rows}
    assert got == {
        ("thesis", "target", "raw"),
        ("thesis", "target", "median"),
        ("thesis", "target", "filtered"),
        ("odometry", "target", "raw"),
    }
    networks = next(r for r in rows if r["method"] == "thesis")
    assert networks["fit_s"] == pytest.approx(3.0)
    assert networks["predict_s"] == pytest.approx(0.5)
    table = result.table.set_index("metric")
    assert networks["x_rmse_m"] == pytest.approx(table.at["x RMSE (m)", "raw"])
    assert networks["yaw_rmse_deg"] == pytest.approx(
        table.at["yaw RMSE (deg, wrapped)", "raw"]
    )
    odometry = next(r for r in rows if r["method"] == "odometry")
    assert odometry["ate_m"] == pytest.approx(0.02 * np.sqrt(2))
    assert odometry["yaw_rmse_deg"] == pytest.approx(np.degrees(0.02))


def test_results_json_is_written_atomically(tmp_path, monkeypatch):
    result = made_result(False)
    write_report(result, tmp_path)
    before = (tmp_path / "results.json").read_text()

    def broken(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="No space"):
        write_report(made_result(True), tmp_path, overwrite=True)
    assert (tmp_path / "results.json").read_text() == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]


def test_optiodom_rows_in_results_json():
    table = pd.DataFrame(
        {
            "run": ["a", "mean"],
            "nominal position RMS (m)": [0.3, 0.3],
            "nominal yaw RMS (deg)": [9.0, 9.0],
            "calibrated position RMS (m)": [0.03, 0.03],
            "calibrated yaw RMS (deg)": [2.0, 2.0],
        }
    )
    result = ExperimentResult("optiodom", table, np.array([]), {}, {}, {}, {})
    rows = results_rows(result)
    assert len(rows) == 4 and all(set(r) == KEYS | {"run"} for r in rows)
    mean = {r["method"]: r for r in rows if r["run"] == "mean"}
    assert mean["calibrated"]["ate_m"] == 0.03
    assert mean["nominal"]["yaw_rmse_deg"] == 9.0


def test_odometry_baseline_starts_at_the_reference_pose():
    truth = _truth(30).to_numpy()
    # the odometry frame: rotated by 1 rad and shifted from the target's
    shifted = integrate([4.0, -2.0, 1.0], increments(truth))
    c, s = np.cos(shifted[:, 2]), np.sin(shifted[:, 2])
    frame = pd.DataFrame(
        {
            "odom.x": shifted[:, 0],
            "odom.y": shifted[:, 1],
            "odom.qx": 0.0,
            "odom.qy": 0.0,
            "odom.qz": np.sin(shifted[:, 2] / 2),
            "odom.qw": np.cos(shifted[:, 2] / 2),
        }
    )
    assert np.allclose(c**2 + s**2, 1.0)
    poses = odometry_baseline(frame, truth[0])
    assert np.allclose(poses[:, :2], truth[:, :2])
    assert np.allclose(np.angle(np.exp(1j * (poses[:, 2] - truth[:, 2]))), 0.0)
    assert odometry_baseline(frame.drop(columns="odom.x"), truth[0]) is None


def test_run_experiment_scores_the_odometry_beside_the_networks(tmp_path):
    model = experiment.PoseModel(
        orientation=make_orientation_pipeline(model__estimator__max_epochs=1),
        position=make_position_pipeline(
            model__estimator__max_epochs=1,
            model__estimator__hidden_size=8,
            model__estimator__embedding_dim=4,
        ),
    )
    result = run_experiment("sim", model=model, durations=(12.0, 8.0), seed=3)
    assert result.method == "model" and not result.fast
    odometry = result.table["odometry"]
    assert np.isfinite(odometry[result.table.metric != "yaw RMSE (deg, plain)"]).all()
    write_report(result, tmp_path)
    stored = json.loads((tmp_path / "results.json").read_text())
    got = {(r["method"], r["reference"], r["stage"]) for r in stored["rows"]}
    assert got == {
        (method, reference, stage)
        for reference in ("target", "true pose")
        for method, stage in [("model", s) for s in experiment.STAGES]
        + [("odometry", "raw")]
    }
    assert "odometry" in stored["timings_s"]


def test_the_demo_command_prints_the_note_the_warning_and_the_baseline(
    monkeypatch, tmp_path, capsys
):
    monkeypatch.setattr(
        experiment, "run_experiment", lambda *a, **k: made_result(True, fast=True)
    )
    assert cli.main(["demo", "--fast", "--quiet", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Smoke test (--fast)")
    assert "Warning: predictions on the test run" in out
    assert "| filtered | odometry | thesis |" in out
    assert "results.json" in out and (tmp_path / "results.json").is_file()


def test_the_fast_setting_tracks_the_target():
    """Issue 15, item 3: the position of ``demo --fast`` follows the target
    (Pearson r >= 0.8 for x and for y after the thesis's filters, on the
    demo's test run with its seed). Only the position pipeline of the demo's
    fast model is fitted (the orientation is not asserted)."""
    model = experiment.make_demo_model("sim", fast=True)
    train, test, _ = experiment._sim_data(True, 0)
    X, targets = model.synchronize(train)
    X_test, truth = model.synchronize(test)
    position = model.position.set_params(model__estimator__random_state=0)
    position.fit(X, targets[["x", "y"]].to_numpy())
    filtered = position.predict(X_test)
    for i, axis in enumerate("xy"):
        r = experiment.pearson_r(truth[axis], filtered[:, i])
        assert r >= 0.8, f"{axis}: Pearson r {r:.3f} after the filters"
