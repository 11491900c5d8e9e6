"""The bad-input suite on the networks and MedianSlopeFilter.fit around them:
parameters, rows and tokens (tiny networks: 1-4 units, one epoch, a few rows, so
that a fit takes milliseconds).

What every case must do is in ``bad_input.py``; the regressions the
suite found here are at the end, named by the behaviour they guard.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
import torch
from bad_input import (
    assert_finite,
    attempt,
    cases,
    rows_and_yaw,
)
from hypothesis import given
from hypothesis import strategies as st
from sklearn.exceptions import DataConversionWarning
from sklearn.utils._param_validation import InvalidParameterError
from strategies import (
    estimator_params,
    mostly,
    token_ids,
)

from seq2seq_pose import (
    ConfigError,
    MedianSlopeFilter,
    RecordingError,
)

pytestmark = pytest.mark.usefixtures("bad_input_counts")


# --------------------------------------------------------------------------
# the networks and the models: parameters and inputs
# --------------------------------------------------------------------------
# Tiny networks (2-4 units, 1 epoch, 4-30 rows): a fit takes milliseconds.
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


# --------------------------------------------------------------------------
# MedianSlopeFilter.fit and predict around a network or a regressor
# --------------------------------------------------------------------------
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


# --------------------------------------------------------------------------
# regressions: minimal reproductions of the bugs the bad-input suite found
# --------------------------------------------------------------------------
# -- the networks and the models ---------------------------------------------
TINY_LSTM = {"hidden_sizes": (2,), "max_epochs": 1, "random_state": 0}
TINY_S2S = {"embedding_dim": 2, "hidden_size": 2, "max_epochs": 1, "random_state": 0}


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
        model, data = LSTMOrientationRegressor(**TINY_LSTM), rows_and_yaw()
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
        model.fit(*rows_and_yaw())


def test_validation_callback_without_validation_set():
    from skorch.callbacks import EarlyStopping

    from seq2seq_pose import LSTMOrientationRegressor

    model = LSTMOrientationRegressor(callbacks=[EarlyStopping()], **TINY_LSTM)
    with pytest.raises(ConfigError, match="validation_fraction=None"):
        model.fit(*rows_and_yaw())
    model.set_params(validation_fraction=0.25).fit(*rows_and_yaw())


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
        model, data = LSTMOrientationRegressor(**TINY_LSTM), rows_and_yaw()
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
        model.fit(*rows_and_yaw())


def test_diverged_training_and_overflowing_outputs():
    from seq2seq_pose import LSTMOrientationRegressor

    X, y = rows_and_yaw()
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

    X, y = rows_and_yaw()
    model = LSTMOrientationRegressor(scale_target=scale_target, **TINY_LSTM)
    with pytest.raises(ValueError, match=r"y \(yaw in degrees\) holds values too"):
        model.fit(X, y * 1e300 if scale_target else y * 1e38)


@pytest.mark.parametrize("label", [None, np.nan], ids=["None", "NaN"])
def test_lstm_missing_group_labels(label):
    from seq2seq_pose import LSTMOrientationRegressor

    X, y = rows_and_yaw()
    groups = [0] * 6 + [label] + [1] * 5
    with pytest.raises(RecordingError, match=r"groups has 1 missing label.*\[6\]"):
        LSTMOrientationRegressor(**TINY_LSTM).fit(X, y, groups=groups)


def test_lstm_text_rows():
    from seq2seq_pose import LSTMOrientationRegressor

    X, y = rows_and_yaw()
    frame = pd.DataFrame(X, columns=["a", "b", "c"]).astype({"b": object})
    frame.loc[4, "b"] = "far"
    with pytest.raises(RecordingError, match="X holds.*'far' in column 'b', row 4"):
        LSTMOrientationRegressor(**TINY_LSTM).fit(frame, y)
    words = y.astype(object)
    words[2] = "north"
    with pytest.raises(RecordingError, match="y holds.*'north'"):
        LSTMOrientationRegressor(**TINY_LSTM).fit(X, words)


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
