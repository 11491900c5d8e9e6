"""Issue 16: atomic writes, overwrite protection, interrupts, hostile model
files and readers that fail clearly instead of returning wrong data."""

import errno
import io
import json
import os
import signal
import subprocess
import sys
import threading
import time
import zipfile

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.utils.validation import check_is_fitted
from skorch.callbacks import Callback, EarlyStopping
from strategies import FaultyFile

from seq2seq_pose import (
    LSTMOrientationRegressor,
    SelectColumns,
    Seq2SeqPositionTranslator,
    load_model,
    save_model,
)
from seq2seq_pose.io import read_tum, write_tum

pytestmark = pytest.mark.filterwarnings("ignore::seq2seq_pose.DataWarning")


# --------------------------------------------------------------------------
# Atomic writes
# --------------------------------------------------------------------------
def inject(monkeypatch, fail_at, exc=None):
    """Make every atomic write fail at its ``fail_at``-th write call; returns
    the counter of write calls (``fail_at=0``: never fail, only count)."""
    from seq2seq_pose import _atomic

    counter = [0]
    real = open

    def faulty_open(*args, **kwargs):
        return FaultyFile(real(*args, **kwargs), counter, fail_at, exc)

    monkeypatch.setattr(_atomic, "open", faulty_open, raising=False)
    return counter


@pytest.fixture(scope="module")
def nets():
    """Two small fitted estimators with different weights (old, new)."""
    rng = np.random.default_rng(0)
    X, y = rng.normal(size=(60, 3)), rng.normal(size=60) * 10
    make = lambda seed: LSTMOrientationRegressor(  # noqa: E731
        window=5, hidden_sizes=(4,), max_epochs=1, random_state=seed
    ).fit(X, y)
    return make(0), make(1), X


def leftovers(folder, keep):
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


@pytest.mark.parametrize(
    "exc", [OSError(errno.ENOSPC, "No space left on device"), KeyboardInterrupt()]
)
def test_save_model_killed_at_every_write_keeps_old_or_new(nets, tmp_path, exc):
    old, new, X = nets
    path = tmp_path / "m.s2sp"
    save_model(old, path)
    old_bytes = path.read_bytes()
    with pytest.MonkeyPatch.context() as mp:
        calls = inject(mp, 0)
        save_model(new, tmp_path / "count.s2sp")
    n_writes = calls[0]
    (tmp_path / "count.s2sp").unlink()
    assert n_writes >= 1  # the file is built in memory, then written
    for fail_at in range(1, n_writes + 1):
        with pytest.MonkeyPatch.context() as mp:
            inject(mp, fail_at, exc)
            with pytest.raises(type(exc)):
                save_model(new, path, overwrite=True)
        assert path.read_bytes() == old_bytes, f"write {fail_at} of {n_writes}"
        assert leftovers(tmp_path, {"m.s2sp"}) == []
        # no old file: a failure leaves nothing
        with pytest.MonkeyPatch.context() as mp:
            inject(mp, fail_at, exc)
            with pytest.raises(type(exc)):
                save_model(new, tmp_path / "fresh.s2sp")
        assert leftovers(tmp_path, {"m.s2sp"}) == []
    save_model(new, path, overwrite=True)
    np.testing.assert_array_equal(load_model(path).predict(X), new.predict(X))


def test_save_model_refuses_to_overwrite(tmp_path):
    path = tmp_path / "m.s2sp"
    save_model(SelectColumns(features=["a"]), path)
    before = path.read_bytes()
    with pytest.raises(FileExistsError, match="m.s2sp exists already.*overwrite=True"):
        save_model(SelectColumns(features=["b"]), path)
    assert path.read_bytes() == before
    save_model(SelectColumns(features=["b"]), path, overwrite=True)
    assert load_model(path).features == ["b"]
    with pytest.raises(IsADirectoryError, match="is a directory"):
        save_model(SelectColumns(), tmp_path, overwrite=True)


def test_new_file_gets_ordinary_permissions(tmp_path):
    path = tmp_path / "m.s2sp"
    save_model(SelectColumns(), path)
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask


def test_write_tum_interrupted_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "poses.tum"
    stamps = np.arange(1000) * 0.1
    poses = np.zeros((1000, 3))
    write_tum(path, stamps[:10], poses[:10])
    before = path.read_bytes()
    inject(monkeypatch, 400, OSError(errno.EFBIG, "File too large"))
    with pytest.raises(OSError, match="File too large"):
        write_tum(path, stamps, poses, overwrite=True)
    monkeypatch.undo()
    assert path.read_bytes() == before and len(read_tum(path)) == 10
    assert leftovers(tmp_path, {"poses.tum"}) == []
    with pytest.raises(FileExistsError, match="write_tum"):
        write_tum(path, stamps, poses)
    write_tum(path, stamps, poses, overwrite=True)
    assert len(read_tum(path)) == 1000


