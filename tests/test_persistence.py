"""save_model / load_model: a model file that loading runs no code from."""

import importlib
import io
import json
import zipfile

import joblib
import numpy as np
import pytest
import torch
from skorch.exceptions import DeviceWarning
from test_model import tiny_model

from seq2seq_pose import ConfigError, ReaderError, load_model, save_model
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.persistence import PAYLOAD, STATE, TRUSTED_TYPES, read_metadata
from seq2seq_pose.pipelines import (
    make_orientation_pipeline,
    make_position_pipeline,
    orientation_target,
    position_target,
)

pytestmark = pytest.mark.filterwarnings("ignore::seq2seq_pose.DataWarning")


@pytest.fixture(scope="module")
def run():
    return make_monarch_run(12.0, "train", random_state=0)


@pytest.fixture(scope="module")
def fitted(run):
    return tiny_model(ground_truth="ground_truth").fit(run)


@pytest.fixture(scope="module")
def frame(fitted, run):
    X, _ = fitted.synchronize(run)
    return X.assign(
        **{
            f"ground_truth.{f}": np.asarray(y)
            for f, y in fitted.synchronize(run)[1].items()
        }
    )


def _rewrite_payload(path, out, edit):
    """Copy the model file ``path`` to ``out`` with its skops schema edited."""
    with zipfile.ZipFile(path) as outer:
        metadata = outer.read("metadata.json")
        payload = outer.read(PAYLOAD)
    inner_out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(payload)) as inner:
        with zipfile.ZipFile(inner_out, "w") as rewritten:
            for name in inner.namelist():
                data = inner.read(name)
                if name == "schema.json":
                    data = json.dumps(edit(json.loads(data))).encode()
                rewritten.writestr(name, data)
    with zipfile.ZipFile(out, "w") as outer:
        outer.writestr("metadata.json", metadata)
        outer.writestr(PAYLOAD, inner_out.getvalue())


def _rewrite_state(path, out, edit):
    """Copy the model file ``path`` to ``out`` with its model.json edited."""
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    members[STATE] = json.dumps(edit(json.loads(members[STATE]))).encode()
    with zipfile.ZipFile(out, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)


def save_skops(model, path, **kwargs):
    """``save_model`` writing format version 1 (the skops payload), as it
    does for a model the plain format cannot hold."""
    from seq2seq_pose import _plain, persistence

    def unsupported(model):
        raise _plain.Unsupported("forced by the test")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(persistence, "_plain_members", unsupported)
        save_model(model, path, **kwargs)


def test_pose_model_round_trip_predicts_identically(fitted, run, tmp_path):
    path = tmp_path / "model.zip"
    save_model(fitted, path, metadata={"topics": {"scan": "/scan"}})
    loaded = load_model(path)
    np.testing.assert_array_equal(
        loaded.predict(run).to_numpy(), fitted.predict(run).to_numpy()
    )
    info = read_metadata(path)
    assert info["user"] == {"topics": {"scan": "/scan"}}
    assert info["class"] == "seq2seq_pose._model.PoseModel"
    assert "seq2seq_pose.nn._orientation.LSTMOrientationRegressor" in info["classes"]
    assert set(info["versions"]) >= {"seq2seq_pose", "torch", "sklearn", "skorch"}
    # the file holds no pickle: nothing but the metadata, state and .npy arrays
    assert info["format_version"] == 2
    names = zipfile.ZipFile(path).namelist()
    assert names[:2] == ["metadata.json", STATE]
    assert all(n.startswith("arrays/") and n.endswith(".npy") for n in names[2:])
    # ... and so does the skops format of version 1, which loads the same
    save_skops(fitted, tmp_path / "skops.zip")
    assert read_metadata(tmp_path / "skops.zip")["format_version"] == 1
    payload = zipfile.ZipFile(tmp_path / "skops.zip").read(PAYLOAD)
    with zipfile.ZipFile(io.BytesIO(payload)) as inner:
        assert all(n == "schema.json" or n.endswith(".npy") for n in inner.namelist())
    np.testing.assert_array_equal(
        load_model(tmp_path / "skops.zip").predict(run).to_numpy(),
        fitted.predict(run).to_numpy(),
    )
    # joblib pickling of a loaded model still works
    buffer = io.BytesIO()
    joblib.dump(loaded, buffer)
    buffer.seek(0)
    np.testing.assert_array_equal(
        joblib.load(buffer).predict(run).to_numpy(), fitted.predict(run).to_numpy()
    )


@pytest.mark.parametrize(
    "make, target, size",
    [
        (make_orientation_pipeline, orientation_target, {"hidden_sizes": (8,)}),
        (make_position_pipeline, position_target, {"hidden_size": 8}),
    ],
    ids=["orientation", "position"],
)
def test_pipeline_round_trip_predicts_identically(make, target, size, frame, tmp_path):
    params = {f"model__estimator__{k}": v for k, v in size.items()}
    pipe = make(model__estimator__max_epochs=1, **params).fit(frame, target(frame))
    path = tmp_path / "pipe.zip"
    save_model(pipe, path)
    np.testing.assert_array_equal(load_model(path).predict(frame), pipe.predict(frame))


