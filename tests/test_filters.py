"""MedianSlopeFilter and the pure filters: thesis sections 4.1-4.2."""

import numpy as np
import pytest
import sklearn
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.exceptions import NotFittedError
from sklearn.linear_model import LinearRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from seq2seq_pose import MedianSlopeFilter
from seq2seq_pose.filters import (
    median_slope_filter,
    rolling_median,
    slope_filter,
)


# --------------------------------------------------------------------------
# reference implementations (slow, obvious)
# --------------------------------------------------------------------------
def _reference_median(y, w, causal=False):
    if causal:
        padded = np.r_[np.full(w - 1, y[0]), y]
        return np.array([np.median(padded[i : i + w]) for i in range(len(y))])
    h = (w - 1) // 2
    padded = np.pad(y, h, mode="edge")
    return np.array([np.median(padded[i : i + w]) for i in range(len(y))])


def _reference_slope(y, w, max_slope, mean="window", causal=False):
    n, h = len(y), (w - 1) // 2
    spike = np.r_[False, np.abs(np.diff(y)) > max_slope]
    out = y.copy()
    for i in np.flatnonzero(spike):
        lo, hi = (
            (max(i - w + 1, 0), i + 1) if causal else (max(i - h, 0), min(i + h + 1, n))
        )
        window, keep = y[lo:hi], ~spike[lo:hi]
        if mean == "inliers" and keep.any():
            window = window[keep]
        out[i] = window.mean()
    return out


@pytest.mark.parametrize("causal", [False, True])
@pytest.mark.parametrize("w", [1, 3, 7, 25])
def test_rolling_median_matches_reference(w, causal):
    y = np.random.default_rng(1).normal(size=60).cumsum()
    np.testing.assert_allclose(
        rolling_median(y, w, causal=causal), _reference_median(y, w, causal)
    )


@pytest.mark.parametrize("causal", [False, True])
@pytest.mark.parametrize("mean", ["window", "inliers"])
@pytest.mark.parametrize("w", [3, 9, 65])
def test_slope_filter_matches_reference(w, mean, causal):
    rng = np.random.default_rng(2)
    y = np.cumsum(rng.normal(0, 0.03, 120))
    y[rng.choice(120, 12, replace=False)] += rng.choice([-2.0, 2.0], 12)
    got = slope_filter(y, w, 0.1, mean=mean, causal=causal)
    np.testing.assert_allclose(
        got, _reference_slope(y, w, 0.1, mean, causal), atol=1e-12
    )


# --------------------------------------------------------------------------
# behaviour the thesis relies on
# --------------------------------------------------------------------------
def test_median_removes_spike_and_keeps_step():
    y = np.r_[np.zeros(20), np.ones(20)]
    y[7] = 5.0  # an isolated spike
    out = rolling_median(y, 5)
    np.testing.assert_array_equal(out, np.r_[np.zeros(20), np.ones(20)])


def test_median_edges_keep_a_ramp():
    # "nearest" padding keeps a ramp exact to the ends (zero padding would not).
    y = np.arange(30.0)
    np.testing.assert_array_equal(rolling_median(y, 25), y)


def test_slope_filter_replaces_a_spike_by_the_window_mean():
    y = np.zeros(11)
    y[5] = 2.0
    thesis = slope_filter(y, 5, 0.5)
    # i=5 (up) and i=6 (back down) are flagged; each takes its window's mean.
    expected = np.zeros(11)
    expected[5] = expected[6] = 2.0 / 5
    np.testing.assert_allclose(thesis, expected)
    np.testing.assert_allclose(
        slope_filter(y, 5, 0.5, mean="inliers"), np.zeros(11), atol=1e-15
    )


