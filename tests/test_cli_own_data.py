"""The command line on a user's own recording (issue 13): a single-laser bag,
ground truth from a second file, time windows, baselines, bad input.

The data are the first 400 scans of the shipped MIT CSAIL run (Kümmerle et
al. 2009, see seq2seq_pose/datasets/data/mit_csail/PROVENANCE.md), with a
corrected log written like the benchmark's: every 5th scan, ranges printed
with 2 decimals, every stamp printed ``1.13486e+09``.
"""

import json
import os

import numpy as np
import pandas as pd
import pytest

import seq2seq_pose
from seq2seq_pose import cli
from seq2seq_pose.datasets import load_mit_csail
from seq2seq_pose.io import write_bag, write_tum

N_SCANS = 400
TINY = """
[sync]
reference = "scan"
[decimate]
steps = { scan = 40 }
[orientation]
"select__features" = ["scan.range_*", "odom.x", "odom.y", "odom.yaw"]
"model__estimator__max_epochs" = 1
[position]
"select__features" = ["scan.range_*", "odom.x", "odom.y", "odom.yaw"]
"model__estimator__max_epochs" = 1
"model__estimator__hidden_size" = 8
"model__estimator__embedding_dim" = 4
"""


def corrected_log(scan, truth, rows, stamp="1.13486e+09") -> str:
    lines = ["# message formats defined: PARAM SYNC ODOM FLASER"]
    for k in rows:
        ranges = " ".join(f"{r:.2f}" for r in scan.iloc[k, 1:])
        x, y, yaw = truth.loc[k, ["x", "y", "yaw"]]
        pose = f"{x:g} {y:g} {yaw:g}"
        lines.append(f"FLASER 361 {ranges} {pose} {pose} {stamp} pippo {stamp}")
    return "\n".join(lines) + "\n"


def relations(truth, step=5) -> str:
    t = truth["stamp"].to_numpy()
    p = truth[["x", "y", "yaw"]].to_numpy()
    out = []
    for i in range(0, len(t) - step, 3):
        j = i + step
        d = p[j, :2] - p[i, :2]
        c, s = np.cos(p[i, 2]), np.sin(p[i, 2])
        dyaw = np.angle(np.exp(1j * (p[j, 2] - p[i, 2])))
        out.append(
            f"{t[i]:.6f} {t[j]:.6f} {c * d[0] + s * d[1]:.6f} "
            f"{-s * d[0] + c * d[1]:.6f} 0 0 0 {dyaw:.6f}"
        )
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def run_files(tmp_path_factory):
    data = load_mit_csail()
    rec = data.recording
    scan = rec["scan"].iloc[:N_SCANS].copy()
    scan.attrs = dict(rec["scan"].attrs)
    end = scan["stamp"].iloc[-1]
    odom = rec["odom"].loc[rec["odom"]["stamp"] <= end + 1.0].reset_index(drop=True)
    truth = rec["ground_truth"].iloc[:N_SCANS].reset_index(drop=True)
    folder = tmp_path_factory.mktemp("csail")
    files = {
        "bag": write_bag({"scan": scan, "odom": odom}, folder / "run.bag"),
        "truth_bag": write_bag(
            {"scan": scan, "odom": odom, "truth": truth}, folder / "truth.bag"
        ),
        "corrected": folder / "run-corrected.log",
        "relations": folder / "run.relations",
        "tum": folder / "truth.tum",
        "csv": folder / "truth.csv",
        "config": folder / "tiny.toml",
    }
    files["corrected"].write_text(corrected_log(scan, truth, range(0, N_SCANS, 5)))
    files["relations"].write_text(relations(truth))
    write_tum(files["tum"], truth)
    truth.to_csv(files["csv"], index=False)
    files["config"].write_text(TINY)
    files["truth"] = truth
    return files


def main(capsys, *args):
    status = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return status, out, err


