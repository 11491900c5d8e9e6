"""Wheel odometry of four-wheel (mecanum or omni) bases: encoder ticks to poses.

The pure helpers are the building blocks; :class:`MecanumOdometry` chains them
on an encoder frame::

    ticks --ticks_to_wheel_angles--> wheel angle increments (rad)
          --wheel_velocities_to_twist--> body-frame increments (dx, dy, dth)
          --integrate_body_increments--> world-frame poses (x, y, yaw)

The forward kinematics are linear, ``[vx, vy, wz] = r * M @ omega``, so the
same matrix turns wheel angle *increments* into body *displacements* without
dividing by the cycle time: the poses do not depend on stamp jitter.
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context
from sklearn.utils._param_validation import Interval, InvalidParameterError, StrOptions

from .._angles import wrap_angle
from .._robot import LX, LY, TICKS_PER_REV, WHEEL_RADIUS, monarch_wheel_matrix
from ..exceptions import RecordingError
from ..recording import ENCODER_FIELDS, STAMP, column, real_values

INTEGRATION_METHODS = ("midpoint", "exact", "euler")
POSE_COLUMNS = (STAMP, "x", "y", "yaw")


def wheel_velocities_to_twist(
    omega: ArrayLike, wheel_radius: float, wheel_matrix: ArrayLike
) -> np.ndarray:
    """Body twist ``[vx, vy, wz] = wheel_radius * M @ omega`` of wheel speeds.

    Linear, so wheel angle increments (rad) give body displacements
    ``[dx, dy, dth]`` the same way.

    Parameters
    ----------
    omega : array-like of shape (4,) or (n, 4)
        Wheel speeds in rad/s (or angle increments in rad), wheels 1-4.
    wheel_radius : float
        Wheel radius in metres.
    wheel_matrix : array-like of shape (3, 4)
        The matrix ``M``, e.g. :func:`seq2seq_pose._robot.monarch_wheel_matrix`.

    Returns
    -------
    twist : ndarray of shape (3,) or (n, 3)
        ``vx, vy`` in m/s (or m) in the body frame, ``wz`` in rad/s (or rad).

    Examples
    --------
    >>> from seq2seq_pose._robot import monarch_wheel_matrix
    >>> wheel_velocities_to_twist([-1, -1, 1, 1], 0.05, monarch_wheel_matrix())
    array([0.05, 0.  , 0.  ])
    """
    m = np.asarray(wheel_matrix, dtype=np.float64)
    return wheel_radius * (np.asarray(omega, dtype=np.float64) @ m.T)


def unwrap_counter(counts: ArrayLike, bits: int) -> np.ndarray:
    """Differences of ``bits``-bit counters along axis 0, undoing wrap-around.

    Each difference is taken modulo ``2**bits`` into ``[-2**(bits-1),
    2**(bits-1))``, which is right for signed and unsigned counters alike as
    long as a wheel turns by fewer than ``2**(bits-1)`` ticks per cycle.

    Examples
    --------
    >>> unwrap_counter([65534, 65535, 0, 3], bits=16).tolist()
    [1.0, 1.0, 3.0]
    >>> unwrap_counter([32767, -32768], bits=16).tolist()  # signed overflow
    [1.0]
    """
    half = 2.0 ** (bits - 1)
    step = np.diff(np.asarray(counts, dtype=np.float64), axis=0)
    return np.mod(step + half, 2.0 * half) - half


def ticks_to_wheel_angles(
    ticks: ArrayLike,
    ticks_per_rev: float,
    *,
    increments: bool = False,
    counter_bits: int | None = None,
) -> np.ndarray:
    """Wheel angle increments (rad) between consecutive encoder readings.

    Parameters
    ----------
    ticks : array-like of shape (n, 4)
        Cumulative counts (default) or, with ``increments=True``, the count
        accumulated over the cycle *ending* at each row.
    ticks_per_rev : float
        Counts per wheel revolution (1 for readings in revolutions).
    increments : bool, default=False
        Whether ``ticks`` holds per-cycle increments. Row 0's increment
        (motion before the first reading) is then dropped.
    counter_bits : int or None, default=None
        Width of cumulative counters that wrap around; see
        :func:`unwrap_counter`.

    Returns
    -------
    dphi : ndarray of shape (n - 1, 4)
        Angle turned by each wheel from row ``k`` to row ``k + 1``.

    Examples
    --------
    >>> ticks_to_wheel_angles([[0, 0, 0, 0], [1, 2, 0, -1]], 4).round(4).tolist()
    [[1.5708, 3.1416, 0.0, -1.5708]]
    """
    ticks = np.asarray(ticks, dtype=np.float64)
    scale = 2.0 * np.pi / ticks_per_rev
    if increments:
        return ticks[1:] * scale
    if counter_bits is not None:
        return unwrap_counter(ticks, counter_bits) * scale
    with np.errstate(over="ignore", invalid="ignore"):
        counts = np.diff(ticks, axis=0)
    dphi = counts * scale
    # Counts near the float64 range (|ticks| ~ 1e308) whose difference
    # overflows: the halved difference, scaled twice as much.
    over = np.isinf(counts) & np.isfinite(ticks[1:]) & np.isfinite(ticks[:-1])
    if over.any():
        dphi[over] = np.diff(0.5 * ticks, axis=0)[over] * (2.0 * scale)
    return dphi


def integrate_body_increments(
    dx: ArrayLike,
    dy: ArrayLike,
    dth: ArrayLike,
    method: str = "midpoint",
    initial_pose: ArrayLike = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """Chain body-frame displacements into world-frame poses (vectorized).

    Step ``k`` moves the robot by ``(dx[k], dy[k])`` in its own frame and
    turns it by ``dth[k]``. The displacement is rotated into the world frame
    by the heading

    - ``"midpoint"``: halfway through the step, ``yaw[k] + dth[k] / 2``
      (second order; the usual odometry update);
    - ``"exact"``: the same heading with the displacement scaled by
      ``sin(dth/2) / (dth/2)``, which is the SE(2) exponential: exact for a
      constant twist over the step (a circular arc);
    - ``"euler"``: at the start of the step, ``yaw[k]`` (first order).

    Parameters
    ----------
    dx, dy : array-like of shape (n,)
        Body-frame displacements in metres (forward, left).
    dth : array-like of shape (n,)
        Heading changes in radians (counter-clockwise).
    method : {"midpoint", "exact", "euler"}, default="midpoint"
        Heading used for each step, see above.
    initial_pose : array-like of shape (3,), default=(0, 0, 0)
        Pose ``(x, y, yaw)`` before the first step.

    Returns
    -------
    poses : ndarray of shape (n + 1, 3)
        ``x, y, yaw`` before the first step and after each step. The yaw is
        continuous (not wrapped): wrap it with
        :func:`seq2seq_pose.geometry.wrap_angle`.

    Examples
    --------
    A quarter of the unit circle, in 100 steps:

    >>> import numpy as np
    >>> step = np.full(100, np.pi / 200)
    >>> integrate_body_increments(step, 0 * step, step, "exact")[-1].round(6)
    array([1.      , 1.      , 1.570796])
    """
    if method not in INTEGRATION_METHODS:
        raise ValueError(f"method must be one of {INTEGRATION_METHODS}, got {method!r}")
    dx, dy, dth = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64).ravel() for a in (dx, dy, dth))
    )
    x0, y0, th0 = np.asarray(initial_pose, dtype=np.float64).reshape(3)
    yaw = th0 + np.concatenate([[0.0], np.cumsum(dth)])
    heading = yaw[:-1] if method == "euler" else yaw[:-1] + 0.5 * dth
    if method == "exact":
        # Chord of the arc: sin(dth/2) / (dth/2) = np.sinc(dth / (2 pi)).
        chord = np.sinc(dth / (2.0 * np.pi))
        dx, dy = dx * chord, dy * chord
    cos, sin = np.cos(heading), np.sin(heading)
    x = x0 + np.concatenate([[0.0], np.cumsum(cos * dx - sin * dy)])
    y = y0 + np.concatenate([[0.0], np.cumsum(sin * dx + cos * dy)])
    return np.column_stack([x, y, yaw])


class MecanumOdometry(TransformerMixin, BaseEstimator):
    """Wheel odometry: an encoder frame to world-frame poses ``stamp, x, y, yaw``.

    The wheel angle increments between readings go through the forward
    kinematics ``[dx, dy, dth] = wheel_radius * M @ dphi`` and are chained in
    the world frame (:func:`integrate_body_increments`). The defaults are the
    thesis robot, MOnarCH: wheels numbered 1-4 counter-clockwise from the
    front-left one, and the driver manual's matrix
    (:func:`seq2seq_pose._robot.monarch_wheel_matrix`). Other robots set
    ``wheel_matrix``: its signs carry their wheel directions.

    Stateless: ``fit`` only checks the parameters, and ``transform`` works
    without it.

    Parameters
    ----------
    wheel_radius : float, default=0.05
        Wheel radius ``r`` in metres.
    lx, ly : float, default=0.14429, 0.175
        x and y distances (m) from a wheel centre to the robot origin; used
        only to build MOnarCH's matrix when ``wheel_matrix`` is None.
    ticks_per_rev : float, default=27592
        Encoder counts per wheel revolution (1 when the readings are in
        revolutions).
    wheel_matrix : array-like of shape (3, 4) or None, default=None
        ``M`` with ``[vx, vy, wz] = wheel_radius * M @ omega`` (omega in
        rad/s, wheels 1-4 as the tick columns). None: MOnarCH's for ``lx``,
        ``ly``.
    increments : bool, default=False
        False: the tick columns are cumulative counts. True: each row holds
        the count accumulated over the cycle ending at that row (the first
        row's is ignored).
    counter_bits : int or None, default=None
        Width (2 to 53) of cumulative counters that wrap around, e.g. 16 or
        32. Signed and unsigned counters are both handled (differences are
        taken modulo ``2**counter_bits``), assuming fewer than
        ``2**(counter_bits - 1)`` ticks per cycle; counts outside
        ``[-2**(counter_bits-1), 2**counter_bits)`` are an error. Only for
        cumulative counts.
    integration : {"midpoint", "exact", "euler"}, default="midpoint"
        Heading of each step: halfway through it, the exact arc (SE(2)
        exponential of a constant twist), or at its start.
    columns : list of 4 str or None, default=None
        The tick columns of wheels 1-4. None: ``ticks_1 ... ticks_4`` of an
        encoders frame, else ``encoders.ticks_1 ...`` of a synchronized frame.
    initial_pose : array-like of shape (3,) or None, default=None
        ``(x, y, yaw)`` (m, m, rad) of the first row; None is ``(0, 0, 0)``.
        The thesis fixed the start pose; set it to anchor the odometry to a
        known pose.

    Attributes
    ----------
    None: the transformer is stateless.

    Notes
    -----
    The frame must have strictly increasing stamps (it is a time series; this
    transformer does not sort: use
    :func:`seq2seq_pose.recording.check_topic_frame` first). NaN or inf
    ticks or stamps, values that are not real numbers (text, booleans,
    complex numbers, datetimes: stamps are seconds) and missing columns are
    errors naming the columns.
    Without ``counter_bits`` a wrapped counter gives a jump in the pose.

    Examples
    --------
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"stamp": [0.0, 0.05, 0.1],
    ...                       "ticks_1": [0, -1379.6, -2759.2],
    ...                       "ticks_2": [0, -1379.6, -2759.2],
    ...                       "ticks_3": [0, 1379.6, 2759.2],
    ...                       "ticks_4": [0, 1379.6, 2759.2]})
    >>> MecanumOdometry().fit_transform(frame).round(4)  # 1/20 turn forward
       stamp       x    y  yaw
    0   0.00  0.0000  0.0  0.0
    1   0.05  0.0157  0.0  0.0
    2   0.10  0.0314  0.0  0.0
    """

    _parameter_constraints = {
        "wheel_radius": [Interval(Real, 0, None, closed="neither")],
        "lx": [Interval(Real, 0, None, closed="left")],
        "ly": [Interval(Real, 0, None, closed="left")],
        "ticks_per_rev": [Interval(Real, 0, None, closed="neither")],
        "wheel_matrix": ["array-like", None],
        "increments": ["boolean"],
        "counter_bits": [Interval(Integral, 2, 53, closed="both"), None],
        "integration": [StrOptions(set(INTEGRATION_METHODS))],
        "columns": [list, tuple, None],
        "initial_pose": ["array-like", None],
    }

    def __init__(
        self,
        wheel_radius=WHEEL_RADIUS,
        lx=LX,
        ly=LY,
        ticks_per_rev=TICKS_PER_REV,
        wheel_matrix=None,
        increments=False,
        counter_bits=None,
        integration="midpoint",
        columns=None,
        initial_pose=None,
    ):
        self.wheel_radius = wheel_radius
        self.lx = lx
        self.ly = ly
        self.ticks_per_rev = ticks_per_rev
        self.wheel_matrix = wheel_matrix
        self.increments = increments
        self.counter_bits = counter_bits
        self.integration = integration
        self.columns = columns
        self.initial_pose = initial_pose

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X=None, y=None):
        """Check the parameters (nothing is learned).

        Parameters
        ----------
        X, y : ignored

        Returns
        -------
        self : MecanumOdometry
        """
        self._check_params()
        return self

    def transform(self, X):
        """Integrate the encoder ticks of ``X`` into poses.

        Parameters
        ----------
        X : pandas.DataFrame
            An encoders frame (``stamp, ticks_1 ... ticks_4``) or a
            synchronized frame (``stamp, encoders.ticks_1 ...``), stamps
            strictly increasing.

        Returns
        -------
        poses : pandas.DataFrame
            ``stamp, x, y, yaw`` (yaw in radians, wrapped into (-pi, pi]),
            one row per row of ``X``, same index; the first row is
            ``initial_pose``.
        """
        self._validate_params()  # stateless: transform may come without fit
        matrix, start = self._check_params()
        stamps, ticks = self._check_frame(X)
        dphi = ticks_to_wheel_angles(
            ticks,
            self.ticks_per_rev,
            increments=self.increments,
            counter_bits=self.counter_bits,
        )
        dx, dy, dth = wheel_velocities_to_twist(dphi, self.wheel_radius, matrix).T
        poses = integrate_body_increments(dx, dy, dth, self.integration, start)
        out = pd.DataFrame(
            {
                STAMP: stamps,
                "x": poses[:, 0],
                "y": poses[:, 1],
                "yaw": wrap_angle(poses[:, 2]),
            },
            index=X.index,
        )
        return out

    def get_feature_names_out(self, input_features=None):
        """``["stamp", "x", "y", "yaw"]``."""
        return np.asarray(POSE_COLUMNS, dtype=object)

    def __sklearn_is_fitted__(self):
        return True  # stateless

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.requires_fit = False
        tags.transformer_tags.preserves_dtype = []
        return tags

    # -- internals --------------------------------------------------------------

    def _check_params(self) -> tuple[np.ndarray, np.ndarray]:
        """The wheel matrix and start pose, checked (shapes, finiteness)."""
        if self.wheel_matrix is None:
            if self.lx + self.ly <= 0:
                raise InvalidParameterError(
                    "MecanumOdometry: lx + ly must be positive to build the "
                    "default wheel_matrix"
                )
            matrix = monarch_wheel_matrix(self.lx, self.ly)
        else:
            matrix = _finite_array(self.wheel_matrix, (3, 4), "wheel_matrix")
        start = (
            np.zeros(3)
            if self.initial_pose is None
            else _finite_array(self.initial_pose, (3,), "initial_pose")
        )
        if self.counter_bits is not None and self.increments:
            raise InvalidParameterError(
                "MecanumOdometry: counter_bits applies to cumulative counts; "
                "with increments=True it must be None"
            )
        if self.columns is not None and (
            len(self.columns) != 4
            or not all(isinstance(c, str) for c in self.columns)
            or len(set(self.columns)) != 4
        ):
            raise InvalidParameterError(
                "The 'columns' parameter of MecanumOdometry must name 4 distinct "
                f"tick columns (wheels 1-4), got {self.columns!r}"
            )
        return matrix, start

    def _tick_columns(self, frame: pd.DataFrame) -> list[str]:
        if self.columns is not None:
            candidates = [list(self.columns)]
        else:
            candidates = [
                list(ENCODER_FIELDS),
                [column("encoders", f) for f in ENCODER_FIELDS],
            ]
        missing = [[c for c in cols if c not in frame.columns] for cols in candidates]
        for cols, miss in zip(candidates, missing):
            if not miss:
                return cols
        best = min(missing, key=len)
        tried = " or ".join(f"{cols[0]} ... {cols[-1]}" for cols in candidates)
        raise RecordingError(
            f"MecanumOdometry: missing tick column(s) {best} (expected {tried}); "
            f"the frame has {list(map(str, frame.columns))[:12]}"
        )

    def _check_frame(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Stamps and ticks of ``X`` as float64, after the contract checks."""
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "MecanumOdometry needs a pandas.DataFrame with a 'stamp' column and "
                f"tick columns, got {type(X).__name__}"
            )
        if STAMP not in X.columns:
            raise RecordingError(
                f"MecanumOdometry: no {STAMP!r} column; the frame has "
                f"{list(map(str, X.columns))[:12]}"
            )
        if len(X) == 0:
            raise RecordingError("MecanumOdometry: the frame has no rows")
        names = [STAMP, *self._tick_columns(X)]
        values = np.column_stack([_numeric(X[name], name) for name in names])
        bad = ~np.isfinite(values)
        if bad.any():
            counts = bad.sum(axis=0)
            cols = {names[j]: int(counts[j]) for j in np.flatnonzero(counts)}
            raise RecordingError(
                f"MecanumOdometry: non-finite values (NaN or inf) in {cols}"
            )
        stamps, ticks = values[:, 0], values[:, 1:]
        steps = np.diff(stamps)
        if np.any(steps <= 0):
            k = int(np.flatnonzero(steps <= 0)[0])
            raise RecordingError(
                f"MecanumOdometry: stamps must be strictly increasing (this "
                f"transformer does not sort); {int(np.sum(steps <= 0))} "
                f"non-increasing step(s), first from row {k} to {k + 1} "
                f"({stamps[k]!r} -> {stamps[k + 1]!r})"
            )
        if self.counter_bits is not None:
            self._check_counter_range(ticks, names[1:])
        return stamps, ticks

    def _check_counter_range(self, ticks: np.ndarray, names: list[str]) -> None:
        low, high = -(2.0 ** (self.counter_bits - 1)), 2.0**self.counter_bits
        out = (ticks < low) | (ticks >= high)
        if out.any():
            col = names[int(np.flatnonzero(out.any(axis=0))[0])]
            raise RecordingError(
                f"MecanumOdometry: column {col!r} has counts outside the range of "
                f"a {self.counter_bits}-bit counter [{low:.0f}, {high:.0f})"
            )


def _finite_array(value, shape: tuple[int, ...], param: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != shape or not np.all(np.isfinite(arr)):
        got = "non-numeric" if arr is None else f"shape {arr.shape}"
        if arr is not None and arr.shape == shape:
            got = "non-finite values"
        raise InvalidParameterError(
            f"The {param!r} parameter of MecanumOdometry must be a finite array of "
            f"shape {shape}, got {got}"
        )
    return arr


def _numeric(series: pd.Series, name: str) -> np.ndarray:
    """A column as float64; booleans, complex numbers, datetimes refused."""
    if name == STAMP:
        return real_values(series, "MecanumOdometry: stamps", " in seconds")
    return real_values(series, f"MecanumOdometry: column {name!r}")
