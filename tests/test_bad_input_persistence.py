"""The bad-input suite on model files and interrupted writes (save_model,
load_model, the atomic writers).

What every case must do is in ``bad_input.py``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from bad_input import (
    COUNTS,
    attempt,
    cases,
    fresh,
    silent_wrong,
)
from hypothesis import given
from hypothesis import strategies as st
from strategies import (
    FaultyFile,
    hostile_model,
    write_faults,
)

from seq2seq_pose import (
    ReaderError,
    io,
)

pytestmark = pytest.mark.usefixtures("bad_input_counts")


# --------------------------------------------------------------------------
# hostile model files, interrupted writes
# --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def saved_net(workdir):
    """A small fitted network, its inputs and the bytes of its model file."""
    from seq2seq_pose import LSTMOrientationRegressor, save_model

    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, 3))
    net = LSTMOrientationRegressor(
        window=4, hidden_sizes=(3,), max_epochs=1, random_state=0
    ).fit(X, X[:, 0])
    from test_persistence import save_skops

    path, old = fresh(workdir, ".s2sp"), fresh(workdir, ".s2sp")
    save_model(net, path)
    save_skops(net, old)  # format version 1
    return {
        "net": net,
        "X": X,
        "bytes": path.read_bytes(),
        "skops bytes": old.read_bytes(),
        "path": path,
    }


@given(data=st.data())
@cases(80)
def test_load_model_on_hostile_files(data, saved_net, workdir):
    from seq2seq_pose import load_model

    original = saved_net[data.draw(st.sampled_from(["bytes", "skops bytes"]))]
    raw, defect = data.draw(hostile_model(original))
    path = fresh(workdir, ".s2sp")
    path.write_bytes(raw)
    model, _ = attempt(
        "persistence.load_model",
        lambda: load_model(path),
        [ReaderError],
        [path.name],
        must=None if defect == "flip" else "error",
        warns=(UserWarning,),  # a flipped version string: "saved by ..."
    )
    path.unlink()
    if model is not None:  # a flip nothing reads: the very same network
        X = saved_net["X"]
        same = np.array_equal(model.predict(X), saved_net["net"].predict(X))
        silent_wrong("persistence.load_model", same, f"{defect}: another model")


@given(
    writer=st.sampled_from(["save_model", "write_tum", "write_report"]),
    fault=write_faults(),
    existing=st.booleans(),
)
@cases(60)
def test_interrupted_writes_keep_the_old_file_or_the_new(
    writer, fault, existing, saved_net, workdir
):
    from unittest import mock

    from seq2seq_pose import _atomic, load_model, save_model
    from seq2seq_pose.report import write_report

    fail_at, exc = fault
    folder = fresh(workdir, "_writes")
    folder.mkdir()
    target = folder / ("report.md" if writer == "write_report" else "out")
    if existing:
        target.write_bytes(b"the old file")
    stamps = np.arange(50) * 0.1
    result = _report_result() if writer == "write_report" else None
    write = {
        "save_model": lambda: save_model(saved_net["net"], target, overwrite=True),
        "write_tum": lambda: io.write_tum(
            target, stamps, np.zeros((50, 3)), overwrite=True
        ),
        "write_report": lambda: write_report(result, folder, overwrite=True),
    }[writer]
    counter, real_open = [0], open

    def faulty_open(*args, **kwargs):
        return FaultyFile(real_open(*args, **kwargs), counter, fail_at, exc)

    with mock.patch.object(_atomic, "open", faulty_open, create=True):
        _, error = attempt(f"atomic {writer}", write, [type(exc)])
    component = f"atomic {writer}"
    temporary = [p.name for p in folder.iterdir() if p.name.endswith(".part")]
    silent_wrong(component, not temporary, f"temporary files left: {temporary}")
    if error is not None:  # the old file, or none
        kept = target.read_bytes() == b"the old file" if existing else None
        ok = kept if existing else not target.exists()
        COUNTS[component, "worked"] += 1  # counted back by silent_wrong if not
        silent_wrong(component, ok, f"write {fail_at} failed: target damaged")
        COUNTS[component, "worked"] -= 1
    elif writer == "save_model":
        X = saved_net["X"]
        same = np.array_equal(
            load_model(target).predict(X), saved_net["net"].predict(X)
        )
        silent_wrong(component, same, "the new model differs")
    elif writer == "write_tum":
        silent_wrong(component, len(io.read_tum(target)) == 50, "poses lost")
    else:
        silent_wrong(component, "# seq2seq_pose demo" in target.read_text(), "")


def _report_result():
    """A tiny ExperimentResult without figures (write_report's text only)."""
    from seq2seq_pose.experiment import ExperimentResult

    fields = ExperimentResult.__dataclass_fields__
    values = dict.fromkeys(fields)
    values.update(
        dataset="sim",
        table=pd.DataFrame({"metric": ["x RMSE (m)"], "value": [0.5]}),
        timings={"fit": 1.0},
        xy_stages={},
    )
    return ExperimentResult(**values)