def test_write_report_refuses_an_existing_report(tmp_path):
    from seq2seq_pose.report import check_report_folder

    (tmp_path / "report.md").write_text("old")
    with pytest.raises(FileExistsError, match="report.md"):
        check_report_folder(tmp_path)
    assert check_report_folder(tmp_path, overwrite=True) == tmp_path


# --------------------------------------------------------------------------
# Interrupts in the Python API
# --------------------------------------------------------------------------
class InterruptAt(Callback):
    def __init__(self, where="batch"):
        self.where = where

    def on_batch_end(self, net, **kwargs):
        if self.where == "batch":
            raise KeyboardInterrupt

    def on_epoch_end(self, net, **kwargs):
        if self.where == "epoch":
            raise KeyboardInterrupt


@pytest.mark.parametrize("where", ["batch", "epoch"])
@pytest.mark.parametrize("kind", ["orientation", "position"])
def test_interrupt_in_the_first_epoch_propagates(kind, where):
    rng = np.random.default_rng(0)
    if kind == "orientation":
        X, y = rng.normal(size=(60, 3)), rng.normal(size=60)
        est = LSTMOrientationRegressor(
            window=5, hidden_sizes=(4,), max_epochs=5, callbacks=[InterruptAt(where)]
        )
    else:
        X = rng.integers(4, 30, size=(60, 6))
        y = np.column_stack([X[:, 0] / 10, X[:, 1] / 20])
        est = Seq2SeqPositionTranslator(
            hidden_size=4,
            embedding_dim=2,
            max_epochs=5,
            callbacks=[InterruptAt(where)],
        )
    with pytest.raises(KeyboardInterrupt):
        est.fit(X, y)
    with pytest.raises(NotFittedError):
        check_is_fitted(est)
    assert not hasattr(est, "net_")


def test_interrupt_also_unfits_an_estimator_fitted_before(nets):
    _, _, X = nets
    est = LSTMOrientationRegressor(window=5, hidden_sizes=(4,), max_epochs=1)
    est.fit(X, X[:, 0])
    est.set_params(callbacks=[InterruptAt()], max_epochs=3)
    with pytest.raises(KeyboardInterrupt):
        est.fit(X, X[:, 0])
    with pytest.raises(NotFittedError):
        est.predict(X)


def test_early_stopping_still_ends_training_quietly(nets):
    _, _, X = nets
    est = LSTMOrientationRegressor(
        window=5,
        hidden_sizes=(4,),
        max_epochs=30,
        lr=1e-12,
        validation_fraction=0.3,
        callbacks=[EarlyStopping(patience=2)],
    ).fit(X, X[:, 0])
    assert len(est.history_) < 30


# --------------------------------------------------------------------------
# Command line: --force, outputs checked first, Ctrl-C
# --------------------------------------------------------------------------
def cli(*args, **kwargs):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "seq2seq_pose.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        **kwargs,
    )


def test_fit_checks_its_output_before_reading_or_training(tmp_path):
    missing_bag = str(tmp_path / "nope.bag")
    result = cli("fit", "--bag", missing_bag, "--model", str(tmp_path))
    assert result.returncode == 1
    assert "is a directory" in result.stderr and "nope.bag" not in result.stderr
    model = tmp_path / "old.s2sp"
    model.write_bytes(b"old model")
    result = cli("fit", "--bag", missing_bag, "--model", str(model))
    assert result.returncode == 1 and "--force" in result.stderr
    assert model.read_bytes() == b"old model"
    result = cli("fit", "--bag", missing_bag, "--model", str(model), "--force")
    assert result.returncode == 1 and "nope.bag" in result.stderr


def test_predict_and_demo_refuse_existing_outputs(tmp_path):
    out = tmp_path / "poses.csv"
    out.write_text("keep")
    result = cli(
        "predict", "--model", str(tmp_path / "m"), "--bag", "b", "--out", str(out)
    )
    assert result.returncode == 1 and "exists already; --force" in result.stderr
    assert out.read_text() == "keep"
    (tmp_path / "report.md").write_text("keep")
    result = cli("demo", "--fast", "--out", str(tmp_path))
    assert result.returncode == 1 and "report.md exists already" in result.stderr


TINY_SLOW = """
[sync]
reference = "scan2"
[ground_truth]
source = "ground_truth"
[orientation]
"model__estimator__max_epochs" = 100000
[position]
"model__estimator__max_epochs" = 1
"""