def one_line_error(status, err, *words):
    assert status != 0
    lines = [ln for ln in err.strip().splitlines() if "warning:" not in ln]
    assert len(lines) == 1 and lines[0].startswith("seq2seq-pose: error:"), err
    for word in words:
        assert str(word) in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def fitted(run_files, tmp_path_factory):
    model = tmp_path_factory.mktemp("model") / "model.zip"
    status = cli.main(
        [
            "fit", "--bag", str(run_files["bag"]),
            "--ground-truth", str(run_files["corrected"]),
            "--train-fraction", "0.6", "--config", str(run_files["config"]),
            "--model", str(model), "--quiet",
        ]
    )  # fmt: skip
    assert status == 0
    return model


# ---------------------------------------------------------------- info (item 1)
def test_info_lists_topics_counts_rates_geometry_and_span(run_files, capsys):
    status, out, _ = main(capsys, "info", run_files["bag"])
    assert status == 0
    assert "ROS 1 bag" in out and "time span: 86.0 s" in out
    assert "/scan (sensor_msgs/msg/LaserScan): 400 messages, 4.69 Hz" in out
    assert "/odom (nav_msgs/msg/Odometry)" in out
    assert (
        "laser: 361 beams, -90.0 to 90.0 deg by 0.500 deg, range 0.10 to 80.0 m" in out
    )


def test_info_of_a_carmen_log_and_a_csv_folder(run_files, tmp_path, capsys):
    status, out, _ = main(
        capsys, "info", run_files["corrected"], "--json", tmp_path / "i.json"
    )
    assert status == 0 and "CARMEN log" in out and "message types: FLASER 80" in out
    assert "file order" in out  # the printed stamps cannot order the lines
    info = json.loads((tmp_path / "i.json").read_text())
    assert info["topics"][0]["messages"] == 80
    from test_io_text import _export  # a rostopic echo -p export

    folder = tmp_path / "csv"
    folder.mkdir()
    _export(run_files["truth"], "pose").to_csv(folder / "truth.csv", index=False)
    status, out, err = main(capsys, "info", folder)
    assert status == 0, err
    assert "CSV" in out and "truth: 400 messages, 4.69 Hz" in out


def test_info_of_a_missing_file(tmp_path, capsys):
    one_line_error(*main(capsys, "info", tmp_path / "nope.bag")[::2], "nope.bag")


# ------------------------------------------------- fit, predict, evaluate (2, 5, 6)
def test_fit_on_a_corrected_log_matched_by_ranges(fitted, run_files, capsys):
    from seq2seq_pose.persistence import read_metadata

    meta = read_metadata(fitted)["user"]
    assert meta["window"][1] - meta["window"][0] == pytest.approx(0.6 * 85.14, abs=0.01)


def test_predict_the_rest_of_the_run_in_each_format(
    fitted, run_files, tmp_path, capsys
):
    for fmt in ("csv", "tum", "kitti"):
        out = tmp_path / f"p.{fmt}"
        status, text, err = main(
            capsys, "predict", "--model", fitted, "--bag", run_files["bag"],
            "--start-fraction", "0.6", "--out", out, "--format", fmt,
        )  # fmt: skip
        assert status == 0, err
        assert f"({160} poses" in text
        lines = [ln for ln in out.read_text().splitlines() if not ln.startswith("#")]
        assert len(lines) == 160 + (fmt == "csv")
        if fmt == "kitti":
            assert len(lines[0].split()) == 12


def test_evaluate_relations_with_odometry_baseline_plot_and_json(
    fitted, run_files, tmp_path, capsys
):
    poses = tmp_path / "p.csv"
    main(capsys, "predict", "--model", fitted, "--bag", run_files["bag"],
         "--start-fraction", "0.6", "--out", poses, "--quiet")  # fmt: skip
    status, out, err = main(
        capsys, "evaluate", "--poses", poses, "--relations", run_files["relations"],
        "--baseline", "odometry", "--bag", run_files["bag"],
        "--plot", tmp_path / "plot.png", "--json", tmp_path / "r.json",
    )  # fmt: skip
    assert status == 0, err
    assert "translational error (m)" in out and "rotational error (deg)" in out
    assert "np.float64" not in out + err
    assert "relations scored: 52 of 132 (80 without a pose" in out
    result = json.loads((tmp_path / "r.json").read_text())
    rel = result["relations"]
    assert rel["estimate"]["count"] == rel["odometry"]["count"] == 52
    assert isinstance(rel["estimate"]["n_skipped"], int)
    assert rel["odometry"]["translation_mean_m"] < 0.2
    assert (tmp_path / "plot.png").stat().st_size > 10_000


