"""PoseFusion: fuse network poses with wheel odometry on SE(2) (Kalman / RTS).

Beyond the thesis: the networks' poses are absolute measurements of the
pose, the wheel odometry's body-frame increments the motion between rows,
combined by an extended Kalman filter or its Rauch-Tung-Striebel smoother
with noise levels fitted on training data. The model, the gating, the
recovery, the fit and why no filtering library is used are written out in
``docs/method.md`` ("The model of PoseFusion"); the recursions live in
:mod:`._ekf`, the noise fit in :mod:`._noise`.
"""

from __future__ import annotations

import warnings
from numbers import Integral, Real
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy.stats import chi2
from sklearn.base import BaseEstimator, _fit_context
from sklearn.exceptions import NotFittedError
from sklearn.utils._param_validation import (
    Interval,
    StrOptions,
)
from sklearn.utils.validation import check_is_fitted

from .. import geometry
from .._compat import NewParametersLoadAsDefaults
from .._warnings import external_stacklevel
from ..exceptions import DataWarning, RecordingError
from ..geometry import wrap_angle
from ._ekf import _GATING_CODES, _backfill, _forward, _full, _Noise, _smooth, _start
from ._fusion_inputs import (
    _as_poses,
    _check_std,
    _frame_poses,
    _group_rows,
    _same_length,
)
from ._noise import (
    _EYE,
    _MIN_STD,
    _fit_correction,
    _fit_variance,
    _motion_regressors,
    _pose_errors,
    _process_variances,
    _robust_std,
)

__all__ = ["FusionResult", "PoseFusion"]

_POSE_COLUMNS = ("x", "y", "yaw")


# --------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------


class FusionResult(NamedTuple):
    """What :meth:`PoseFusion.fuse` returns.

    Attributes
    ----------
    poses : ndarray of shape (n_samples, 3)
        Fused ``x, y, yaw`` (yaw wrapped into (-pi, pi]).
    cov : ndarray of shape (n_samples, 3, 3) or None
        Their covariances (with ``return_cov=True``).
    outliers : ndarray of bool of shape (n_samples, 2)
        Position (column 0) and yaw (column 1) measurements beyond the gate,
        rejected or down-weighted.
    resets : ndarray of bool of shape (n_samples, 2)
        Rows where a run of ``reset_after`` agreeing outliers moved the
        position (column 0) or the yaw (column 1) estimate.
    nis : ndarray of shape (n_samples, 2)
        Normalized innovation squared (squared Mahalanobis distance) of the
        position and the yaw measurement; NaN where none was used. Its mean
        is about 2 and 1 when the noise levels fit the data.
    """

    poses: np.ndarray
    cov: np.ndarray | None
    outliers: np.ndarray
    resets: np.ndarray
    nis: np.ndarray


