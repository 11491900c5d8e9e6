"""Property-based bad-input suite: malformed recordings, frames, files, configs,
and malformed parameters and inputs of the networks and of PoseModel (tiny
networks: 1-4 units, one epoch, a few rows, so that a fit takes milliseconds).

Every generated case must either work as documented (then its output is
checked: no NaN or inf the component invented, stamps clean, columns as
announced) or raise one of the documented exception types with a message
that names the topic, column, parameter, line or file at fault. An
IndexError, KeyError, AttributeError or TypeError from deep inside, a hang or
a silent NaN fails the case.

Cases are counted per component and outcome ("worked", "clear error") and the
counts are printed when the module finishes (``pytest -q -s
tests/test_bad_input.py``; without ``-s`` too, through the terminal reporter).

Bugs this suite found are kept as regression tests at the end, named by the
behaviour they guard, each with a minimal reproduction of the input that once
failed. Inputs the strategies cannot draw there (wrong stamp dtypes,
float64-range values) have only those tests; the others are drawn by the
property tests too.
"""

from __future__ import annotations

import contextlib
import gzip
import itertools
import re
import signal
import subprocess
import sys
import threading
import warnings
from collections import Counter
from fnmatch import fnmatchcase
from numbers import Integral, Real
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st
from sklearn.exceptions import DataConversionWarning
from sklearn.utils._param_validation import InvalidParameterError
from strategies import (
    FATAL_STAMPS,
    ROS_TIME_LIMIT_NS,
    SPECIAL_FILES,
    STAMP_KINDS,
    FaultyFile,
    any_value,
    carmen_line,
    carmen_log,
    estimator_params,
    finite_array,
    garbage_bytes,
    header_stamp_ns,
    hostile_model,
    hostile_toml_value,
    junk_name,
    mostly,
    non_finite_token,
    number_line,
    quaternion_rows,
    rarely,
    scan_csv_header,
    special,
    synchronized_frame,
    token_ids,
    topic_frame,
    underscore_number,
    widen,
    write_faults,
)

from seq2seq_pose import (
    CmTokenizer,
    ConfigError,
    DataWarning,
    LidarDecimator,
    MecanumOdometry,
    MedianSlopeFilter,
    QuatToYaw,
    ReaderError,
    RecordingError,
    SelectColumns,
    SyncTopics,
    io,
    metrics,
)
from seq2seq_pose._validation import QUAT_FIELDS, THESIS_FEATURES, range_field
from seq2seq_pose.config import DEFAULTS, load_config, parse_config

# --------------------------------------------------------------------------
# counting, outcome checks, settings
# --------------------------------------------------------------------------
COUNTS: Counter = Counter()
COUNTS_KINDS = ("tried", "worked", "clear error", "failed", "traceback", "silent wrong")
HANG_S = 20  # a single call longer than this is a hang
SETTINGS = {
    "deadline": 5000,  # ms; generous, every example is tiny
    "derandomize": True,  # the same examples on every run and in CI
    "database": None,
    "phases": [Phase.explicit, Phase.generate, Phase.shrink],  # no libcst "explain"
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.filter_too_much],
}


def cases(n: int):
    """Hypothesis settings for ``n`` examples."""
    return settings(max_examples=n, **SETTINGS)


@pytest.fixture(scope="module", autouse=True)
def _print_counts(request):
    yield
    components = sorted({c for c, _ in COUNTS})
    lines = ["", "bad-input cases (component: tried / worked / clear error):"]

    def row(name, names, failed=False):
        n = {k: sum(COUNTS[c, k] for c in names) for k in COUNTS_KINDS}
        end = (
            f"   (failed: {n['failed']}; tracebacks: {n['traceback']}, "
            f"silent wrong: {n['silent wrong']})"
            if failed
            else ""
        )
        return (
            f"  {name:<26} {n['tried']:>5} / {n['worked']:>5} / "
            f"{n['clear error']:>5}{end}"
        )

    lines += [row(c, [c]) for c in components]
    networks = [c for c in components if c in NET_COMPONENTS]
    if networks and len(networks) < len(components):
        lines.append(row("networks and models", networks))
    lines.append(row("TOTAL", components, failed=True))
    # Shown with and without -s: capture is suspended as capsys.disabled() does.
    plugins = request.config.pluginmanager
    capture = plugins.get_plugin("capturemanager")
    reporter = plugins.get_plugin("terminalreporter")
    with capture.global_and_fixture_disabled() if capture else contextlib.nullcontext():
        if reporter is not None:
            for line in lines:
                reporter.write_line(line)
        else:  # pragma: no cover - e.g. an xdist worker
            print("\n".join(lines), file=sys.__stderr__)


@contextlib.contextmanager
def _time_limit(seconds: float):
    """Raise TimeoutError in the main thread after ``seconds`` (a hang guard)."""

    def expire(signum, frame):
        raise TimeoutError(f"the call did not return within {seconds} s (a hang?)")

    if not hasattr(signal, "setitimer") or (  # Windows, or not the main thread
        threading.current_thread() is not threading.main_thread()
    ):
        yield
        return
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def attempt(component, call, errors=(), mentions=(), must=None, warns=()):
    """Run one case; count it; return ``(result, None)`` or ``(None, error)``.

    ``errors``: the exception types the case may raise; anything else fails
    it. ``mentions``: strings of which a raised message must contain at least
    one. ``must``: ``"work"`` or ``"error"`` when the case has to end that way.
    Only :class:`~seq2seq_pose.DataWarning` (the documented repairs), numpy's
    RuntimeWarning (arithmetic on NaN the input already had) and the
    categories in ``warns`` (warnings the case documents) may be emitted.
    """
    COUNTS[component, "tried"] += 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _time_limit(HANG_S):
                result = call()
        except tuple(errors) as exc:
            if must == "work":
                COUNTS[component, "failed"] += 1
                COUNTS[component, "traceback"] += 1
                raise AssertionError(f"{component}: this case must work") from exc
            message = str(exc)
            if mentions and not any(str(m) in message for m in mentions):
                COUNTS[component, "failed"] += 1
                COUNTS[component, "traceback"] += 1  # an unclear error
                raise AssertionError(
                    f"{component}: {type(exc).__name__} {message!r} names none of "
                    f"{sorted(map(str, mentions))}"
                ) from exc
            COUNTS[component, "clear error"] += 1
            return None, exc
        except BaseException:
            COUNTS[component, "failed"] += 1
            COUNTS[component, "traceback"] += 1
            raise
    allowed = (DataWarning, RuntimeWarning, *warns)
    unexpected = [w for w in caught if not issubclass(w.category, allowed)]
    assert not unexpected, [f"{w.category.__name__}: {w.message}" for w in unexpected]
    if must == "error":
        COUNTS[component, "failed"] += 1
        COUNTS[component, "silent wrong"] += 1
        raise AssertionError(f"{component}: this case must raise, it returned")
    COUNTS[component, "worked"] += 1
    return result, None


def assert_finite(values, what: str) -> None:
    arr = np.asarray(values, dtype=np.float64)
    assert np.isfinite(arr).all(), f"{what}: non-finite values {arr}"


