"""Issue 24.1, 24.6, 24.7, 24.10: model files that inflate by fan-out or by
a huge inner schema are refused before anything is inflated; every file that
save_model writes loads (degenerate ones too); the errors name the real
cause; saving the same model twice gives the same bytes."""

import io
import json
import os
import subprocess
import sys
import zipfile

import joblib
import numpy as np
import pytest
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer, StandardScaler
from strategies import fan_out_zip, json_bomb, zip_bytes
from test_persistence import save_skops

from seq2seq_pose import ReaderError, SelectColumns, load_model, save_model
from seq2seq_pose.persistence import (
    MAX_ENTRIES,
    PAYLOAD,
    STATE,
    read_metadata,
)

MIB = 1 << 20


@pytest.fixture
def model_file(tmp_path):
    path = tmp_path / "m.s2sp"
    save_model(SelectColumns(features=["odom.x"]), path, metadata={"run": 1})
    return path


def members_of(path) -> dict:
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def refused(path, *words) -> str:
    with pytest.raises(ReaderError) as info:
        load_model(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    for word in words:
        assert word in message, message
    return message


# -- fan-out and totals ------------------------------------------------------
@pytest.mark.parametrize("same_name", [False, True], ids=["names", "one-name"])
@pytest.mark.parametrize("copies", [2, 3000])
def test_an_entry_referenced_many_times_is_refused(
    model_file, tmp_path, copies, same_name
):
    bomb = tmp_path / "bomb.s2sp"
    bomb.write_bytes(fan_out_zip(members_of(model_file), copies, same_name, MIB))
    assert bomb.stat().st_size < MIB  # 3000 references: a few hundred KB
    refused(bomb, "share their data" if not same_name else "named twice")


def test_many_entries_inflating_past_the_total_are_refused(model_file, tmp_path):
    members = members_of(model_file)
    members.update({f"arrays/{i}.npy": bytes(MIB) for i in range(1, 200)})
    bomb = tmp_path / "bomb.s2sp"
    bomb.write_bytes(zip_bytes(members))  # 199 MiB of zeros in ~200 KB
    refused(bomb, "in all", "zip bomb")


def test_entry_count_is_read_before_the_directory(model_file, tmp_path):
    members = members_of(model_file)
    members.update({f"arrays/{i}.npy": b"" for i in range(1, MAX_ENTRIES + 1)})
    bomb = tmp_path / "bomb.s2sp"
    bomb.write_bytes(zip_bytes(members))
    refused(bomb, f"{MAX_ENTRIES + 2} entries", "refused")


def test_inner_schema_bombs_are_refused(model_file, tmp_path):
    members = members_of(model_file)
    members[STATE] = json_bomb(17)
    bomb = tmp_path / "bomb.s2sp"
    bomb.write_bytes(zip_bytes(members))
    assert "trusted" not in refused(bomb, f"'{STATE}'", "17.0 MiB")
    # the skops payload's schema.json, inside model.skops
    old = tmp_path / "old.s2sp"
    save_skops(SelectColumns(features=["odom.x"]), old)
    members = members_of(old)
    inner = members_of(io.BytesIO(members[PAYLOAD]))
    inner["schema.json"] = json_bomb(9)
    members[PAYLOAD] = zip_bytes(inner)
    bomb.write_bytes(zip_bytes(members))
    refused(bomb, "'schema.json' (inside model.skops)", "trusted=True")


def test_a_large_skops_schema_of_an_old_file_loads_when_trusted(tmp_path, monkeypatch):
    from seq2seq_pose import _archive

    old = tmp_path / "old.s2sp"
    save_skops(SelectColumns(features=["odom.x"]), old)
    monkeypatch.setattr(_archive, "MAX_SKOPS_SCHEMA_BYTES", 100)
    refused(old, "'schema.json' (inside model.skops)", "trusted=True")
    assert load_model(old, trusted=True).features == ["odom.x"]


def test_save_model_never_writes_a_state_load_model_refuses(tmp_path, monkeypatch):
    from seq2seq_pose import persistence

    model = SelectColumns(features=[f"f{i}" for i in range(1000)])
    monkeypatch.setattr(persistence, "MAX_SCHEMA_BYTES", 1000)
    with pytest.raises(ValueError, match="more than the 0.0 MiB load_model reads"):
        save_model(model, tmp_path / "m.zip")
    assert not (tmp_path / "m.zip").exists()


def test_cli_predict_on_a_bomb_is_one_line_and_writes_nothing(
    model_file, tmp_path, capsys
):
    from seq2seq_pose import cli

    bomb = tmp_path / "bomb.zip"
    bomb.write_bytes(fan_out_zip(members_of(model_file), 3000, False, MIB))
    out = tmp_path / "poses.csv"
    args = ["predict", "--model", str(bomb), "--bag", "run.bag", "--out", str(out)]
    assert cli.main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "share their data" in err[0], err
    assert not out.exists()


# -- what save_model writes, load_model reads ---------------------------------
def test_degenerate_valid_models_round_trip(tmp_path):
    X = np.zeros((10, 200_000))  # arrays of zeros: they compress ~1000:1
    scaler = StandardScaler().fit(X)
    save_model(scaler, tmp_path / "zeros.zip", metadata={"pad": [0] * 400_000})
    loaded = load_model(tmp_path / "zeros.zip")
    np.testing.assert_array_equal(loaded.transform(X), scaler.transform(X))
    assert read_metadata(tmp_path / "zeros.zip")["user"]["pad"] == [0] * 400_000
    big = SelectColumns(features=["a"])
    big.zeros_ = np.zeros(20 * MIB // 8)  # 20 MiB inflating from ~20 KB
    save_model(big, tmp_path / "big.zip")
    assert (tmp_path / "big.zip").stat().st_size < MIB
    np.testing.assert_array_equal(load_model(tmp_path / "big.zip").zeros_, big.zeros_)
    save_skops(scaler, tmp_path / "zeros1.zip")  # format version 1 too
    np.testing.assert_array_equal(
        load_model(tmp_path / "zeros1.zip").transform(X), scaler.transform(X)
    )


def test_scikit_learn_classifiers_use_the_plain_format(tmp_path):
    rng = np.random.default_rng(0)
    X, y = rng.normal(size=(50, 3)), rng.integers(0, 2, 50)
    pipe = make_pipeline(StandardScaler(), LogisticRegression()).fit(X, y)
    path = tmp_path / "clf.zip"
    save_model(pipe, path)
    assert read_metadata(path)["format_version"] == 2
    assert (
        "sklearn.linear_model._logistic.LogisticRegression"
        in (read_metadata(path)["classes"])
    )
    np.testing.assert_array_equal(
        load_model(path).predict_proba(X), pipe.predict_proba(X)
    )


def test_loading_the_plain_format_imports_no_skops_nor_torch(tmp_path):
    rng = np.random.default_rng(0)
    X, y = rng.normal(size=(50, 3)), rng.integers(0, 2, 50)
    save_model(LogisticRegression().fit(X, y), tmp_path / "clf.zip")
    code = (
        "import sys; from seq2seq_pose import load_model; "
        f"load_model({str(tmp_path / 'clf.zip')!r}); "
        "print(sorted(m for m in ('skops', 'torch', 'skorch') if m in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_what_the_plain_format_cannot_hold_is_written_by_skops(tmp_path):
    pipe = make_pipeline(FunctionTransformer(np.log1p), StandardScaler())
    X = np.abs(np.random.default_rng(0).normal(size=(20, 2)))
    pipe.fit(X)
    save_model(pipe, tmp_path / "a.zip")
    save_model(pipe, tmp_path / "b.zip")
    assert read_metadata(tmp_path / "a.zip")["format_version"] == 1
    assert (tmp_path / "a.zip").read_bytes() == (tmp_path / "b.zip").read_bytes()
    np.testing.assert_array_equal(
        load_model(tmp_path / "a.zip").transform(X), pipe.transform(X)
    )


def test_same_model_same_bytes_in_another_process(tmp_path):
    rng = np.random.default_rng(0)
    X, y = rng.normal(size=(50, 3)), rng.integers(0, 2, 50)
    model = make_pipeline(StandardScaler(), LogisticRegression()).fit(X, y)
    joblib.dump(model, tmp_path / "model.joblib")
    save_model(model, tmp_path / "here.zip", metadata={"b": 1, "a": [2]})
    code = (
        "import joblib; from seq2seq_pose import save_model; "
        f"m = joblib.load({str(tmp_path / 'model.joblib')!r}); "
        f"save_model(m, {str(tmp_path / 'there.zip')!r}, "
        "metadata={'b': 1, 'a': [2]})"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, env=env)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "here.zip").read_bytes() == (tmp_path / "there.zip").read_bytes()
    with zipfile.ZipFile(tmp_path / "here.zip") as archive:
        assert {i.date_time for i in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        assert list(json.loads(archive.read("metadata.json"))) == sorted(
            json.loads(archive.read("metadata.json"))
        )


# -- errors that name the real cause ------------------------------------------
def test_truncated_and_empty_files_say_so(model_file, tmp_path):
    data = model_file.read_bytes()
    cut = tmp_path / "cut.s2sp"
    cut.write_bytes(data[: len(data) // 2])
    message = refused(cut, "damaged or truncated")
    assert "trusted" not in message
    cut.write_bytes(b"")
    assert "trusted" not in refused(cut, "is empty")
    cut.write_bytes(zip_bytes({"a.txt": b"hello"}))
    assert "trusted" not in refused(cut, "a zip, but not a seq2seq_pose model")
    cut.write_bytes(b"just text")
    assert "trusted" not in refused(cut, "not a seq2seq_pose model file")
    joblib.dump(SelectColumns(), tmp_path / "m.joblib")
    refused(tmp_path / "m.joblib", "trusted=True")
    # a text pickle (protocol 0) is no zip either: trusted=True still loads it
    import pickle

    cut.write_bytes(pickle.dumps(SelectColumns(features=["b"]), protocol=0))
    refused(cut, "not a seq2seq_pose model file")
    assert load_model(cut, trusted=True).features == ["b"]
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ReaderError, match="damaged or truncated"):
        load_model(cut, trusted=True)


def test_unreadable_file_says_permission_denied(model_file, monkeypatch):
    real = os.open

    def denied(path, *args, **kwargs):
        if str(path) == str(model_file):
            raise PermissionError(13, "Permission denied")
        return real(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", denied)
    assert "trusted" not in refused(model_file, "permission denied")


@pytest.mark.parametrize("kind", ["fifo", "dir", "dev", "loop", "dangling"])
def test_cli_names_what_the_model_path_is(tmp_path, capsys, kind):
    from seq2seq_pose import cli

    path = tmp_path / "m.zip"
    words = {
        "fifo": "FIFO",
        "dir": "is a directory",
        "dev": "character device",
        "loop": "loop of symbolic links",
        "dangling": "symbolic link to a missing file",
    }[kind]
    if kind == "fifo":
        os.mkfifo(path)  # no writer: opening it blocking would hang
    elif kind == "dir":
        path.mkdir()
    elif kind == "dev":
        path = "/dev/zero"
    elif kind == "loop":
        path.symlink_to(path)
    else:
        path.symlink_to(tmp_path / "gone.zip")
    out = tmp_path / "p.csv"
    assert (
        cli.main(["predict", "--model", str(path), "--bag", "b", "--out", str(out)])
        == 1
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0] and str(path) in err[0], err
    assert "no such" not in err[0]
    assert not out.exists()


@pytest.mark.filterwarnings("ignore::seq2seq_pose.DataWarning")
def test_two_best_fits_give_the_same_file(tmp_path):
    from seq2seq_pose import make_model
    from seq2seq_pose.datasets import make_monarch_run

    run = make_monarch_run(8.0, "train", random_state=0)
    for name in ("a.zip", "b.zip"):
        save_model(make_model(run, preset="best").fit(run), tmp_path / name)
    assert (tmp_path / "a.zip").read_bytes() == (tmp_path / "b.zip").read_bytes()
    assert read_metadata(tmp_path / "a.zip")["format_version"] == 2
    loaded = load_model(tmp_path / "a.zip")
    assert all(np.isnan(v) for v in loaded.fit_seconds_.values())
