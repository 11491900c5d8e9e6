"""The bad-input suite on SyncTopics, LidarDecimator, QuatToYaw, SelectColumns
and CmTokenizer.

What every case must do is in ``bad_input.py``.

Bugs the suite found here are kept as regression tests at the end, named by
the behaviour they guard, each with a minimal reproduction of the input that
once failed. Inputs the strategies cannot draw (wrong stamp dtypes,
float64-range values) have only those tests; the others are drawn by the
property tests too.
"""

from __future__ import annotations

import warnings
from fnmatch import fnmatchcase
from numbers import Integral

import numpy as np
import pandas as pd
import pytest
from bad_input import (
    METHODS,
    assert_finite,
    attempt,
    cases,
)
from hypothesis import assume, given
from hypothesis import strategies as st
from sklearn.utils._param_validation import InvalidParameterError
from strategies import (
    FATAL_STAMPS,
    STAMP_KINDS,
    finite_array,
    junk_name,
    mostly,
    quaternion_rows,
    rarely,
    synchronized_frame,
    topic_frame,
    widen,
)

from seq2seq_pose import (
    CmTokenizer,
    DataWarning,
    LidarDecimator,
    MecanumOdometry,
    QuatToYaw,
    RecordingError,
    SelectColumns,
    SyncTopics,
    metrics,
)
from seq2seq_pose.recording import QUAT_FIELDS, THESIS_FEATURES, range_field

pytestmark = pytest.mark.usefixtures("bad_input_counts")


# --------------------------------------------------------------------------
# SyncTopics
# --------------------------------------------------------------------------
TOPIC_KINDS = {
    "scan2": "laser",
    "scan": "laser",
    "odom": "odom",
    "encoders": "encoders",
    "ground_truth": "ground_truth",
    "extra": "other",
}
GOOD_TOLERANCES = (None, None, 0.0, 0.05, 1.0, 1e4)
BAD_TOLERANCES = (-1.0, np.nan, "x")
NON_FATAL = tuple(k for k in STAMP_KINDS if k not in FATAL_STAMPS)


@st.composite
def recordings(draw, broken=True):
    """A recording of 0-4 topics, ``scan2`` usually among them; frames as
    :func:`strategies.topic_frame` draws them; the reference laser's beam
    count sometimes changes mid-run."""
    names = draw(st.lists(st.sampled_from(list(TOPIC_KINDS)), unique=True, max_size=4))
    if not draw(rarely(10)):
        names = ["scan2", *(n for n in names if n != "scan2")]
    kinds = STAMP_KINDS if broken else NON_FATAL
    frames = {
        t: draw(topic_frame(TOPIC_KINDS[t], stamp_kinds=kinds, broken=broken))
        for t in names
    }
    scan2 = frames.get("scan2")
    if scan2 is not None and not scan2.fatal and draw(st.booleans()):
        wider = widen(scan2.frame, draw(st.integers(1, 3)))
        frames["scan2"] = scan2._replace(frame=wider)
    return frames


def _reference_stamps(frame) -> np.ndarray:
    return np.unique(pd.to_numeric(frame["stamp"]).to_numpy(np.float64))


def _check_no_invented_nan(out: pd.DataFrame, recording: dict, topics) -> None:
    """A column of ``out`` may hold NaN or inf only if its input column did
    (the four quaternion columns of a topic count as one: they are
    interpolated together)."""
    for topic in topics:
        frame = recording[topic]
        fields = [c for c in frame.columns if c != "stamp"]
        quat = [f for f in fields if f in QUAT_FIELDS]
        for field in fields:
            group = quat if field in QUAT_FIELDS and len(quat) == 4 else [field]
            if not all(pd.api.types.is_numeric_dtype(frame[g]) for g in group):
                continue
            inputs = frame[group]
            if inputs.isna().to_numpy().any():
                continue
            if not np.isfinite(inputs.to_numpy(np.float64)).all():
                continue
            assert_finite(
                out[f"{topic}.{field}"], f"SyncTopics invented in {topic}.{field}"
            )


