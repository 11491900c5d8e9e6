"""The bad-input suite on MedianSlopeFilter.filter.

What every case must do is in ``bad_input.py``; the regressions the
suite found here are at the end, named by the behaviour they guard.
"""

from __future__ import annotations

import subprocess
import sys
from numbers import Integral, Real
from pathlib import Path

import numpy as np
import pytest
from bad_input import (
    assert_finite,
    attempt,
    cases,
)
from hypothesis import given
from hypothesis import strategies as st
from sklearn.utils._param_validation import InvalidParameterError
from strategies import (
    finite_array,
    mostly,
    rarely,
)

from seq2seq_pose import (
    MedianSlopeFilter,
)

pytestmark = pytest.mark.usefixtures("bad_input_counts")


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
# regressions: minimal reproductions of the bugs the bad-input suite found
# --------------------------------------------------------------------------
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