_names = itertools.count()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A folder for the files of every example (unique names, no clean-up race)."""
    return tmp_path_factory.mktemp("bad_input")


def fresh(folder: Path, suffix: str) -> Path:
    return folder / f"case{next(_names)}{suffix}"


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
METHODS = ("next", "previous", "nearest", "linear")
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
# MecanumOdometry
# --------------------------------------------------------------------------
ODOMETRY_PARAMS = {
    "wheel_radius": ([0.05, 0.1], [0, -1, np.nan, "x"]),
    "ticks_per_rev": ([27592, 1], [0, np.inf]),
    "counter_bits": ([None, None, None, 16, 32], [1, 54]),
    "increments": ([False, False, True], ["yes"]),
    "integration": (["midpoint", "exact", "euler"], ["rk4"]),
    "columns": (
        [None, ["ticks_1", "ticks_2", "ticks_3", "ticks_4"]],
        [["a", "b", "c"], [1, 2, 3, 4]],
    ),
    "initial_pose": ([None, (1.0, 2.0, 0.5)], [(1.0, 2.0), (np.nan, 0.0, 0.0)]),
    "wheel_matrix": ([None, np.ones((3, 4))], [np.eye(3), np.full((3, 4), np.nan)]),
}


@st.composite
def odometry_params(draw):
    params, bad = {}, []
    for name, (good, wrong) in ODOMETRY_PARAMS.items():
        pick_bad = draw(rarely(21))
        params[name] = draw(st.sampled_from(wrong if pick_bad else good))
        if pick_bad:
            bad.append(name)
    if params["counter_bits"] is not None and params["increments"] is True:
        bad.append("counter_bits")
    return params, bad


@given(
    n=mostly(st.integers(1, 8), st.just(0)),
    params=odometry_params(),
    synchronized=st.booleans(),
    defect=mostly(
        st.just("none"), st.sampled_from(["nonfinite", "text", "missing"]), 4
    ),
    data=st.data(),
)
@cases(200)
def test_mecanum_odometry_on_malformed_encoders(n, params, synchronized, defect, data):
    from strategies import stamps as stamp_strategy

    params, bad = params
    s = data.draw(stamp_strategy(n))
    names = [f"ticks_{k}" for k in range(1, 5)]
    if synchronized and params["columns"] is None:
        names = [f"encoders.{c}" for c in names]
    bits = params["counter_bits"]
    big = (
        2**40
        if bits is None
        else 2 ** (bits - 1) + data.draw(mostly(st.just(0), st.just(9)))
    )
    ticks = np.array(
        data.draw(
            st.lists(
                st.lists(st.integers(-big, big), min_size=4, max_size=4),
                min_size=n,
                max_size=n,
            )
        ),
        dtype=np.float64,
    ).reshape(n, 4)
    X = pd.DataFrame(ticks, columns=names)
    X.insert(0, "stamp", s.values)
    culprit = data.draw(st.sampled_from(names))
    if defect == "nonfinite" and n:
        X.loc[data.draw(st.integers(0, n - 1)), culprit] = data.draw(special)
    elif defect == "text" and n:
        X[culprit] = X[culprit].astype(object)
        X.loc[data.draw(st.integers(0, n - 1)), culprit] = "12 ticks"
    elif defect == "missing":
        X = X.drop(columns=culprit)
    else:
        defect = "none"
    odo = MecanumOdometry(**params)
    run = lambda: odo.fit_transform(X)  # noqa: E731
    if bad:
        attempt("MecanumOdometry", run, [InvalidParameterError], bad, must="error")
        return
    stamp_bad = s.kind in FATAL_STAMPS or (
        n >= 2 and not np.all(np.diff(pd.to_numeric(X["stamp"]).to_numpy(float)) > 0)
    )
    counter = params["counter_bits"]
    out_of_range = (
        counter is not None
        and ((ticks < -(2.0 ** (counter - 1))) | (ticks >= 2.0**counter)).any()
    )
    if n == 0 or defect != "none" or stamp_bad or out_of_range:
        attempt(
            "MecanumOdometry",
            run,
            [RecordingError],
            [culprit, "stamp", "no rows", *(names if out_of_range else [])],
            must="error",
        )
        return
    out, _ = attempt("MecanumOdometry", run, must="work")
    assert list(out.columns) == ["stamp", "x", "y", "yaw"] and len(out) == n
    assert_finite(out, "MecanumOdometry poses")
    assert np.all((out["yaw"] > -np.pi - 1e-12) & (out["yaw"] <= np.pi + 1e-12))
    start = params["initial_pose"] or (0.0, 0.0, 0.0)
    np.testing.assert_allclose(out.iloc[0, 1:3], start[:2])


# --------------------------------------------------------------------------
# MedianSlopeFilter.filter
# --------------------------------------------------------------------------
WINDOWS = mostly(
    st.integers(0, 20).map(lambda k: 2 * k + 1),
    st.one_of(
        st.integers(-2, 20).map(lambda k: 2 * k),
        st.sampled_from([2.0, "3", None, True]),
    ),
    5,
)
BAD_SLOPES = st.sampled_from([0, -1, np.nan, np.inf, "x"])
BAD_ANGULAR = st.sampled_from(["deg", ["x"], 3])


def per_column(n_cols: int, scalar, entry):
    """A scalar parameter, one entry per column, or (rarely) a wrong length."""
    right = st.lists(entry, min_size=n_cols, max_size=n_cols)
    wrong = st.lists(entry, min_size=n_cols + 1, max_size=n_cols + 1)
    return mostly(st.one_of(scalar, right), wrong, 6)


@given(
    shape=mostly(
        st.one_of(
            st.tuples(st.integers(1, 30)),
            st.tuples(st.integers(1, 30), st.integers(1, 3)),
        ),
        st.sampled_from([(), (2, 2, 2), (0,), (0, 2)]),
    ),
    data=st.data(),
    median_window=WINDOWS,
    slope_window=WINDOWS,
    bad_slope=rarely(10),
    bad_angular=rarely(10),
    slope_mean=mostly(st.sampled_from(["window", "inliers"]), st.just("mean")),
    causal=mostly(st.booleans(), st.just("yes")),
    groups=mostly(
        st.sampled_from(["none", "ok", "mixed"]), st.sampled_from(["short", "missing"])
    ),
)
@cases(250)
def test_median_slope_filter_on_malformed_signals(
    shape,
    data,
    median_window,
    slope_window,
    bad_slope,
    bad_angular,
    slope_mean,
    causal,
    groups,
):
    y = finite_array(data.draw, shape, 5)
    n = shape[0] if shape else 0
    n_cols = shape[1] if len(shape) == 2 else 1
    slope = st.floats(0.01, 10.0)
    max_slope = data.draw(
        BAD_SLOPES
        if bad_slope
        else per_column(n_cols, st.one_of(st.none(), slope), slope)
    )
    angle = st.sampled_from([None, "degrees", "radians"])
    angular = data.draw(
        BAD_ANGULAR if bad_angular else per_column(n_cols, angle, angle)
    )
    runs = np.arange(n) // 4
    g = {
        "none": None,
        "ok": runs,
        "mixed": [int(r) if r % 2 else f"run{r}" for r in runs],  # labels of any type
        "short": np.zeros(max(n - 1, 0)),
        "missing": np.where(np.arange(n) == n // 2, np.nan, runs),  # a NaN label
    }[groups]
    filt = MedianSlopeFilter(
        median_window=median_window,
        slope_window=slope_window,
        max_slope=max_slope,
        slope_mean=slope_mean,
        angular=angular,
        causal=causal,
    )
    run = lambda: filt.filter(y, groups=g)  # noqa: E731
    bad = []
    for name, w in (("median_window", median_window), ("slope_window", slope_window)):
        if not isinstance(w, Integral) or isinstance(w, bool) or w < 1 or w % 2 == 0:
            bad.append(name)
    if (
        isinstance(max_slope, str)
        or (isinstance(max_slope, Real) and not max_slope > 0)
        or max_slope == np.inf
    ):
        bad.append("max_slope")
    if angular in ("deg", 3):
        bad.append("angular")
    if slope_mean == "mean":
        bad.append("slope_mean")
    if causal == "yes":
        bad.append("causal")
    if bad:
        attempt("MedianSlopeFilter", run, [InvalidParameterError], bad, must="error")
        return
    culprits = ["y must", "y has"]
    if isinstance(max_slope, list) and (
        len(max_slope) != n_cols or min(max_slope) <= 0
    ):
        culprits.append("max_slope")
    if isinstance(angular, list | tuple) and (
        len(angular) != n_cols
        and not (len(shape) == 1 and len(angular) == 1)
        or any(a not in (None, "degrees", "radians") for a in angular)
    ):
        culprits.append("angular")
    if groups in ("short", "missing"):
        culprits.append("groups")
    y_bad = len(shape) not in (1, 2) or n == 0 or not np.isfinite(y).all()
    out, _ = attempt(
        "MedianSlopeFilter",
        run,
        [ValueError],
        culprits,
        must="error" if y_bad or len(culprits) > 2 else "work",
    )
    if out is None:
        return
    assert out.shape == y.shape
    assert_finite(out, "MedianSlopeFilter.filter")
    if angular == "degrees":
        assert np.all((out > -180 - 1e-9) & (out <= 180 + 1e-9))


# --------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------
@st.composite
def pose_arrays(draw, widths):
    """A pair of pose-like inputs: mostly of one of the natural ``widths`` (0:
    1D), sometimes of any shape, other lengths, dtypes or containers. Returns
    ``(a, b, clean)``, ``clean`` when both are valid inputs of the metric."""
    n = draw(mostly(st.integers(1, 5), st.just(0)))
    width = draw(mostly(st.sampled_from(widths), st.sampled_from([0, 1, 2, 3, 4, -1])))
    flaws = []
    shape_a = {0: (n,), -1: ()}.get(width, (n, width))
    shape_b = draw(
        mostly(st.just(shape_a), st.sampled_from([(n + 1, 3), (n,), (n, 2)]))
    )

    def make(shape):
        size = int(np.prod(shape))
        arr = finite_array(draw, shape, 6)
        container = draw(
            mostly(st.sampled_from(["array", "list", "frame"]), st.just("text"))
        )
        if not np.isfinite(arr).all() or (container == "text" and size):
            flaws.append(shape)
        if container == "list":
            return arr.tolist()
        if container == "frame" and arr.ndim == 2 and arr.shape[1] in (2, 3):
            return pd.DataFrame(arr, columns=["x", "y", "yaw"][: arr.shape[1]])
        if container == "text" and size:
            out = arr.astype(object)
            out.flat[0] = "one"
            return out
        return arr

    a, b = make(shape_a), make(shape_b)
    clean = n >= 1 and width in widths and shape_b == shape_a and not flaws
    return a, b, clean


# name -> (call, argument names its errors may name, natural widths)
METRIC_CALLS = {
    "rmse": (lambda a, b, k: metrics.rmse(a, b), ("y_true", "y_pred"), [0, 1, 2, 3]),
    "euclidean_error": (
        lambda a, b, k: metrics.euclidean_error(a, b),
        ("xy_true", "xy_pred"),
        [2, 3],
    ),
    "yaw_error": (
        lambda a, b, k: metrics.yaw_error(a, b, degrees=k["degrees"]),
        ("yaw_true", "yaw_pred"),
        [0, 1],
    ),
    "yaw_rmse": (
        lambda a, b, k: metrics.yaw_rmse(a, b),
        ("yaw_true", "yaw_pred"),
        [0, 1],
    ),
    "align_se2": (
        lambda a, b, k: metrics.align_se2(a, b),
        ("traj_est", "traj_ref"),
        [2, 3],
    ),
    "ate": (
        lambda a, b, k: metrics.ate(a, b, align=k["align"]),
        ("poses_true", "poses_pred", "traj_est", "traj_ref", "xy_true", "xy_pred"),
        [2, 3],
    ),
    "rpe": (
        lambda a, b, k: metrics.rpe(a, b, delta=k["delta"]),
        ("poses_true", "poses_pred", "delta"),
        [3],
    ),
}


def _numbers(result):
    """Every number in a metric's result (floats, arrays, ErrorStats, tuples)."""
    if isinstance(result, dict):
        return [x for v in result.values() for x in _numbers(v)]
    if isinstance(result, metrics.ErrorStats):
        return list(result.as_dict().values())
    if isinstance(result, tuple):
        return [x for v in result for x in _numbers(v)]
    return list(np.ravel(np.asarray(result, dtype=np.float64)))


@given(
    data=st.data(),
    name=st.sampled_from(sorted(METRIC_CALLS)),
    degrees=st.booleans(),
    align=st.booleans(),
    delta=mostly(st.sampled_from([1, 2]), st.sampled_from([0, -1, 1.0, True, 10]), 4),
)
@cases(250)
def test_metrics_on_malformed_poses(data, name, degrees, align, delta):
    call, arguments, widths = METRIC_CALLS[name]
    a, b, clean = data.draw(pose_arrays(widths))
    if name == "rpe":
        n = len(a)
        clean = clean and type(delta) is int and 1 <= delta < n
    kw = {"degrees": degrees, "align": align, "delta": delta}
    result, _ = attempt(
        "metrics",
        lambda: call(a, b, kw),
        [ValueError],
        arguments,
        must="work" if clean else None,
    )
    if result is not None:
        assert_finite(_numbers(result), f"metrics.{name}")