def test_pickle_is_refused_unless_trusted(fitted, run, tmp_path):
    path = tmp_path / "model.joblib"
    joblib.dump(fitted, path)
    with pytest.raises(ReaderError, match="trusted=True"):
        load_model(path)
    loaded = load_model(path, trusted=True)
    np.testing.assert_array_equal(
        loaded.predict(run).to_numpy(), fitted.predict(run).to_numpy()
    )


def test_missing_and_garbage_files(tmp_path):
    with pytest.raises(ReaderError, match="no such model file"):
        load_model(tmp_path / "nope.zip")
    garbage = tmp_path / "garbage.zip"
    garbage.write_bytes(b"not a model")
    with pytest.raises(ReaderError, match="garbage.zip is not a seq2seq_pose model"):
        load_model(garbage)


def test_tampered_class_path_is_refused(fitted, tmp_path):
    path, bad = tmp_path / "model.zip", tmp_path / "bad.zip"
    save_skops(fitted, path)

    def edit(schema):
        schema["__module__"], schema["__class__"] = "subprocess", "Popen"
        return schema

    _rewrite_payload(path, bad, edit)
    with pytest.raises(ReaderError, match="subprocess.Popen"):
        load_model(bad)


def put(state, node):
    """Add ``node`` to the state of the model at the root of ``state``."""
    state["root"]["state"]["items"].append(["extra_", node])


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda s: s["root"].update({"class": "subprocess.Popen"}), "subprocess.Popen"),
        (lambda s: put(s, {"$": "type", "class": "os.system"}), "os.system"),
        (  # a scikit-learn name that is no estimator
            lambda s: s["root"].update({"class": "sklearn.utils.Bunch"}),
            "sklearn.utils.Bunch",
        ),
        (lambda s: put(s, {"$": "pickle"}), "unknown kind"),
        (lambda s: s["root"].update({"state": [1]}), "not a table"),
        (lambda s: put(s, {"$": "array", "file": "metadata.json"}), "lacks"),
        (lambda s: put(s, {"$": "scalar", "dtype": "O", "value": 1}), "dtype"),
        (lambda s: put(s, {"$": "ref", "id": 99}), "unknown object"),
        (lambda s: put(s, {"$": "objects", "shape": [3], "items": []}), "shape"),
        (lambda s: s.update(root=[1]), "no estimator"),
    ],
    ids=["popen", "function", "not-an-estimator", "kind", "state", "array", "dtype",
         "ref", "objects", "root"],
)  # fmt: skip
def test_tampered_plain_state_is_refused(fitted, tmp_path, edit, words):
    import subprocess

    path, bad = tmp_path / "model.zip", tmp_path / "bad.zip"
    save_model(fitted, path)

    def edited(state):
        edit(state)
        return state

    _rewrite_state(path, bad, edited)
    with pytest.MonkeyPatch.context() as mp:  # nothing named may run
        mp.setattr(subprocess, "Popen", None)
        with pytest.raises(ReaderError, match=words) as info:
            load_model(bad)
    assert str(bad) in str(info.value) and "\n" not in str(info.value)


def test_plain_array_header_that_lies_allocates_nothing(tmp_path):
    from seq2seq_pose import SelectColumns

    path, bad = tmp_path / "m.zip", tmp_path / "bad.zip"
    model = SelectColumns(features=["a"])
    model.weights_ = np.arange(4.0)  # an array of the state
    save_model(model, path)
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    header = members["arrays/0.npy"]
    members["arrays/0.npy"] = header.replace(b"(4,)", b"(4000000000000,)")
    with zipfile.ZipFile(bad, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(ReaderError, match="header says"):
        load_model(bad)
    np.testing.assert_array_equal(load_model(path).weights_, np.arange(4.0))


def test_allow_list_names_real_classes():
    for path in TRUSTED_TYPES:
        module, name = path.rsplit(".", 1)
        assert isinstance(getattr(importlib.import_module(module), name), type)


def test_version_mismatch_warns_with_both_versions(tmp_path, monkeypatch):
    from seq2seq_pose import SelectColumns, persistence

    path = tmp_path / "m.zip"
    monkeypatch.setattr(persistence, "__version__", "0.0.1")
    save_model(SelectColumns(), path)
    monkeypatch.undo()
    with pytest.warns(UserWarning, match=r"seq2seq_pose 0\.0\.1, this is .*0\.1"):
        load_model(path)


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a CPU-only machine")
def test_model_saved_on_cuda_loads_on_cpu(fitted, run, tmp_path):
    expected = fitted.predict(run).to_numpy()
    estimators = [
        fitted.orientation_.named_steps["model"].estimator_,
        fitted.position_.named_steps["model"].estimator_,
    ]
    path = tmp_path / "model.zip"
    try:
        for est in estimators:  # fake a GPU-trained model
            est.device = "cuda"
            est.net_.device = "cuda"
        save_model(fitted, path)
    finally:
        for est in estimators:
            est.device = "cpu"
            est.net_.device = "cpu"
    with pytest.warns(DeviceWarning, match="device='cuda'"):
        loaded = load_model(path)
    est = loaded.orientation_.named_steps["model"].estimator_
    assert str(est.net_.device) == "cpu"
    assert est.device == "cuda"  # the parameter is kept: refitting asks for it
    np.testing.assert_array_equal(loaded.predict(run).to_numpy(), expected)
    with pytest.raises(ConfigError, match="device='cuda'"):
        est.fit(np.zeros((20, 3)), np.zeros(20))
