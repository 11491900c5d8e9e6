"""MedianSlopeFilter: the post-processing of the thesis (sections 4.1-4.2).

The networks' predictions are noisy in time: jitter on the orientation and
spikes on the position. The thesis smooths them, per output column and in time
order, with

1. a **median filter** (window 15 for yaw, 25 for x and y), then
2. a **slope filter** (window 65, threshold 0.1 m): where the discrete
   difference between consecutive points exceeds the largest displacement the
   robot can make in one step (1 m/s at 10 Hz), the point is replaced by the
   mean of a moving window around it.

The pure functions :func:`rolling_median`, :func:`slope_filter` and
:func:`median_slope_filter` do the work on arrays (vectorized: one
``scipy.ndimage`` call per column and a few cumulative sums per sequence,
no loop over points); :class:`MedianSlopeFilter` wraps a regressor and filters its
predictions.

Definitions (the thesis states them in words; these are the exact rules)
-----------------------------------------------------------------------
Median
    Centred window of ``w`` (odd) samples, ``median(y[i-h .. i+h])`` with
    ``h = (w - 1) // 2``. Edges are padded with the first / last sample
    (``scipy.ndimage.median_filter(mode="nearest")``), which keeps a ramp
    exact up to the ends (zero padding, as ``scipy.signal.medfilt`` does, would
    pull the ends towards 0; the thesis does not say which it used).
Slope
    A point ``i > 0`` is a *spike* when ``|y[i] - y[i-1]| > max_slope``; the
    first point never is. Flags are computed on the input of the stage (the
    median output), all at once, not sequentially. Each spike is replaced by
    the mean of the window of ``slope_window`` samples centred at ``i``,
    truncated at the ends of the sequence (mean of the samples that exist).
    ``slope_mean="window"`` (thesis) averages every sample of that window, the
    spikes included; ``slope_mean="inliers"`` averages only its non-spike
    samples (more robust: a spike no longer pulls its own replacement; falls
    back to the whole window where every sample is a spike). A single-sample
    spike flags two points, the spike and the sample after it (the way back),
    so both are replaced.
Causal mode
    ``causal=True`` uses trailing windows ``y[i-w+1 .. i]`` (padded with the
    first sample at the start), so no output depends on a later sample. The
    price is a delay: on a trend the trailing median lags ``(w - 1) / 2``
    samples (1.2 s for ``w=25`` at 10 Hz), and so does the trailing mean that
    replaces a spike. Window lengths stay odd, as in centred mode.
Angles
    ``angular="degrees"`` / ``"radians"`` (or one entry per column) makes the
    filters circular: each column is unwrapped (``numpy.unwrap``: consecutive
    differences taken wrapped) before filtering and wrapped into (-180, 180]
    (or (-pi, pi]) after, so a sequence crossing +-180 deg is filtered
    without the jump the thesis saw (section 4.3), and its slope differences
    are the wrapped ones. On the unwrapped (continuous) series the linear
    median is the circular median as long as a window's values span less
    than half a turn; a wider window still yields one of its own angles.
Groups
    With ``groups``, each group's rows (in their order) are filtered as one
    sequence, so no window crosses a recording boundary. Labels may be of
    any hashable type (mixed ones too); a missing label (NaN, None) is an
    error, as such a row belongs to no recording.
"""

from __future__ import annotations

import inspect
from numbers import Integral, Real

import numpy as np
from scipy import ndimage
from sklearn import get_config
from sklearn.base import (
    BaseEstimator,
    MetaEstimatorMixin,
    RegressorMixin,
    _fit_context,
    clone,
)
from sklearn.exceptions import NotFittedError
from sklearn.utils._param_validation import (
    HasMethods,
    Interval,
    InvalidParameterError,
    StrOptions,
)
from sklearn.utils._tags import get_tags
from sklearn.utils.metadata_routing import (
    MetadataRouter,
    MethodMapping,
    process_routing,
)
from sklearn.utils.validation import check_is_fitted

from .._angles import wrap_angle
from .._structure import row_context
from ..recording import group_codes

_PERIODS = {None: np.nan, "radians": 2 * np.pi, "degrees": 360.0}