@given(
    n=mostly(st.integers(1, 5), st.just(0)),
    m=mostly(st.integers(1, 4), st.just(0)),
    data=st.data(),
    tolerance=mostly(
        st.sampled_from([1e-3, 0.0, 1.0]), st.sampled_from([-1.0, np.nan, "0.1", None])
    ),
    missing=mostly(st.sampled_from(["raise", "skip"]), st.just("ignore")),
    as_frame=st.booleans(),
)
@cases(150)
def test_relation_error_on_malformed_relations(
    n, m, data, tolerance, missing, as_frame
):
    stamps = finite_array(data.draw, (n,), 10, st.floats(0, 3))
    poses = finite_array(data.draw, (n, 3), 10)
    k = data.draw(mostly(st.just(5), st.just(4), 10))
    times = mostly(st.sampled_from(list(stamps) or [0.0]), st.floats(0, 3), 10)
    rel = finite_array(data.draw, (m, 5), 10)
    for i in range(m):
        rel[i, :2] = data.draw(times), data.draw(times)
    rel = rel[:, :k]
    if as_frame:
        rel = pd.DataFrame(rel, columns=["t1", "t2", "x", "y", "yaw"][:k])
    result, _ = attempt(
        "metrics.relation_error",
        lambda: metrics.relation_error(
            stamps, poses, rel, tolerance=tolerance, missing=missing
        ),
        [ValueError],
        ["stamps", "poses", "relations", "tolerance", "missing", "relation_error"],
    )
    if result is not None:
        assert result.count >= 1
        assert_finite(result.trans, "relation_error trans")
        assert_finite(result.rot, "relation_error rot")
        assert_finite(list(result.summary().values()), "relation_error summary")


@given(
    name=st.one_of(
        st.sampled_from([*metrics.get_scorer_names(), "r2", "neg_mean_absolute_error"]),
        junk_name,
        st.none(),
        st.sampled_from([["neg_rmse"], {"neg_rmse": 1}, 3]),  # not a name
    )
)
@cases(40)
def test_get_scorer_on_unknown_names(name):
    scorer, _ = attempt(
        "metrics.get_scorer",
        lambda: metrics.get_scorer(name),
        [ValueError],
        [repr(name)],
    )
    if name is not None and scorer is not None:
        assert callable(scorer)


# --------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------
# Plausible values of each key (a TOML file would give these types); any other
# value of any type one time in four.
GOOD_CONFIG = {
    "sync": {
        "reference": st.sampled_from(["scan2", "scan", "odom"]),
        "method": st.sampled_from(METHODS),
        "tolerance": st.one_of(st.floats(1e-3, 10.0), st.integers(1, 5)),
    },
    "ground_truth": {"source": st.sampled_from(["encoders", "ground_truth"])},
    "decimate": {
        "steps": st.dictionaries(
            st.sampled_from(["scan", "scan2"]), st.integers(1, 12), max_size=2
        ),
    },
    "topics": {"odom": st.just("/odom"), "scan": st.just("/scan_front")},
    "kinematics": {
        "wheel_radius": st.floats(0.01, 1.0),
        "lx": st.floats(0.0, 1.0),
        "counter_bits": st.sampled_from([16, 32]),
        "wheel_matrix": st.just(np.ones((3, 4)).tolist()),
    },
    "orientation": {"model__estimator__max_epochs": st.integers(1, 50)},
    "position": {"model__estimator__max_epochs": st.integers(1, 50)},
}


@st.composite
def raw_configs(draw):
    known = st.sampled_from(sorted(GOOD_CONFIG))
    sections = draw(st.lists(mostly(known, junk_name), unique=True, max_size=4))
    raw = {}
    for section in sections:
        good = GOOD_CONFIG.get(section, {})
        if draw(rarely(12)):
            raw[section] = draw(any_value)  # a section that is not a table
            continue
        names = st.sampled_from(sorted(good)) if good else junk_name
        keys = draw(st.lists(mostly(names, junk_name), unique=True, max_size=3))
        raw[section] = {
            k: draw(mostly(good[k], any_value, 4) if k in good else any_value)
            for k in keys
        }
    return raw


@given(raw=mostly(raw_configs(), any_value))
@cases(250)
def test_parse_config_on_malformed_tables(raw):
    names = ["expected a table"]
    if isinstance(raw, dict):
        keys = [*raw, *(k for v in raw.values() if isinstance(v, dict) for k in v)]
        names += [str(k) for k in keys] + [repr(k) for k in keys]
    cfg, _ = attempt("config", lambda: parse_config(raw), [ConfigError], names)
    if cfg is None:
        return
    assert set(cfg) == set(DEFAULTS)
    sync = cfg["sync"]
    assert sync["method"] in METHODS and isinstance(sync["reference"], str)
    tol = sync["tolerance"]
    assert tol is None or (
        isinstance(tol, int | float) and not isinstance(tol, bool) and tol > 0
    )
    assert isinstance(cfg["ground_truth"]["source"], str)
    assert all(isinstance(v, str) for v in cfg["topics"].values())
    steps = cfg["decimate"]["steps"]
    assert all(type(s) is int and s >= 1 for s in steps.values())
    # what the config accepted, the estimators accept; kinematics values are
    # checked by MecanumOdometry itself, naming the parameter
    SyncTopics(**sync)._validate_params()
    LidarDecimator(steps=steps)._check_steps()
    kinematics = cfg["kinematics"]
    attempt(
        "config.kinematics",
        lambda: MecanumOdometry(**kinematics).fit(),
        [InvalidParameterError],
        list(kinematics) + ["lx + ly"],
    )


@given(
    content=st.one_of(
        garbage_bytes,
        st.sampled_from(
            [
                b"[sync]\nmethod = 'next'\n",
                b"[sync\n",
                b"x = = 1\n",
                b"[sink]\n",
                b"[sync]\ntolerance = -1\n",
                b"\xff\xfe[sync]",
            ]
        ),
    )
)
@cases(60)
def test_load_config_on_garbage_files(content, workdir):
    path = fresh(workdir, ".toml")
    path.write_bytes(content)
    attempt("config", lambda: load_config(path), [ConfigError], [path.name, "config:"])


# --------------------------------------------------------------------------
# readers
# --------------------------------------------------------------------------
def check_recording_output(recording) -> None:
    """A reader's output: a non-empty recording whose frames have float64,
    finite, strictly increasing stamps."""
    assert isinstance(recording, dict) and recording
    for topic, frame in recording.items():
        stamps = frame["stamp"].to_numpy()
        assert stamps.dtype == np.float64
        assert_finite(stamps, f"{topic} stamps")
        assert np.all(np.diff(stamps) > 0), f"{topic}: stamps not increasing"


@pytest.fixture(scope="module")
def bags(workdir):
    """A small ROS 1 bag and ROS 2 mcap of a 6 s simulated run: their bytes."""
    from seq2seq_pose.datasets import make_monarch_run

    run = make_monarch_run(duration=6, random_state=0)
    ros1 = io.write_bag(run, workdir / "run.bag")
    ros2 = io.write_bag(run, workdir / "run2", version=2)
    mcap = next(ros2.glob("*.mcap"))
    return {
        ".bag": ros1.read_bytes(),
        ".mcap": mcap.read_bytes(),
        "metadata": (ros2 / "metadata.yaml").read_bytes(),
        "mcap_path": mcap,
        "topics": set(run),
    }


@given(
    suffix=st.sampled_from([".bag", ".mcap", "metadata"]),
    damage=st.sampled_from(["cut", "cut", "flip", "flip", "flip", "garbage", "empty"]),
    where=st.floats(0.0, 1.0),
    noise=st.binary(min_size=1, max_size=4),
)
@cases(50)
def test_read_bag_on_truncated_and_corrupt_bags(
    bags, workdir, suffix, damage, where, noise
):
    good = bags[suffix]
    at = int(where * len(good))
    raw = {
        "cut": good[:at],
        "flip": good[:at] + noise + good[at + len(noise) :],
        "garbage": noise * 64,
        "empty": b"",
    }[damage]
    if suffix == "metadata":  # a ROS 2 bag folder whose metadata.yaml is damaged
        folder = fresh(workdir, "_ros2")
        folder.mkdir()
        (folder / bags["mcap_path"].name).write_bytes(bags[".mcap"])
        (folder / "metadata.yaml").write_bytes(raw)
        path = folder
    else:
        path = fresh(workdir, suffix)
        path.write_bytes(raw)
    rec, _ = attempt(
        "io.read_bag", lambda: io.read_bag(path), [ReaderError], [path.name]
    )
    if rec is not None:
        assert set(rec) <= bags["topics"]
        check_recording_output(rec)


@given(
    drawn=carmen_log(),
    packing=st.sampled_from(["plain", "gzip", "cut_gzip"]),
    cut=st.floats(0.1, 0.9),
)
@cases(150)
def test_read_carmen_on_malformed_logs(drawn, packing, cut, workdir):
    text, defects = drawn
    raw = text.encode("latin-1")
    if packing != "plain":
        raw = gzip.compress(raw)
        if packing == "cut_gzip":
            raw = raw[: max(1, int(cut * len(raw)))]
    path = fresh(workdir, ".log.gz" if packing != "plain" else ".log")
    path.write_bytes(raw)
    # only harmless defects and one laser or ODOM line: it must read
    harmless = set(defects) <= {"none", "comment", "blank", "unknown"}
    readable = any(
        d == "none" and not line.startswith("TRUEPOS")
        for d, line in zip(defects, text.splitlines(), strict=False)
    )
    must = "work" if harmless and readable and packing != "cut_gzip" else None
    # Every error, a NaN or inf stamp's included, is a ReaderError naming the file.
    rec, _ = attempt(
        "io.read_carmen",
        lambda: io.read_carmen(path),
        [ReaderError],
        [path.name],
        must=must,
    )
    if rec is not None:
        check_recording_output(rec)