def test_slope_filter_truncates_windows_at_edges():
    y = np.array([0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    out = slope_filter(y, 7, 1.0)
    # i=1: window [0..4] (truncated) -> 3/5; i=2: window [0..5] -> 3/6.
    np.testing.assert_allclose(out[:3], [0.0, 0.6, 0.5])


def test_slope_filter_leaves_plausible_motion_alone():
    y = np.arange(100) * 0.09  # 0.9 m/s at 10 Hz, under max_slope=0.1
    np.testing.assert_array_equal(slope_filter(y, 65, 0.1), y)
    np.testing.assert_array_equal(slope_filter(y * 100, 65, None), y * 100)


def test_slope_filter_per_column_thresholds():
    y = np.zeros((9, 2))
    y[4] = [1.0, 1.0]
    out = slope_filter(y, 3, [0.5, 2.0], mean="inliers")
    np.testing.assert_array_equal(out[:, 0], 0.0)
    np.testing.assert_array_equal(out[:, 1], y[:, 1])


def test_thesis_pipeline_improves_spiky_positions():
    rng = np.random.default_rng(3)
    t = np.arange(2000) / 10.0
    truth = np.column_stack([np.sin(t / 10), np.cos(t / 13)]) * 3
    pred = truth + rng.normal(0, 0.05, truth.shape)
    spikes = rng.random(truth.shape) < 0.1
    pred[spikes] += rng.normal(0, 1.5, spikes.sum())
    stages = median_slope_filter(pred, return_stages=True)

    def err(p):
        return np.sqrt(np.mean((p - truth) ** 2))

    assert err(stages["median"]) < err(pred) / 3
    assert err(stages["filtered"]) <= err(stages["median"])


# --------------------------------------------------------------------------
# causal mode
# --------------------------------------------------------------------------
@pytest.mark.parametrize("mean", ["window", "inliers"])
def test_causal_outputs_do_not_depend_on_the_future(mean):
    rng = np.random.default_rng(4)
    y = np.cumsum(rng.normal(0, 0.05, 200))
    y[::17] += 1.0
    changed = y.copy()
    changed[120:] = rng.normal(0, 5, 80)
    kw = {"median_window": 15, "slope_window": 31, "slope_mean": mean}
    kw["causal"] = True
    a, b = median_slope_filter(y, **kw), median_slope_filter(changed, **kw)
    np.testing.assert_array_equal(a[:120], b[:120])
    # the centred filter does look ahead
    c, d = median_slope_filter(y), median_slope_filter(changed)
    assert not np.array_equal(c[:120], d[:120])


def test_causal_median_lags_half_a_window():
    y = np.arange(100.0)
    out = rolling_median(y, 25, causal=True)
    np.testing.assert_array_equal(out[24:], y[24:] - 12)


@pytest.mark.parametrize("causal", [False, True])
def test_even_windows_are_refused(causal):
    with pytest.raises(ValueError, match="window must be odd"):
        rolling_median(np.arange(5.0), 2, causal=causal)


# --------------------------------------------------------------------------
# angles
# --------------------------------------------------------------------------
def test_circular_median_across_180_has_no_jump():
    rng = np.random.default_rng(5)
    true = np.linspace(150.0, 210.0, 61)  # crosses +-180
    noisy = true + rng.normal(0, 2.0, 61)
    noisy[30] += 90.0  # a spike at the crossing
    wrapped = (noisy + 180) % 360 - 180
    out = rolling_median(wrapped, 7, angular="degrees")
    err = (out - true + 180) % 360 - 180
    assert np.abs(err).max() < 8
    assert np.all(out > -180) and np.all(out <= 180)
    # the linear median of the wrapped series breaks at the crossing
    lin_err = (rolling_median(wrapped, 7) - true + 180) % 360 - 180
    assert np.abs(lin_err).max() > 20


def test_circular_slope_uses_wrapped_differences():
    yaw = np.array([3.0, 3.1, -3.13, -3.05, -2.95])  # radians, crossing pi
    np.testing.assert_allclose(slope_filter(yaw, 3, 0.2, angular="radians"), yaw)
    assert not np.allclose(slope_filter(yaw, 3, 0.2), yaw)


def test_angular_per_column():
    y = np.column_stack([np.full(5, 179.0), np.full(5, 1.0)])
    y[2] = [-179.0, 1.0]
    out = median_slope_filter(
        y, median_window=3, slope_window=1, angular=["degrees", None]
    )
    np.testing.assert_allclose(out[:, 0], [179, 179, 179, 179, 179])
    with pytest.raises(ValueError, match="angular has 1 entries"):
        median_slope_filter(y, angular=["degrees"])


# --------------------------------------------------------------------------
# groups
# --------------------------------------------------------------------------
def test_groups_are_filtered_separately():
    rng = np.random.default_rng(6)
    a = np.cumsum(rng.normal(0, 0.05, 50))
    b = 10 + np.cumsum(rng.normal(0, 0.05, 40))
    y = np.r_[a, b]
    groups = np.r_[np.zeros(50), np.ones(40)]
    out = median_slope_filter(y, median_window=9, slope_window=15, groups=groups)
    np.testing.assert_array_equal(
        out,
        np.r_[
            median_slope_filter(a, median_window=9, slope_window=15),
            median_slope_filter(b, median_window=9, slope_window=15),
        ],
    )
    # without groups the 10 m jump between recordings is "filtered" away
    assert not np.array_equal(
        out, median_slope_filter(y, median_window=9, slope_window=15)
    )


def test_interleaved_groups_keep_row_order():
    y = np.array([0.0, 100.0, 0.0, 100.0, 5.0, 100.0, 0.0, 100.0])
    groups = np.array([0, 1, 0, 1, 0, 1, 0, 1])
    out = rolling_median(y, 3, groups=groups)
    np.testing.assert_array_equal(out, [0.0, 100.0, 0.0, 100.0, 0.0, 100.0, 0.0, 100.0])


def test_group_labels_of_any_type():
    y = np.array([0.0, 100.0, 0.0, 100.0, 5.0, 100.0])
    expected = rolling_median(y, 3, groups=[0, 1, 0, 1, 0, 1])
    mixed = rolling_median(y, 3, groups=[0, "b", 0, "b", 0, "b"])
    strings = rolling_median(y, 3, groups=np.array(["a", "b"] * 3))
    np.testing.assert_array_equal(mixed, expected)
    np.testing.assert_array_equal(strings, expected)


@pytest.mark.parametrize(
    "groups", [[0.0, np.nan, np.nan, 1.0], [0, "a", None, "a"]], ids=["nan", "none"]
)
def test_missing_group_labels_are_an_error(groups):
    with pytest.raises(ValueError, match=r"groups has \d missing label.*rows \[\d"):
        median_slope_filter(np.arange(4.0), median_window=3, groups=groups)


@pytest.mark.parametrize("causal", [False, True])
@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_window_longer_than_the_signal_gives_the_unclamped_result(n, causal):
    """The window is clamped to 2n - 1 samples: compare with scipy's own
    result for windows that are still cheap to run unclamped."""
    from scipy import ndimage

    y = np.random.default_rng(n).integers(-3, 4, (n, 2)).astype(float)
    for w in (2 * n - 1, 2 * n + 1, 4 * n + 3, 101):
        origin = (w - 1) // 2 if causal else 0
        reference = np.column_stack(
            [
                ndimage.median_filter(y[:, j], size=w, mode="nearest", origin=origin)
                for j in range(2)
            ]
        )
        got = rolling_median(y, w, causal=causal)
        np.testing.assert_array_equal(got, reference)


def test_huge_windows_on_a_short_signal_are_cheap():
    # unclamped, scipy would pad to 1e9 + 3 samples (7.45 GiB)
    y = [1.0, 2.0, 9.0]
    huge = MedianSlopeFilter(median_window=10**9 + 1, slope_window=10**9 + 1)
    small = MedianSlopeFilter(median_window=5, slope_window=5)
    np.testing.assert_array_equal(huge.filter(y), small.filter(y))


# --------------------------------------------------------------------------
# input validation
# --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"median_window": 0}, "median_window must be an int >= 1"),
        ({"median_window": 4}, "median_window must be odd"),
        ({"slope_window": 2.5}, "slope_window must be an int"),
        ({"slope_window": True}, "slope_window must be an int"),
        ({"max_slope": 0.0}, "max_slope must be > 0"),
        ({"max_slope": [0.1, 0.1, 0.1]}, "one value per column"),
        ({"slope_mean": "median"}, "slope_mean must be"),
        ({"angular": "grad"}, "angular must be None"),
        ({"groups": np.zeros(3)}, r"groups must have shape \(10,\)"),
    ],
)
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        median_slope_filter(np.zeros((10, 2)), **kwargs)