# --------------------------------------------------------------------------
# input checks shared by the pure functions
# --------------------------------------------------------------------------
def _as_signal(y, name: str = "y") -> tuple[np.ndarray, bool]:
    """``y`` as a float64 2D (n_samples, n_columns) array, and whether it was 1D."""
    arr = np.asarray(y, dtype=np.float64)
    if arr.ndim not in (1, 2) or arr.shape[0] == 0:
        raise ValueError(
            f"{name} must be 1D (n_samples,) or 2D (n_samples, n_columns) with at "
            f"least one sample, got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        rows = np.unique(np.nonzero(bad)[0])[:5].tolist()
        raise ValueError(
            f"{name} has {int(bad.sum())} non-finite value(s) (rows {rows}); "
            "the filters need finite values"
        )
    return (arr[:, None], True) if arr.ndim == 1 else (arr, False)


def _check_window(window, name: str) -> int:
    if isinstance(window, bool) or not isinstance(window, Integral) or window < 1:
        raise ValueError(f"{name} must be an int >= 1, got {window!r}")
    if window % 2 == 0:
        # Centred windows need a middle; odd in causal mode too, so that one
        # window length means the same median (no "upper median" of two).
        raise ValueError(f"{name} must be odd, got {window}")
    return int(window)


def _periods(angular, n_columns: int) -> np.ndarray:
    """Period per column (NaN for linear columns) from ``angular``."""
    if angular is None or isinstance(angular, str):
        if angular not in _PERIODS:
            raise ValueError(
                "angular must be None, 'radians', 'degrees' or one of those per "
                f"column, got {angular!r}"
            )
        return np.full(n_columns, _PERIODS[angular])
    angular = list(angular)
    if len(angular) != n_columns:
        raise ValueError(
            f"angular has {len(angular)} entries but the signal has {n_columns} "
            "column(s); give one of None, 'radians', 'degrees' per column"
        )
    bad = [a for a in angular if a not in _PERIODS]
    if bad:
        raise ValueError(
            f"angular entries must be None, 'radians' or 'degrees', got {bad}"
        )
    return np.array([_PERIODS[a] for a in angular])


def _max_slopes(max_slope, n_columns: int) -> np.ndarray:
    """Threshold per column (inf disables) from ``max_slope``."""
    if max_slope is None:
        return np.full(n_columns, np.inf)
    slopes = np.asarray(max_slope, dtype=np.float64)
    if slopes.ndim == 0:
        slopes = np.full(n_columns, float(slopes))
    if slopes.shape != (n_columns,):
        raise ValueError(
            f"max_slope must be a float or one value per column ({n_columns}), "
            f"got shape {slopes.shape}"
        )
    if np.any(np.isnan(slopes) | (slopes <= 0)):
        raise ValueError(f"max_slope must be > 0 (or None), got {max_slope!r}")
    return slopes


def _per_group(func, y: np.ndarray, groups: np.ndarray | None) -> np.ndarray:
    """Apply ``func`` to each group's rows as one sequence (all rows if None);
    ``groups`` are the codes of :func:`~seq2seq_pose.recording.group_codes`."""
    if groups is None:
        return func(y)
    out = None
    for g in range(int(groups.max()) + 1):
        rows = np.flatnonzero(groups == g)
        part = func(y[rows])
        if out is None:
            out = np.empty((len(y),) + part.shape[1:], dtype=part.dtype)
        out[rows] = part
    return out


def _unwrap(y: np.ndarray, periods: np.ndarray) -> np.ndarray:
    """Unwrap the circular columns of ``y`` (a copy when any is circular)."""
    circular = np.flatnonzero(~np.isnan(periods))
    if circular.size == 0:
        return y
    y = y.copy()
    for j in circular:
        y[:, j] = np.unwrap(y[:, j], period=periods[j])
    return y


def _wrap(y: np.ndarray, periods: np.ndarray) -> np.ndarray:
    for j in np.flatnonzero(~np.isnan(periods)):
        y[:, j] = wrap_angle(y[:, j], degrees=periods[j] == 360.0)
    return y


# --------------------------------------------------------------------------
# the two stages, on one sequence (n_samples, n_columns)
# --------------------------------------------------------------------------
def _median(y: np.ndarray, window: int, causal: bool) -> np.ndarray:
    # With edge padding, a window longer than 2n - 1 samples gives the result
    # of 2n - 1 (each extra pair adds one copy of each end sample, which moves
    # no median; trailing windows: every output is already y[0]), so memory
    # stays O(n) whatever the window.
    window = min(window, 2 * len(y) - 1)
    if window == 1:
        return y.copy()
    # ndimage's origin shifts the window left: (w - 1) // 2 makes it trailing.
    # One 1D call per column is ~10x faster than one (w, 1) call on the 2D array.
    origin = (window - 1) // 2 if causal else 0
    out = np.empty_like(y)
    for j in range(y.shape[1]):
        out[:, j] = ndimage.median_filter(
            y[:, j], size=window, mode="nearest", origin=origin
        )
    return out


def _window_sums(values: np.ndarray, window: int, causal: bool) -> np.ndarray:
    """Sum of ``values`` over each row's window, truncated at the ends."""
    n = len(values)
    csum = np.zeros((n + 1, values.shape[1]))
    np.cumsum(values, axis=0, out=csum[1:])
    i = np.arange(n)
    if causal:
        lo, hi = np.maximum(i - window + 1, 0), i + 1
    else:
        half = (window - 1) // 2
        lo, hi = np.maximum(i - half, 0), np.minimum(i + half + 1, n)
    return csum[hi] - csum[lo]


def _slope(
    y: np.ndarray, window: int, slopes: np.ndarray, mean: str, causal: bool
) -> np.ndarray:
    if window == 1 or np.all(np.isinf(slopes)) or len(y) < 2:
        return y.copy()
    spike = np.zeros(y.shape, dtype=bool)
    spike[1:] = np.abs(np.diff(y, axis=0)) > slopes
    if not spike.any():
        return y.copy()
    # Window means from cumulative sums (O(n) whatever the window), relative to
    # the first sample so the sums stay small; y[0] keeps the causal mode causal
    # even in the last bit (a global mean would mix the future into rounding).
    offset = y[0]
    centred = y - offset
    ones = np.ones_like(y)
    window_mean = _window_sums(centred, window, causal) / _window_sums(
        ones, window, causal
    )
    if mean == "inliers":
        keep = ~spike
        count = _window_sums(keep.astype(np.float64), window, causal)
        total = _window_sums(np.where(keep, centred, 0.0), window, causal)
        with np.errstate(invalid="ignore", divide="ignore"):
            inlier_mean = total / count
        window_mean = np.where(count > 0, inlier_mean, window_mean)
    return np.where(spike, window_mean + offset, y)


# --------------------------------------------------------------------------
# public pure functions
# --------------------------------------------------------------------------
def rolling_median(
    y,
    window: int = 25,
    *,
    causal: bool = False,
    angular=None,
    groups=None,
) -> np.ndarray:
    """Median filter along the rows (time) of each column of ``y``.

    Parameters
    ----------
    y : array-like of shape (n_samples,) or (n_samples, n_columns)
        Finite values, rows in time order.
    window : int, default=25
        Window length in samples, odd; 1 returns a copy.
    causal : bool, default=False
        Trailing windows (past samples only) instead of centred ones.
    angular : None, "radians", "degrees" or sequence of those, default=None
        Circular columns, filtered unwrapped and returned wrapped.
    groups : array-like of shape (n_samples,), default=None
        Rows of each group are filtered as a separate sequence.

    Returns
    -------
    ndarray of the shape of ``y``, float64.

    Examples
    --------
    >>> rolling_median([0.0, 0.0, 9.0, 0.0, 0.0, 1.0, 1.0, 1.0], window=3).tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    >>> rolling_median([170.0, 179.0, -178.0, -170.0], 3, angular="degrees").tolist()
    [170.0, 179.0, -178.0, -170.0]
    """
    arr, flat = _as_signal(y)
    window = _check_window(window, "window")
    periods = _periods(angular, arr.shape[1])
    groups = group_codes(groups, len(arr))
    out = _per_group(
        lambda s: _wrap(_median(_unwrap(s, periods), window, causal), periods),
        arr,
        groups,
    )
    return out[:, 0] if flat else out


def slope_filter(
    y,
    window: int = 65,
    max_slope=0.1,
    *,
    mean: str = "window",
    causal: bool = False,
    angular=None,
    groups=None,
) -> np.ndarray:
    """Replace the points after a step larger than ``max_slope`` by a window mean.

    Parameters
    ----------
    y : array-like of shape (n_samples,) or (n_samples, n_columns)
        Finite values, rows in time order.
    window : int, default=65
        Length (odd) of the window whose mean replaces a spike, truncated at
        the ends; 1 returns a copy.
    max_slope : float, array-like of shape (n_columns,) or None, default=0.1
        Largest plausible difference between consecutive samples, in the unit
        of the column (the thesis: 0.1 m, 1 m/s at 10 Hz); None disables.
    mean : {"window", "inliers"}, default="window"
        Average the whole window (thesis) or only its non-spike samples.
    causal : bool, default=False
        Trailing windows (past samples only) instead of centred ones.
    angular : None, "radians", "degrees" or sequence of those, default=None
        Circular columns: wrapped differences, result wrapped.
    groups : array-like of shape (n_samples,), default=None
        Rows of each group are filtered as a separate sequence.

    Returns
    -------
    ndarray of the shape of ``y``, float64.

    Examples
    --------
    >>> y = [0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
    >>> slope_filter(y, window=5, max_slope=0.5, mean="inliers").tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    >>> slope_filter(y, window=5, max_slope=0.5).tolist()  # the thesis' mean
    [0.0, 0.0, 0.0, 0.6, 0.6, 0.0, 0.0]
    """
    arr, flat = _as_signal(y)
    window = _check_window(window, "window")
    if mean not in ("window", "inliers"):
        raise ValueError(f"mean must be 'window' or 'inliers', got {mean!r}")
    slopes = _max_slopes(max_slope, arr.shape[1])
    periods = _periods(angular, arr.shape[1])
    groups = group_codes(groups, len(arr))
    out = _per_group(
        lambda s: _wrap(
            _slope(_unwrap(s, periods), window, slopes, mean, causal), periods
        ),
        arr,
        groups,
    )
    return out[:, 0] if flat else out


def median_slope_filter(
    y,
    *,
    median_window: int = 25,
    slope_window: int = 65,
    max_slope=0.1,
    slope_mean: str = "window",
    angular=None,
    causal: bool = False,
    groups=None,
    return_stages: bool = False,
):
    """The thesis post-processing: :func:`rolling_median` then :func:`slope_filter`.

    Parameters
    ----------
    y : array-like of shape (n_samples,) or (n_samples, n_columns)
        Finite values, rows in time order.
    median_window, slope_window : int, default=25, 65
        Window lengths (odd); 1 disables a stage.
    max_slope : float, array-like of shape (n_columns,) or None, default=0.1
        Spike threshold per step; None disables the slope stage.
    slope_mean : {"window", "inliers"}, default="window"
        See :func:`slope_filter`.
    angular : None, "radians", "degrees" or sequence of those, default=None
        Circular columns.
    causal : bool, default=False
        Trailing windows only.
    groups : array-like of shape (n_samples,), default=None
        Rows of each group are filtered as a separate sequence.
    return_stages : bool, default=False
        Return ``{"median": ..., "filtered": ...}`` instead of the result.

    Returns
    -------
    ndarray of the shape of ``y``, or a dict of two of them.

    Examples
    --------
    >>> y = [0.0, 0.1, 0.2, 5.0, 0.4, 0.5, 0.6]
    >>> median_slope_filter(y, median_window=3, slope_window=3).round(2).tolist()
    [0.0, 0.1, 0.2, 0.4, 0.5, 0.5, 0.6]
    """
    arr, flat = _as_signal(y)
    median_window = _check_window(median_window, "median_window")
    slope_window = _check_window(slope_window, "slope_window")
    if slope_mean not in ("window", "inliers"):
        raise ValueError(
            f"slope_mean must be 'window' or 'inliers', got {slope_mean!r}"
        )
    slopes = _max_slopes(max_slope, arr.shape[1])
    periods = _periods(angular, arr.shape[1])
    groups = group_codes(groups, len(arr))

    def stages(s):
        med = _wrap(_median(_unwrap(s, periods), median_window, causal), periods)
        filt = _slope(_unwrap(med, periods), slope_window, slopes, slope_mean, causal)
        return np.hstack([med, _wrap(filt, periods)])

    both = _per_group(stages, arr, groups)
    med, filt = np.split(both, 2, axis=1)
    if flat:
        med, filt = med[:, 0], filt[:, 0]
    return {"median": med, "filtered": filt} if return_stages else filt


# --------------------------------------------------------------------------
# the meta-estimator
# --------------------------------------------------------------------------
def _accepts(method, name: str) -> bool:
    """Whether ``method``'s signature names the parameter ``name``."""
    try:
        return name in inspect.signature(method).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return False


class MedianSlopeFilter(MetaEstimatorMixin, RegressorMixin, BaseEstimator):
    """Fit a regressor, then median- and slope-filter its predictions in time.

    The post-processing of the thesis (sections 4.1-4.2) as a meta-estimator:
    ``fit`` fits a clone of ``estimator``; ``predict`` filters the clone's
    predictions per output column, rows taken in time order. The exact rules
    (edges, spikes, angles, causal windows) are in the module docstring of
    ``seq2seq_pose.filters._median_slope``; :meth:`filter` applies them to any array.

    Parameters
    ----------
    estimator : regressor or None, default=None
        The regressor whose predictions are filtered (cloned in ``fit``).
        None leaves only :meth:`filter` usable: ``fit`` then raises.
    median_window : int, default=25
        Median window in samples: 25 for x, y and 15 for yaw in the thesis.
        Odd; 1 disables the median.
    slope_window : int, default=65
        Window (odd) whose mean replaces a spike, truncated at the ends; 1
        disables the slope stage.
    max_slope : float, array-like of shape (n_outputs,) or None, default=0.1
        Largest plausible change between consecutive predictions, in the unit
        of the output (thesis: 0.1 m at 1 m/s and 10 Hz). None disables.
    slope_mean : {"window", "inliers"}, default="window"
        Replace a spike by the mean of its whole window (thesis wording) or of
        the window's non-spike samples (robust to the spike itself).
    angular : None, "radians", "degrees" or list of those, default=None
        Output columns that are angles: filtered on the circle (unwrapped,
        wrapped back), which removes the +-180 deg jump. None: thesis.
    causal : bool, default=False
        Trailing windows, for online use: no output depends on a later row;
        the median then lags ``(median_window - 1) / 2`` rows on a trend.
        False: centred windows, offline, as in the thesis.

    Attributes
    ----------
    estimator_ : estimator
        The fitted clone of ``estimator``.
    n_features_in_ : int
        Number of features seen by ``estimator_`` in ``fit``.
    feature_names_in_ : ndarray of str
        Names of those features, when ``X`` had string column names.

    See Also
    --------
    median_slope_filter : the same filter as a function.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import LinearRegression
    >>> t = np.arange(200.0)[:, None]
    >>> y = 0.05 * t[:, 0]
    >>> model = MedianSlopeFilter(LinearRegression(), median_window=5).fit(t, y)
    >>> spiky = np.r_[y[:50], 9.0, y[51:]]
    >>> float(model.filter(spiky)[50].round(2))
    2.5
    >>> sorted(model.predict_stages(t))
    ['filtered', 'median', 'raw']
    """

    _parameter_constraints: dict = {
        "estimator": [HasMethods(["fit", "predict"]), None],
        "median_window": [Interval(Integral, 1, None, closed="left")],
        "slope_window": [Interval(Integral, 1, None, closed="left")],
        "max_slope": [Interval(Real, 0, None, closed="neither"), "array-like", None],
        "slope_mean": [StrOptions({"window", "inliers"})],
        "angular": [None, StrOptions({"radians", "degrees"}), list, tuple],
        "causal": ["boolean"],
    }

    def __init__(
        self,
        estimator=None,
        *,
        median_window=25,
        slope_window=65,
        max_slope=0.1,
        slope_mean="window",
        angular=None,
        causal=False,
    ):
        self.estimator = estimator
        self.median_window = median_window
        self.slope_window = slope_window
        self.max_slope = max_slope
        self.slope_mean = slope_mean
        self.angular = angular
        self.causal = causal

    # -- parameters ---------------------------------------------------------
    def _check_windows(self) -> None:
        for name in ("median_window", "slope_window"):
            window = getattr(self, name)
            if isinstance(window, bool) or window % 2 == 0:
                raise InvalidParameterError(
                    f"The {name!r} parameter of {type(self).__name__} must be an "
                    f"odd int >= 1, got {getattr(self, name)}"
                )

    # -- fitting ------------------------------------------------------------
    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y, **fit_params):
        """Fit a clone of ``estimator`` on ``X, y``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs, passed unchanged to the estimator.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.
        **fit_params : dict
            Without metadata routing: passed to ``estimator.fit``. With
            ``sklearn.set_config(enable_metadata_routing=True)``: routed to it
            as it requests (e.g. ``set_fit_request(groups=True)``).

        Returns
        -------
        self : MedianSlopeFilter
        """
        self._check_windows()
        if self.estimator is None:
            raise InvalidParameterError(
                f"{type(self).__name__}(estimator=None) can only filter arrays "
                "(call .filter(y)); fit needs an estimator with fit and predict"
            )
        if isinstance(self.estimator, type):  # has fit and predict, cannot clone
            raise InvalidParameterError(
                f"The 'estimator' parameter of {type(self).__name__} must be an "
                f"estimator instance, got the class {self.estimator.__name__}; "
                f"use {self.estimator.__name__}()"
            )
        if get_config()["enable_metadata_routing"]:
            routed = process_routing(self, "fit", **fit_params)["estimator"]["fit"]
        else:
            routed = fit_params
        self.estimator_ = clone(self.estimator).fit(X, y, **routed)
        return self

    @property
    def n_features_in_(self):
        """Number of features seen by the fitted estimator."""
        try:
            check_is_fitted(self)
        except NotFittedError as exc:
            raise AttributeError(
                f"{type(self).__name__} has no n_features_in_ before fit"
            ) from exc
        return self.estimator_.n_features_in_

    @property
    def feature_names_in_(self):
        """Feature names seen by the fitted estimator."""
        check_is_fitted(self)
        return self.estimator_.feature_names_in_

    def __sklearn_is_fitted__(self):
        return hasattr(self, "estimator_")

    # -- prediction ---------------------------------------------------------
    def _raw_predict(self, X, groups, predict_params):
        check_is_fitted(self)
        if get_config()["enable_metadata_routing"]:
            params = dict(predict_params)
            if groups is not None:
                params["groups"] = groups
            routed = process_routing(self, "predict", **params)["estimator"]["predict"]
        else:
            # Old-style forwarding; groups go on only to an estimator that
            # names them (e.g. a sequence model that cuts windows per group).
            routed = dict(predict_params)
            if groups is not None and _accepts(self.estimator_.predict, "groups"):
                routed["groups"] = groups
        return self.estimator_.predict(X, **routed)

    def predict(self, X, groups=None, **predict_params):
        """Predict with ``estimator_`` and return the filtered predictions.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs, rows in time order.
        groups : array-like of shape (n_samples,), default=None
            Recording of each row: each group is filtered on its own, so no
            window crosses a recording boundary. With metadata routing enabled
            a meta-estimator (Pipeline) passes it only after
            ``set_predict_request(groups=True)``, and it is routed on to
            ``estimator_.predict`` as that requests: an estimator whose
            ``predict`` names ``groups`` must say
            ``set_predict_request(groups=True or False)``, as scikit-learn
            requires. Without routing it goes on to ``estimator_.predict``
            only if that names a ``groups`` parameter.
        **predict_params : dict
            Passed (or routed) to ``estimator_.predict``.

        Returns
        -------
        y_pred : ndarray of shape (n_samples,) or (n_samples, n_outputs)
        """
        return self.predict_stages(X, groups=groups, **predict_params)["filtered"]

    def predict_stages(self, X, groups=None, **predict_params):
        """The predictions before, between and after the two filters.

        Same parameters as :meth:`predict`; ``estimator_`` predicts once.

        Returns
        -------
        stages : dict
            ``{"raw": ..., "median": ..., "filtered": ...}``, arrays of the
            shape of ``estimator_.predict(X)``; ``"filtered"`` is
            :meth:`predict`'s result.
        """
        raw = np.asarray(self._raw_predict(X, groups, predict_params))
        stages = self.filter(raw, groups=groups, return_stages=True)
        return {"raw": raw, **stages}

    def filter_reach(self) -> tuple[int, int]:
        """Raw predictions before and after a row that its filtered value reads.

        Centred windows reach half of each window both ways, trailing ones
        (``causal=True``) ``median_window + slope_window - 2`` rows back; one
        more row back in both cases for the spike flag of the first row of a
        slope window (``slope_mean="inliers"``), which needs the row before it.

        Returns
        -------
        left, right : int

        Examples
        --------
        >>> MedianSlopeFilter(median_window=3, slope_window=5).filter_reach()
        (4, 3)
        >>> trailing = MedianSlopeFilter(median_window=3, slope_window=5, causal=True)
        >>> trailing.filter_reach()
        (7, 0)
        """
        median, slope = self.median_window, self.slope_window
        if self.causal:
            return median + slope - 1, 0
        half = median // 2 + slope // 2
        return half + 1, half

    def row_context(self) -> tuple[int, int]:
        """Rows of ``X`` before and after a row that its prediction depends on:
        the filter's reach (:meth:`filter_reach`) plus the inner estimator's
        context (see :func:`seq2seq_pose.pipelines.row_context`).

        Returns
        -------
        left, right : int
        """
        left, right = self.filter_reach()
        inner = getattr(self, "estimator_", self.estimator)
        inner_left, inner_right = row_context(inner)
        return left + inner_left, right + inner_right

    def filter(self, y, groups=None, return_stages=False):
        """Filter any array with this estimator's parameters; needs no fit.

        Parameters
        ----------
        y : array-like of shape (n_samples,) or (n_samples, n_columns)
            Finite values, rows in time order.
        groups : array-like of shape (n_samples,), default=None
            Rows of each group are filtered as a separate sequence.
        return_stages : bool, default=False
            Return ``{"median": ..., "filtered": ...}``.

        Returns
        -------
        ndarray of the shape of ``y``, or a dict of two.
        """
        return median_slope_filter(
            y,
            groups=groups,
            return_stages=return_stages,
            **self._filter_params(np.ndim(y)),
        )

    def _filter_params(self, ndim: int) -> dict:
        """The validated keywords of :func:`median_slope_filter` for arrays of
        ``ndim`` dimensions (streaming validates them once, not per row)."""
        self._validate_params()
        self._check_windows()
        if isinstance(self.angular, list | tuple) and ndim == 1:
            angular = self.angular[0] if len(self.angular) == 1 else self.angular
        else:
            angular = self.angular
        return {
            "median_window": self.median_window,
            "slope_window": self.slope_window,
            "max_slope": self.max_slope,
            "slope_mean": self.slope_mean,
            "angular": angular,
            "causal": self.causal,
        }

    # -- metadata routing and tags -------------------------------------------
    def get_metadata_routing(self):
        """Metadata routing: ``groups`` for ``predict`` itself, the rest to the
        estimator (``fit`` -> ``fit``, ``predict`` -> ``predict``).

        Returns
        -------
        routing : sklearn.utils.metadata_routing.MetadataRouter
        """
        router = MetadataRouter(owner=self).add_self_request(self)
        if self.estimator is not None:
            router.add(
                estimator=self.estimator,
                method_mapping=MethodMapping()
                .add(caller="fit", callee="fit")
                .add(caller="predict", callee="predict"),
            )
        return router

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        if self.estimator is None:
            return tags
        inner = get_tags(self.estimator)
        tags.input_tags = inner.input_tags
        tags.target_tags.multi_output = inner.target_tags.multi_output
        tags.target_tags.single_output = inner.target_tags.single_output
        tags.requires_fit = inner.requires_fit
        # The filter needs finite predictions, so NaN targets cannot pass.
        tags.target_tags.required = True
        return tags