def test_evaluate_against_a_corrected_log_and_tolerance(run_files, tmp_path, capsys):
    truth = run_files["truth"]
    poses = tmp_path / "p.tum"
    write_tum(poses, truth.assign(stamp=truth["stamp"] + 0.02))  # off the stamps
    args = ("evaluate", "--poses", poses, "--relations", run_files["relations"])
    one_line_error(*main(capsys, *args)[::2], "p.tum", "--tolerance")
    status, out, err = main(
        capsys, *args, "--tolerance", "0.05", "--ground-truth", run_files["corrected"],
        "--bag", run_files["bag"], "--align",
    )  # fmt: skip
    assert status == 0, err
    assert "relations scored: 132 of 132 (0 without" in out
    assert "80 of 80 corrected poses" in out and "SE(2)-aligned on it (--align)" in out
    one_line_error(
        *main(capsys, *args, "--missing", "error")[::2], "132 of 132 relation(s)"
    )


@pytest.mark.parametrize("kind", ["tum", "csv", "topic"])
def test_fit_ground_truth_from_a_tum_file_a_csv_or_a_topic(
    run_files, tmp_path, kind, capsys
):
    bag = run_files["truth_bag" if kind == "topic" else "bag"]
    truth = "/truth" if kind == "topic" else run_files[kind]
    model = tmp_path / "m.zip"
    status, out, err = main(
        capsys, "fit", "--bag", bag, "--ground-truth", truth, "--start", "0",
        "--end", "30", "--config", run_files["config"], "--model", model, "--quiet",
    )  # fmt: skip
    assert status == 0, err
    assert "400 ground-truth poses" in out and model.is_file()
    assert "fitting on 141 scan messages (29.9 s of the recording)" in out


def test_ground_truth_from_another_bag(run_files, tmp_path, capsys):
    other = write_bag({"truth": run_files["truth"]}, tmp_path / "mocap.bag")
    both = write_bag(
        {"truth": run_files["truth"], "pose2": run_files["truth"]}, tmp_path / "two.bag"
    )
    args = ("--end", "20", "--config", run_files["config"], "--quiet")
    for spec in (other, f"{both}:/pose2"):
        model = tmp_path / "m.zip"
        status, out, err = main(
            capsys, "fit", "--bag", run_files["bag"], "--ground-truth", spec,
            "--model", model, *args,
        )  # fmt: skip
        assert status == 0, err
        assert "400 ground-truth poses from" in out and model.is_file()
        model.unlink()
    one_line_error(
        *main(capsys, "fit", "--bag", run_files["bag"], "--ground-truth", both,
              "--model", tmp_path / "m.zip", *args)[::2],
        "two.bag", "name the ground-truth topic",
    )  # fmt: skip


def test_an_odometry_topic_is_ground_truth(run_files, tmp_path, capsys):
    from seq2seq_pose.io import read_bag

    rec = read_bag(run_files["bag"])
    rec["truth_odom"] = rec["odom"]  # nav_msgs/Odometry: quaternions, no yaw
    bag = write_bag(rec, tmp_path / "odom-truth.bag")
    status, out, err = main(
        capsys, "fit", "--bag", bag, "--ground-truth", "/truth_odom",
        "--end", "20", "--config", run_files["config"], "--model", tmp_path / "m.zip",
        "--quiet",
    )  # fmt: skip
    assert status == 0, err  # quaternions, no yaw column: accepted