@pytest.mark.parametrize("existing", [False, True])
def test_sigint_during_fit_exits_130_and_writes_nothing(tmp_path, existing):
    from seq2seq_pose.datasets import make_monarch_run
    from seq2seq_pose.io import write_bag

    bag = tmp_path / "run.bag"
    write_bag(make_monarch_run(8.0, random_state=0), bag)
    config = tmp_path / "c.toml"
    config.write_text(TINY_SLOW)
    model = tmp_path / "m.s2sp"
    if existing:
        model.write_bytes(b"old model")
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    args = ["fit", "--bag", str(bag), "--config", str(config), "--model", str(model)]
    stderr_file = tmp_path / "stderr.txt"
    with open(stderr_file, "w") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "seq2seq_pose.cli", *args, "--force"],
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
            env=env,
        )
    try:
        # wait until training runs (skorch prints its epoch table on stdout)
        lines = []
        reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
        reader.start()
        deadline = time.monotonic() + 300
        while not any("epoch" in ln for ln in lines) and time.monotonic() < deadline:
            assert proc.poll() is None, stderr_file.read_text()  # ended early
            time.sleep(0.1)
        assert any("epoch" in line for line in lines), lines
        start = time.monotonic()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        elapsed = time.monotonic() - start
    finally:
        if proc.poll() is None:  # the interrupt was ignored
            proc.kill()
            proc.wait()
    reader.join(timeout=10)
    stderr = stderr_file.read_text()
    stderr_file.unlink()
    print(f"fit exited {elapsed:.2f} s after SIGINT")
    assert proc.returncode == 130, stderr
    # (after the progress bar's unfinished line)
    assert stderr.rstrip().endswith("seq2seq-pose: interrupted; nothing written")
    assert stderr.count("seq2seq-pose:") == 1
    assert "Traceback" not in stderr
    assert not any("model:" in line for line in lines)
    assert elapsed < 10
    if existing:
        assert model.read_bytes() == b"old model"
    else:
        assert not model.exists()
    assert leftovers(tmp_path, {"run.bag", "c.toml", "m.s2sp"}) == []


def test_ctrl_c_in_demo_and_predict_writes_nothing(tmp_path, monkeypatch, capsys):
    from seq2seq_pose import cli, experiment

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(experiment, "run_experiment", interrupted)
    (tmp_path / "report.md").write_text("old report")
    assert cli.main(["demo", "--fast", "--force", "--out", str(tmp_path)]) == 130
    assert (tmp_path / "report.md").read_text() == "old report"

    class Model:
        predict = staticmethod(interrupted)

    from seq2seq_pose import persistence

    monkeypatch.setattr(
        persistence, "load_model_bundle", lambda path: {"model": Model()}
    )
    monkeypatch.setattr(cli, "_read", lambda path, topics=None: {})
    out = tmp_path / "poses.csv"
    args = ["predict", "--model", "m", "--bag", "b", "--out", str(out)]
    assert cli.main(args) == 130
    assert not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["seq2seq-pose: interrupted; nothing written"] * 2


# --------------------------------------------------------------------------
# Hostile model files
# --------------------------------------------------------------------------
@pytest.fixture
def model_file(tmp_path):
    path = tmp_path / "m.s2sp"
    save_model(SelectColumns(features=["odom.x"]), path, metadata={"run": 1})
    return path


def rewrite(path, out, members=None, metadata=None, compress=zipfile.ZIP_DEFLATED):
    """Copy the model file with members replaced (bytes) or metadata edited."""
    with zipfile.ZipFile(path) as archive:
        content = {name: archive.read(name) for name in archive.namelist()}
    if metadata is not None:
        info = json.loads(content["metadata.json"])
        metadata(info)
        content["metadata.json"] = json.dumps(info).encode()
    content.update(members or {})
    with zipfile.ZipFile(out, "w", compression=compress) as archive:
        for name, data in content.items():
            archive.writestr(name, data)
    return out


def zipped(members):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return buffer.getvalue()


def refused(path, *words):
    from seq2seq_pose import ReaderError
    from seq2seq_pose.persistence import read_metadata

    with pytest.raises(ReaderError) as info:
        load_model(path)
    message = str(info.value)
    assert str(path) in message
    for word in words:
        assert word in message, message
    if "format_version" in words or "metadata.json" in words:
        with pytest.raises(ReaderError, match=words[0]):
            read_metadata(path)
    return message


@pytest.fixture
def skops_file(tmp_path):
    """A model file of format version 1 (a skops payload)."""
    from test_persistence import save_skops

    path = tmp_path / "skops.s2sp"
    save_skops(SelectColumns(features=["odom.x"]), path, metadata={"run": 1})
    return path