@given(
    frames=recordings(),
    method=st.sampled_from(METHODS),
    tolerance=mostly(st.sampled_from(GOOD_TOLERANCES), st.sampled_from(BAD_TOLERANCES)),
    topics=mostly(
        st.one_of(
            st.none(),
            st.lists(st.sampled_from(list(TOPIC_KINDS)), unique=True, max_size=3),
            st.lists(st.sampled_from(list(TOPIC_KINDS)), max_size=2).map(tuple),
        ),
        st.sampled_from(["odom", [1], ["odom", "ghost"]]),
    ),
    reference=mostly(st.just("scan2"), st.sampled_from(["ghost", "odom"])),
)
@cases(160)
def test_sync_topics_on_malformed_recordings(
    frames, method, tolerance, topics, reference
):
    recording = {t: f.frame for t, f in frames.items()}
    sync = SyncTopics(
        reference=reference, method=method, topics=topics, tolerance=tolerance
    )
    bad_params = []
    if tolerance in BAD_TOLERANCES or (
        isinstance(tolerance, float) and np.isnan(tolerance)
    ):
        bad_params.append("tolerance")
    if isinstance(topics, str) or (
        isinstance(topics, list | tuple) and not all(isinstance(t, str) for t in topics)
    ):
        bad_params.append("topics")
    if bad_params:
        attempt(
            "SyncTopics",
            lambda: sync.fit_transform(recording),
            [InvalidParameterError],
            bad_params,
            must="error",
        )
        return
    required = list(dict.fromkeys([reference, *(topics or [])]))
    missing = [t for t in required if t not in recording]
    selected = (
        list(recording) if topics is None else [t for t in recording if t in required]
    )
    fatal = [t for t in selected if frames[t].fatal]
    if missing or fatal:
        attempt(
            "SyncTopics",
            lambda: sync.fit_transform(recording),
            [RecordingError],
            missing + fatal,
            must="error",
        )
        return
    out, error = attempt(
        "SyncTopics",
        lambda: sync.fit_transform(recording),
        [RecordingError],
        ["could be matched"],
    )
    if error is not None:
        assert reference in str(error)
        return
    assert list(out.columns) == list(sync.get_feature_names_out())
    stamps = out["stamp"].to_numpy(np.float64)
    assert_finite(stamps, "SyncTopics stamps")
    assert np.all(np.diff(stamps) > 0), "stamps not strictly increasing"
    assert np.isin(stamps, _reference_stamps(recording[reference])).all()
    assert out.attrs["sync"]["n_kept"] == len(out)
    assert set(sync.topics_) == set(selected)
    _check_no_invented_nan(out, recording, sync.topics_)


TRANSFORM_MUTATIONS = (
    "none",
    "widen",
    "narrow",
    "drop_field",
    "add_field",
    "reorder",
    "extra_topic",
    "drop_topic",
    "shift",
)


@given(
    frames=recordings(broken=False),
    method=st.sampled_from(METHODS),
    listed=st.booleans(),
    mutation=st.sampled_from(TRANSFORM_MUTATIONS),
    data=st.data(),
)
@cases(80)
def test_sync_topics_transform_with_other_columns(
    frames, method, listed, mutation, data
):
    recording = {t: f.frame for t, f in frames.items()}
    assume("scan2" in recording and len(recording) >= 2)
    topics = sorted(recording) if listed else None
    sync = SyncTopics(method=method, topics=topics)
    fitted, _ = attempt(
        "SyncTopics.transform", lambda: sync.fit(recording), [RecordingError]
    )
    if fitted is None:
        return
    other = dict(recording)
    topic = data.draw(st.sampled_from(sorted(recording)))
    frame = other[topic].copy()
    fields = [c for c in frame.columns if c != "stamp"]
    expect, culprit = "error", topic
    if mutation == "widen" and TOPIC_KINDS[topic] == "laser":
        frame[range_field(len(fields))] = 1.0
    elif mutation == "narrow" and TOPIC_KINDS[topic] == "laser" and len(fields) > 1:
        frame = frame.drop(columns=fields[-1])
    elif mutation == "drop_field":
        frame = frame.drop(columns=fields[0])
    elif mutation == "add_field":
        frame["junk"] = 0.0
    elif mutation == "reorder" and len(fields) >= 2:
        frame = frame[["stamp", *fields[::-1]]]
    elif mutation == "extra_topic":
        other["ghost"] = frame
        expect, culprit = ("work" if listed else "error"), "ghost"
    elif mutation == "drop_topic" and topic != "scan2":
        del other[topic]
        frame = None
    elif mutation == "shift":
        frame["stamp"] = pd.to_numeric(frame["stamp"]) + 3600.0
        expect = None  # works, or no stamp can be matched any more
    else:
        expect = "work"
    if frame is not None:
        frame.attrs = dict(recording[topic].attrs)
        other[topic] = frame
    out, error = attempt(
        "SyncTopics.transform",
        lambda: sync.transform(other),
        [RecordingError],
        [culprit, "could be matched"],
        must=expect if expect != "work" else None,
    )
    if expect == "work" and error is not None:
        assert "could be matched" in str(error)
    if out is not None:
        assert list(out.columns) == list(sync.get_feature_names_out())


