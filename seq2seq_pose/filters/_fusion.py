"""PoseFusion: fuse network poses with wheel odometry on SE(2) (Kalman / RTS).

Beyond the thesis. :class:`~seq2seq_pose.MedianSlopeFilter` smooths each
output of the networks on its own, with windows and thresholds chosen by hand.
:class:`PoseFusion` instead treats the networks' poses as *absolute
measurements* of the pose and the wheel odometry as the *motion* between rows,
and combines them with the uncertainty of each, fitted on training data: the
result keeps the local accuracy of the odometry (smooth, no jitter) and the
absolute accuracy of the networks (no drift).

The model
---------
State
    The pose ``(x, y, yaw)`` in the world frame of the measurements, yaw in
    radians, always wrapped into (-pi, pi].
Motion
    Row ``k`` moves the state by the odometry increment expressed in the body
    frame, ``u_k = inverse(odom[k-1]) o odom[k]`` (so the odometry's own frame
    and its drift do not matter, only its local motion), composed onto the
    state: ``x_k = x_{k-1} o u_k``. An extended Kalman filter (EKF) linearizes
    that composition (Jacobians of the SE(2) composition with respect to the
    state and to the increment).
Process noise
    Zero-mean errors on the three body-frame components of ``u_k``, with the
    standard deviation of the odometry motion model of Thrun, Burgard and Fox
    (*Probabilistic Robotics*, 2005, sec. 5.4) per component ``j``::

        std_j(k) = sqrt((A[j, 0] * d_k)**2 + (A[j, 1] * |dyaw_k|)**2 + A[j, 2]**2)

    with ``d_k`` the distance travelled and ``dyaw_k`` the angle turned in the
    row, and ``A`` = ``odometry_std`` of shape (3, 3): rows ``x`` (forward),
    ``y`` (lateral), ``yaw``; columns *per metre travelled*, *per radian
    turned*, *floor per row*. The noise is per row, so fit it at the rate you
    filter at.
Measurements
    The network's pose, ``z_k = x_k + v_k``, with independent errors of
    standard deviation ``measurement_std = (x, y, yaw)``. Position and yaw are
    updated one after the other (exact for independent errors with this
    measurement model), each with its own gate, since the thesis predicts them
    with separate networks whose spikes are independent. Innovations of yaw are
    wrapped, so 179 deg against -179 deg is a 2 deg innovation.
Robustness
    The networks' predictions have spikes (of over 1.5 m in the thesis, figs.
    4.6-4.9). Each innovation's squared Mahalanobis distance
    ``d2 = nu' S^-1 nu`` is compared with the ``gate_probability`` quantile
    ``g`` of the chi-square distribution (2 degrees of freedom for the
    position, 1 for yaw). Beyond it, with ``gating="reject"`` the measurement
    is ignored (prediction only); with ``"huber"`` it is down-weighted, its
    innovation covariance inflated by ``sqrt(d2 / g)`` so that it pulls no
    harder than a measurement on the gate (the Huber M-estimator's weight);
    with None every measurement is used as it is.
Recovery
    A gate alone never lets a filter recover once it is off by more than the
    gate (its covariance grows too slowly with the motion): a robot pushed
    aside, or a start on a spike, would be followed on odometry for ever.
    After ``reset_after`` consecutive outliers that agree with one another,
    the estimate moves by their median innovation (random spikes do not
    agree, a displaced robot's measurements do). The smoother takes that
    move as a jump at the first row of the run, not as drift to spread over
    the rows before it.
Missing measurements
    Rows whose measured position (or yaw) has a NaN skip that update: the
    odometry bridges them. Online, when the network is slower than the
    odometry, give every odometry row and NaN where no prediction has come.
Start
    Each sequence (each group) starts at its first complete measurement, with
    the measurement covariance, or at a given ``initial_pose``. Rows before
    the start have no estimate in ``mode="filter"`` (NaN, with a
    :class:`~seq2seq_pose.DataWarning`); ``mode="smooth"`` fills them by
    composing the odometry backwards from the smoothed start.
Smoother
    ``mode="smooth"`` runs the filter, then the Rauch-Tung-Striebel (RTS)
    backward pass, with the filter's Jacobians (the EKF-RTS smoother; yaw
    differences wrapped): every output then uses every row, past and future,
    so it is offline only. ``mode="filter"`` is causal: row ``k`` uses rows
    ``0..k`` only, for online use.

Fitting
-------
:meth:`PoseFusion.fit` (:meth:`PoseFusion.fit_poses` on arrays) estimates the
noise from training poses with their ground truth: ``measurement_std_`` as
the robust standard deviation (1.4826 x the median absolute deviation) of
``measurement - truth`` per axis, which the spikes do not inflate;
``odometry_std_`` by non-negative least squares of the squared errors of the
odometry increments (against the truth's increments) on ``d**2``,
``dyaw**2`` and 1, per component, refitted once without the errors beyond 5
standard deviations. A systematic odometry error (a scale error, slip) enters
the fitted coefficients as noise, which is what keeps the filter consistent
when the odometry drifts. Either can be set by hand instead (the parameter,
not None, is used as it is).

Two faces
---------
On frames, as the last step of a :class:`~sklearn.pipeline.Pipeline` or in
:class:`~sklearn.model_selection.GridSearchCV`: ``fit(X, y)``,
``predict(X)`` and ``score(X, y)``, where ``X`` is a synchronized frame with
the odometry topic (``"{odometry}.x"``, ``"{odometry}.y"`` and
``"{odometry}.yaw"`` or its quaternion) and the measurement topic
(``"{measurements}.x"``, ``.y``, ``.yaw``) and ``y`` the true poses. On
arrays of ``x, y, yaw`` rows: :meth:`~PoseFusion.fit_poses`,
:meth:`~PoseFusion.filter`, :meth:`~PoseFusion.fuse` (with covariances and
the gating diagnostics) and :meth:`~PoseFusion.correct_odometry`. Both faces
run the same code on the same arrays, so they give the same poses.

Why not a filtering library
---------------------------
None of the Python filtering libraries fits this case cleanly. ``filterpy``
(1.4.5 of 2018, then a 2.0.0) works on vector states: its
``KalmanFilter.rts_smoother`` is linear (``x[k+1] - F x[k]``, no control
input), ``ExtendedKalmanFilter`` has no smoother, and
``UnscentedKalmanFilter.rts_smoother`` calls ``fx(x, dt)`` without the row's
control input and with one ``Q`` for every row, so neither the odometry nor
its motion-dependent noise can enter the smoother; its ``residual`` hooks
wrap innovations but the smoothed yaw is never wrapped. ``pykalman`` is
linear-Gaussian (plus an additive unscented filter), with no angle residuals.
Lie-group estimation libraries (``navlie``, a 0.0.1 pre-release on PyPI;
``manifpy``, bindings of the C++ ``manif``) model SE(2) properly but bring a
dependency and a per-row chain of Python objects for a 3-state problem. The
model here is small: a 3-state EKF with an identity measurement, written as a
tight loop over Python floats (the covariance as its six distinct entries,
closed-form 2x2 inverses) with numpy for everything outside the recursion
(increments, noise, the smoother's gains, solved for all rows at once). It
takes well under a second for 72 000 rows.

Known limits
------------
The Kalman filter assumes white errors. The networks' errors are correlated in
time (a bias over a stretch of the room), and so is the slip of the wheels: the
reported covariances are then too small, and a long stretch of biased
measurements is followed rather than rejected.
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
    InvalidParameterError,
    StrOptions,
)
from sklearn.utils.validation import check_is_fitted

from .. import geometry
from .._angles import quat_to_yaw
from .._compat import NewParametersLoadAsDefaults
from .._warnings import external_stacklevel
from ..exceptions import DataWarning, RecordingError
from ..geometry import wrap_angle
from ..recording import QUAT_FIELDS, column, real_values, require_columns
from ._ekf import _GATING_CODES, _backfill, _forward, _full, _Noise, _smooth, _start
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
def _as_poses(values, name: str, allow_nan: bool = False) -> np.ndarray:
    """``values`` as a float64 (n, 3) array of ``x, y, yaw`` rows."""
    if isinstance(values, pd.DataFrame) and set(_POSE_COLUMNS) <= set(values.columns):
        values = values[list(_POSE_COLUMNS)]
    try:
        arr = np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise RecordingError(f"{name} must be numeric poses ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise RecordingError(
            f"{name} must have shape (n_samples, 3) (x, y, yaw in radians) with at "
            f"least one row, got shape {arr.shape}"
        )
    bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
    if bad.any():
        rows = np.unique(np.nonzero(bad)[0])[:5].tolist()
        what = "infinite" if allow_nan else "non-finite"
        raise RecordingError(
            f"{name} has {int(bad.sum())} {what} value(s) (rows {rows})"
            + ("; NaN marks a missing measurement" if allow_nan else "")
        )
    return arr


def _same_length(arrays: dict[str, np.ndarray]) -> int:
    lengths = {name: len(a) for name, a in arrays.items()}
    if len(set(lengths.values())) > 1:
        shown = ", ".join(f"{name} {n}" for name, n in lengths.items())
        raise RecordingError(
            f"{', '.join(lengths)} must have one row per time step each, got {shown}"
        )
    return next(iter(lengths.values()))


def _group_rows(groups, n: int) -> list[np.ndarray]:
    """Row indices of each group (sorted labels), rows kept in their order."""
    if groups is None:
        return [np.arange(n)]
    groups = np.asarray(groups)
    if groups.shape != (n,):
        raise RecordingError(
            f"groups must have shape ({n},) like the rows of the poses, got "
            f"{groups.shape}"
        )
    _, inverse = np.unique(groups, return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    bounds = np.flatnonzero(np.diff(inverse[order])) + 1
    return np.split(order, bounds)


def _check_std(value, name: str, shape: tuple[int, ...], positive: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise InvalidParameterError(
            f"The {name!r} parameter of PoseFusion must have shape {shape}, got "
            f"{arr.shape}"
        )
    ok = np.isfinite(arr) & ((arr > 0) if positive else (arr >= 0))
    if not ok.all():
        need = "> 0" if positive else ">= 0"
        raise InvalidParameterError(
            f"The {name!r} parameter of PoseFusion must be finite and {need}, got "
            f"{arr.tolist()}"
        )
    return arr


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


def _frame_poses(X, topic: str, name: str, allow_nan: bool = False) -> np.ndarray:
    """The ``x, y, yaw`` of ``topic`` in a synchronized frame, as checked poses.

    Yaw is the ``"{topic}.yaw"`` column (radians, the data model's unit) or,
    without it, the yaw of the topic's quaternion: a frame straight out of
    :class:`~seq2seq_pose.SyncTopics` has the quaternion of the odometry.
    """
    xy = [column(topic, "x"), column(topic, "y")]
    yaw = column(topic, "yaw")
    quat = [column(topic, q) for q in QUAT_FIELDS]
    has_quat = yaw not in X.columns and all(q in X.columns for q in quat)
    needed = xy + (quat if has_quat else [yaw])
    require_columns(X, needed, f"PoseFusion {name} (topic {topic!r})")
    values = [real_values(X[c], f"PoseFusion: column {c!r}") for c in needed]
    if has_quat:
        values = [*values[:2], quat_to_yaw(*values[2:])]
    return _as_poses(np.column_stack(values), f"{name} ({topic!r})", allow_nan)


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
    network's poses (e.g. of :class:`~seq2seq_pose.Seq2SeqPositionTranslator`
    and :class:`~seq2seq_pose.LSTMOrientationRegressor`) correct it. A
    principled alternative to :class:`~seq2seq_pose.MedianSlopeFilter`: the
    noise levels are fitted on training data instead of windows chosen by
    hand, and the output keeps the odometry's local accuracy. The model, the
    gating and the fit are described in the module :mod:`seq2seq_pose.filters._fusion`.

    It has two faces. On a synchronized frame it is a scikit-learn estimator,
    ``fit(X, y)`` / ``predict(X)`` / ``score(X, y)``, the last step of a
    :class:`~sklearn.pipeline.Pipeline` whose parameters
    :class:`~sklearn.model_selection.GridSearchCV` can search: ``X`` holds
    the odometry and the measurements as the topics ``odometry`` and
    ``measurements``, ``y`` the true poses. On arrays of poses,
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
    noise parameters are given.

    In :class:`~sklearn.model_selection.GridSearchCV`, split the rows with
    :class:`~sklearn.model_selection.TimeSeriesSplit`: rows are time steps,
    and every training fold should be one stretch of them. Shuffled rows have
    no odometry increments to speak of, and the training rows of ``KFold``
    (the default) join the rows before and after its test block, a jump that
    the noise fit would take for an odometry error.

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
        :func:`~seq2seq_pose.localization.relation_score`. The coefficient of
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