def test_payload_bomb_is_refused_before_inflating(model_file, tmp_path, monkeypatch):
    from seq2seq_pose import _archive

    monkeypatch.setattr(_archive, "TOTAL_FLOOR", 8 << 20)
    bomb = rewrite(model_file, tmp_path / "b.s2sp", {"arrays/0.npy": bytes(64 << 20)})
    assert bomb.stat().st_size < 1 << 20
    refused(bomb, "inflate to", "in all", "zip bomb")


def test_metadata_bomb_is_refused(model_file, tmp_path):
    text = b'{"format": "seq2seq_pose.model", "pad": "' + b" " * (32 << 20) + b'"}'
    bomb = rewrite(model_file, tmp_path / "b.s2sp", {"metadata.json": text})
    refused(bomb, "'metadata.json'", "inflate to 32.0 MiB")


def test_bomb_inside_the_skops_payload_is_refused(skops_file, tmp_path, monkeypatch):
    from seq2seq_pose import _archive

    monkeypatch.setattr(_archive, "TOTAL_FLOOR", 8 << 20)
    inner = zipped({"schema.json": b"{}", "a.npy": bytes(64 << 20)})
    bomb = rewrite(skops_file, tmp_path / "b.s2sp", {"model.skops": inner})
    refused(bomb, "inside model.skops", "in all")


def test_member_size_cap(model_file, skops_file, tmp_path, monkeypatch):
    from seq2seq_pose import _archive

    monkeypatch.setattr(_archive, "MAX_SCHEMA_BYTES", 100)
    refused(model_file, "'model.json'", "more than the 0.0 MiB")
    monkeypatch.undo()
    monkeypatch.setattr(_archive, "MAX_MEMBER_BYTES", 100)
    refused(skops_file, "'model.skops'", "more than the 0.0 MiB")


@pytest.fixture(scope="module")
def net_file(nets, tmp_path_factory):
    path = tmp_path_factory.mktemp("net") / "net.s2sp"
    save_model(nets[0], path)
    return path


def test_flipped_byte_is_one_reader_error(nets, net_file, tmp_path):
    from seq2seq_pose import ReaderError

    original = net_file.read_bytes()
    outcomes = {"refused": 0, "same model": 0}
    for offset in range(0, len(original), max(1, len(original) // 150)):
        data = bytearray(original)
        data[offset] ^= 0xFF
        bad = tmp_path / "flipped.s2sp"
        bad.write_bytes(bytes(data))
        try:
            loaded = load_model(bad)
        except ReaderError as exc:
            assert str(bad) in str(exc)
            outcomes["refused"] += 1
        else:  # the flip hit a byte that does not matter (a date, padding)
            X = nets[2]
            np.testing.assert_array_equal(loaded.predict(X), nets[0].predict(X))
            outcomes["same model"] += 1
    assert outcomes["refused"] > 100


def test_truncated_file(net_file, tmp_path):
    from seq2seq_pose import ReaderError

    data = net_file.read_bytes()
    directory = data.find(b"PK\x01\x02")  # the central directory, at the end
    for keep in range(0, directory, 97):
        cut = tmp_path / "cut.s2sp"
        cut.write_bytes(data[:keep])  # a file cut short
        with pytest.raises(ReaderError, match="cut.s2sp"):
            load_model(cut)
        # a write that lost its middle: the directory points past the data
        cut.write_bytes(data[:keep] + data[directory:])
        with pytest.raises(ReaderError, match="cut.s2sp.*damaged or truncated"):
            load_model(cut)


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda m: m.update(versions="garbage"), ["'versions' must be"]),
        (lambda m: m.pop("user"), ["no 'user'"]),
        (lambda m: m.update(user=[1]), ["'user' must be"]),
        (lambda m: m.update(format_version=99), ["format_version 99", "reads"]),
        (lambda m: m.update(format_version="1"), ["format_version must be"]),
        (lambda m: m.update(format_version=True), ["format_version must be"]),
        (lambda m: m.update(classes=[5]), ["must be text"]),
        (lambda m: m["versions"].update(seq2seq_pose=[1]), ["must be text"]),
    ],
    ids=[
        "versions",
        "no-user",
        "user-list",
        "format-99",
        "format-text",
        "format-bool",
        "classes",
        "version-list",
    ],
)
def test_malformed_metadata(model_file, tmp_path, edit, words):
    bad = rewrite(model_file, tmp_path / "bad.s2sp", metadata=edit)
    refused(bad, *words)