@given(
    frames=recordings(broken=False),
    method=st.sampled_from(METHODS),
    extra=st.integers(1, 4),
    step=st.integers(1, 4),
)
@cases(60)
def test_mid_run_beam_count_change_is_filled_by_the_decimator(
    frames, method, extra, step
):
    """Two scans of one topic concatenated with different widths (the earlier
    rows NaN-padded by pandas): the sync keeps the NaN it was given, the
    decimator with the default fill turns every reading finite."""
    assume("scan2" in frames)
    recording = {t: f.frame for t, f in frames.items()}
    recording["scan2"] = widen(recording["scan2"], extra)
    synced, _ = attempt(
        "SyncTopics+Lidar",
        lambda: SyncTopics(method=method).fit_transform(recording),
        [RecordingError],
        ["could be matched"],
    )
    if synced is None:
        return
    dec = LidarDecimator(steps={"scan2": step})
    out, _ = attempt("SyncTopics+Lidar", lambda: dec.fit_transform(synced), must="work")
    beams = [c for c in out.columns if c.startswith("scan2.range_")]
    assert len(beams) == -(-dec.n_beams_["scan2"] // step)
    assert_finite(out[beams], "LidarDecimator default fill")


# --------------------------------------------------------------------------
# LidarDecimator
# --------------------------------------------------------------------------
STEP_VALUES = mostly(st.integers(1, 15), st.sampled_from([0, -1, 2.0, True, "5", None]))
FILLS = mostly(
    st.sampled_from(["range_max", "range_min", "nan", 0.5, 1e3, -1.0, np.nan, np.inf]),
    st.sampled_from(["zero", None]),
)
LIMITS = mostly(
    st.sampled_from([(0.1, 5.0), (0.0, 1e3)]),
    st.sampled_from([(5.0, 0.1), (np.nan, 1.0), "ab", 5, (0, 1, 2), (-1, 2)]),
    4,
)


def _valid_limits(limits) -> bool:
    try:
        lo, hi = (float(v) for v in limits)
    except (TypeError, ValueError):
        return False
    return 0 <= lo < hi


@given(
    drawn=synchronized_frame(),
    steps=st.dictionaries(
        mostly(st.sampled_from(["scan", "scan2"]), st.just("ghost")),
        STEP_VALUES,
        max_size=2,
    ),
    fill=FILLS,
    range_limits=st.one_of(
        st.none(),
        st.dictionaries(
            mostly(st.sampled_from(["scan", "scan2"]), st.just("ghost")),
            LIMITS,
            max_size=2,
        ),
    ),
    extra=st.integers(-2, 2),
)
@cases(200)
def test_lidar_decimator_on_malformed_frames(drawn, steps, fill, range_limits, extra):
    X, widths = drawn
    dec = LidarDecimator(steps=steps, fill=fill, range_limits=range_limits)
    fit = lambda: dec.fit_transform(X)  # noqa: E731
    bad = [
        t
        for t, s in steps.items()
        if not isinstance(s, Integral) or isinstance(s, bool) or s < 1
    ]
    if fill is None or (
        isinstance(fill, str) and fill not in ("range_max", "range_min", "nan")
    ):
        attempt("LidarDecimator", fit, [InvalidParameterError], ["fill"], must="error")
        return
    if bad:
        attempt("LidarDecimator", fit, [InvalidParameterError], ["steps"], must="error")
        return
    unknown = [t for t in [*steps, *(range_limits or {})] if t not in widths]
    invalid = []
    for topic in steps:
        if range_limits and topic in range_limits:
            limits = range_limits[topic]
        else:
            geometry = X.attrs["laser"].get(topic, {})
            limits = (geometry.get("range_min"), geometry.get("range_max"))
        if not _valid_limits(limits):
            invalid.append(topic)
    if unknown or invalid:
        attempt(
            "LidarDecimator", fit, [RecordingError], unknown + invalid, must="error"
        )
        return
    out, _ = attempt("LidarDecimator", fit, must="work")
    assert list(out.columns) == list(dec.get_feature_names_out())
    for topic, step in steps.items():
        kept = [c for c in out.columns if c.startswith(f"{topic}.range_")]
        assert len(kept) == -(-widths[topic] // step)
        values = out[kept].to_numpy(np.float64)
        lo, hi = dec.range_limits_[topic]
        filled = dec._fill_value(topic)
        if np.isfinite(filled):
            assert_finite(values, f"LidarDecimator fill={fill!r}")
        ok = ((values >= lo) & (values <= hi) & (values != 0)) | (values == filled)
        ok |= np.isnan(values) & np.isnan(filled)
        assert ok.all(), f"readings outside [{lo}, {hi}] and not the fill {filled}"
    # the same topics with another beam count at transform time
    changed = [t for t in steps if extra and widths[t] + extra >= 1]
    if not changed:
        return
    topic = changed[0]
    other = X.copy()
    beams = [c for c in X.columns if c.startswith(f"{topic}.range_")]
    if extra < 0:
        other = other.drop(columns=beams[extra:])
    else:
        for i in range(widths[topic], widths[topic] + extra):
            other[f"{topic}.{range_field(i)}"] = 1.0
    other.attrs = X.attrs
    attempt(
        "LidarDecimator",
        lambda: dec.transform(other),
        [RecordingError],
        [topic],
        must="error",
    )


# --------------------------------------------------------------------------
# QuatToYaw
# --------------------------------------------------------------------------
@st.composite
def quaternion_frame(draw):
    n = draw(st.integers(0, 6))
    q = draw(quaternion_rows(n))
    bad_rows = []
    defect = draw(mostly(st.just("none"), st.sampled_from(["nan", "inf", "zero"]), 3))
    if n and defect != "none":
        i = draw(st.integers(0, n - 1))
        if defect == "zero":
            q[i] = 0.0
        else:
            q[i, draw(st.integers(0, 3))] = np.nan if defect == "nan" else np.inf
        bad_rows.append(i)
    X = pd.DataFrame({"stamp": np.arange(float(n)), "odom.x": 1.0})
    for j, f in enumerate(QUAT_FIELDS):
        X[f"odom.{f}"] = q[:, j]
    if draw(rarely(8)):
        X["odom.yaw"] = 0.0  # already there: QuatToYaw must refuse to overwrite it
    if draw(rarely(8)):
        X = X.drop(columns=f"odom.{draw(st.sampled_from(QUAT_FIELDS))}")
    return X, bad_rows


@given(
    drawn=quaternion_frame(),
    topics=mostly(
        st.sampled_from([("odom",), ["odom"], ()]),
        st.sampled_from([("odom", "ghost"), ("odom", "odom"), (1,), "odom"]),
        4,
    ),
    degrees=mostly(st.booleans(), st.sampled_from(["yes", 1])),
)
@cases(150)
def test_quat_to_yaw_on_malformed_quaternions(drawn, topics, degrees):
    X, bad_rows = drawn
    q2y = QuatToYaw(topics=topics, degrees=degrees)
    run = lambda: q2y.fit_transform(X)  # noqa: E731
    bad = []
    if not isinstance(degrees, bool):
        bad.append("degrees")
    if not isinstance(topics, tuple | list) or (
        any(not isinstance(t, str) for t in topics) or len(set(topics)) < len(topics)
    ):
        bad.append("topics")
    if bad:
        attempt("QuatToYaw", run, [InvalidParameterError], bad, must="error")
        return
    if not topics:
        out, _ = attempt("QuatToYaw", run, must="work")
        pd.testing.assert_frame_equal(out, X)
        return
    complete = all(f"odom.{f}" in X.columns for f in QUAT_FIELDS)
    if not complete or "ghost" in topics or "odom.yaw" in X.columns or bad_rows:
        attempt("QuatToYaw", run, [RecordingError], ["odom", "ghost"], must="error")
        return
    out, _ = attempt("QuatToYaw", run, must="work")
    assert list(out.columns) == list(q2y.get_feature_names_out())
    yaw = out["odom.yaw"].to_numpy()
    assert_finite(yaw, "QuatToYaw yaw")
    half = 180.0 if degrees else np.pi
    assert np.all((yaw > -half - 1e-9) & (yaw <= half + 1e-9))


# --------------------------------------------------------------------------
# SelectColumns
# --------------------------------------------------------------------------
POOL = (
    "stamp",
    "odom.x",
    "odom.y",
    "odom.yaw",
    "odom.vx",
    "odom.vy",
    "scan.range_0000",
    "scan.range_0001",
    "scan2.range_0000",
    "encoders.ticks_1",
    "ground_truth.x",
)
PATTERNS = (*POOL, "odom.*", "scan*.range_*", "*", "*.x", "ghost.*", "scan2.range_*")


@given(
    columns=st.lists(st.sampled_from(POOL), unique=True, max_size=len(POOL)),
    features=st.one_of(
        st.just("thesis"),
        st.lists(st.one_of(st.sampled_from(PATTERNS), junk_name), max_size=4),
        st.lists(st.sampled_from(PATTERNS), max_size=4).map(tuple),
    ),
    dropped=st.sets(st.sampled_from(POOL)),
)
@cases(150)
def test_select_columns_patterns_and_missing_columns(columns, features, dropped):
    X = pd.DataFrame(np.zeros((2, len(columns))), columns=columns)
    sel = SelectColumns(features=features)
    patterns = THESIS_FEATURES if features == "thesis" else features
    unmatched = [p for p in patterns if not any(fnmatchcase(c, p) for c in columns)]
    if unmatched:
        attempt(
            "SelectColumns",
            lambda: sel.fit_transform(X),
            [RecordingError],
            [repr(unmatched[0])],
            must="error",
        )
        return
    out, _ = attempt("SelectColumns", lambda: sel.fit_transform(X), must="work")
    expected = list(
        dict.fromkeys(c for p in patterns for c in columns if fnmatchcase(c, p))
    )
    assert list(out.columns) == expected == list(sel.get_feature_names_out())
    other = X.drop(columns=[c for c in dropped if c in X.columns])
    lost = [c for c in expected if c in dropped]
    attempt(
        "SelectColumns",
        lambda: sel.transform(other),
        [RecordingError],
        lost,
        must="error" if lost else "work",
    )


# --------------------------------------------------------------------------
# CmTokenizer
# --------------------------------------------------------------------------
# (value, level): "ok", "constraint" (refused by the parameter constraints,
# before the data is looked at) or "dict" (a dict entry refused once the
# columns are known, after the finiteness check).
SCALES = (
    (100, "ok"),
    ("thesis", "ok"),
    ("cm-deg", "ok"),
    (1.0, "ok"),
    (0.001, "ok"),
    ({"*": 100}, "ok"),
    ({"*": 100, "a": 1}, "ok"),
    (0, "constraint"),
    (-1, "constraint"),
    (np.nan, "constraint"),
    ("x", "constraint"),
    ({"*": "x"}, "dict"),
    ({"*": 0}, "dict"),
    ({"a": 10}, "a only"),
)
CLIPS = (
    (999, "ok"),
    (None, "ok"),
    (0, "ok"),
    (5, "ok"),
    ({"*": 999}, "ok"),
    ({"*": 10, "a": None}, "ok"),
    (-1, "constraint"),
    (9.5, "constraint"),
    ({"*": -1}, "dict"),
    ({"*": 9.5}, "dict"),
)


@given(
    n=mostly(st.integers(1, 5), st.just(0)),
    m=st.integers(1, 3),
    data=st.data(),
    named=st.booleans(),
    scale=mostly(
        st.sampled_from([s for s in SCALES if s[1] == "ok"]),
        st.sampled_from([s for s in SCALES if s[1] != "ok"]),
    ),
    clip=mostly(
        st.sampled_from([c for c in CLIPS if c[1] == "ok"]),
        st.sampled_from([c for c in CLIPS if c[1] != "ok"]),
    ),
)
@cases(200)
def test_cm_tokenizer_on_malformed_values(n, m, data, named, scale, clip):
    values = finite_array(data.draw, (n, m), 4, st.floats(-20, 20))
    if n and data.draw(rarely(8)):  # beyond 2**53 at any scale
        values[data.draw(st.integers(0, n - 1)), 0] = data.draw(
            st.sampled_from([1e300, -1e300])
        )
    names = ["a", "b", "c"][:m] if named else [f"x{j}" for j in range(m)]
    X = pd.DataFrame(values, columns=names) if named else values
    (scale, scale_level), (clip, clip_level) = scale, clip
    if scale_level == "a only":
        scale_level = "ok" if names == ["a"] else "dict"
    levels = {scale_level, clip_level}
    tok = CmTokenizer(scale=scale, clip=clip)
    fit = lambda: tok.fit_transform(X)  # noqa: E731
    nonfinite = not np.isfinite(values).all()
    huge = bool((np.abs(values) > 1e100).any())  # beyond 2**53 at any scale
    if "constraint" in levels:
        ids, _ = attempt(
            "CmTokenizer", fit, [InvalidParameterError], ["scale", "clip"], must="error"
        )
    elif n == 0:
        ids, _ = attempt("CmTokenizer", fit, [ValueError], ["sample"], must="error")
    elif nonfinite:
        ids, _ = attempt("CmTokenizer", fit, [RecordingError], names, must="error")
    elif "dict" in levels:
        ids, _ = attempt(
            "CmTokenizer", fit, [InvalidParameterError], ["scale", "clip"], must="error"
        )
    else:
        ids, _ = attempt(
            "CmTokenizer",
            fit,
            [RecordingError],
            names,
            must="error" if huge else "work",
        )
    if ids is None:
        return
    assert ids.dtype == np.int64 and ids.shape == (n, m)
    assert ids.min() >= 4 and ids.max() < len(tok.words_)  # no UNK on its own data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)  # clipping, counted in fit
        assert np.array_equal(ids, tok.transform(X))
    back = tok.inverse_transform(ids)
    assert_finite(back, "CmTokenizer.inverse_transform")
    expected = (
        np.clip(np.rint(values * tok.scales_), -tok.clips_, tok.clips_) / tok.scales_
    )
    np.testing.assert_allclose(back, expected, rtol=1e-12, atol=0)
    # token ids of every kind, in and out of the vocabulary
    bogus = data.draw(
        st.lists(
            st.one_of(
                st.integers(-3, len(tok.words_) + 3),
                st.sampled_from([1.5, np.nan, 2.0]),
            ),
            min_size=m,
            max_size=m,
        )
    )
    back, _ = attempt(
        "CmTokenizer.inverse",
        lambda: tok.inverse_transform([bogus]),
        [ValueError],
        ["ids"],
    )
    if back is not None:
        ids = np.asarray(bogus, dtype=np.int64)
        assert np.array_equal(np.isnan(back[0]), ids < 4)  # reserved ids -> NaN


# --------------------------------------------------------------------------
# regressions: minimal reproductions of the bugs the bad-input suite found
# --------------------------------------------------------------------------
def _two_topics(**odom_fields):
    scan2 = pd.DataFrame({"stamp": [1.0, 2.0], "range_0000": [1.0, 1.1]})
    odom = pd.DataFrame({"stamp": [0.9, 1.5, 2.1], **odom_fields})
    return {"scan2": scan2, "odom": odom}


def test_sync_transform_missing_topic():
    rec = _two_topics(x=[0.0, 1.0, 2.0])
    sync = SyncTopics().fit(rec)
    with pytest.raises(RecordingError, match="odom"):
        sync.transform({"scan2": rec["scan2"]})


def test_sync_duplicate_columns():
    rec = _two_topics(x=[0.0, 1.0, 2.0], y=[0.0, 1.0, 2.0])
    rec["odom"].columns = ["stamp", "x", "x"]
    with pytest.raises(RecordingError, match="odom"):
        SyncTopics().fit_transform(rec)


def test_sync_linear_zero_quaternion():
    rec = _two_topics(qx=0.0, qy=0.0, qz=0.0, qw=0.0)
    # decided: an error naming the topic (as QuatToYaw's), never NaN
    with pytest.raises(RecordingError, match="'odom' has 3 all-zero quaternion"):
        SyncTopics(method="linear").fit_transform(rec)


@pytest.mark.parametrize(
    "stamps",
    [
        pytest.param([False, True], id="bool"),
        pytest.param(pd.date_range("2020-01-01", periods=2, freq="s"), id="datetime64"),
        pytest.param(np.array([0.9, 1.5]) + 1j, id="complex"),
    ],
)
@pytest.mark.parametrize("component", ["SyncTopics", "MecanumOdometry"])
def test_stamps_of_wrong_dtype(stamps, component):
    if component == "SyncTopics":
        rec = _two_topics(x=[0.0, 1.0, 2.0])
        rec["odom"] = rec["odom"].iloc[:2].assign(stamp=stamps)
        call = lambda: SyncTopics().fit_transform(rec)  # noqa: E731
    else:
        enc = pd.DataFrame(
            {"stamp": stamps, **{f"ticks_{k}": [0, 1] for k in range(1, 5)}}
        )
        call = lambda: MecanumOdometry().fit_transform(enc)  # noqa: E731
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(RecordingError, match="stamp"):
            call()


def _scan_frame(**ranges):
    X = pd.DataFrame({"stamp": [0.0, 1.0], **ranges})
    X.attrs["laser"] = {"scan": {"range_min": 0.1, "range_max": 5.0}}
    return X


def test_lidar_text_readings():
    X = _scan_frame(**{"scan.range_0000": ["1.0", "far"]})
    with pytest.raises(RecordingError, match="scan"):
        LidarDecimator(steps={"scan": 1}).fit_transform(X)


def test_lidar_infinite_range_max():
    X = _scan_frame(**{"scan.range_0000": [1.0, np.nan]})
    X.attrs["laser"]["scan"]["range_max"] = np.inf
    # decided: inf is no upper limit, but cannot be fill="range_max" (the default)
    with pytest.raises(RecordingError, match="range_max of laser topic 'scan' is inf"):
        LidarDecimator(steps={"scan": 1}).fit_transform(X)
    out = LidarDecimator(steps={"scan": 1}, fill="range_min").fit_transform(X)
    assert_finite(out["scan.range_0000"], "fill='range_min'")


@pytest.mark.parametrize("laser", ["not a dict", {"scan": None}], ids=["str", "None"])
def test_lidar_malformed_attrs(laser):
    X = _scan_frame(**{"scan.range_0000": [1.0, 2.0]})
    X.attrs["laser"] = laser
    with pytest.raises(RecordingError, match="scan"):
        LidarDecimator(steps={"scan": 1}).fit_transform(X)


def _quaternion_frame(qz, qw):
    return pd.DataFrame(
        {
            "stamp": [0.0],
            "odom.qx": [0.0],
            "odom.qy": [0.0],
            "odom.qz": [qz],
            "odom.qw": [qw],
        }
    )


def test_quat_to_yaw_text():
    X = _quaternion_frame("0.7", "one")
    with pytest.raises(RecordingError, match="odom"):
        QuatToYaw().fit_transform(X)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("scale", [1e-200, 1e200], ids=["tiny", "huge"])
def test_quat_to_yaw_extreme_norms(scale):
    half = np.radians(90.0) / 2
    X = _quaternion_frame(scale * np.sin(half), scale * np.cos(half))
    yaw = QuatToYaw().fit_transform(X)["odom.yaw"].iloc[0]
    assert yaw == pytest.approx(90.0)


@pytest.mark.parametrize("pattern", [1, None], ids=["int", "None"])
def test_select_columns_non_str_pattern(pattern):
    X = pd.DataFrame({"odom.x": [1.0]})
    with pytest.raises(InvalidParameterError, match="features"):
        SelectColumns(features=["odom.x", pattern]).fit(X)


def test_select_columns_non_str_column_names():
    X = pd.DataFrame({"stamp": [0.0], 7: [1.0]})
    out = SelectColumns(features=["7"]).fit_transform(X)
    assert out.shape == (1, 1)


@pytest.mark.parametrize(
    "case",
    ["sync_linear", "sync_linear_yaw", "odometry_ticks", "rmse"],
)
def test_overflow_of_finite_inputs(case):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if case.startswith("sync"):
            field = "yaw" if case.endswith("yaw") else "x"
            rec = _two_topics(**{field: [1e308, -1e308, 1e308]})
            out = SyncTopics(method="linear").fit_transform(rec)[f"odom.{field}"]
        elif case == "odometry_ticks":
            enc = pd.DataFrame(
                {
                    "stamp": [0.0, 1.0],
                    "ticks_1": [-1e308, 1e308],
                    **{f"ticks_{k}": 0.0 for k in (2, 3, 4)},
                }
            )
            out = MecanumOdometry().fit_transform(enc)
        else:
            out = metrics.rmse([1e200], [-1e200])
    assert_finite(out, case)
