"""The bad-input suite on PoseModel: fit and predict on malformed recordings
(tiny networks: 1-4 units, one epoch, a few rows).

What every case must do is in ``bad_input.py``; the regressions the
suite found here are at the end, named by the behaviour they guard.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from bad_input import (
    assert_finite,
    attempt,
    cases,
    rows_and_yaw,
)
from hypothesis import given
from hypothesis import strategies as st
from sklearn.utils._param_validation import InvalidParameterError
from strategies import (
    mostly,
)

from seq2seq_pose import (
    DataWarning,
    MedianSlopeFilter,
    RecordingError,
)
from seq2seq_pose.recording import range_field

# pose_model, fitted once for the module, also loads torch and the networks and
# runs their first fit before any timed example: alone in a worker, the first
# example would pay for them (hypothesis has no deadline, see conftest.py).
pytestmark = pytest.mark.usefixtures("bad_input_counts", "pose_model")


# --------------------------------------------------------------------------
# PoseModel
# --------------------------------------------------------------------------
def tiny_pose_model(window=2, **params):
    """A PoseModel of 2-unit networks, 1 epoch, filter windows of 3 rows."""
    from seq2seq_pose import PoseModel
    from seq2seq_pose.pipelines import make_orientation_pipeline, make_position_pipeline

    # every 100th beam: a 13-token sentence, not the thesis's ~200
    filters = {
        "decimate__steps": {"scan": 100, "scan2": 100},
        "model__median_window": 3,
        "model__slope_window": 3,
    }
    return PoseModel(
        orientation=make_orientation_pipeline(
            model__estimator__window=window,
            model__estimator__hidden_sizes=(2,),
            model__estimator__max_epochs=1,
            model__estimator__random_state=0,
            **filters,
        ),
        position=make_position_pipeline(
            model__estimator__hidden_size=2,
            model__estimator__embedding_dim=2,
            model__estimator__max_epochs=1,
            model__estimator__random_state=0,
            **filters,
        ),
        **params,
    )


class _Runs(tuple):
    def __repr__(self):  # hypothesis prints the arguments of a failing example
        return "toy_runs"


@pytest.fixture(scope="module")
def toy_runs():
    """Two short recordings with the thesis topics (train, test)."""
    from conftest import make_toy_recording

    return _Runs((make_toy_recording(2.5, seed=0), make_toy_recording(1.5, seed=1)))


def _set(recording, topic, **columns):
    frame = recording[topic].assign(**columns)
    frame.attrs = dict(recording[topic].attrs)
    return {**recording, topic: frame}


def mutate_recording(recording, mutation: str, data) -> tuple[dict, list | None]:
    """``recording`` with ``mutation``; and the strings an error must hold
    (``None``: it must work, ``[]``: either way, unnamed ``"maybe"`` cases
    get their strings)."""
    rec = dict(recording)
    if mutation == "none":
        return rec, None
    if mutation == "laser_nan":
        return _set(rec, "scan", range_0000=np.nan, range_0005=np.inf), None
    if mutation == "stamps_backwards":
        odom = rec["odom"]
        order = np.r_[1, 0, 2 : len(odom)]
        rec["odom"] = odom.iloc[order].reset_index(drop=True)
        return rec, None
    if mutation == "extra_topic":
        rec["labels"] = pd.DataFrame({"stamp": [0.5, 1.5], "label": ["a", "b"]})
        return rec, None
    if mutation == "few_rows":
        k = data.draw(st.integers(1, 6), label="rows")
        return {t: f.iloc[: k * (2 if t != "scan2" else 1)] for t, f in rec.items()}, [
            "could be matched",
            "window=",
        ]
    if mutation == "shift_hours":
        return _set(rec, "odom", stamp=rec["odom"]["stamp"] + 3600.0), [
            "could be matched"
        ]
    if mutation in ("odom_nan", "odom_inf", "odom_text"):
        value = {"odom_nan": np.nan, "odom_inf": np.inf, "odom_text": "12 m"}[mutation]
        x = rec["odom"]["x"].astype(object if mutation == "odom_text" else float)
        x.iloc[len(x) // 2 :] = value  # more than one row: the sync skips some
        return _set(rec, "odom", x=x), ["'odom.x'"]
    topic = data.draw(st.sampled_from(["odom", "scan", "scan2"]), label="topic")
    if mutation == "missing_topic":
        del rec[topic]
    elif mutation == "empty_topic":
        empty = rec[topic].iloc[:0]
        empty.attrs = dict(rec[topic].attrs)
        rec[topic] = empty
    elif mutation == "drop_beam" and topic != "odom":
        frame = rec[topic].drop(columns=rec[topic].columns[-1])
        frame.attrs = dict(rec[topic].attrs)
        rec[topic] = frame
    elif mutation == "add_beam" and topic != "odom":
        n = sum(c.startswith("range_") for c in rec[topic].columns)
        rec = _set(rec, topic, **{range_field(n): 1.0})
    else:  # a beam change on odometry: an extra field
        rec = _set(rec, "odom", junk=0.0)
    return rec, [f"'{topic}'", f"'{topic}."]  # the topic, or its columns


FIT_MUTATIONS = (
    "none",
    "laser_nan",
    "stamps_backwards",
    "extra_topic",
    "few_rows",
    "odom_nan",
    "odom_inf",
    "odom_text",
    "missing_topic",
    "empty_topic",
    "target",
)
TARGET_DEFECTS = ("nan", "inf", "text", "missing", "no_topic")
# PoseModel parameters: (params, strings naming them); one in eight is drawn.
BAD_POSE_PARAMS = (
    ({"inputs": ["odom", "scan2", "ghost"]}, ["'ghost'"]),
    ({"inputs": "odom"}, ["'inputs'"]),
    ({"inputs": ["odom", "scan"]}, ["'scan2'"]),  # without the reference topic
    ({"sync": "SyncTopics"}, ["'sync'"]),
    ({"ground_truth": 3}, ["'ground_truth'"]),
    ({"ground_truth": "mocap"}, ["'mocap'"]),
    ({"kinematics": "x"}, ["'kinematics'"]),
    ({"window": 50}, ["window="]),  # more than the synchronized rows
)


def _damage_target(rec, source: str, defect: str, field: str):
    if defect == "no_topic":
        return {t: f for t, f in rec.items() if t != source}, [f"'{source}'"]
    if source == "encoders":
        field = f"ticks_{int(field == 'y') + 1}"
    if defect == "missing":
        frame = rec[source].drop(columns=field)
        return {**rec, source: frame}, [f"{field!r}"]
    values = rec[source][field].astype(object if defect == "text" else float)
    values.iloc[len(values) // 3] = {"nan": np.nan, "inf": -np.inf, "text": "n/a"}[
        defect
    ]
    return _set(rec, source, **{field: values}), [f"{field!r}"]


@pytest.mark.usefixtures("one_torch_thread")
@given(
    mutation=mostly(st.just("none"), st.sampled_from(FIT_MUTATIONS), 2),
    source=st.sampled_from(["ground_truth", "encoders"]),
    defect=st.sampled_from(TARGET_DEFECTS),
    field=st.sampled_from(["x", "y", "yaw"]),
    window=st.integers(1, 3),
    bad_params=mostly(st.none(), st.sampled_from(BAD_POSE_PARAMS), 8),
    data=st.data(),
)
@cases(25)
def test_pose_model_fit_on_malformed_recordings(
    toy_runs, mutation, source, defect, field, window, bad_params, data
):
    train, test = toy_runs
    params = {"ground_truth": source}
    mentions = None
    if bad_params is not None:
        params.update(bad_params[0])
        mentions = bad_params[1]
        window = params.pop("window", window)
    if mutation == "target":
        rec, expect = _damage_target(train, source, defect, field)
    else:
        rec, expect = mutate_recording(train, mutation, data)
    model = tiny_pose_model(window=window, **params)
    must = "error" if (mentions or expect) else "work"
    if expect == ["could be matched", "window="] and not mentions:
        must = None  # works if enough rows are left
    fitted, _ = attempt(
        "PoseModel.fit",
        lambda: model.fit(rec),
        [ValueError],
        [*(mentions or []), *(expect or [])],
        must=must,
    )
    if fitted is None:
        return
    poses, _ = attempt(
        "PoseModel.predict", lambda: fitted.predict(rec, chunk_size=None), must="work"
    )
    check_poses(poses, rec)


def check_poses(poses, recording) -> None:
    """What PoseModel.predict returns: one finite pose per matched reference
    stamp, in time order, yaw wrapped."""
    assert list(poses.columns) == ["stamp", "x", "y", "yaw"]
    assert_finite(poses[["x", "y", "yaw"]], "PoseModel.predict poses")
    stamps = poses["stamp"].to_numpy()
    assert np.all(np.diff(stamps) > 0)
    assert np.isin(stamps, recording["scan2"]["stamp"].to_numpy()).all()
    assert np.all(np.abs(poses["yaw"]) <= np.pi + 1e-12)


@pytest.fixture(scope="module")
def pose_model(toy_runs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return tiny_pose_model(ground_truth="ground_truth").fit(toy_runs[0])


PREDICT_MUTATIONS = (
    *FIT_MUTATIONS[:-1],
    "shift_hours",
    "drop_beam",
    "add_beam",
    "not_a_recording",
)


@pytest.mark.usefixtures("one_torch_thread")
@given(
    mutation=mostly(st.just("none"), st.sampled_from(PREDICT_MUTATIONS), 2),
    chunk_size=mostly(
        st.sampled_from([None, None, 7, 10**9, np.int64(4), 3, 1]),
        st.sampled_from([0, -1, 2.5, True, "5"]),
        6,
    ),
    data=st.data(),
)
@cases(30)
def test_pose_model_predict_on_malformed_recordings(
    pose_model, toy_runs, mutation, chunk_size, data
):
    test = toy_runs[1]
    if mutation == "not_a_recording":
        rec, expect = [test["odom"]], ["expected a recording"]
    else:
        rec, expect = mutate_recording(test, mutation, data)
    bad_chunk = chunk_size is not None and (
        isinstance(chunk_size, bool | str | float) or chunk_size < 1
    )
    mentions = ["chunk_size"] if bad_chunk else expect
    must = "error" if (bad_chunk or expect) else "work"
    if expect in (["could be matched", "window="], ["could be matched"]):
        must = "error" if bad_chunk else None
    poses, _ = attempt(
        "PoseModel.predict",
        lambda: pose_model.predict(rec, chunk_size=chunk_size),
        [ValueError],
        mentions or [],
        must=must,
    )
    if poses is None:
        return
    check_poses(poses, rec)
    if chunk_size is not None:  # chunks give the poses of one pass
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataWarning)
            whole = pose_model.predict(rec, chunk_size=None)
        np.testing.assert_allclose(poses.to_numpy(), whole.to_numpy(), atol=1e-9)


# --------------------------------------------------------------------------
# regressions: minimal reproductions of the bugs the bad-input suite found
# --------------------------------------------------------------------------
@pytest.mark.parametrize("owner", ["MedianSlopeFilter", "PoseModel"])
def test_estimator_class_instead_of_instance(owner, toy_runs):
    from sklearn.linear_model import LinearRegression

    from seq2seq_pose import PoseModel

    # A class has fit and predict too, and then fails to be cloned.
    if owner == "MedianSlopeFilter":
        model, data = MedianSlopeFilter(LinearRegression), rows_and_yaw()
    else:
        model, data = PoseModel(orientation=LinearRegression), toy_runs[:1]
    with pytest.raises(InvalidParameterError, match="must be an estimator instance"):
        model.fit(*data)


@pytest.mark.parametrize("defect", [np.nan, np.inf, "n/a"], ids=["nan", "inf", "text"])
def test_pose_model_targets_not_finite(defect, toy_runs):
    truth = toy_runs[0]["ground_truth"]
    x = truth["x"].astype(object if defect == "n/a" else float)
    x.iloc[3] = defect
    rec = {**toy_runs[0], "ground_truth": truth.assign(x=x)}
    model = tiny_pose_model(ground_truth="ground_truth")
    with pytest.raises(RecordingError, match="topic 'ground_truth': column 'x'"):
        model.fit(rec)


@pytest.mark.parametrize("defect", [np.inf, "12 m"], ids=["inf", "text"])
def test_pose_model_inputs_not_numbers(defect, pose_model, toy_runs):
    rec = toy_runs[1]
    x = rec["odom"]["x"].astype(object if defect == "12 m" else float)
    x.iloc[:] = defect
    rec = {**rec, "odom": rec["odom"].assign(x=x)}
    with pytest.raises(RecordingError, match=r"'odom\.x' \((inf|text)\)"):
        pose_model.predict(rec)
    with pytest.raises(RecordingError, match=r"'odom\.x' \((inf|text)\)"):
        tiny_pose_model(ground_truth="ground_truth").fit(rec)
