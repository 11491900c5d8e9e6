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
:func:`median_slope_filter` (in :mod:`._rolling`, with the exact rules of
each filter) do the work on arrays (vectorized: one
``scipy.ndimage`` call per column and a few cumulative sums per sequence,
no loop over points); :class:`MedianSlopeFilter` wraps a regressor and filters its
predictions.
"""

from __future__ import annotations

import inspect
from numbers import Integral, Real

import numpy as np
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

from .._structure import row_context
from ._rolling import (
    median_slope_filter,
)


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