CSV_HEADER = [
    "%time",
    "field.header.seq",
    "field.header.stamp",
    "field.header.frame_id",
]
CSV_FIELDS = {
    "odom": [
        f"field.pose.pose.{f}"
        for f in (
            "position.x",
            "position.y",
            "orientation.x",
            "orientation.y",
            "orientation.z",
            "orientation.w",
        )
    ]
    + [
        "field.twist.twist.linear.x",
        "field.twist.twist.linear.y",
        "field.twist.twist.angular.z",
    ],
    "pose": [
        f"field.pose.{f}"
        for f in (
            "position.x",
            "position.y",
            "orientation.x",
            "orientation.y",
            "orientation.z",
            "orientation.w",
        )
    ],
    "laser": [
        "field.angle_min",
        "field.angle_max",
        "field.angle_increment",
        "field.range_min",
        "field.range_max",
        "field.ranges0",
        "field.ranges1",
    ],
    "joint": [f"field.position{k}" for k in range(4)],
    "omni": [f"field.dtheta{k}" for k in range(1, 5)],
}
GEOMETRY_COLUMNS = (
    "field.angle_min",
    "field.angle_increment",
    "field.range_min",
    "field.range_max",
)


@given(
    kind=st.sampled_from(sorted(CSV_FIELDS)),
    n=st.integers(1, 4),
    mutation=mostly(
        st.sampled_from(["none", "nan_value", "drop"]),
        st.sampled_from(
            [
                "text",
                "empty_cell",
                "extra_cell",
                "float_stamp",
                "text_stamp",
                "garbage",
                "empty",
                "header_only",
            ]
        ),
        2,
    ),
    data=st.data(),
)
@cases(120)
def test_read_topic_csv_on_malformed_exports(kind, n, mutation, data, workdir):
    fields = CSV_FIELDS[kind]
    header = CSV_HEADER + fields
    rows = []
    for i in range(n):
        values = ["0.5"] * len(fields)
        if kind in ("odom", "pose"):
            values[fields.index(f"{fields[0][:-10]}orientation.w")] = "1.0"
        rows.append([str(10**9 * i), str(i), str(10**9 + 10**8 * i), "base", *values])
    j = data.draw(st.integers(len(CSV_HEADER), len(header) - 1))
    culprit = header[j]
    if mutation == "drop":
        header = header[:j] + header[j + 1 :]
        rows = [r[:j] + r[j + 1 :] for r in rows]
    elif mutation in ("text", "empty_cell", "nan_value"):
        rows[data.draw(st.integers(0, n - 1))][j] = {
            "text": "abc",
            "empty_cell": "",
            "nan_value": "nan",
        }[mutation]
    elif mutation == "extra_cell":
        rows[data.draw(st.integers(0, n - 1))].append("1.0")
    elif mutation == "float_stamp":
        rows[0][2] = "1.5"
    elif mutation == "text_stamp":
        rows[0][2] = "noon"
    text = "\n".join(",".join(r) for r in [header, *rows]) + "\n"
    raw = {
        "garbage": data.draw(garbage_bytes),
        "empty": b"",
        "header_only": ",".join(header).encode(),
    }.get(mutation, text.encode())
    path = fresh(workdir, ".csv")
    path.write_bytes(raw)
    must = "work" if mutation in ("none", "nan_value") else None
    if (
        mutation == "nan_value"
        and kind in ("odom", "pose")
        and "orientation" in culprit
    ):
        must = None  # NaN quaternion -> NaN yaw, from the file's own NaN
    if mutation == "nan_value" and culprit in GEOMETRY_COLUMNS:
        must = "error"  # NaN laser geometry: every beam angle would be NaN
    rec, _ = attempt(
        "io.read_topic_csv",
        lambda: io.read_topic_csv({"topic": path}),
        [ReaderError],
        [path.name],
        must=must,
    )
    if rec is not None:
        check_recording_output(rec)


def _numbers_of(line: str, sep=None):
    tokens = (
        line.replace(",", " ").split()
        if sep == "tum"
        else (line.split(",") if sep == "," else line.split())
    )
    try:
        return [float(t) for t in tokens]
    except ValueError:
        return None


@given(
    lines=st.lists(
        st.one_of(number_line(8), st.sampled_from(["", "# comment"])), max_size=5
    )
)
@cases(100)
def test_read_relations_on_malformed_lines(lines, workdir):
    path = fresh(workdir, ".relations")
    path.write_text("\n".join(lines), encoding="latin-1")
    data = [ln for ln in lines if ln.split() and not ln.split()[0].startswith("#")]
    ok = data and all(
        (v := _numbers_of(ln)) is not None and len(v) == 8 and np.isfinite(v).all()
        for ln in data
    )
    rel, _ = attempt(
        "io.read_relations",
        lambda: io.read_relations(path),
        [ReaderError],
        [path.name],
        must="work" if ok else "error",
    )
    if rel is not None:
        assert list(rel.columns) == ["t1", "t2", "x", "y", "yaw"] and len(rel) == len(
            data
        )


@given(
    lines=st.lists(
        st.one_of(
            number_line(8),
            number_line(8, ","),
            st.sampled_from(["", "# timestamp tx ty"]),
        ),
        max_size=5,
    )
)
@cases(100)
def test_read_tum_on_malformed_lines(lines, workdir):
    path = fresh(workdir, ".tum")
    path.write_text("\n".join(lines), encoding="utf-8")
    rec, _ = attempt(
        "io.read_tum", lambda: io.read_tum(path), [ReaderError], [path.name]
    )
    data = [ln.strip() for ln in lines if ln.strip() and not ln.strip().startswith("#")]
    parsed = [_numbers_of(ln, "tum") for ln in data]
    valid = data and all(
        v is not None and len(v) == 8 and np.isfinite(v).all() and any(v[4:])
        for v in parsed
    )
    assert (rec is not None) == bool(valid)
    if rec is not None:
        check_recording_output({"tum": rec})
        assert_finite(rec[["x", "y", "yaw"]], "read_tum poses")


@given(
    lines=st.lists(st.one_of(number_line(8, ","), st.just("")), max_size=5),
    packing=st.sampled_from(["plain", "gzip", "garbage"]),
    data=st.data(),
)
@cases(100)
def test_read_optiodom_on_malformed_runs(lines, packing, data, workdir):
    raw = "\n".join(lines).encode()
    if packing == "gzip":
        raw = gzip.compress(raw)
    elif packing == "garbage":
        raw = data.draw(garbage_bytes)
    path = fresh(workdir, "_run-01.csv")
    path.write_bytes(raw)
    rec, _ = attempt(
        "io.read_optiodom",
        lambda: io.read_optiodom(path),
        [ReaderError, RecordingError],
        [path.name, "encoders", "ground_truth"],
    )
    if rec is not None:
        assert sorted(rec) == ["encoders", "ground_truth"]
        check_recording_output(rec)
        for frame in rec.values():
            assert_finite(frame, "read_optiodom")


@given(
    suffix=st.sampled_from(
        [".bag", ".mcap", ".db3", ".csv", ".csv.gz", ".log", ".clf", ".gz", ".txt", ""]
    ),
    content=garbage_bytes,
)
@cases(60)
def test_read_recording_on_garbage_files(suffix, content, workdir):
    path = fresh(workdir, suffix)
    path.write_bytes(content)
    rec, _ = attempt(
        "io.read_recording", lambda: io.read_recording(path), [ReaderError], [path.name]
    )
    if rec is not None:
        check_recording_output(rec)


# --------------------------------------------------------------------------
# the networks and the models: parameters and inputs
# --------------------------------------------------------------------------
# Tiny networks (2-4 units, 1 epoch, 4-30 rows): a fit takes milliseconds.
NET_COMPONENTS = (
    "LSTMOrientationRegressor",
    "Seq2SeqPositionTranslator",
    "MedianSlopeFilter.fit",
    "PoseModel.fit",
    "PoseModel.predict",
)
# Strings besides 'name' and name= that name a parameter in a message.
ALIASES = {
    "callbacks": ["callback name"],
    "target_scale": ["scale"],
    "target_clip": ["'clip'"],
    "groups": ["groups must", "groups has"],
    "max_slope": ["max_slope must"],
    "angular": ["angular has"],
}


def naming(*names) -> list[str]:
    """The strings of which one must be in an error about ``names``."""
    return [m for n in names for m in (f"'{n}'", f"{n}=", *ALIASES.get(n, ()))]


def _callbacks():
    from skorch.callbacks import EarlyStopping, EpochTimer

    good = [
        None,
        [],
        [EpochTimer()],
        [("timer", EpochTimer())],
        [EarlyStopping(patience=1)],  # needs validation_fraction
        [EarlyStopping],
        [("stop", EarlyStopping())],
    ]
    bad = [
        "EarlyStopping",
        [1],
        ["EarlyStopping"],
        [("stop", 1)],
        [object()],
        [print],
        [("t", EpochTimer()), ("t", EpochTimer())],
        [("train_loss", EpochTimer())],  # a name the net uses itself
    ]
    return good, bad


def _net_params(good=(), bad=()):
    return (
        [None, {}, {"iterator_train__shuffle": False}, *good],
        [
            "x",
            [("lr", 0.1)],
            {"bogus": 1},
            {"module__bogus": 1},
            {"iterator_train__bogus": 1},
            {"optimizer__weight_decay": "x"},
            {"criterion__reduction": "none"},
            {"module__dropout": 5.0},
            {"lr": 0.1},
            {"max_epochs": 2},
            {"train_split": None},
            {"callbacks": []},
            *bad,
        ],
    )


