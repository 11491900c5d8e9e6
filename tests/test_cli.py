"""The ``seq2seq-pose`` command, driven as a subprocess like a user would."""

import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.io import write_bag, write_tum


def run(*args, cwd=None):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "seq2seq_pose.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=600,
    )


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "run.bag"
    write_bag(make_monarch_run(8.0, random_state=0), path)
    return path


@pytest.fixture(scope="module")
def fitted(bag, tmp_path_factory, tiny_config):
    folder = tmp_path_factory.mktemp("model")
    config = tiny_config
    model = folder / "model.joblib"
    result = run(
        "fit",
        "--bag",
        str(bag),
        "--config",
        str(config),
        "--model",
        str(model),
        "--quiet",
    )
    assert result.returncode == 0, result.stderr
    return model


def one_line_error(result):
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert lines and lines[-1].startswith("seq2seq-pose: error:"), result.stderr
    assert "Traceback" not in result.stderr
    return lines[-1]


def test_fit_predict_evaluate_round_trip(fitted, bag, tmp_path):
    poses = tmp_path / "poses.csv"
    result = run(
        "predict", "--model", str(fitted), "--bag", str(bag), "--out", str(poses)
    )
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(poses)
    assert list(frame.columns) == ["stamp", "x", "y", "yaw"]
    assert len(frame) > 50 and np.isfinite(frame.to_numpy()).all()

    tum = tmp_path / "poses.tum"
    assert (
        run(
            "predict",
            "--model",
            str(fitted),
            "--bag",
            str(bag),
            "--out",
            str(tum),
            "--format",
            "tum",
        ).returncode
        == 0
    )
    assert len(tum.read_text().split("\n")) > 50

    truth = make_monarch_run(8.0, random_state=0)["ground_truth"]
    gt = tmp_path / "gt.tum"
    write_tum(gt, truth["stamp"], truth[["x", "y", "yaw"]])
    result = run("evaluate", "--poses", str(poses), "--ground-truth", str(gt))
    assert result.returncode == 0, result.stderr
    assert "ATE RMSE (m)" in result.stdout


def test_missing_bag(tmp_path):
    line = one_line_error(
        run(
            "fit",
            "--bag",
            str(tmp_path / "nope.bag"),
            "--model",
            str(tmp_path / "m.joblib"),
        )
    )
    assert "nope.bag" in line


def fit_with_config(bag, tmp_path, text):
    config = tmp_path / "c.toml"
    config.write_text(text)
    model = tmp_path / "m.joblib"
    return run("fit", "--bag", str(bag), "--config", str(config), "--model", str(model))


@pytest.mark.parametrize(
    "config, expected",
    [
        ('[topics]\nscan = "/front_laser"\n', ["/front_laser", "topics present"]),
        ('[sync]\nrefrence = "scan2"\n', ["refrence", "valid"]),
        ('[position]\n"model__estimator__epochs" = 1\n', ["[position]", "epochs"]),
        ("[sync\n", ["not valid TOML"]),
    ],
    ids=["missing-topic", "unknown-key", "unknown-parameter", "bad-toml"],
)
def test_bad_config(bag, tmp_path, config, expected):
    line = one_line_error(fit_with_config(bag, tmp_path, config))
    for word in expected:
        assert word in line


def test_unreadable_model_file(bag, tmp_path):
    model = tmp_path / "model.joblib"
    model.write_bytes(b"not a model at all")
    line = one_line_error(
        run(
            "predict",
            "--model",
            str(model),
            "--bag",
            str(bag),
            "--out",
            str(tmp_path / "p.csv"),
        )
    )
    assert "model.joblib" in line


def test_output_folder_not_writable(fitted, bag, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    line = one_line_error(
        run(
            "predict",
            "--model",
            str(fitted),
            "--bag",
            str(bag),
            "--out",
            str(blocker / "sub" / "p.csv"),
        )
    )
    assert "cannot write" in line


def test_debug_shows_the_traceback(tmp_path):
    result = run(
        "--debug",
        "fit",
        "--bag",
        str(tmp_path / "nope.bag"),
        "--model",
        str(tmp_path / "m.joblib"),
    )
    assert result.returncode != 0 and "Traceback" in result.stderr


def test_demo_optiodom_writes_a_report(tmp_path):
    result = run("demo", "--dataset", "optiodom", "--out", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr
    assert "calibrated position RMS (m)" in result.stdout
    assert (tmp_path / "out" / "report.md").is_file()


def test_demo_variants_are_exclusive(tmp_path):
    result = run("demo", "--relative", "--joint", "--out", str(tmp_path / "out"))
    assert result.returncode != 0
    assert "not allowed with argument" in result.stderr


def test_demo_joint_reaches_the_experiment(monkeypatch, tmp_path):
    from seq2seq_pose import cli, experiment

    seen = {}

    def fake(dataset, **kwargs):
        seen.update(kwargs)
        raise SystemExit(0)

    monkeypatch.setattr(experiment, "run_experiment", fake)
    with pytest.raises(SystemExit):
        cli.main(["demo", "--fast", "--joint", "--out", str(tmp_path)])
    assert seen["joint"] is True and seen["relative"] is False


def test_fit_one_network_for_the_pose_from_the_config(bag, tmp_path):
    config = """
[ground_truth]
source = "ground_truth"
[pose]
"model__estimator__max_epochs" = 1
"model__estimator__hidden_size" = 8
"model__estimator__embedding_dim" = 4
"model__estimator__front_end_stride" = 8
"""
    result = fit_with_config(bag, tmp_path, config)
    assert result.returncode == 0, result.stderr
    from seq2seq_pose import OdometryRelative, load_model

    model = load_model(tmp_path / "m.joblib")
    assert isinstance(model.pose_, OdometryRelative) and not hasattr(model, "position_")
    poses = tmp_path / "poses.csv"
    result = run(
        "predict",
        "--model",
        str(tmp_path / "m.joblib"),
        "--bag",
        str(bag),
        "--out",
        str(poses),
    )
    assert result.returncode == 0, result.stderr
    assert np.isfinite(pd.read_csv(poses)[["x", "y", "yaw"]].to_numpy()).all()


@pytest.mark.parametrize(
    "config, expected",
    [
        ('[pose]\n[position]\n"model__estimator__max_epochs" = 1\n', "not both"),
        ('[pose]\nrelative = "yes"\n', "relative must be true or false"),
        ('[pose]\n"model__estimator__epochs" = 1\n', "[pose]"),
    ],
    ids=["both", "relative", "unknown-parameter"],
)
def test_bad_pose_config(bag, tmp_path, config, expected):
    assert expected in one_line_error(fit_with_config(bag, tmp_path, config))