@pytest.mark.parametrize(
    "y, match",
    [(np.zeros((2, 2, 2)), "1D .* or 2D"), (np.array([0.0, np.nan]), "non-finite")],
)
def test_bad_signals(y, match):
    with pytest.raises(ValueError, match=match):
        rolling_median(y, 3)


def test_short_and_constant_signals():
    assert rolling_median([1.0], 25).tolist() == [1.0]
    assert slope_filter([1.0], 65).tolist() == [1.0]
    assert median_slope_filter(np.ones(3)).tolist() == [1.0, 1.0, 1.0]


# --------------------------------------------------------------------------
# the meta-estimator
# --------------------------------------------------------------------------
@pytest.fixture
def series():
    rng = np.random.default_rng(7)
    t = np.arange(300) / 10.0
    X = np.column_stack([t, np.sin(t)])
    y = 0.1 * t + np.sin(t) + rng.normal(0, 0.02, t.size)
    return X, y


def test_predict_stages(series):
    X, y = series
    model = MedianSlopeFilter(LinearRegression(), median_window=5, slope_window=9).fit(
        X, y
    )
    stages = model.predict_stages(X)
    raw = model.estimator_.predict(X)
    np.testing.assert_array_equal(stages["raw"], raw)
    np.testing.assert_array_equal(stages["median"], rolling_median(raw, 5))
    np.testing.assert_array_equal(stages["filtered"], model.filter(raw))
    np.testing.assert_array_equal(model.predict(X), stages["filtered"])