# --------------------------------------------------------------------------
# the estimator
# --------------------------------------------------------------------------
# A PoseFusion saved before the frame face has no odometry and measurements
# parameters: it loads with their defaults (its array face never reads them).
class PoseFusion(NewParametersLoadAsDefaults, BaseEstimator):
    """Fuse absolute pose measurements with wheel odometry on SE(2).

    An extended Kalman filter (``mode="filter"``, causal) or its
    Rauch-Tung-Striebel smoother (``mode="smooth"``, offline) over the pose
    ``(x, y, yaw)``: the odometry's body-frame increments move the state, the
    network's poses correct it, with noise levels fitted on training data
    instead of the hand-chosen windows of
    :class:`~seq2seq_pose.MedianSlopeFilter`. The model, the gating and the
    fit are written out in ``docs/method.md`` ("The model of PoseFusion").

    On a synchronized frame it is a scikit-learn estimator (``fit(X, y)``,
    ``predict(X)``, ``score(X, y)``; ``X`` holds the topics ``odometry`` and
    ``measurements``, ``y`` the true poses); on arrays of poses,
    :meth:`fit_poses`, :meth:`filter` and :meth:`fuse` do the same.

    Parameters
    ----------
    odometry : str, default="odom"
        Odometry topic of the frame: the columns ``"{odometry}.x"``,
        ``"{odometry}.y"`` and ``"{odometry}.yaw"`` (radians) or, without a
        yaw column, the quaternion ``"{odometry}.qx"`` ... ``"{odometry}.qw"``
        (as :class:`~seq2seq_pose.SyncTopics` gives it). Only its increments
        are used, so its frame does not matter. The array face ignores it.
    measurements : str, default="network"
        Topic of the absolute pose measurements in the frame (the network's
        poses): the columns ``"{measurements}.x"``, ``"{measurements}.y"`` and
        ``"{measurements}.yaw"``, yaw in radians (``np.radians`` of the
        degrees of the orientation network). NaN marks a missing
        measurement. The array face ignores it.
    mode : {"smooth", "filter"}, default="smooth"
        ``"filter"``: causal, each output uses the rows up to it (online).
        ``"smooth"``: the RTS smoother, each output uses every row (offline).
    measurement_std : array-like of shape (3,) or None, default=None
        Standard deviation of the measurement errors in ``x`` (m), ``y`` (m)
        and ``yaw`` (rad). None: fitted by :meth:`fit`.
    odometry_std : array-like of shape (3, 3) or None, default=None
        Odometry noise per row: rows ``x`` (forward, m), ``y`` (lateral, m),
        ``yaw`` (rad) of the body-frame increment; columns the standard
        deviation *per metre travelled*, *per radian turned* and the *floor
        per row*, combined as the root of the sum of squares. None: fitted by
        :meth:`fit`.
    gating : {"reject", "huber"} or None, default="reject"
        What happens to a measurement whose squared Mahalanobis distance is
        beyond the gate: ignored, down-weighted (Huber), or (None) used as is.
    gate_probability : float in (0, 1), default=0.999
        The gate is this quantile of the chi-square distribution (2 degrees of
        freedom for the position, 1 for yaw): the share of correct
        measurements that pass, if the noise levels fit.
    reset_after : int >= 1 or None, default=10
        After this many consecutive outliers of the position (or of the yaw)
        that agree with one another (each within the gate of their median,
        with the measurement covariance), the estimate moves by their median
        innovation and restarts with the measurement covariance: the robot
        was moved without the odometry seeing it (pushed, slipping, a bad
        start), which the gate alone would reject for ever. Random spikes do
        not agree and never trigger it. In rows: 10 is 1 s at 10 Hz. None:
        never.
    odometry_correction : {"linear"} or None, default=None
        ``"linear"``: :meth:`fit` also calibrates the odometry, a 3x3 matrix
        ``M`` by least squares such that the true body-frame increments are
        ``u @ M`` (wrong wheel radii or track width, a scale error, a lateral
        drift per metre: the linear calibration of wheel odometry), and the
        filter moves the state by the corrected increments; the odometry
        noise is then fitted on the corrected increments. None: the
        increments are used as they are.

    Attributes
    ----------
    measurement_std_ : ndarray of shape (3,)
        Measurement noise used (fitted, or ``measurement_std`` when given).
    odometry_std_ : ndarray of shape (3, 3)
        Odometry noise used (fitted, or ``odometry_std`` when given).
    odometry_matrix_ : ndarray of shape (3, 3)
        The increment correction ``M`` (identity unless
        ``odometry_correction="linear"``).
    measurement_bias_ : ndarray of shape (3,)
        Median of ``measurement - truth`` per axis seen in :meth:`fit` (not
        corrected: a large value says the network is biased).
    n_samples_fit_ : int
        Rows seen in :meth:`fit`.
    n_features_in_ : int
        Columns of the frame seen in :meth:`fit` (not set by
        :meth:`fit_poses`).
    feature_names_in_ : ndarray of str
        Their names (not set by :meth:`fit_poses`).

    See Also
    --------
    MedianSlopeFilter : the thesis post-processing, per output column.

    Notes
    -----
    :meth:`predict`, :meth:`filter` and :meth:`fuse` need no fit when both
    noise parameters are given. In
    :class:`~sklearn.model_selection.GridSearchCV`, split the rows with
    :class:`~sklearn.model_selection.TimeSeriesSplit` (rows are time steps;
    see ``docs/method.md``).

    Examples
    --------
    Three laps of a circle (yaw crosses +-pi), odometry with scale errors in its
    own frame (it drifts), noisy measurements:

    >>> import numpy as np
    >>> import pandas as pd
    >>> from seq2seq_pose.geometry import increments, integrate
    >>> rng = np.random.default_rng(0)
    >>> t = np.linspace(0, 6 * np.pi, 600)
    >>> truth = np.column_stack([2 * np.cos(t), 2 * np.sin(t), t + np.pi / 2])
    >>> truth[:, 2] = np.angle(np.exp(1j * truth[:, 2]))
    >>> odom = integrate([0.0, 0.0, 0.0], increments(truth) * [1.03, 1.0, 1.02])
    >>> meas = truth + rng.normal(0, [0.1, 0.1, 0.05], truth.shape)

    On a frame, the odometry and the measurements as topics:

    >>> X = pd.DataFrame(np.hstack([odom, meas]), columns=[
    ...     "odom.x", "odom.y", "odom.yaw", "network.x", "network.y", "network.yaw"])
    >>> fusion = PoseFusion().fit(X, truth)
    >>> fusion.measurement_std_.round(2).tolist()
    [0.09, 0.1, 0.05]
    >>> fusion.odometry_std_[[0, 2], [0, 1]].round(2).tolist()  # x/m, yaw/rad
    [0.03, 0.02]
    >>> def error(p):
    ...     return round(float(np.sqrt(np.mean((p[:, :2] - truth[:, :2]) ** 2) * 2)), 2)
    >>> error(meas), error(fusion.predict(X))
    (0.14, 0.05)

    The same on arrays of poses:

    >>> same = PoseFusion().fit_poses(odom, meas, truth)
    >>> bool(np.array_equal(same.filter(odom, meas), fusion.predict(X)))
    True
    """

    _parameter_constraints: dict = {
        "odometry": [str],
        "measurements": [str],
        "mode": [StrOptions({"filter", "smooth"})],
        "measurement_std": ["array-like", None],
        "odometry_std": ["array-like", None],
        "gating": [StrOptions({"reject", "huber"}), None],
        "gate_probability": [Interval(Real, 0, 1, closed="neither")],
        "reset_after": [Interval(Integral, 1, None, closed="left"), None],
        "odometry_correction": [StrOptions({"linear"}), None],
    }

    def __init__(
        self,
        *,
        odometry="odom",
        measurements="network",
        mode="smooth",
        measurement_std=None,
        odometry_std=None,
        gating="reject",
        gate_probability=0.999,
        reset_after=10,
        odometry_correction=None,
    ):
        self.odometry = odometry
        self.measurements = measurements
        self.mode = mode
        self.measurement_std = measurement_std
        self.odometry_std = odometry_std
        self.gating = gating
        self.gate_probability = gate_probability
        self.reset_after = reset_after
        self.odometry_correction = odometry_correction

    # -- the frame face -------------------------------------------------------
    def _frame(self, X):
        """Odometry and measurement poses of a synchronized frame."""
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "PoseFusion needs a synchronized pandas.DataFrame with the topics "
                f"{self.odometry!r} and {self.measurements!r}, got "
                f"{type(X).__name__}; on arrays of poses use fit_poses, filter "
                "or fuse"
            )
        return (
            _frame_poses(X, self.odometry, "odometry"),
            _frame_poses(X, self.measurements, "measurements", allow_nan=True),
        )

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, groups=None):
        """Estimate the noise levels from a synchronized frame and its true poses.

        Parameters
        ----------
        X : pandas.DataFrame
            Synchronized frame, rows in time order, with the ``odometry`` and
            the ``measurements`` topics (see the parameters).
        y : array-like of shape (n_samples, 3) or DataFrame
            True poses ``x, y, yaw`` (radians) on the rows of ``X``, in the
            measurements' frame; a DataFrame is read by its ``x, y, yaw``
            columns.
        groups : array-like of shape (n_samples,), default=None
            Recording of each row: no increment is taken across recordings.

        Returns
        -------
        self : PoseFusion
        """
        if y is None:  # worded as scikit-learn's own check expects
            raise RecordingError(
                "PoseFusion requires y to be passed, but the target y is None: "
                "give the true poses x, y, yaw of the rows of X"
            )
        odom, meas = self._frame(X)
        self._fit(odom, meas, _as_poses(y, "y"), groups)
        self.n_features_in_ = X.shape[1]
        self.feature_names_in_ = np.asarray(X.columns, dtype=object)
        return self

    def predict(self, X, groups=None, *, initial_pose=None) -> np.ndarray:
        """Fused poses of a synchronized frame: filtered (causal) or smoothed.

        Parameters
        ----------
        X : pandas.DataFrame
            Synchronized frame, rows in time order, with the ``odometry`` and
            the ``measurements`` topics. NaN in ``"{measurements}.x"`` or
            ``.y`` skips the position update of the row, NaN in ``.yaw`` its
            yaw update.
        groups : array-like of shape (n_samples,), default=None
            Recording of each row: the filter restarts for each group.
        initial_pose : array-like of shape (3,) or (n_groups, 3), default=None
            Start pose of each sequence (groups in sorted order), with the
            measurement covariance. None: the first complete measurement.

        Returns
        -------
        poses : ndarray of shape (n_samples, 3)
            ``x, y, yaw`` (yaw in radians, wrapped into (-pi, pi]).
        """
        return self._run(lambda: self._frame(X), groups, initial_pose, False).poses

    def score(self, X, y, groups=None, sample_weight=None) -> float:
        """Negative pose error of :meth:`predict`: greater is better.

        The position RMSE (m) plus the RMSE of the wrapped yaw error (rad),
        negated, so that :class:`~sklearn.model_selection.GridSearchCV`
        maximizes it as it does scikit-learn's ``neg_*`` scorers. One radian
        weighs as much as one metre, as in
        :func:`~seq2seq_pose.metrics.relation_score`. The coefficient of
        determination of :class:`~sklearn.base.RegressorMixin` is not used:
        it would treat a yaw of 179 deg against -179 deg as an error of
        358 deg. Rows without an estimate (``mode="filter"`` before the first
        measurement) are left out.

        Parameters
        ----------
        X : pandas.DataFrame
            As in :meth:`predict`.
        y : array-like of shape (n_samples, 3) or DataFrame
            True poses ``x, y, yaw`` (radians).
        groups : array-like of shape (n_samples,), default=None
            As in :meth:`predict`.
        sample_weight : array-like of shape (n_samples,), default=None
            Weight of each row in the means.

        Returns
        -------
        score : float
            ``-(position RMSE + yaw RMSE)``; 0 for a perfect estimate.

        Examples
        --------
        >>> import pandas as pd
        >>> X = pd.DataFrame({"odom.x": [0.0, 1.0, 2.0], "odom.y": 0.0,
        ...                   "odom.yaw": 0.0, "network.x": [0.0, 1.0, 2.0],
        ...                   "network.y": 0.0, "network.yaw": 0.0})
        >>> fusion = PoseFusion(measurement_std=[0.1, 0.1, 0.1],
        ...                     odometry_std=np.full((3, 3), 0.01))
        >>> fusion.score(X, [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
        -0.0
        """
        poses = self.predict(X, groups)
        true = _as_poses(y, "y")
        _same_length({"X": poses, "y": true})
        w = np.ones(len(true)) if sample_weight is None else np.asarray(sample_weight)
        if w.shape != (len(true),):
            raise RecordingError(
                f"sample_weight must have shape ({len(true)},), got {w.shape}"
            )
        ok = np.isfinite(poses).all(axis=1) & (w > 0)
        if not ok.any():
            return -np.inf
        err = _pose_errors(poses[ok], true[ok])
        position = np.average(err[:, 0] ** 2 + err[:, 1] ** 2, weights=w[ok])
        yaw = np.average(err[:, 2] ** 2, weights=w[ok])
        return -float(np.sqrt(position) + np.sqrt(yaw))

    # -- the array face -------------------------------------------------------
    @_fit_context(prefer_skip_nested_validation=True)
    def fit_poses(self, odometry, measurements, truth, groups=None):
        """Estimate the noise levels from arrays of training poses and the truth.

        The array face of :meth:`fit`: the same fit, on poses instead of a
        frame.

        Parameters
        ----------
        odometry : array-like of shape (n_samples, 3) or DataFrame
            Odometry poses ``x, y, yaw`` (radians) in time order, in any frame;
            a DataFrame is read by its ``x, y, yaw`` columns.
        measurements : array-like of shape (n_samples, 3) or DataFrame
            The network's poses on the same rows (NaN: no measurement).
        truth : array-like of shape (n_samples, 3) or DataFrame
            Ground-truth poses on the same rows, in the measurements' frame.
        groups : array-like of shape (n_samples,), default=None
            Recording of each row: no increment is taken across recordings.

        Returns
        -------
        self : PoseFusion

        Examples
        --------
        >>> odom = np.zeros((30, 3))
        >>> odom[:, 0] = 0.1 * np.arange(30)
        >>> fusion = PoseFusion().fit_poses(odom, odom, odom)
        >>> fusion.n_samples_fit_
        30
        """
        self._fit(
            _as_poses(odometry, "odometry"),
            _as_poses(measurements, "measurements", allow_nan=True),
            _as_poses(truth, "truth"),
            groups,
        )
        # A frame seen by an earlier fit says nothing about these arrays.
        for name in ("n_features_in_", "feature_names_in_"):
            self.__dict__.pop(name, None)
        return self

    def _fit(self, odom, meas, true, groups):
        """The fit on checked poses, shared by both faces."""
        n = _same_length({"odometry": odom, "measurements": meas, "truth": true})
        rows = _group_rows(groups, n)
        if n - len(rows) < 3:
            raise RecordingError(
                f"fit needs at least 3 odometry increments within recordings, got "
                f"{n - len(rows)} ({n} rows in {len(rows)} group(s))"
            )
        err = _pose_errors(meas, true)
        finite = np.isfinite(err)
        if (finite.sum(axis=0) < 2).any():
            raise RecordingError(
                "measurements must have at least 2 finite values per axis "
                f"(x, y, yaw) to fit the noise, got {finite.sum(axis=0).tolist()}"
            )
        self.measurement_bias_ = np.nanmedian(err, axis=0)
        if self.measurement_std is None:
            std = np.maximum(_robust_std(err), _MIN_STD)
        else:
            std = _check_std(self.measurement_std, "measurement_std", (3,), True)
        self.measurement_std_ = std

        # Increments within each group only (row 0 of each has none).
        u_odom = np.vstack([geometry.increments(odom[idx])[1:] for idx in rows])
        u_true = np.vstack([geometry.increments(true[idx])[1:] for idx in rows])
        self.odometry_matrix_ = np.eye(3)
        if self.odometry_correction == "linear":
            self.odometry_matrix_ = _fit_correction(odom, true, rows)
        if self.odometry_std is None:
            self.odometry_std_ = self._fit_odometry(
                u_odom @ self.odometry_matrix_, u_true
            )
        else:
            self.odometry_std_ = _check_std(
                self.odometry_std, "odometry_std", (3, 3), False
            )
        self.n_samples_fit_ = n
        return self

    @staticmethod
    def _fit_odometry(u_odom, u_true) -> np.ndarray:
        err = _pose_errors(u_odom, u_true)
        terms = _motion_regressors(u_odom)
        return np.sqrt([_fit_variance(terms, err[:, j] ** 2) for j in range(3)])

    def __sklearn_is_fitted__(self):
        return hasattr(self, "measurement_std_") or (
            self.measurement_std is not None and self.odometry_std is not None
        )

    def _noise(self) -> tuple[np.ndarray, np.ndarray]:
        """Measurement and odometry noise: the fitted ones, else the parameters."""
        if hasattr(self, "measurement_std_"):
            return self.measurement_std_, self.odometry_std_
        if self.measurement_std is None or self.odometry_std is None:
            raise NotFittedError(
                "This PoseFusion instance is not fitted yet: call fit(X, y) or "
                "fit_poses(odometry, measurements, truth), or give both "
                "measurement_std and odometry_std"
            )
        return (
            _check_std(self.measurement_std, "measurement_std", (3,), True),
            _check_std(self.odometry_std, "odometry_std", (3, 3), False),
        )

    def correct_odometry(self, odometry, *, initial_pose=None) -> np.ndarray:
        """Dead reckoning with the corrected increments (``odometry_matrix_``).

        Parameters
        ----------
        odometry : array-like of shape (n_samples, 3) or DataFrame
            Odometry poses ``x, y, yaw`` (radians) in time order.
        initial_pose : array-like of shape (3,), default=None
            Where the result starts; None: the first odometry pose.

        Returns
        -------
        poses : ndarray of shape (n_samples, 3)
            The increments of ``odometry`` times ``odometry_matrix_``, composed
            from ``initial_pose``: the calibrated odometry.

        Examples
        --------
        Odometry that reads 10 % too far, on a straight line:

        >>> odom = np.zeros((30, 3))
        >>> odom[:, 0] = 0.11 * np.arange(30)
        >>> truth = odom / 1.1
        >>> fusion = PoseFusion(odometry_correction="linear").fit_poses(
        ...     odom, truth, truth)
        >>> fusion.correct_odometry(odom)[[1, -1], 0].round(6).tolist()
        [0.1, 2.9]
        """
        check_is_fitted(self, "odometry_matrix_")
        odom = _as_poses(odometry, "odometry")
        start = (
            odom[0] if initial_pose is None else self._initial_poses(initial_pose, 1)[0]
        )
        return geometry.integrate(
            start, geometry.increments(odom) @ self.odometry_matrix_
        )

    def filter(self, odometry, measurements, groups=None, *, initial_pose=None):
        """Fused poses of arrays: the filtered (causal) or smoothed trajectory.

        The array face of :meth:`predict`.

        Parameters
        ----------
        odometry : array-like of shape (n_samples, 3) or DataFrame
            Odometry poses ``x, y, yaw`` (radians) in time order; only their
            increments are used, so their frame does not matter.
        measurements : array-like of shape (n_samples, 3) or DataFrame
            Absolute poses (the network's) on the same rows, yaw in radians
            (``np.radians`` of a network trained on ``QuatToYaw``'s default
            degrees). NaN in ``x`` or ``y`` skips the position update of the
            row, NaN in ``yaw`` its yaw update.
        groups : array-like of shape (n_samples,), default=None
            Recording of each row: the filter restarts for each group.
        initial_pose : array-like of shape (3,) or (n_groups, 3), default=None
            Start pose of each sequence (groups in sorted order), with the
            measurement covariance. None: the first complete measurement.

        Returns
        -------
        poses : ndarray of shape (n_samples, 3)
        """
        arrays = self._arrays(odometry, measurements)
        return self._run(arrays, groups, initial_pose, False).poses

    def fuse(
        self,
        odometry,
        measurements,
        groups=None,
        *,
        initial_pose=None,
        return_cov=False,
    ) -> FusionResult:
        """Like :meth:`filter`, with covariances and the gating diagnostics.

        Parameters
        ----------
        odometry, measurements, groups, initial_pose
            As in :meth:`filter`.
        return_cov : bool, default=False
            Also return the covariance of every fused pose.

        Returns
        -------
        FusionResult
            ``(poses, cov, outliers, resets, nis)``.
        """
        arrays = self._arrays(odometry, measurements)
        return self._run(arrays, groups, initial_pose, return_cov)

    @staticmethod
    def _arrays(odometry, measurements):
        """What the array face reads: the two pose arrays, checked when called."""
        return lambda: (
            _as_poses(odometry, "odometry"),
            _as_poses(measurements, "measurements", allow_nan=True),
        )

    def _run(self, read, groups, initial_pose, return_cov):
        """Filter or smooth the poses that ``read()`` returns.

        ``read`` is called after the parameters and the fit are checked, so
        that both faces refuse a bad parameter or an unfitted estimator before
        they look at the data.
        """
        self._validate_params()
        r_std, o_std = self._noise()
        odom, meas = read()
        n = _same_length({"odometry": odom, "measurements": meas})
        rows = _group_rows(groups, n)
        init = self._initial_poses(initial_pose, len(rows))
        noise = _Noise(
            r_std**2,
            float(chi2.ppf(self.gate_probability, 2)),
            float(chi2.ppf(self.gate_probability, 1)),
            _GATING_CODES[self.gating],
            self.reset_after,
        )
        result = FusionResult(
            np.full((n, 3), np.nan),
            np.full((n, 3, 3), np.nan) if return_cov else None,
            np.zeros((n, 2), dtype=bool),
            np.zeros((n, 2), dtype=bool),
            np.full((n, 2), np.nan),
        )
        late = []
        for g, idx in enumerate(rows):
            start, x0 = _start(meas[idx], None if init is None else init[g], g, idx)
            u = geometry.increments(odom[idx]) @ getattr(self, "odometry_matrix_", _EYE)
            q = _process_variances(u, o_std)
            fp = _forward(u, q, meas[idx], noise, x0, start, self.mode == "smooth")
            if self.mode == "smooth":
                xs, ps = _smooth(fp, return_cov)
                if start > 0:
                    _backfill(xs, ps, u, q, start)
            else:
                xs, ps = fp.x_filt, _full(fp.p_filt) if return_cov else None
                if start > 0:
                    late.append((g, start))
            result.poses[idx] = xs
            if return_cov:
                result.cov[idx] = ps
            result.outliers[idx], result.resets[idx] = fp.outlier, fp.reset
            result.nis[idx] = fp.nis
        if late:
            warnings.warn(
                f"PoseFusion(mode='filter'): {len(late)} group(s) start with rows "
                "before their first complete measurement, left NaN (first: group "
                f"{late[0][0]}, {late[0][1]} row(s)); pass initial_pose, or use "
                "mode='smooth' to fill them from the odometry",
                DataWarning,
                stacklevel=external_stacklevel(),
            )
        return result

    @staticmethod
    def _initial_poses(initial_pose, n_groups: int) -> np.ndarray | None:
        if initial_pose is None:
            return None
        init = np.asarray(initial_pose, dtype=np.float64)
        if init.shape == (3,):
            init = np.broadcast_to(init, (n_groups, 3))
        if init.shape != (n_groups, 3) or not np.isfinite(init).all():
            raise RecordingError(
                f"initial_pose must be finite with shape (3,) or (n_groups, 3) = "
                f"({n_groups}, 3), got shape {init.shape}"
            )
        return np.column_stack([init[:, :2], wrap_angle(init[:, 2])])

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True  # missing measurements
        # y is the (n, 3) true poses. X is a frame read by its topics'
        # columns; two_d_array stays True so that scikit-learn's API checks
        # run (the tests list those that feed unnamed arrays).
        tags.target_tags.required = True
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        tags.requires_fit = self.measurement_std is None or self.odometry_std is None
        return tags