# name -> (good, bad[, maybe]): what both networks share (NeuralRegressor).
NET_PARAMS = {
    "max_epochs": ([1], [0, -1, 1.5, None, True]),
    "batch_size": ([4, 64, 10**9], [0, -2, 2.5, True]),
    "lr": ([1e-3, 0.1], [0, -1.0, np.nan, np.inf, "x"], [1e30, 1e38]),
    "optimizer": (["adam", "sgd", "rmsprop", "adamw"], ["lbfgs", "ADAM", int, None]),
    "random_state": ([0, None, 7], ["x", -1]),
    "device": (["cpu"], ["tpu", 3], ["cuda"]),  # cuda works where there is one
    "verbose": ([0, False], [-1, "x"]),
    "callbacks": _callbacks(),
    "validation_fraction": ([None, None, 0.25], [0, 1.0, -0.5, "x", 0.01]),
}
LSTM_PARAMS = {
    **NET_PARAMS,
    "window": ([1, 2, 3, np.int64(2)], [0, -1, 2.0, "3", None, True, 50]),
    "hidden_sizes": (
        [(2,), (3, 2), [4], (np.int64(2),)],
        [(), (0,), (-1,), (2.0,), (True,), "2", 2, None, np.array([2])]
        + [(10**12,), (2, 2**70)],  # too large to allocate, beyond int64
    ),
    "target": (["degrees", "sincos"], ["rad", None]),
    "scale_target": ([True, False], ["yes", 2]),
    "net_params": _net_params(
        good=[{"module__dropout": 0.1}, {"criterion": torch.nn.L1Loss}],
        bad=[{"module__hidden_sizes": (2,)}, {"module__n_features": 3}],
    ),
}
S2S_PARAMS = {
    **NET_PARAMS,
    "embedding_dim": ([1, 2, 3], [0, -1, 2.0, None, 10**12]),
    "hidden_size": ([1, 2, 4], [0, -3, 2.5, "2", 10**12]),
    "target_scale": ([100, 1.0, 10, 1e-300], [0, -1, np.nan, 1e300]),
    "target_clip": ([999, 5, 1, None], [0, -1, 9.5]),
    "cell": (["lstm", "gru"], ["rnn", None]),
    "bidirectional": ([False, True], ["yes"]),
    "attention": ([None, "luong", "bahdanau"], ["dot"]),
    "net_params": _net_params(
        good=[{"module__dropout": 0.1}, {"criterion__label_smoothing": 0.1}],
        bad=[
            {"module__hidden_size": 2},
            {"module__n_input_words": 30},
            {"criterion": torch.nn.MSELoss},  # not over words
        ],
    ),
}


def _needs_validation(params) -> bool:
    from skorch.callbacks import EarlyStopping

    callbacks = params.get("callbacks")
    if not isinstance(callbacks, list):
        return False
    inner = [c[1] if isinstance(c, tuple) else c for c in callbacks]
    return any(c is EarlyStopping or isinstance(c, EarlyStopping) for c in inner)


def _expected(drawn) -> tuple[list, list]:
    """``(bad, maybe)`` names of a drawn ``Params``, cross-parameter rules
    included."""
    bad, maybe = list(drawn.bad), list(drawn.maybe)
    if _needs_validation(drawn.params) and drawn.params["validation_fraction"] is None:
        bad.append("validation_fraction")  # EarlyStopping reads valid_loss
    return bad, maybe


def fit_network(component, estimator, X, y, bad, maybe, **kw):
    """``attempt`` fitting ``estimator``: it must refuse a bad parameter naming
    it, may refuse a "maybe" one naming it, and must work otherwise."""
    return attempt(
        component,
        lambda: estimator.fit(X, y),
        [ValueError],  # InvalidParameterError, ConfigError, RecordingError too
        naming(*bad, *maybe),
        must="error" if bad else (None if maybe else "work"),
        **kw,
    )


@pytest.mark.usefixtures("one_torch_thread")
@given(drawn=estimator_params(LSTM_PARAMS), n=st.integers(4, 16))
@cases(40)
def test_lstm_orientation_regressor_on_malformed_parameters(drawn, n):
    from seq2seq_pose import LSTMOrientationRegressor

    rng = np.random.default_rng(n)
    X = rng.normal(size=(n, 3))
    y = 40.0 * X[:, 0]
    bad, maybe = _expected(drawn)
    model = LSTMOrientationRegressor(**drawn.params)
    sincos = drawn.params["target"] == "sincos"
    fitted, _ = fit_network(
        "LSTMOrientationRegressor",
        model,
        X,
        y,
        bad,
        maybe,
        warns=(UserWarning,) if sincos else (),  # a last layer of 1 unit
    )
    if fitted is None:
        return
    out, _ = attempt(
        "LSTMOrientationRegressor",
        lambda: fitted.predict(X),
        [ValueError],
        naming("lr"),  # outputs overflowing after a huge lr
        must=None if "lr" in maybe else "work",
    )
    if out is not None:
        assert out.shape == (n,)
        assert_finite(out, "LSTMOrientationRegressor.predict")
        if sincos:
            assert np.all(np.abs(out) <= 180.0 + 1e-9)


@pytest.mark.usefixtures("one_torch_thread")
@given(drawn=estimator_params(S2S_PARAMS), n=st.integers(4, 16), data=st.data())
@cases(40)
def test_seq2seq_position_translator_on_malformed_parameters(drawn, n, data):
    from seq2seq_pose import Seq2SeqPositionTranslator

    X = token_ids(data.draw, (n, 3))
    y = np.column_stack([X[:, 0] / 10.0, -X[:, 1] / 20.0])
    bad, maybe = _expected(drawn)
    model = Seq2SeqPositionTranslator(**drawn.params)
    fitted, _ = fit_network("Seq2SeqPositionTranslator", model, X, y, bad, maybe)
    if fitted is None:
        return
    out, _ = attempt(
        "Seq2SeqPositionTranslator", lambda: fitted.predict(X), must="work"
    )
    assert out.shape == (n, 2)
    assert_finite(out, "Seq2SeqPositionTranslator.predict")
    clip, scale = drawn.params["target_clip"], drawn.params["target_scale"]
    if clip is not None:
        assert np.all(np.abs(out) <= clip / scale + 1e-9)


# Defects of the rows given to a network, and the strings its error must hold.
X_DEFECTS = {
    "none": None,
    "numeric_text": None,  # "1.5": converted, as scikit-learn does
    "bool": None,
    "nan": ["X contains NaN"],
    "inf": ["X contains inf"],
    "huge": ["X contains inf"],  # 1e300 is inf in float32, the network's dtype
    "none_entry": ["X contains NaN"],
    "words": ["X holds non-numeric"],
    "3d": ["Found array with dim 3"],
    "no_columns": ["0 feature(s)"],
}
Y_DEFECTS = {
    "none": None,
    "numeric_text": None,
    "column": None,  # (n, 1): scikit-learn's DataConversionWarning, then works
    "nan": ["Input y contains NaN"],
    "inf": ["Input y contains infinity"],
    "huge": ["y (yaw in degrees) holds values too large"],
    "words": ["y holds non-numeric"],
    "2d": ["y should be a 1d array"],
    "short": ["inconsistent numbers of samples", "0 sample(s)"],  # n=1: none left
}
GROUP_DEFECTS = {
    "none": None,
    "ok": None,
    "mixed": None,  # labels of any types
    "short": ["groups must be one label per row"],
    "nan": ["groups has"],
    "none_label": ["groups has"],
}
PREDICT_DEFECTS = {
    "none": None,
    "one_row": None,
    "more_rows": None,
    "nan": ["X contains NaN"],
    "other_width": ["features"],
    "empty": ["0 sample(s)"],
}