def test_a_model_saved_from_python_predicts(run_files, tmp_path, capsys):
    from seq2seq_pose import PoseModel, SyncTopics, save_model
    from seq2seq_pose.io import read_bag
    from seq2seq_pose.pipelines import make_orientation_pipeline, make_position_pipeline

    rec = read_bag(run_files["bag"])
    rec["ground_truth"] = run_files["truth"]
    features = ["scan.range_*", "odom.x", "odom.y", "odom.yaw"]
    common = {"decimate__steps": {"scan": 40}, "select__features": features}
    model = PoseModel(
        sync=SyncTopics(reference="scan"),
        orientation=make_orientation_pipeline(**common, model__estimator__max_epochs=1),
        position=make_position_pipeline(
            **common, model__estimator__max_epochs=1,
            model__estimator__hidden_size=8, model__estimator__embedding_dim=4,
        ),
        ground_truth="ground_truth",
    ).fit(rec)  # fmt: skip
    save_model(model, tmp_path / "py.zip")  # no metadata at all
    status, out, err = main(
        capsys, "predict", "--model", tmp_path / "py.zip", "--bag", run_files["bag"],
        "--out", tmp_path / "p.csv", "--quiet",
    )  # fmt: skip
    assert status == 0, err and "(400 poses" in out


@pytest.mark.skipif(
    not hasattr(seq2seq_pose, "make_model"), reason="make_model not available yet"
)
def test_fit_with_the_best_preset_from_the_recording(run_files, tmp_path, capsys):
    model = tmp_path / "best.zip"
    status, out, err = main(
        capsys, "fit", "--bag", run_files["bag"], "--ground-truth",
        run_files["corrected"], "--train-fraction", "0.6", "--preset", "best",
        "--model", model, "--quiet",
    )  # fmt: skip
    assert status == 0, err
    poses = tmp_path / "p.csv"
    status, out, err = main(
        capsys, "predict", "--model", model, "--bag", run_files["bag"],
        "--start-fraction", "0.6", "--out", poses, "--quiet",
    )  # fmt: skip
    assert status == 0, err
    frame = pd.read_csv(poses)
    assert list(frame.columns) == ["stamp", "x", "y", "yaw"] and len(frame) == 160
    # A known start pose (where the robot was put down, in the map's frame).
    status, out, err = main(
        capsys, "predict", "--model", model, "--bag", run_files["bag"],
        "--start-fraction", "0.6", "--out", poses, "--quiet", "--force",
        "--start-pose", "1.0", "-2.0", "0.5",
    )  # fmt: skip
    assert status == 0, err
    first = pd.read_csv(poses).iloc[0]
    np.testing.assert_allclose(first[["x", "y", "yaw"]].to_numpy(float), [1, -2, 0.5])
    # Or the ground truth of the run gives it (the pose at the first scan).
    status, out, err = main(
        capsys, "predict", "--model", model, "--bag", run_files["bag"],
        "--start-fraction", "0.6", "--out", poses, "--quiet", "--force",
        "--ground-truth", run_files["corrected"],
    )  # fmt: skip
    assert status == 0, err
    assert "matched a scan" in out and "odometry's pose" not in err
    status, out, err = main(
        capsys, "predict", "--model", model, "--bag", run_files["bag"],
        "--out", poses, "--quiet", "--force", "--ground-truth",
        run_files["corrected"], "--start-pose", "0", "0", "0",
    )  # fmt: skip
    one_line_error(status, err, "--ground-truth", "--start-pose")


def test_start_pose_of_a_model_of_absolute_poses(fitted, run_files, tmp_path, capsys):
    status, out, err = main(
        capsys, "predict", "--model", fitted, "--bag", run_files["bag"],
        "--out", tmp_path / "p.csv", "--quiet", "--start-pose", "0", "0", "0",
    )  # fmt: skip
    one_line_error(status, err, "--start-pose", "absolute poses")
    assert not (tmp_path / "p.csv").exists()


# ------------------------------------------------------------ bad input, one line
def fit_args(run_files, model, *extra):
    return (
        "fit", "--bag", run_files["bag"], "--config", run_files["config"],
        "--model", model, "--quiet", *extra,
    )  # fmt: skip


@pytest.mark.parametrize("fraction", ["0", "1", "1.5", "-0.2"])
def test_fraction_outside_zero_one(run_files, tmp_path, fraction, capsys):
    model = tmp_path / "m.zip"
    args = fit_args(run_files, model, "--ground-truth", run_files["tum"])
    one_line_error(
        *main(capsys, *args, "--train-fraction", fraction)[::2],
        "--train-fraction",
        "between 0 and 1",
    )
    assert not model.exists()
    out = tmp_path / "p.csv"
    status, _, err = main(
        capsys, "predict", "--model", tmp_path / "nope.zip", "--bag", run_files["bag"],
        "--start-fraction", fraction, "--out", out,
    )  # fmt: skip
    one_line_error(status, err, "--start-fraction")
    assert not out.exists()


