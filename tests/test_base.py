"""The shared rooms: set_random_state, one PRESETS, ParameterError, and a CLI
that imports the library's public names only."""

import ast
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from sklearn.ensemble import BaggingRegressor
from sklearn.pipeline import Pipeline
from sklearn.tree import DecisionTreeRegressor

import seq2seq_pose
from seq2seq_pose import ConfigError, ParameterError, make_model
from seq2seq_pose.base import set_random_state
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.io import read_poses, write_kitti, write_poses

CLI = Path(seq2seq_pose.__file__).parent / "cli.py"


def test_set_random_state_seeds_every_unset_random_state_nested_too():
    inner = BaggingRegressor(DecisionTreeRegressor(), random_state=7)
    pipe = Pipeline([("model", inner), ("tree", DecisionTreeRegressor())])
    params = set_random_state(pipe, 3).get_params()
    assert params["model__random_state"] == 7  # set: kept
    assert params["model__estimator__random_state"] == 3
    assert params["tree__random_state"] == 3
    params = set_random_state(pipe, 5, overwrite=True).get_params()
    assert {params[k] for k in params if k.endswith("random_state")} == {5}
    assert set_random_state(pipe, None) is pipe
    assert pipe.get_params()["tree__random_state"] == 5


def test_make_model_seeds_the_thesis_networks_through_set_random_state():
    run = make_monarch_run(duration=20.0, random_state=0)
    params = make_model(run, preset="thesis", random_state=4).get_params()
    seeds = {k: v for k, v in params.items() if k.endswith("random_state")}
    assert seeds and set(seeds.values()) == {4}
    unseeded = make_model(run, preset="thesis").get_params()
    assert all(unseeded[k] is None for k in seeds)


def test_one_presets_tuple_the_recommended_first():
    from seq2seq_pose import _presets

    assert seq2seq_pose.PRESETS == ("best", "thesis")
    assert _presets.PRESETS is seq2seq_pose.PRESETS
    source = CLI.read_text(encoding="utf-8")
    assert "PRESETS = " not in source  # the CLI reads the package's


def test_parameter_errors_are_their_own_type_and_still_config_errors():
    run = make_monarch_run(duration=20.0, random_state=0)
    with pytest.raises(ParameterError, match="preset must be one of") as info:
        make_model(run, preset="magic")
    assert isinstance(info.value, ConfigError) and isinstance(info.value, ValueError)
    from seq2seq_pose.config import parse_config

    with pytest.raises(ConfigError) as info:
        parse_config({"sink": {}})
    assert not isinstance(info.value, ParameterError)  # a configuration error


def test_the_cli_imports_public_names_only():
    tree = ast.parse(CLI.read_text(encoding="utf-8"))
    private = [
        node.module
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom)
        and node.level
        and any(part.startswith("_") for part in (node.module or "").split("."))
    ]
    assert private == []


def test_no_cli_function_is_long():
    tree = ast.parse(CLI.read_text(encoding="utf-8"))
    long = [
        (node.name, node.end_lineno - node.lineno + 1)
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and node.end_lineno - node.lineno >= 80
    ]
    assert long == []


def test_write_poses_in_each_format(tmp_path):
    poses = pd.DataFrame(
        {"stamp": [0.0, 0.1], "x": [1.0, 2.0], "y": [0.5, 0.0], "yaw": [0.0, np.pi / 2]}
    )
    for fmt in ("csv", "tum"):
        path = write_poses(tmp_path / f"p.{fmt}", poses, fmt)
        np.testing.assert_allclose(read_poses(path).to_numpy(), poses.to_numpy())
    write_kitti(tmp_path / "p.kitti", poses)
    rows = np.loadtxt(tmp_path / "p.kitti")
    assert rows.shape == (2, 12)
    matrix = rows[1].reshape(3, 4)
    np.testing.assert_allclose(matrix[:, 3], [2.0, 0.0, 0.0])
    np.testing.assert_allclose(matrix[:2, :2], [[0, -1], [1, 0]], atol=1e-9)
    with pytest.raises(FileExistsError):
        write_poses(tmp_path / "p.csv", poses)
    with pytest.raises(ValueError, match="format must be one of"):
        write_poses(tmp_path / "q.txt", poses, "g2o")


def test_fit_says_why_a_scan_got_no_pose(tmp_path, capsys):
    from seq2seq_pose import cli
    from seq2seq_pose.io import write_bag

    run = make_monarch_run(duration=10.0, random_state=0)
    rec = {k: run[k] for k in ("scan", "odom", "ground_truth")}
    last_scan = rec["scan"]["stamp"].iloc[-1]
    rec["odom"] = rec["odom"].loc[rec["odom"]["stamp"] < last_scan - 1e-3]
    write_bag(rec, tmp_path / "run.bag")
    status = cli.main(
        ["fit", "--bag", str(tmp_path / "run.bag"), "--model", str(tmp_path / "m.zip")]
    )
    out = capsys.readouterr().out
    assert status == 0
    n_scans = len(rec["scan"])
    assert f"fitting on {n_scans} scan messages" in out
    found = re.search(
        r"on (\d+) poses \((\d+) of the (\d+) scan messages got no pose: "
        r"(\d+) without a odom message around them\)",
        out,
    )
    assert found, out
    poses, missing, total, unmatched = map(int, found.groups())
    assert total == n_scans and poses + missing == n_scans and missing == unmatched
    assert missing >= 1
