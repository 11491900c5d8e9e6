"""SelectColumns and WeightColumns: pick the feature columns of a synchronized
frame by pattern, and weigh them."""

from fnmatch import fnmatchcase

import numpy as np
import pandas as pd
from sklearn.base import (
    BaseEstimator,
    OneToOneFeatureMixin,
    TransformerMixin,
    _fit_context,
)
from sklearn.utils._param_validation import InvalidParameterError, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ..base import RowHookMixin
from ..exceptions import RecordingError
from ..recording import THESIS_FEATURES, finite_float


class SelectColumns(RowHookMixin, TransformerMixin, BaseEstimator):
    """Keep the columns of a synchronized frame that match glob patterns.

    The pipelines put it after :class:`~seq2seq_pose.QuatToYaw` so that the
    networks see the thesis input vector (eq. 3.6) ``[scan, scan2, x, y, yaw,
    vx, vy, stamp]`` and never ``encoders.*`` or ``ground_truth.*``.

    Parameters
    ----------
    features : "thesis" or list of str, default="thesis"
        Column names or :mod:`fnmatch` patterns (``"scan.range_*"``), kept in
        the order of the patterns, then of the frame. ``"thesis"`` is
        ``("scan.range_*", "scan2.range_*", "odom.x", "odom.y", "odom.yaw",
        "odom.vx", "odom.vy", "stamp")``. Patterns match the column names as
        strings (a column ``7`` is matched by ``"7"``); the output keeps the
        columns of ``X`` under those string names.

    Attributes
    ----------
    feature_names_in_ : ndarray of str
        Columns seen in ``fit``.
    n_features_in_ : int
        Number of columns seen in ``fit``.
    columns_ : ndarray of str
        The columns kept, in output order.

    Examples
    --------
    >>> import pandas as pd
    >>> X = pd.DataFrame({"stamp": [0.0], "odom.x": [1.0], "ground_truth.x": [2.0]})
    >>> SelectColumns(features=["odom.*", "stamp"]).fit_transform(X)
       odom.x  stamp
    0     1.0    0.0
    """

    _parameter_constraints = {"features": [StrOptions({"thesis"}), list, tuple]}

    def __init__(self, features="thesis"):
        self.features = features

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Resolve the patterns against the columns of ``X``."""
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "SelectColumns needs a pandas.DataFrame with named columns "
                f"(a synchronized frame), got {type(X).__name__}"
            )
        patterns = THESIS_FEATURES if self.features == "thesis" else self.features
        bad = [p for p in patterns if not isinstance(p, str)]
        if bad:
            raise InvalidParameterError(
                "The 'features' parameter of SelectColumns must be 'thesis' or a "
                f"list of column names or patterns (str); got {bad!r} in it"
            )
        names = [str(c) for c in X.columns]
        twice = sorted(set(pd.Index(names)[pd.Index(names).duplicated()]))
        if twice:
            raise RecordingError(
                f"SelectColumns: duplicated column name(s) {twice[:5]}; each "
                "column needs a name of its own"
            )
        kept: dict[str, None] = {}
        for pattern in patterns:
            hits = [n for n in names if fnmatchcase(n, pattern)]
            if not hits:
                raise RecordingError(
                    f"SelectColumns: feature {pattern!r} matches no column; "
                    f"columns start {names[:10]}"
                )
            kept.update(dict.fromkeys(hits))
        self.feature_names_in_ = np.asarray(names, dtype=object)
        self.n_features_in_ = len(names)
        self.columns_ = np.asarray(list(kept), dtype=object)
        return self

    def _row_hook(self, names):
        """The row hook of :meth:`row_transform`."""
        position = {str(n): i for i, n in enumerate(names)}
        if any(str(n) not in position for n in self.columns_):
            return None
        index = np.asarray([position[str(n)] for n in self.columns_])
        return (lambda values: values[index]), [str(n) for n in self.columns_]

    def transform(self, X):
        """Return the selected columns of ``X`` (a DataFrame)."""
        check_is_fitted(self)
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                f"SelectColumns needs a pandas.DataFrame, got {type(X).__name__}"
            )
        labels = {str(c): c for c in X.columns}  # names as in fit -> labels of X
        missing = [c for c in self.columns_ if c not in labels]
        if missing:
            raise RecordingError(
                f"SelectColumns: column(s) {missing[:5]} seen in fit are missing"
            )
        out = X[[labels[c] for c in self.columns_]]
        if any(not isinstance(c, str) for c in out.columns):
            out = out.set_axis(list(self.columns_), axis=1)
        return out

    def get_feature_names_out(self, input_features=None):
        """The selected column names."""
        check_is_fitted(self)
        return self.columns_.copy()

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        return tags


class WeightColumns(
    RowHookMixin, OneToOneFeatureMixin, TransformerMixin, BaseEstimator
):
    """Multiply the columns that match glob patterns by fixed weights.

    In the orientation pipeline it follows the ``StandardScaler``: every
    feature then has unit variance, so the ~190 laser beams together weigh
    190 times the one odometry yaw. Weighting the beams down lets the
    network read the yaw first and the beams for what they add (see the
    method page's Reproduction section for the measurement).

    Parameters
    ----------
    weights : dict of str to float or None, default=None
        Column name or :mod:`fnmatch` pattern to its weight; the first
        pattern that matches a column gives its weight, columns that no
        pattern matches keep 1. A pattern may match no column (the
        orientation pipeline's ``"*.range_*"`` on features without a laser);
        ``weights_`` shows what each column got. None: all weights 1 (the
        identity). Unnamed arrays have the column names
        ``x0``, ``x1``, ...

    Attributes
    ----------
    weights_ : ndarray of shape (n_features_in_,)
        The weight of each column.
    n_features_in_ : int
        Number of columns seen in ``fit``.
    feature_names_in_ : ndarray of str
        Column names seen in ``fit``, when they were strings.

    Examples
    --------
    >>> import pandas as pd
    >>> X = pd.DataFrame({"scan.range_0": [2.0, -2.0], "odom.yaw": [1.0, -1.0]})
    >>> w = WeightColumns(weights={"scan.range_*": 0.5}).set_output(transform="pandas")
    >>> w.fit_transform(X)
       scan.range_0  odom.yaw
    0           1.0       1.0
    1          -1.0      -1.0
    """

    _parameter_constraints = {"weights": [dict, None]}

    def __init__(self, weights=None):
        self.weights = weights

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Resolve the patterns against the columns of ``X``."""
        X = validate_data(self, X, ensure_all_finite="allow-nan")
        names = getattr(self, "feature_names_in_", None)
        if names is None:
            names = [f"x{i}" for i in range(X.shape[1])]
        names = [str(n) for n in names]
        weights = np.ones(len(names))
        assigned = np.zeros(len(names), dtype=bool)
        for pattern, weight in (self.weights or {}).items():
            if not isinstance(pattern, str) or isinstance(weight, bool):
                raise InvalidParameterError(
                    "The 'weights' parameter of WeightColumns must map column "
                    f"names or patterns (str) to numbers; got {pattern!r}: "
                    f"{weight!r}"
                )
            number = finite_float(weight)
            if number is None:
                raise InvalidParameterError(
                    f"WeightColumns: the weight of {pattern!r} must be a finite "
                    f"number, got {weight!r}"
                )
            hits = np.array([fnmatchcase(n, pattern) for n in names], dtype=bool)
            weights[hits & ~assigned] = number
            assigned |= hits
        self.weights_ = weights
        return self

    def _row_hook(self, names):
        """The row hook of :meth:`row_transform`."""
        weights = self.weights_
        return (lambda values: values * weights), [str(n) for n in names]

    def transform(self, X):
        """``X`` with each column multiplied by its weight."""
        check_is_fitted(self)
        X = validate_data(
            self,
            X,
            reset=False,
            ensure_all_finite="allow-nan",
            dtype=[np.float64, np.float32],
        )
        return X * self.weights_.astype(X.dtype)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        tags.transformer_tags.preserves_dtype = ["float64", "float32"]
        return tags
