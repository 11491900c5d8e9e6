"""The bad-input suite on MecanumOdometry.

What every case must do is in ``bad_input.py``.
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
from sklearn.utils._param_validation import InvalidParameterError
from strategies import (
    FATAL_STAMPS,
    mostly,
    rarely,
    special,
)

from seq2seq_pose import (
    MecanumOdometry,
    RecordingError,
)

pytestmark = pytest.mark.usefixtures("bad_input_counts")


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