def _rows(kind: str, n: int, width: int, rng) -> object:
    X = rng.normal(size=(n, width))
    if kind == "no_columns":
        return X[:, :0]
    if kind == "3d":
        return X[:, :, None]
    if kind == "bool":
        return X > 0
    if kind == "numeric_text":
        return X.astype(str)
    if not n:
        return X
    if kind in ("nan", "inf", "huge"):
        X[n // 2, width - 1] = {"nan": np.nan, "inf": -np.inf, "huge": 1e300}[kind]
    elif kind in ("none_entry", "words"):
        X = X.astype(object)
        X[n // 2, width - 1] = None if kind == "none_entry" else "far"
    return X


def _yaw(kind: str, X, n: int, rng) -> object:
    y = 30.0 * rng.normal(size=n)
    if kind == "numeric_text":
        return y.astype(str)
    if kind == "column":
        return y[:, None]
    if kind == "2d":
        return np.column_stack([y, y])
    if kind == "short":
        return y[:-1]
    if n and kind in ("nan", "inf", "huge", "words"):
        y = y.astype(object) if kind == "words" else y
        y[n // 2] = {"nan": np.nan, "inf": np.inf, "huge": 1e300, "words": "north"}[
            kind
        ]
    return y


def _groups(kind: str, n: int):
    runs = np.arange(n) // 3
    return {
        "none": None,
        "ok": runs,
        "mixed": [int(r) if r % 2 else f"run{r}" for r in runs],
        "short": runs[:-1],
        "nan": np.where(np.arange(n) == n // 2, np.nan, runs),
        "none_label": [None if i == n // 2 else int(r) for i, r in enumerate(runs)],
    }[kind]


def _predict_rows(kind: str, X: np.ndarray, rng) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    return {
        "none": X,
        "one_row": X[:1],
        "more_rows": np.vstack([X, X]),
        "nan": np.where(np.arange(X.size).reshape(X.shape) == 0, np.nan, X),
        "other_width": np.hstack([X, X[:, :1]]),
        "empty": X[:0],
    }[kind]


def _defects(*pairs) -> list[str] | None:
    """The strings naming the drawn defects (``None``: no defect)."""
    found = [m for table, kind in pairs for m in (table[kind] or [])]
    return found or None


@pytest.mark.usefixtures("one_torch_thread")
@given(
    n=st.sampled_from([0, 1, 2, 5, 12, 20]),
    width=st.integers(1, 3),
    window=st.integers(1, 3),
    x_kind=mostly(st.just("none"), st.sampled_from(sorted(X_DEFECTS)), 3),
    y_kind=mostly(st.just("none"), st.sampled_from(sorted(Y_DEFECTS)), 3),
    g_kind=mostly(
        st.sampled_from(["none", "ok"]), st.sampled_from(sorted(GROUP_DEFECTS)), 4
    ),
    p_kind=mostly(st.just("none"), st.sampled_from(sorted(PREDICT_DEFECTS)), 3),
)
@cases(40)
def test_lstm_orientation_regressor_on_malformed_rows(
    n, width, window, x_kind, y_kind, g_kind, p_kind
):
    from seq2seq_pose import LSTMOrientationRegressor

    rng = np.random.default_rng(n + 10 * width)
    X = _rows(x_kind, n, width, rng)
    y = _yaw(y_kind, X, n, rng)
    groups = _groups(g_kind, n)
    model = LSTMOrientationRegressor(
        window=window, hidden_sizes=(2,), max_epochs=1, random_state=0
    )
    expect = _defects((X_DEFECTS, x_kind), (Y_DEFECTS, y_kind), (GROUP_DEFECTS, g_kind))
    if n == 0:
        expect = [*(expect or []), "0 sample(s)"]
    elif n < window:
        expect = [*(expect or []), "window="]
    fitted, _ = attempt(
        "LSTMOrientationRegressor",
        lambda: model.fit(X, y, groups=groups),
        [ValueError],
        expect or [],
        must="error" if expect else "work",
        warns=(DataConversionWarning,) if y_kind == "column" else (),
    )
    if fitted is None:
        return
    rows = _predict_rows(p_kind, X, rng)
    out, _ = attempt(
        "LSTMOrientationRegressor",
        lambda: fitted.predict(rows),
        [ValueError],
        PREDICT_DEFECTS[p_kind] or [],
        must="error" if PREDICT_DEFECTS[p_kind] else "work",
    )
    if out is not None:
        assert out.shape == (len(rows),)
        assert_finite(out, "LSTMOrientationRegressor.predict")


# Token rows given to the translator.
TOKEN_DEFECTS = {
    "none": None,
    "float_ids": None,  # floats with integral values are ids
    "bool": None,
    "large_ids": None,  # a large vocabulary, still small enough to build
    "negative": ["Negative values"],
    "fraction": ["Non-integer values"],
    "nan": ["X contains NaN"],
    "inf": ["X contains inf"],
    "huge_ids": ["Too large"],  # beyond any vocabulary (>= 2**31)
    "huge_float_ids": ["Too large"],  # beyond int64: no wrap to negative ids
    "text": ["non-numeric", "as text"],
    "no_columns": ["0 feature(s)"],
}
POSITION_DEFECTS = {
    "none": None,
    "one_column": None,  # (n,): one output, returned 1D
    "numeric_text": None,
    "beyond_clip": None,  # clipped, with a DataWarning
    "nan": ["Input y contains NaN"],
    "inf": ["Input y contains infinity"],
    "huge": ["scale"],  # no word (round(y * scale)) is an exact int any more
    "3d": ["y must be positions"],
    "no_columns": ["0 feature(s)"],
    "short": ["inconsistent numbers of samples", "0 sample(s)"],  # n=1: none left
}
TOKEN_PREDICT_DEFECTS = {
    "none": None,
    "one_row": None,
    "unseen_ids": None,  # beyond the vocabulary of fit: UNK_ID
    "negative": ["Negative values"],
    "fraction": ["Non-integer values"],
    "nan": ["X contains NaN"],
    "other_width": ["features"],
    "empty": ["0 sample(s)"],
}


def _tokens(kind: str, ids: np.ndarray) -> np.ndarray:
    n, width = ids.shape
    if kind == "no_columns":
        return ids[:, :0]
    if kind == "bool":
        return ids > 9
    if kind == "text":
        X = ids.astype(object)
        X[n // 2, width - 1] = "far"
        return X
    floats = ("float_ids", "fraction", "nan", "inf", "huge_float_ids")
    X = (ids.astype(np.float64) if kind in floats else ids).copy()
    value = {
        "large_ids": 10**5,
        "negative": -1,
        "fraction": 4.5,
        "nan": np.nan,
        "inf": np.inf,
        "huge_ids": 10**12,
        "huge_float_ids": 2.0**63,
    }.get(kind)
    if value is not None:
        X[n // 2, width - 1] = value
    return X


def _positions(kind: str, ids: np.ndarray) -> np.ndarray:
    y = np.column_stack([ids[:, 0] / 10.0, -ids[:, -1] / 20.0])
    n = len(y)
    if kind == "one_column":
        return y[:, 0]
    if kind == "numeric_text":
        return y.astype(str)
    if kind == "3d":
        return y[:, :, None]
    if kind == "no_columns":
        return y[:, :0]
    if kind == "short":
        return y[:-1]
    value = {"beyond_clip": 50.0, "nan": np.nan, "inf": -np.inf, "huge": 1e300}.get(
        kind
    )
    if value is not None:
        y[n // 2, 0] = value
    return y


@pytest.mark.usefixtures("one_torch_thread")
@given(
    n=st.sampled_from([1, 2, 5, 12]),
    width=st.integers(1, 4),
    x_kind=mostly(st.just("none"), st.sampled_from(sorted(TOKEN_DEFECTS)), 3),
    y_kind=mostly(st.just("none"), st.sampled_from(sorted(POSITION_DEFECTS)), 3),
    p_kind=mostly(st.just("none"), st.sampled_from(sorted(TOKEN_PREDICT_DEFECTS)), 3),
    data=st.data(),
)
@cases(40)
def test_seq2seq_position_translator_on_malformed_tokens(
    n, width, x_kind, y_kind, p_kind, data
):
    from seq2seq_pose import Seq2SeqPositionTranslator

    ids = token_ids(data.draw, (n, width))
    X, y = _tokens(x_kind, ids), _positions(y_kind, ids)
    model = Seq2SeqPositionTranslator(
        embedding_dim=2, hidden_size=3, max_epochs=1, random_state=0
    )
    expect = _defects((TOKEN_DEFECTS, x_kind), (POSITION_DEFECTS, y_kind))
    fitted, _ = attempt(
        "Seq2SeqPositionTranslator",
        lambda: model.fit(X, y),
        [ValueError],
        expect or [],
        must="error" if expect else "work",
    )
    if fitted is None:
        return
    rows = {
        "none": X,
        "one_row": X[:1],
        "unseen_ids": np.asarray(X) + 1000,
        "negative": -np.ones_like(X, dtype=np.int64),
        "fraction": np.asarray(X) + 0.5,
        "nan": np.full(np.shape(X), np.nan),
        "other_width": np.hstack([ids, ids[:, :1]]),
        "empty": X[:0],
    }[p_kind]
    out, _ = attempt(
        "Seq2SeqPositionTranslator",
        lambda: fitted.predict(rows),
        [ValueError],
        TOKEN_PREDICT_DEFECTS[p_kind] or [],
        must="error" if TOKEN_PREDICT_DEFECTS[p_kind] else "work",
    )
    if out is not None:
        assert out.shape == (len(rows), *np.shape(y)[1:])
        assert_finite(out, "Seq2SeqPositionTranslator.predict")
        # every decoded value is a training word (clipped to +-9.99 m)
        words = fitted.target_tokenizer_.words_[4:].astype(float) / 100.0
        assert np.isin(np.round(out, 6), np.round(words, 6)).all()


FILTER_PARAMS = {
    "median_window": ([1, 3, 5, 51], [0, -1, 4, 2.0, "3", True]),  # 51: > rows
    "slope_window": ([1, 3, 9, 51], [0, 2, 3.0, None]),
    "max_slope": ([None, 0.1, 5.0], [0, -1.0, np.nan, np.inf, "x"]),
    "slope_mean": (["window", "inliers"], ["mean"]),
    "angular": ([None, "degrees"], ["deg", 3]),
    "causal": ([False, True], ["yes"]),
}


@pytest.mark.usefixtures("one_torch_thread")
@given(
    drawn=estimator_params(FILTER_PARAMS, one_in=10),
    inner=mostly(
        st.sampled_from(["lstm", "linear", "linear2"]),
        st.sampled_from(["none", "class", "text", "object"]),
        10,
    ),
    per_column=mostly(st.just("scalar"), st.sampled_from(["right", "wrong"]), 4),
    n=st.integers(3, 20),
    g_kind=mostly(
        st.sampled_from(["none", "ok", "mixed"]), st.sampled_from(["short", "nan"]), 6
    ),
)
@cases(30)
def test_median_slope_filter_fit_predict_on_malformed_configurations(
    drawn, inner, per_column, n, g_kind
):
    from sklearn.linear_model import LinearRegression

    from seq2seq_pose import LSTMOrientationRegressor

    rng = np.random.default_rng(n)
    X = rng.normal(size=(n, 2))
    y = 10.0 * X[:, 0]
    if inner == "linear2":
        y = np.column_stack([y, -y])
    estimator = {
        "lstm": LSTMOrientationRegressor(
            window=2, hidden_sizes=(2,), max_epochs=1, random_state=0
        ),
        "linear": LinearRegression(),
        "linear2": LinearRegression(),
        "none": None,
        "class": LinearRegression,  # has fit and predict, yet is no estimator
        "text": "LinearRegression",
        "object": object(),
    }[inner]
    params, (bad, _) = dict(drawn.params), _expected(drawn)
    n_out = 2 if inner == "linear2" else 1
    for name, entry in (("max_slope", 0.5), ("angular", "degrees")):
        if per_column != "scalar" and name not in bad:
            # one entry per output column, or one too many
            params[name] = [entry] * (n_out + (per_column == "wrong"))
            if per_column == "wrong":
                bad.append(name)
    if inner not in ("lstm", "linear", "linear2"):
        bad.append("estimator")
    filt = MedianSlopeFilter(estimator, **params)
    groups = _groups(g_kind, n)
    if GROUP_DEFECTS[g_kind] and not bad:
        bad.append("groups")
    out, _ = attempt(
        "MedianSlopeFilter.fit",
        lambda: filt.fit(X, y).predict(X, groups=groups),
        [ValueError],
        naming(*bad),
        must="error" if bad else "work",
    )
    if out is None:
        return
    assert out.shape == y.shape
    assert_finite(out, "MedianSlopeFilter.predict")
    if params["angular"] == "degrees" or (
        isinstance(params["angular"], list) and "degrees" in params["angular"]
    ):
        assert np.all((out > -180 - 1e-9) & (out <= 180 + 1e-9))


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
# regressions: minimal reproductions of the bugs this suite found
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


def test_filter_nan_groups():
    y = np.array([1.0, 2.0, 3.0, 4.0])
    filt = MedianSlopeFilter(median_window=3, slope_window=3)
    # decided: a NaN label is an error (such a row belongs to no recording)
    with pytest.raises(ValueError, match=r"groups has 2 missing label.*\[1, 2\]"):
        filt.filter(y, groups=[0.0, np.nan, np.nan, 1.0])


def test_filter_mixed_groups():
    filt = MedianSlopeFilter(median_window=3, slope_window=3)
    with pytest.raises(ValueError, match="groups"):
        filt.filter([1.0, 2.0, 3.0], groups=[0, "a", None])


def test_filter_window_longer_than_signal():
    # In a child process with 1.5 GiB of address space, so that the bug is a
    # MemoryError there and not the OOM killer here.
    code = (
        "import resource\n"
        "resource.setrlimit(resource.RLIMIT_AS, (3 << 29, 3 << 29))\n"
        "from seq2seq_pose import MedianSlopeFilter\n"
        "print('imported', flush=True)\n"
        "f = MedianSlopeFilter(median_window=10**8 + 1, slope_window=3)\n"
        "f.filter([1.0, 2.0, 3.0])\n"
    )
    root = Path(__file__).resolve().parents[1]
    threads = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    one_thread = dict.fromkeys(threads, "1")
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=root,
        capture_output=True,
        timeout=120,
        env={"PYTHONPATH": str(root), "PATH": "", **one_thread},
    )
    if b"imported" not in done.stdout:
        pytest.skip("cannot import the package under the address-space limit")
    assert done.returncode == 0, done.stderr.decode()[-300:]


@pytest.mark.parametrize("tolerance", ["0.1", None], ids=["str", "None"])
def test_relation_error_tolerance(tolerance):
    rel = [[0.0, 1.0, 1.0, 0.0, 0.0]]
    with pytest.raises(ValueError, match="tolerance"):
        metrics.relation_error(
            [0.0, 1.0], [[0, 0, 0], [1, 0, 0]], rel, tolerance=tolerance
        )


def test_config_nan_tolerance():
    with pytest.raises(ConfigError, match="tolerance"):
        parse_config({"sync": {"tolerance": float("nan")}})


def test_carmen_zero_readings(tmp_path):
    path = tmp_path / "zero.log"
    path.write_text("FLASER 0 0 0 0 0 0 0 1.0 h 1.0\nFLASER 0 0 0 0 0 0 0 2.0 h 2.0\n")
    with pytest.raises(ReaderError, match="zero.log"):
        io.read_carmen(path)


def test_carmen_corrupt_gzip(tmp_path):
    # a gzip header, then a deflate block of the invalid type 3
    path = tmp_path / "corrupt.log.gz"
    path.write_bytes(b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\xff\xff\xff\xff\xff")
    with pytest.raises(ReaderError, match="corrupt.log.gz"):
        io.read_carmen(path)


def test_carmen_nan_stamp(tmp_path):
    path = tmp_path / "nan.log"
    path.write_text("ODOM 0 0 0 0 0 0 1.0 h 1\nODOM 0 0 0 0 0 0 nan h 2\n")
    with pytest.raises(ReaderError, match="nan.log"):
        io.read_carmen(path)


@pytest.mark.parametrize(
    "kind, dropped",
    [("laser", c) for c in GEOMETRY_COLUMNS[1:]]
    + [("omni", f"field.dtheta{k}") for k in (2, 3, 4)],
)
def test_csv_layout_column_missing(tmp_path, kind, dropped):
    fields = {
        "laser": [*GEOMETRY_COLUMNS, "field.ranges0"],
        "omni": [f"field.dtheta{k}" for k in range(1, 5)],
    }[kind]
    columns = ["field.header.stamp", *(c for c in fields if c != dropped)]
    path = tmp_path / "topic.csv"
    path.write_text(
        ",".join(columns)
        + "\n"
        + ",".join(["1000"] + ["0.5"] * (len(columns) - 1))
        + "\n"
    )
    with pytest.raises(ReaderError, match="topic.csv"):
        io.read_topic_csv({"topic": path})


def test_load_config_not_utf8(tmp_path):
    path = tmp_path / "config.toml"
    path.write_bytes(b"\xff\xfe[sync]\n")
    with pytest.raises(ConfigError, match="config.toml"):
        load_config(path)


@pytest.mark.parametrize("what", ["missing", "folder"])
def test_optiodom_missing_file(tmp_path, what):
    path = tmp_path / "none_run-01.csv" if what == "missing" else tmp_path
    with pytest.raises(ReaderError, match=str(path.name)):
        io.read_optiodom(path)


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


# -- the networks and the models ---------------------------------------------
TINY_LSTM = {"hidden_sizes": (2,), "max_epochs": 1, "random_state": 0}
TINY_S2S = {"embedding_dim": 2, "hidden_size": 2, "max_epochs": 1, "random_state": 0}


def _rows_and_yaw(n=12):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(n, 3))
    return X, 30.0 * X[:, 0]


def _sentences(n=12):
    X = np.arange(4, 4 + 3 * n).reshape(n, 3) % 17 + 4
    return X, np.column_stack([X[:, 0] / 10, X[:, 1] / 20])


@pytest.mark.parametrize(
    "which, params, name",
    [
        ("lstm", {"hidden_sizes": (10**12,)}, "hidden_sizes=(1000000000000,)"),
        ("lstm", {"hidden_sizes": (2, 2**70)}, "hidden_sizes="),  # beyond int64
        ("s2s", {"hidden_size": 10**12}, "hidden_size=1000000000000"),
        ("s2s", {"embedding_dim": 10**12}, "embedding_dim=1000000000000"),
    ],
)
def test_network_too_large_to_allocate(which, params, name):
    from seq2seq_pose import LSTMOrientationRegressor, Seq2SeqPositionTranslator

    if which == "lstm":
        model, data = LSTMOrientationRegressor(**TINY_LSTM), _rows_and_yaw()
    else:
        model, data = Seq2SeqPositionTranslator(**TINY_S2S), _sentences()
    with pytest.raises(ConfigError, match=re.escape(name)):
        model.set_params(**params).fit(*data)


@pytest.mark.parametrize(
    "callbacks",
    [[1], ["EarlyStopping"], [("stop", 1)], [object()], "dup", "own_name"],
)
def test_callbacks_that_are_not_callbacks(callbacks):
    from skorch.callbacks import EpochTimer

    from seq2seq_pose import LSTMOrientationRegressor

    if callbacks == "dup":
        callbacks = [("t", EpochTimer()), ("t", EpochTimer())]
    elif callbacks == "own_name":
        callbacks = [("train_loss", EpochTimer())]
    model = LSTMOrientationRegressor(callbacks=callbacks, **TINY_LSTM)
    with pytest.raises(InvalidParameterError, match="'callbacks' parameter"):
        model.fit(*_rows_and_yaw())


def test_validation_callback_without_validation_set():
    from skorch.callbacks import EarlyStopping

    from seq2seq_pose import LSTMOrientationRegressor

    model = LSTMOrientationRegressor(callbacks=[EarlyStopping()], **TINY_LSTM)
    with pytest.raises(ConfigError, match="validation_fraction=None"):
        model.fit(*_rows_and_yaw())
    model.set_params(validation_fraction=0.25).fit(*_rows_and_yaw())


@pytest.mark.filterwarnings("ignore:Using a target size:UserWarning")  # MSELoss
@pytest.mark.parametrize(
    "which, net_params",
    [
        ("lstm", {"iterator_train__bogus": 1}),  # reaches the DataLoader
        ("lstm", {"criterion__reduction": "none"}),  # a loss per row
        ("s2s", {"criterion": torch.nn.MSELoss}),  # not over the target words
    ],
)
def test_net_params_failing_in_training(which, net_params):
    from seq2seq_pose import LSTMOrientationRegressor, Seq2SeqPositionTranslator

    if which == "lstm":
        model, data = LSTMOrientationRegressor(**TINY_LSTM), _rows_and_yaw()
    else:
        model, data = Seq2SeqPositionTranslator(**TINY_S2S), _sentences()
    model.set_params(net_params=net_params)
    with pytest.raises(InvalidParameterError, match="net_params="):
        model.fit(*data)


@pytest.mark.parametrize(
    "params, name",
    [
        ({"optimizer": int}, "'optimizer' parameter"),  # a class, no optimizer
        ({"window": True}, "'window' parameter"),  # bools pass Interval(Integral)
        ({"batch_size": True}, "'batch_size' parameter"),
        ({"max_epochs": False}, "'max_epochs' parameter"),
    ],
)
def test_parameters_of_the_wrong_kind(params, name):
    from seq2seq_pose import LSTMOrientationRegressor

    model = LSTMOrientationRegressor(**{**TINY_LSTM, **params})
    with pytest.raises(InvalidParameterError, match=name):
        model.fit(*_rows_and_yaw())


def test_diverged_training_and_overflowing_outputs():
    from seq2seq_pose import LSTMOrientationRegressor

    X, y = _rows_and_yaw()
    model = LSTMOrientationRegressor(**TINY_LSTM, scale_target=False)
    with pytest.raises(ConfigError, match=r"training diverged.*lr=1e\+38"):
        model.set_params(lr=1e38, optimizer="sgd").fit(X, y)
    # Adam's first step is 10 lr: beyond float32, a RuntimeError inside torch
    with pytest.raises(ConfigError, match=r"step overflows float32 with lr=1e\+38"):
        model.set_params(lr=1e38, optimizer="adam").fit(X, y)
    # finite weights whose outputs overflow float32: no silent inf
    model = LSTMOrientationRegressor(**TINY_LSTM).fit(X, y)
    with torch.no_grad():
        for weight in model.net_.module_.layers.parameters():
            weight.fill_(10.0)  # saturated gates: every hidden state is +0.76
        model.net_.module_.head.weight.fill_(3e38)
        model.net_.module_.head.bias.fill_(3e38)
    with pytest.raises(ConfigError, match="overflow"):
        model.predict(X)


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")  # y.std()
@pytest.mark.parametrize("scale_target", [True, False])
def test_lstm_targets_beyond_float32(scale_target):
    from seq2seq_pose import LSTMOrientationRegressor

    X, y = _rows_and_yaw()
    model = LSTMOrientationRegressor(scale_target=scale_target, **TINY_LSTM)
    with pytest.raises(ValueError, match=r"y \(yaw in degrees\) holds values too"):
        model.fit(X, y * 1e300 if scale_target else y * 1e38)


@pytest.mark.parametrize("label", [None, np.nan], ids=["None", "NaN"])
def test_lstm_missing_group_labels(label):
    from seq2seq_pose import LSTMOrientationRegressor

    X, y = _rows_and_yaw()
    groups = [0] * 6 + [label] + [1] * 5
    with pytest.raises(RecordingError, match=r"groups has 1 missing label.*\[6\]"):
        LSTMOrientationRegressor(**TINY_LSTM).fit(X, y, groups=groups)


def test_lstm_text_rows():
    from seq2seq_pose import LSTMOrientationRegressor

    X, y = _rows_and_yaw()
    frame = pd.DataFrame(X, columns=["a", "b", "c"]).astype({"b": object})
    frame.loc[4, "b"] = "far"
    with pytest.raises(RecordingError, match="X holds.*'far' in column 'b', row 4"):
        LSTMOrientationRegressor(**TINY_LSTM).fit(frame, y)
    words = y.astype(object)
    words[2] = "north"
    with pytest.raises(RecordingError, match="y holds.*'north'"):
        LSTMOrientationRegressor(**TINY_LSTM).fit(X, words)


@pytest.mark.parametrize("owner", ["MedianSlopeFilter", "PoseModel"])
def test_estimator_class_instead_of_instance(owner, toy_runs):
    from sklearn.linear_model import LinearRegression

    from seq2seq_pose import PoseModel

    # A class has fit and predict too, and then fails to be cloned.
    if owner == "MedianSlopeFilter":
        model, data = MedianSlopeFilter(LinearRegression), _rows_and_yaw()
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


# The translator cast float ids beyond int64 to negative ids (IndexError deep
# in torch), allocated an embedding row per id up to 10**12, and passed text
# to scikit-learn's check, whose message names no column.
@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
@pytest.mark.parametrize("value", [2.0**63, 1e300, 10**12])
def test_translator_ids_beyond_any_vocabulary(value):
    from seq2seq_pose import Seq2SeqPositionTranslator

    X, y = _sentences()
    X = X.astype(float)
    X[0, 0] = value
    with pytest.raises(RecordingError, match="column 0"):
        Seq2SeqPositionTranslator(**TINY_S2S).fit(X, y)


@pytest.mark.parametrize("where", ["X", "X_numeric_text", "y"])
def test_translator_text_names_the_column(where):
    from seq2seq_pose import Seq2SeqPositionTranslator

    X, y = _sentences()
    if where == "X":
        X = X.astype(object)
        X[3, 1] = "far"
    elif where == "X_numeric_text":
        X = X.astype(str)  # "4": a number to LSTMOrientationRegressor
    else:
        y = y.astype(object)
        y[3, 1] = "north"
    with pytest.raises(RecordingError, match="column"):
        Seq2SeqPositionTranslator(**TINY_S2S).fit(X, y)


# --------------------------------------------------------------------------
# Issue 16: hostile model files, interrupted writes, malformed scan headers,
# extreme stamps, NaN laser geometry, underscore literals
# --------------------------------------------------------------------------
def silent_wrong(component: str, ok: bool, what: str) -> None:
    """Count and fail a case that returned wrong data without a word."""
    if not ok:
        COUNTS[component, "worked"] -= 1
        COUNTS[component, "failed"] += 1
        COUNTS[component, "silent wrong"] += 1
        raise AssertionError(f"{component}: {what}")


@pytest.fixture(scope="module")
def saved_net(workdir):
    """A small fitted network, its inputs and the bytes of its model file."""
    from seq2seq_pose import LSTMOrientationRegressor, save_model

    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, 3))
    net = LSTMOrientationRegressor(
        window=4, hidden_sizes=(3,), max_epochs=1, random_state=0
    ).fit(X, X[:, 0])
    path = fresh(workdir, ".s2sp")
    save_model(net, path)
    return {"net": net, "X": X, "bytes": path.read_bytes(), "path": path}


@given(data=st.data())
@cases(80)
def test_load_model_on_hostile_files(data, saved_net, workdir):
    from seq2seq_pose import load_model

    raw, defect = data.draw(hostile_model(saved_net["bytes"]))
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


LASER_GEOMETRY_VALUES = ["-1.5", "0.25", "0.0", "30.0"]


def _scan_export(columns, stamps, geometry_rows=None) -> str:
    header = CSV_HEADER + list(GEOMETRY_COLUMNS) + columns
    rows = []
    for i, stamp in enumerate(stamps):
        geometry = (geometry_rows or {}).get(i, LASER_GEOMETRY_VALUES)
        rows.append(
            [str(i), str(i), str(stamp), "laser", *geometry] + ["1.5"] * len(columns)
        )
    return "\n".join(",".join(r) for r in [header, *rows]) + "\n"


@given(n_beams=st.integers(2, 12), data=st.data())
@cases(60)
def test_read_topic_csv_on_malformed_scan_headers(n_beams, data, workdir):
    columns, defect = data.draw(scan_csv_header(n_beams))
    path = fresh(workdir, ".csv")
    stamps = [10**9 + 10**8 * i for i in range(3)]
    path.write_text(_scan_export(columns, stamps))
    must = "work" if defect in ("none", "swap") else "error"
    rec, _ = attempt(
        "io.read_topic_csv header",
        lambda: io.read_topic_csv({"scan": path}),
        [ReaderError],
        ["field.ranges"] if must == "error" else [],
        must=must,
    )
    if rec is not None:
        check_recording_output(rec)
        n = len([c for c in columns if c.startswith("field.ranges")])
        silent_wrong(
            "io.read_topic_csv header",
            rec["scan"].shape[1] - 1 == n,
            "beams lost",
        )


@given(stamp=header_stamp_ns, row=st.integers(0, 2))
@cases(60)
def test_read_topic_csv_on_extreme_stamps(stamp, row, workdir):
    stamps = [10**9 + 10**8 * i for i in range(3)]
    stamps[row] = stamp
    path = fresh(workdir, ".csv")
    path.write_text(_scan_export(["field.ranges0", "field.ranges1"], stamps))
    valid = 0 <= stamp < ROS_TIME_LIMIT_NS
    rec, _ = attempt(
        "io.read_topic_csv stamps",
        lambda: io.read_topic_csv({"scan": path}),
        [ReaderError],
        ["field.header.stamp"],
        must="work" if valid else "error",
    )
    if rec is not None:
        check_recording_output(rec)
        got = rec["scan"]["stamp"].to_numpy()
        silent_wrong(
            "io.read_topic_csv stamps",
            np.isclose(got, stamp / 1e9, rtol=0, atol=1e-6).any(),
            f"stamp {stamp} read as {got}",
        )


@given(
    reader=st.sampled_from(["csv", "carmen", "bag"]),
    field=st.integers(0, 3),
    value=non_finite_token,
    row=st.integers(0, 2),
)
@cases(40)
def test_readers_refuse_non_finite_laser_geometry(reader, field, value, row, workdir):
    component = f"laser geometry ({reader})"
    if reader == "csv":
        path = fresh(workdir, ".csv")
        geometry = list(LASER_GEOMETRY_VALUES)
        geometry[field] = value
        stamps = [10**9 + 10**8 * i for i in range(3)]
        path.write_text(_scan_export(["field.ranges0"], stamps, {row: geometry}))
        read = lambda: io.read_topic_csv({"scan": path})  # noqa: E731
        mentions = [GEOMETRY_COLUMNS[field]]
    elif reader == "carmen":
        path = fresh(workdir, ".log")
        lines = []
        for i in range(3):
            tokens = carmen_line("ROBOTLASER1", 3, 10.0 + 0.1 * i)
            if i == row:
                tokens[2 + field] = value  # start, fov, resolution, max range
            lines.append(" ".join(tokens))
        path.write_text("\n".join(lines) + "\n")
        read = lambda: io.read_carmen(path)  # noqa: E731
        mentions = [f"line {row + 1}"]
    else:
        path = fresh(workdir, ".bag")
        frame = pd.DataFrame({"stamp": [1.0, 1.1, 1.2], "range_0000": [1.0, 1.0, 1.0]})
        frame.attrs.update(
            angle_min=-1.5, angle_increment=0.25, range_min=0.0, range_max=30.0
        )
        frame.attrs[sorted(frame.attrs)[field]] = float(value)
        io.write_bag({"scan": frame}, path)
        read = lambda: io.read_bag(path)  # noqa: E731
        mentions = [path.name]
    attempt(component, read, [ReaderError], mentions, must="error")


@given(
    fmt=st.sampled_from(["tum", "relations", "carmen"]),
    token=underscore_number,
    data=st.data(),
)
@cases(60)
def test_readers_refuse_underscore_literals(fmt, token, data, workdir):
    if fmt == "carmen":  # FLASER: count, ranges, 6 pose fields and the stamp
        tokens = carmen_line("FLASER", 3, 10.0)
        tokens[data.draw(st.integers(1, 3 + 8))] = token
        read, suffix = io.read_carmen, ".log"
    else:
        tokens = ["1.0", "2.0", *["0.0"] * 5, "1.0"]
        tokens[data.draw(st.integers(0, 7))] = token
        read = io.read_tum if fmt == "tum" else io.read_relations
        suffix = f".{fmt}"
    path = fresh(workdir, suffix)
    path.write_text(" ".join(tokens) + "\n")
    attempt(
        f"underscores ({fmt})",
        lambda: read(path),
        [ReaderError],
        [path.name],
        must="error",
    )


def _special_file(kind: str, folder: Path, suffix: str) -> Path:
    import os

    path = fresh(folder, suffix)
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "zero":
        path.symlink_to("/dev/zero")
    elif kind == "loop":
        path.symlink_to(path)
    else:
        path.mkdir()
    return path


SPECIAL_READERS = {
    ".tum": io.read_tum,
    ".relations": io.read_relations,
    ".log": io.read_carmen,
    ".bag": io.read_bag,
    ".csv": lambda p: io.read_topic_csv({"topic": p}),
    "recording.log": io.read_recording,
}


@given(
    kind=st.sampled_from(SPECIAL_FILES),
    suffix=st.sampled_from(sorted(SPECIAL_READERS)),
)
@cases(40)
def test_readers_on_special_files(kind, suffix, workdir):
    if kind == "folder" and suffix in (".bag", "recording.log"):
        return  # a folder may be a ROS 2 bag or a folder of CSVs
    path = _special_file(kind, workdir, suffix.removeprefix("recording"))
    attempt(
        f"special files ({kind})",
        lambda: SPECIAL_READERS[suffix](path),
        [ReaderError],
        [path.name],
        must="error",
    )


@given(section=st.sampled_from(["sync", "orientation"]), value=hostile_toml_value)
@cases(20)
def test_load_config_on_hostile_values(section, value, workdir):
    path = fresh(workdir, ".toml")
    path.write_text(f"[{section}]\ntolerance = {value}\n")
    attempt(
        "config (hostile TOML)",
        lambda: load_config(path),
        [ConfigError],
        [path.name],
        must="error",
    )
