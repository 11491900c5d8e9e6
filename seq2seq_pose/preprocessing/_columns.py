"""SelectColumns: pick the feature columns of a synchronized frame by pattern."""

from fnmatch import fnmatchcase

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context
from sklearn.utils._param_validation import InvalidParameterError, StrOptions
from sklearn.utils.validation import check_is_fitted

from .._validation import THESIS_FEATURES
from ..exceptions import RecordingError


class SelectColumns(TransformerMixin, BaseEstimator):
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