def test_deeply_nested_json(model_file, skops_file, tmp_path):
    deep = b'{"format": "seq2seq_pose.model", "x": ' + b"[" * 200_000 + b"]" * 200_000
    bad = rewrite(model_file, tmp_path / "deep.s2sp", {"metadata.json": deep + b"}"})
    refused(bad, "nested too deeply")
    for depth in (200_000, 900):  # too deep for json, for the decoder
        deep = (
            b'{"root": {"$": "object", "id": 0, "class": '
            b'"seq2seq_pose.preprocessing._columns.SelectColumns", "state": '
            b'{"$": "dict", "items": [["x", ' + b"[" * depth + b"]" * depth + b"]]}}}"
        )
        bad = rewrite(model_file, tmp_path / "deep1.s2sp", {"model.json": deep})
        refused(bad, "nested too deeply")
    model_file = skops_file
    with zipfile.ZipFile(model_file) as archive:
        payload = archive.read("model.skops")
    with zipfile.ZipFile(io.BytesIO(payload)) as inner:
        members = {n: inner.read(n) for n in inner.namelist()}
    members["schema.json"] = b"[" * 200_000 + b"]" * 200_000
    bad = rewrite(model_file, tmp_path / "deep2.s2sp", {"model.skops": zipped(members)})
    refused(bad, "RecursionError")


def test_not_a_regular_file(tmp_path):
    from seq2seq_pose import ReaderError

    fifo = tmp_path / "fifo.s2sp"
    os.mkfifo(fifo)
    with pytest.raises(ReaderError, match="not a regular file"):
        load_model(fifo)
    with pytest.raises(ReaderError, match="not a regular file"):
        load_model("/dev/zero")
    loop = tmp_path / "loop.s2sp"
    loop.symlink_to(loop)
    with pytest.raises(ReaderError, match="symbolic links"):
        load_model(loop)
    with pytest.raises(ReaderError, match="is a directory"):
        load_model(tmp_path)


def test_cli_refuses_bad_topics_in_a_model(tmp_path, capsys):
    from seq2seq_pose import cli

    path = tmp_path / "m.s2sp"
    meta = {"format": cli.MODEL_FORMAT, "topics": {"scan": 5}}
    save_model(SelectColumns(), path, metadata=meta)
    args = ["predict", "--model", str(path), "--bag", "b", "--out", str(tmp_path / "p")]
    assert cli.main(args) == 1
    err = capsys.readouterr().err
    assert "topics" in err and "scan" in err and "Traceback" not in err


# --------------------------------------------------------------------------
# Reproducible by default
# --------------------------------------------------------------------------


def test_fit_is_seeded_by_default(tmp_path, tiny_config):
    from seq2seq_pose import cli
    from seq2seq_pose.datasets import make_monarch_run
    from seq2seq_pose.io import write_bag
    from seq2seq_pose.persistence import read_metadata

    recording = make_monarch_run(8.0, random_state=0)
    bag = tmp_path / "run.bag"
    write_bag(recording, bag)
    config = tiny_config
    poses = []
    for name, extra in [("a", []), ("b", []), ("c", ["--seed", "7"])]:
        model = tmp_path / f"{name}.s2sp"
        args = ["fit", "--bag", str(bag), "--config", str(config), "--quiet"]
        assert cli.main([*args, "--model", str(model), *extra]) == 0
        assert read_metadata(model)["user"]["seed"] == (7 if extra else 0)
        fitted = load_model(model)
        est = fitted.position_.named_steps["model"].estimator_
        assert est.random_state == (7 if extra else 0)
        poses.append(fitted.predict(recording).to_numpy())
    np.testing.assert_array_equal(poses[0], poses[1])
    assert not np.array_equal(poses[0], poses[2])
    # the same fit, the same file: its hash identifies the model
    assert (tmp_path / "a.s2sp").read_bytes() == (tmp_path / "b.s2sp").read_bytes()


def test_interrupted_pose_model_is_not_fitted():
    from conftest import make_toy_recording

    from seq2seq_pose import PoseModel
    from seq2seq_pose.pipelines import (
        make_orientation_pipeline,
        make_position_pipeline,
    )

    model = PoseModel(
        orientation=make_orientation_pipeline(model__estimator__max_epochs=1),
        position=make_position_pipeline(
            model__estimator__max_epochs=3,
            model__estimator__hidden_size=4,
            model__estimator__embedding_dim=2,
            model__estimator__callbacks=[InterruptAt("epoch")],
        ),
    )
    with pytest.raises(KeyboardInterrupt):
        model.fit(make_toy_recording(6.0, seed=0))
    with pytest.raises(NotFittedError):
        check_is_fitted(model)
    assert not hasattr(model, "orientation_")