def test_multi_output_is_filtered_per_column(series):
    X, y = series
    Y = np.column_stack([y, -y])
    model = MedianSlopeFilter(LinearRegression(), median_window=5).fit(X, Y)
    pred = model.predict(X)
    assert pred.shape == (300, 2)
    np.testing.assert_allclose(pred[:, 0], -pred[:, 1])


def test_filter_needs_no_fit_and_estimator_none_cannot_fit(series):
    X, y = series
    f = MedianSlopeFilter(median_window=3, slope_window=1)
    assert f.filter([0.0, 9.0, 0.0, 0.0]).tolist() == [0.0, 0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="estimator=None"):
        f.fit(X, y)
    with pytest.raises(NotFittedError):
        MedianSlopeFilter(LinearRegression()).predict(X)


def test_parameter_errors_are_raised_in_fit_and_filter(series):
    X, y = series
    with pytest.raises(ValueError, match="'median_window' .* must be an odd int"):
        MedianSlopeFilter(LinearRegression(), median_window=4).fit(X, y)
    with pytest.raises(ValueError, match="'slope_window' .* must be an odd int"):
        MedianSlopeFilter(slope_window=2, causal=True).filter(y)
    with pytest.raises(ValueError, match="slope_mean"):
        MedianSlopeFilter(slope_mean="mode").filter(y)
    with pytest.raises(ValueError, match="'median_window' .* got True"):
        MedianSlopeFilter(median_window=True).filter(y)  # not read as 1


def test_clone_keeps_parameters():
    model = MedianSlopeFilter(LinearRegression(), median_window=15, angular="degrees")
    params = clone(model).get_params()
    assert params["median_window"] == 15 and params["angular"] == "degrees"
    assert isinstance(params["estimator"], LinearRegression)


def test_tags_follow_the_inner_estimator():
    tags = MedianSlopeFilter(HistGradientBoostingRegressor()).__sklearn_tags__()
    assert tags.input_tags.allow_nan
    assert (
        not MedianSlopeFilter(LinearRegression())
        .__sklearn_tags__()
        .input_tags.allow_nan
    )
    assert (
        MedianSlopeFilter(LinearRegression())
        .__sklearn_tags__()
        .target_tags.multi_output
    )


class _GroupsRegressor(RegressorMixin, BaseEstimator):
    """Predicts its first feature; records the groups it was given."""

    def fit(self, X, y, groups=None):
        self.fit_groups_ = groups
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def predict(self, X, groups=None):
        self.predict_groups_ = groups
        return np.asarray(X, dtype=float)[:, 0]


def _two_recordings():
    # two recordings, each a slow ramp; the second starts 50 m away
    X = np.r_[np.arange(20.0) * 0.01, 50 + np.arange(20.0) * 0.01][:, None]
    return X, X[:, 0], np.repeat([0, 1], 20)


def test_groups_without_routing():
    X, y, groups = _two_recordings()
    model = MedianSlopeFilter(_GroupsRegressor(), median_window=5, slope_window=7)
    model.fit(X, y, groups=groups)
    assert model.estimator_.fit_groups_ is groups
    pred = model.predict(X, groups=groups)
    # the inner predict names `groups`, so it gets them
    assert model.estimator_.predict_groups_ is groups
    np.testing.assert_allclose(pred, y)
    # without groups the windows cross the boundary and smear the jump
    assert not np.allclose(model.predict(X), y)


def test_groups_with_metadata_routing():
    X, y, groups = _two_recordings()
    with sklearn.config_context(enable_metadata_routing=True):
        inner = _GroupsRegressor().set_fit_request(groups=True)
        inner.set_predict_request(groups=False)
        step = MedianSlopeFilter(inner, median_window=5, slope_window=7)
        pipe = make_pipeline(StandardScaler(), step.set_predict_request(groups=True))
        pipe.fit(X, y, groups=groups)
        fitted = pipe[-1].estimator_
        np.testing.assert_array_equal(fitted.fit_groups_, groups)
        pred = pipe.predict(X, groups=groups)
        assert fitted.predict_groups_ is None  # predict_request(groups=False)
        np.testing.assert_allclose(pred, StandardScaler().fit_transform(X)[:, 0])

        unrequested = make_pipeline(
            MedianSlopeFilter(LinearRegression(), median_window=5)
        ).fit(X, y)
        with pytest.raises(sklearn.exceptions.UnsetMetadataPassedError, match="groups"):
            unrequested.predict(X, groups=groups)


def test_routing_metadata_request():
    with sklearn.config_context(enable_metadata_routing=True):
        model = MedianSlopeFilter(LinearRegression()).set_predict_request(groups=True)
        routing = model.get_metadata_routing()
        assert routing.consumes("predict", ["groups"]) == {"groups"}
        assert routing.consumes("fit", ["groups"]) == set()