def test_missing_ground_truth_file(run_files, tmp_path, capsys):
    model = tmp_path / "m.zip"
    args = fit_args(run_files, model, "--ground-truth", tmp_path / "gt.tum")
    one_line_error(*main(capsys, *args)[::2], "gt.tum", "no such file")
    assert not model.exists()


def test_ground_truth_overlapping_no_scan(run_files, tmp_path, capsys):
    truth = run_files["truth"]
    shifted = tmp_path / "other-clock.tum"
    write_tum(shifted, truth.assign(stamp=truth["stamp"] - 1.1e9))
    model = tmp_path / "m.zip"
    line = one_line_error(
        *main(capsys, *fit_args(run_files, model, "--ground-truth", shifted))[::2],
        "other-clock.tum",
        "overlap no scan",
    )
    assert "run.bag" in line and not model.exists()


def test_corrected_log_matching_no_scan(run_files, tmp_path, capsys):
    scan = run_files["truth"].iloc[:3]
    other = tmp_path / "other-corrected.log"
    fake = pd.DataFrame(np.full((3, 362), 3.25), columns=["stamp", *range(361)])
    other.write_text(corrected_log(fake, scan, range(3)))
    model = tmp_path / "m.zip"
    one_line_error(
        *main(capsys, *fit_args(run_files, model, "--ground-truth", other))[::2],
        "other-corrected.log",
        "none of its 3 corrected laser lines",
    )
    assert not model.exists()


def test_recording_without_ground_truth(run_files, tmp_path, capsys):
    # The recommended preset fits the untrained pose graph, and says so.
    model = tmp_path / "m.zip"
    status, out, err = main(capsys, "fit", "--bag", run_files["bag"], "--model", model)
    assert status == 0 and "untrained pose graph" in err, err
    assert "selected graph without map" in out and model.exists()
    poses = tmp_path / "p.csv"
    status, out, err = main(
        capsys, "predict", "--model", model, "--bag", run_files["bag"], "--out", poses
    )
    assert status == 0 and poses.exists(), err
    # The thesis networks need targets: one line naming the way out.
    thesis = tmp_path / "t.zip"
    one_line_error(
        *main(
            capsys, "fit", "--bag", run_files["bag"], "--model", thesis,
            "--preset", "thesis",
        )[::2],
        "run.bag",
        "--ground-truth",
    )  # fmt: skip
    assert not thesis.exists()


def test_missing_files_name_themselves(run_files, tmp_path, capsys):
    missing = tmp_path / "nope.bag"
    one_line_error(
        *main(capsys, "fit", "--bag", missing, "--model", tmp_path / "m.zip")[::2],
        "nope.bag",
    )
    one_line_error(
        *main(capsys, "predict", "--model", tmp_path / "m.zip", "--bag", missing,
              "--out", tmp_path / "p.csv")[::2],
        "m.zip", "no such model file",
    )  # fmt: skip
    json_out = tmp_path / "r.json"
    one_line_error(
        *main(capsys, "evaluate", "--poses", tmp_path / "p.csv", "--relations",
              run_files["relations"], "--json", json_out)[::2],
        "p.csv", "no such poses file",
    )  # fmt: skip
    assert not json_out.exists()
    one_line_error(
        *main(capsys, "evaluate", "--poses", run_files["tum"], "--relations",
              tmp_path / "r.relations")[::2],
        "r.relations",
    )  # fmt: skip


def test_no_partial_output_when_predict_fails(fitted, run_files, tmp_path, capsys):
    out = tmp_path / "p.csv"
    status, _, err = main(
        capsys, "predict", "--model", fitted, "--bag", run_files["bag"],
        "--start", "500", "--out", out,
    )  # fmt: skip
    one_line_error(status, err, "holds no scan")
    assert not out.exists() and not any(
        p.name.endswith(".partial") for p in tmp_path.iterdir()
    )
    assert os.listdir(tmp_path) == []
