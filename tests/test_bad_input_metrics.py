"""The bad-input suite on the metrics and the scorers.

What every case must do is in ``bad_input.py``; the regressions the
suite found here are at the end, named by the behaviour they guard.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from bad_input import (
    assert_finite,
    attempt,
    cases,
)
from hypothesis import given
from hypothesis import strategies as st
from strategies import (
    finite_array,
    junk_name,
    mostly,
)

from seq2seq_pose import (
    metrics,
)

pytestmark = pytest.mark.usefixtures("bad_input_counts")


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
# regressions: minimal reproductions of the bugs the bad-input suite found
# --------------------------------------------------------------------------
@pytest.mark.parametrize("tolerance", ["0.1", None], ids=["str", "None"])
def test_relation_error_tolerance(tolerance):
    rel = [[0.0, 1.0, 1.0, 0.0, 0.0]]
    with pytest.raises(ValueError, match="tolerance"):
        metrics.relation_error(
            [0.0, 1.0], [[0, 0, 0], [1, 0, 0]], rel, tolerance=tolerance
        )
