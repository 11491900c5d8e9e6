"""Issue 24, command-line outputs and inputs: an output that appeared while a
command ran is never replaced (and the command fails), ``--json`` outputs are
not overwritten without ``--force``, and pose files that are no regular file
or hold ``0_4`` get one true line."""

import os
from pathlib import Path

import pytest
from bad_input import cases
from hypothesis import given
from strategies import mid_run_output

from seq2seq_pose import PoseModel, cli
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.io import write_bag


@pytest.fixture(scope="module")
def fitted(tmp_path_factory, tiny_config):
    folder = tmp_path_factory.mktemp("outputs")
    bag = folder / "run.bag"
    write_bag(make_monarch_run(8.0, random_state=0), bag)
    model = folder / "model.s2sp"
    args = ["fit", "--bag", str(bag), "--config", str(tiny_config), "--model"]
    assert cli.main([*args, str(model), "--quiet"]) == 0
    return bag, model


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err and err[-1].startswith("seq2seq-pose: error:"), err
    assert not any("Traceback" in line for line in err)
    return err[-1]


def make_there(path: Path, kind: str) -> None:
    if kind == "file":
        path.write_text("someone else's poses\n")
    elif kind == "symlink":
        path.symlink_to(path.parent / "elsewhere.txt")
    else:
        path.mkdir()


def unchanged(path: Path, kind: str) -> bool:
    if kind == "file":
        return path.read_text() == "someone else's poses\n"
    if kind == "symlink":
        return path.is_symlink() and not (path.parent / "elsewhere.txt").exists()
    return path.is_dir() and not any(path.iterdir())


def predict(bag, model, out, *extra):
    args = ["predict", "--bag", str(bag), "--model", str(model), "--out", str(out)]
    return cli.main([*args, "--quiet", *extra])


def test_an_output_that_appears_during_predict_is_kept(
    fitted, tmp_path, capsys, monkeypatch
):
    bag, model = fitted
    out = tmp_path / "poses.tum"
    original = PoseModel.predict

    def predict_then_appear(self, *args, **kwargs):
        poses = original(self, *args, **kwargs)
        make_there(out, "file")  # another program, or a second predict
        return poses

    monkeypatch.setattr(PoseModel, "predict", predict_then_appear)
    assert predict(bag, model, out) != 0
    assert "appeared while" in one_line_error(capsys)
    assert unchanged(out, "file")
    assert [p.name for p in tmp_path.iterdir()] == ["poses.tum"]  # no .part left
    assert predict(bag, model, out, "--force") == 0  # --force replaces it
    assert out.read_text().startswith("stamp,x,y,yaw")


@given(moment=mid_run_output)
@cases(9)
def test_property_mid_run_outputs(fitted, tmp_path_factory, moment):
    import seq2seq_pose._atomic as atomic

    when, kind = moment
    bag, model = fitted
    folder = tmp_path_factory.mktemp("mid")
    out = folder / "poses.csv"
    if when == "before":
        make_there(out, kind)
    with pytest.MonkeyPatch.context() as patch:
        if when == "during":
            original = PoseModel.predict

            def hook(self, *args, **kwargs):
                poses = original(self, *args, **kwargs)
                make_there(out, kind)
                return poses

            patch.setattr(PoseModel, "predict", hook)
        elif when == "publish":
            publish = atomic._publish

            def hook(temporary, path, *args, **kwargs):
                make_there(out, kind)
                return publish(temporary, path, *args, **kwargs)

            patch.setattr(atomic, "_publish", hook)
        assert predict(bag, model, out, "--format", "csv") != 0
    assert unchanged(out, kind)
    assert [p.name for p in folder.iterdir()] == ["poses.csv"]  # no .part left


@pytest.mark.parametrize("command", ["evaluate", "info"])
def test_json_outputs_need_force(fitted, tmp_path, capsys, command):
    bag, model = fitted
    poses = tmp_path / "p.csv"
    assert predict(bag, model, poses) == 0
    target = tmp_path / "result.json"
    target.write_text("{}\n")
    if command == "evaluate":
        args = ["evaluate", "--poses", str(poses), "--ground-truth", str(poses)]
    else:
        args = ["info", str(bag)]
    capsys.readouterr()
    assert cli.main([*args, "--json", str(target)]) != 0
    assert "exists already" in one_line_error(capsys)
    assert target.read_text() == "{}\n"
    assert cli.main([*args, "--json", str(target), "--force"]) == 0
    assert target.read_text() != "{}\n"


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda p: os.mkfifo(p), "a FIFO"),
        (lambda p: p.mkdir(), "a folder"),
        (lambda p: p.symlink_to("/dev/zero"), "a character device"),
        (lambda p: p.symlink_to(p), "a symbolic link loop"),
    ],
)
def test_poses_that_are_no_regular_file(tmp_path, capsys, make, words):
    poses = tmp_path / "p.csv"
    make(poses)
    truth = tmp_path / "t.csv"
    truth.write_text("stamp,x,y,yaw\n0.0,0.0,0,0\n1.0,1.0,0,0\n")
    assert cli.main(["evaluate", "--poses", str(poses), "--ground-truth", str(truth)])
    line = one_line_error(capsys)
    assert words in line and "no such" not in line


def test_poses_with_digit_separators(tmp_path, capsys):
    poses, truth = tmp_path / "p.csv", tmp_path / "t.csv"
    poses.write_text("stamp,x,y,yaw\n0.0,0_5,0,0\n1.0,1.0,0,0\n2.0,2.0,0,0\n")
    truth.write_text("stamp,x,y,yaw\n0.0,0.05,0,0\n1.0,1.0,0,0\n2.0,2.0,0,0\n")
    assert cli.main(["evaluate", "--poses", str(poses), "--ground-truth", str(truth)])
    assert "p.csv: line 2, column 'x': '0_5' is not a number" in one_line_error(capsys)


def test_two_predicts_to_one_new_path_one_wins(fitted, tmp_path):
    # whatever the interleaving, exactly one publishes: the other finds the
    # file at its start check or when it publishes (os.link), and exits 1
    import subprocess
    import sys

    bag, model = fitted
    out = tmp_path / "poses.csv"
    args = ["predict", "--bag", str(bag), "--model", str(model), "--out", str(out)]
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "seq2seq_pose.cli", *args, "--quiet"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        for _ in range(2)
    ]
    results = [(p.wait(), p.stderr.read()) for p in procs]
    assert sorted(code for code, _ in results) == [0, 1], results
    loser = next(err for code, err in results if code == 1)
    assert "Traceback" not in loser
    assert "exists already" in loser or "appeared while" in loser
    assert [p.name for p in tmp_path.iterdir()] == ["poses.csv"]
