"""OdometryRelative: learn the correction to wheel odometry, not the pose itself."""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.base import (
    BaseEstimator,
    MetaEstimatorMixin,
    RegressorMixin,
    _fit_context,
    clone,
)
from sklearn.utils._param_validation import HasMethods, StrOptions
from sklearn.utils.validation import check_is_fitted

from ._angles import angle_periods, wrap_angle, yaw_for_network
from ._structure import predict_stages, row_context
from .exceptions import RecordingError
from .recording import split_column, yaw_of


class OdometryRelative(MetaEstimatorMixin, RegressorMixin, BaseEstimator):
    """Fit ``estimator`` on ``y - odometry`` and add the odometry back.

    The thesis networks predict absolute positions in centimetre words, which
    limits them to ±9.99 m and makes them relearn what the wheel odometry
    already knows. Predicting the *correction* to the odometry pose instead
    removes the range limit (the correction stays small anywhere in a large
    building, so its words cover it at 1 cm) and starts from odometry's
    accuracy: a network that learns nothing returns the odometry.

    Parameters
    ----------
    estimator : estimator
        Fitted on the synchronized frame ``X`` and the residual targets, e.g.
        :func:`~seq2seq_pose.pipelines.make_position_pipeline`.
    base : tuple of str, default=("odom.x", "odom.y")
        Columns of ``X`` subtracted from the targets, one per target column.
        ``"{topic}.yaw"`` is computed from ``{topic}.qx ... qw`` when the frame
        has the quaternion instead (in degrees when ``angular="degrees"``).
    angular : {"degrees", "radians"}, None or list of those, default=None
        Targets are angles: residuals and predictions are wrapped. A list
        gives one entry per target column, e.g. ``[None, None, "degrees"]``
        for the joint pose ``x, y, yaw``
        (:func:`~seq2seq_pose.pipelines.make_pose_pipeline`).

    Attributes
    ----------
    estimator_ : estimator
        The fitted clone of ``estimator``.
    n_outputs_ : int

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from sklearn.linear_model import LinearRegression
    >>> X = pd.DataFrame({"odom.x": np.arange(5.0), "f": np.ones(5)})
    >>> y = X["odom.x"].to_numpy() + 0.5
    >>> model = OdometryRelative(LinearRegression(), base=("odom.x",)).fit(X, y)
    >>> model.predict(X).round(3).tolist()
    [0.5, 1.5, 2.5, 3.5, 4.5]
    """

    _parameter_constraints = {
        "estimator": [HasMethods(["fit", "predict"])],
        "base": [tuple, list],
        "angular": [StrOptions({"degrees", "radians"}), None, list, tuple],
    }

    def __init__(self, estimator, *, base=("odom.x", "odom.y"), angular=None):
        self.estimator = estimator
        self.base = base
        self.angular = angular

    def _base(self, X) -> np.ndarray:
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "OdometryRelative needs a synchronized frame (pandas.DataFrame) "
                f"with the columns {list(self.base)}, got {type(X).__name__}"
            )
        columns = []
        for name in self.base:
            if name in X.columns:
                columns.append(X[name].to_numpy(np.float64))
                continue
            topic, field = split_column(name)
            yaw = yaw_of(X, topic) if field == "yaw" else None  # no yaw column
            if yaw is None:
                raise RecordingError(
                    f"OdometryRelative: no column {name!r} in X (base={self.base})"
                )
            degrees = angle_periods(self.angular, len(self.base))[len(columns)] == 360
            columns.append(yaw_for_network(yaw) if degrees else yaw)
        return np.column_stack(columns)

    def _wrap(self, values: np.ndarray) -> np.ndarray:
        periods = angle_periods(self.angular, values.shape[1])
        out = values.copy()
        for i, period in enumerate(periods):
            if np.isfinite(period):
                out[:, i] = wrap_angle(values[:, i], degrees=period == 360)
        return out

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y, **fit_params):
        """Fit the estimator on the residual ``y - base``."""
        base = self._base(X)
        y = np.asarray(y, dtype=np.float64)
        y2 = y.reshape(len(y), -1)
        if y2.shape != base.shape:
            raise ValueError(
                f"y has {y2.shape[1]} column(s) but base names {base.shape[1]}: "
                f"{list(self.base)}"
            )
        residual = self._wrap(y2 - base)
        self.n_outputs_ = y2.shape[1]
        target = residual.ravel() if y.ndim == 1 else residual
        self.estimator_ = clone(self.estimator).fit(X, target, **fit_params)
        return self

    def _add_base(self, residual, base) -> np.ndarray:
        residual = np.asarray(residual, dtype=np.float64).reshape(len(base), -1)
        out = self._wrap(residual + base)
        return out.ravel() if self.n_outputs_ == 1 else out

    def add_odometry(self, residual, X) -> np.ndarray:
        """``residual`` (the estimator's output on the rows of ``X``) plus the
        odometry of ``X``, wrapped where ``angular`` says: the pose.

        What :meth:`predict` returns for the estimator's own output; a caller
        running the estimator itself (e.g. row by row, online) finishes with
        it.
        """
        check_is_fitted(self)
        return self._add_base(residual, self._base(X))

    def predict(self, X):
        """The estimator's residual plus the odometry of ``X``."""
        return self.add_odometry(self.estimator_.predict(X), X)

    def row_context(self) -> tuple[int, int]:
        """Rows before and after a row that its prediction depends on: those
        of the estimator (the odometry is added row by row; see
        :func:`seq2seq_pose.pipelines.row_context`)."""
        return row_context(getattr(self, "estimator_", self.estimator))

    def predict_stages(self, X) -> dict[str, np.ndarray]:
        """Per filter stage, when the estimator is a pipeline ending in a
        :class:`~seq2seq_pose.MedianSlopeFilter` (see
        :func:`seq2seq_pose.pipelines.predict_stages`)."""
        check_is_fitted(self)
        base = self._base(X)
        stages = predict_stages(self.estimator_, X)
        return {name: self._add_base(v, base) for name, v in stages.items()}
