"""Scan-to-local-map registration on small_gicp, as a transformer of
synchronized frames.

Each laser row becomes 2D points (z = 0) in the laser frame, from its ranges
and the geometry SyncTopics keeps in ``frame.attrs["laser"]``. The scan is
registered to a local map — the points of the last ``keyframes`` keyframe
scans, placed at their matched poses — starting from the previous matched
pose moved by the odometry increment, first with a wide correspondence
distance (to pull in a poor guess), then with a narrow one (for accuracy).

A registration is **trusted** only when it converged, a share of at least
``min_inlier_ratio`` of the scan's points found a map point within the narrow
distance, and its correction of the odometry guess is within
``max_correction``; otherwise the row falls back to the odometry increment
(the usual failure of scan matching is a few wrong registrations that
dominate every long-range error, so catching them matters as much as the
accuracy of the good ones). After ``reset_after`` untrusted rows in a row the
map is started again from the current scan, so that one bad stretch does not
leave the matcher registering against a map it has left.

The output is one row per input row: the body-frame increments since the
previous row of the odometry (``odom.dx, odom.dy, odom.dyaw``) and of the
matcher (``match.dx, match.dy, match.dyaw``), the inlier share
(``match.inliers``) and whether the row was trusted (``match.ok``). Angles
are radians. :func:`seq2seq_pose.geometry.integrate` turns increments back
into poses.
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from . import geometry
from ._angles import quat_to_yaw
from ._compat import NewParametersLoadAsDefaults
from .base import FrameTransformerMixin
from .exceptions import ConfigError, RecordingError
from .recording import (
    QUAT_FIELDS,
    STAMP,
    column,
    is_range_field,
    laser_topics,
    require_columns,
    split_column,
    topic_columns,
)

__all__ = ["ScanMatcher", "map_points", "odometry_poses"]

INCREMENT_FIELDS = ("dx", "dy", "dyaw")
MATCH_TOPIC = "match"
_MIN_POINTS = 20  # fewer valid beams than this: too little to register


def _backend():
    try:
        import small_gicp
    except ImportError as exc:  # pragma: no cover - small_gicp is a dependency
        raise ConfigError(
            "ScanMatcher needs small_gicp (pip install small_gicp)"
        ) from exc
    return small_gicp


def odometry_poses(X: pd.DataFrame, topic: str = "odom") -> np.ndarray:
    """``(n, 3)`` odometry poses ``x, y, yaw`` (radians) of a synchronized frame.

    Reads ``{topic}.x``, ``{topic}.y`` and ``{topic}.yaw`` or the quaternion
    ``{topic}.qx … qw``.

    Examples
    --------
    >>> import pandas as pd
    >>> X = pd.DataFrame({"odom.x": [0.0, 1.0], "odom.y": [0.0, 0.0],
    ...                   "odom.qx": 0.0, "odom.qy": 0.0,
    ...                   "odom.qz": [0.0, 1.0], "odom.qw": [1.0, 0.0]})
    >>> odometry_poses(X).round(4).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 3.1416]]
    """
    xy = [column(topic, "x"), column(topic, "y")]
    require_columns(X, xy, "ScanMatcher input")
    if column(topic, "yaw") in X.columns:
        yaw = X[column(topic, "yaw")].to_numpy(np.float64)
    else:
        quat = [column(topic, q) for q in QUAT_FIELDS]
        if not all(q in X.columns for q in quat):
            raise RecordingError(
                f"odometry topic {topic!r}: needs a '{topic}.yaw' column or the "
                f"quaternion {quat} in the synchronized frame"
            )
        yaw = quat_to_yaw(*(X[q].to_numpy(np.float64) for q in quat))
    poses = np.column_stack([X[xy].to_numpy(np.float64), yaw])
    bad = ~np.isfinite(poses).all(axis=1)
    if bad.any():
        raise RecordingError(
            f"odometry topic {topic!r}: {int(bad.sum())} non-finite pose(s) in "
            f"the synchronized frame, first at row {int(np.flatnonzero(bad)[0])}"
        )
    return poses


def _beams(columns, topic: str) -> list[str]:
    """The range columns of laser ``topic``, in beam order."""
    return [
        c for c in topic_columns(columns, topic) if is_range_field(split_column(c)[1])
    ]


def _lift(pose) -> np.ndarray:
    """SE(2) pose -> 4x4 SE(3) matrix (a rotation about z)."""
    m = np.eye(4)
    m3 = geometry.to_matrix(pose)
    m[:2, :2], m[:2, 3] = m3[:2, :2], m3[:2, 2]
    return m


class _Registration:
    """The matcher's state along one run: its local map and last pose.

    ``step(ranges, odometry_increment)`` registers one scan and returns its
    increment, inlier share and trust; used row by row by
    :class:`ScanMatcher` and by streaming.
    """

    def __init__(self, params: dict, geometry_: dict, n_beams: int):
        self.sg = _backend()
        self.p = params
        angles = geometry_["angle_min"] + geometry_["angle_increment"] * np.arange(
            n_beams
        )
        self.cos, self.sin = np.cos(angles), np.sin(angles)
        self.lo = float(geometry_["range_min"])
        self.hi = min(float(geometry_["range_max"]), float(params["max_range"]))
        self.keys: list[np.ndarray] = []
        self.pose = None  # matcher pose of the last row (its own frame)
        self.key_pose = None
        self.last = np.zeros(3)  # the last increment: a constant-velocity guess
        self.streak = 0
        self.map = None

    def _points(self, ranges: np.ndarray) -> np.ndarray:
        # Readings at range_max and beyond are "no return" (Freiburg: 81.9 m).
        ok = np.isfinite(ranges) & (ranges > self.lo) & (ranges < self.hi)
        r = ranges[ok]
        return np.column_stack([r * self.cos[ok], r * self.sin[ok], np.zeros(r.size)])

    def _add_key(self, points: np.ndarray, clear: bool) -> None:
        if clear:
            self.keys.clear()
        m = _lift(self.pose)
        self.keys.append(points @ m[:3, :3].T + m[:3, 3])
        del self.keys[: -self.p["keyframes"]]
        self.map = self.sg.preprocess_points(
            np.vstack(self.keys), self.p["downsampling"], num_neighbors=10
        )
        self.key_pose = self.pose.copy()

    def step(self, ranges: np.ndarray, odometry_increment: np.ndarray):
        """Register one scan: its base-frame increment, inlier share, trust."""
        mount = self.p["mount"]
        laser_guess = geometry.compose(
            geometry.compose(geometry.inverse(mount), odometry_increment), mount
        )
        increment, inliers, ok = self._step(ranges, laser_guess)
        # The laser's motion, seen from the base: mount (+) u (+) mount^-1.
        base = geometry.compose(
            geometry.compose(mount, increment), geometry.inverse(mount)
        )
        return base, inliers, ok

    def _align(self, target, tree, points, guess):
        """Register ``points`` to a preprocessed map from ``guess``.

        Returns the matched pose, the inlier share and whether it is trusted
        (converged, enough inliers, a small residual, a bounded correction).
        """
        p = self.p
        source, _ = self.sg.preprocess_points(
            points, p["downsampling"], num_neighbors=10
        )

        def align(start, distance):
            return self.sg.align(
                target,
                source,
                tree,
                start,
                registration_type=p["registration"],
                max_correspondence_distance=distance,
                max_iterations=p["max_iterations"],
            )

        fine = p["max_correspondence_distance"]
        if p["coarse"] == "always" and p["coarse_distance"]:
            start = align(_lift(guess), p["coarse_distance"]).T_target_source
            result = align(start, fine)
        else:
            result = align(_lift(guess), fine)
            poor = result.num_inliers / max(source.size(), 1) < p["min_inlier_ratio"]
            if p["coarse"] == "when_poor" and p["coarse_distance"] and poor:
                # A poor guess: pull it in with wide correspondences first.
                start = align(_lift(guess), p["coarse_distance"]).T_target_source
                result = align(start, fine)
        matched = geometry.from_matrix(result.T_target_source)
        correction = geometry.relative(guess, matched)
        inliers = result.num_inliers / max(source.size(), 1)
        residual = np.sqrt(result.error / max(result.num_inliers, 1))
        max_shift, max_turn = p["max_correction"]
        ok = bool(
            result.converged
            and inliers >= p["min_inlier_ratio"]
            # Points scattered at random also find neighbours within the
            # distance, but their residuals fill it evenly (rms ~0.7 x it);
            # a registered structure leaves the sensor noise.
            and residual <= p["max_residual"] * fine
            and np.hypot(*correction[:2]) <= max_shift
            and abs(correction[2]) <= max_turn
        )
        return matched, inliers, ok

    def _step(self, ranges: np.ndarray, odometry_increment: np.ndarray):
        p = self.p
        points = self._points(np.asarray(ranges, np.float64))
        if self.pose is None:  # first row: the map starts here
            self.pose = np.zeros(3)
            if len(points) >= _MIN_POINTS:
                self._add_key(points, clear=True)
            return np.zeros(3), 1.0, True
        guess = geometry.compose(self.pose, odometry_increment)
        estimate, inliers, ok = guess, 0.0, False
        if len(points) >= _MIN_POINTS and self.map is not None:
            matched, inliers, ok = self._align(*self.map, points, guess)
            if ok:
                estimate = matched
            elif p["retry"]:
                # Odometry that lags (stale messages, then one catch-up jump)
                # puts its guess beyond the trusted correction, and the row
                # would fall back to the very odometry that is wrong: try
                # again from the matcher's own last motion, then from none.
                for step in (self.last, np.zeros(3)):
                    again = geometry.compose(self.pose, step)
                    matched, share, trusted = self._align(*self.map, points, again)
                    if trusted:
                        estimate, inliers, ok = matched, share, True
                        break
        increment = geometry.relative(self.pose, estimate)
        self.last = increment
        self.pose = estimate
        self.streak = 0 if ok else self.streak + 1
        reset = self.streak >= p["reset_after"]
        if len(points) >= _MIN_POINTS and (ok or reset):
            moved = geometry.relative(self.key_pose, self.pose) if self.keys else None
            if (
                reset
                or moved is None
                or np.hypot(*moved[:2]) > p["keyframe_distance"]
                or abs(moved[2]) > p["keyframe_angle"]
            ):
                self._add_key(points, clear=reset)
                self.streak = 0
        return increment, float(inliers), ok


def map_points(ranges, poses, params: dict, geometry_: dict) -> np.ndarray:
    """The 2D points of a map: scans placed at known poses, voxel-downsampled.

    Keyframes only (a scan once the pose has moved by the matcher's
    ``keyframe_distance`` or ``keyframe_angle``), so that a robot standing
    still does not weight its spot; the points of all of them downsampled to
    the matcher's ``downsampling`` voxels.

    Parameters
    ----------
    ranges : ndarray of shape (n, n_beams)
        Scans of the laser the matcher registers.
    poses : ndarray of shape (n, 3)
        Base poses ``x, y, yaw`` (radians) of the scans, in the map's frame.
    params : dict
        The matcher's settings (``ScanMatcher._params()``).
    geometry_ : dict
        The laser geometry (``ScanMatcher.geometry_``).

    Returns
    -------
    points : ndarray of shape (m, 2)
        ``x, y`` of the map points (m).
    """
    ranges = np.asarray(ranges, np.float64)
    poses = np.asarray(poses, np.float64)
    scans = _Registration(params, geometry_, ranges.shape[1])
    mount = params["mount"]
    parts, last = [], None
    for k in range(len(ranges)):
        if last is not None:
            moved = geometry.relative(last, poses[k])
            if (
                np.hypot(*moved[:2]) < params["keyframe_distance"]
                and abs(moved[2]) < params["keyframe_angle"]
            ):
                continue
        points = scans._points(ranges[k])
        if len(points) < _MIN_POINTS:
            continue
        m = _lift(geometry.compose(poses[k], mount))
        parts.append(points @ m[:3, :3].T + m[:3, 3])
        last = poses[k]
    if not parts:
        return np.zeros((0, 2))
    cloud = scans.sg.voxelgrid_sampling(np.vstack(parts), params["downsampling"])
    return np.ascontiguousarray(cloud.points()[:, :2], dtype=np.float64)


class _MapRegistration:
    """Registration of single scans to a fixed map (of the training span).

    ``correct(ranges, pose)`` registers a scan from a base-pose guess and
    returns the registered base pose and whether it is trusted (the same
    tests as the local matcher's: converged, enough inliers, a small
    residual, a bounded correction); the map stays as it is.
    """

    def __init__(self, params: dict, geometry_: dict, n_beams: int, points):
        # From the tracked pose only, no wide first pass: wide correspondences
        # in a known map pull a scan onto the wrong wall more often than they
        # rescue a poor guess (time-series CV on the Intel training span).
        params = {**params, "coarse_distance": 0.0}
        self.registration = _Registration(params, geometry_, n_beams)
        points = np.asarray(points, np.float64).reshape(-1, 2)
        self.mount = params["mount"]
        self.map = None
        if len(points) >= _MIN_POINTS:
            flat = np.column_stack([points, np.zeros(len(points))])
            self.map = self.registration.sg.preprocess_points(
                flat, params["downsampling"], num_neighbors=10
            )

    def correct(self, ranges, pose):
        """Registered base pose of one scan from the guess ``pose``, and trust."""
        points = self.registration._points(np.asarray(ranges, np.float64))
        if self.map is None or len(points) < _MIN_POINTS:
            return pose, False
        guess = geometry.compose(pose, self.mount)
        matched, _, ok = self.registration._align(*self.map, points, guess)
        if not ok:
            return pose, False
        return geometry.compose(matched, geometry.inverse(self.mount)), True


class ScanMatcher(NewParametersLoadAsDefaults, FrameTransformerMixin, BaseEstimator):
    """Body-frame motion of every row by scan-to-local-map registration.

    Parameters
    ----------
    scan : str or None, default=None
        Laser topic registered; None: the only laser topic of the frame (an
        error when there are several).
    odometry : str, default="odom"
        Odometry topic of the synchronized frame (``x, y`` and ``yaw`` or a
        quaternion): its increments are the initial guesses and the fallback.
    registration : {"ICP", "GICP", "PLANE_ICP"}, default="ICP"
        small_gicp's registration. Point-to-point ICP suits flat 2D points
        (GICP and point-to-plane need a surface that a flat scan lacks).
    downsampling : float, default=0.05
        Voxel size (m) of the scan and map points.
    coarse_distance : float, default=1.5
        Correspondence distance (m) of a first, wide registration from the
        odometry guess, which pulls in a poor guess; 0 never does it.
    coarse : {"always", "when_poor"}, default="always"
        Whether the wide registration always comes first, or only when the
        narrow one from the guess finds too few inliers (wide
        correspondences in a small room can bias the result).
    max_correspondence_distance : float, default=0.2
        Correspondence distance (m) of the final registration; also the
        distance within which a point counts as an inlier.
    max_range : float, default=30.0
        Beams at or beyond this range (m) are not used.
    keyframes : int, default=10
        Scans in the local map.
    keyframe_distance, keyframe_angle : float, default=0.3, 0.1745
        Motion (m, rad) since the last keyframe after which a trusted scan
        becomes a keyframe.
    min_inlier_ratio : float, default=0.6
        Share of the scan's points that must find a map point.
    max_residual : float, default=0.4
        Largest root-mean-square residual of the inliers, as a share of
        ``max_correspondence_distance``, of a trusted registration.
    max_correction : tuple of 2 float, default=(1.0, 0.6)
        Largest correction (m, rad) of the odometry guess that is trusted.
    reset_after : int, default=3
        Untrusted rows in a row after which the map restarts.
    retry : bool, default=True
        When the registration from the odometry guess is not trusted, register
        again from the matcher's own last increment (constant velocity) and
        from no motion, and keep the first that is trusted. Odometry that lags
        the scans (a few stale messages, then one catch-up jump: MIT CSAIL
        turns 85° in one row after four rows of none) otherwise gives a guess
        beyond ``max_correction``, and the row falls back to that odometry.
    max_iterations : int, default=30
        Iterations of each registration.
    mount : tuple of 3 float or None, default=None
        The laser's pose ``(x, y, yaw)`` in the base frame (m, rad), so that
        the matched laser motion becomes the base's; None is the base's own
        origin (as for the Freiburg recordings, whose laser poses are the
        robot's). :func:`~seq2seq_pose.make_model` passes the laser frame's
        ``attrs["mount"]`` when it has one.

    Attributes
    ----------
    scan_ : str
        The laser topic.
    geometry_ : dict
        Its ``angle_min, angle_increment, range_min, range_max``.
    columns_ : ndarray of str
        ``stamp`` (when the input has it), the odometry and matched
        increments, ``match.inliers`` and ``match.ok``.
    n_features_in_, feature_names_in_
        The input columns.

    Examples
    --------
    >>> from seq2seq_pose import SyncTopics
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> run = make_monarch_run(duration=10.0, random_state=0)
    >>> X = SyncTopics(reference="scan2").fit_transform(
    ...     {t: run[t] for t in ("scan2", "odom")})
    >>> out = ScanMatcher(scan="scan2").fit_transform(X)
    >>> list(out.columns)[1:4]
    ['odom.dx', 'odom.dy', 'odom.dyaw']
    >>> bool(out["match.ok"].mean() > 0.9)
    True
    """

    _parameter_constraints = {
        "scan": [str, None],
        "odometry": [str],
        "registration": [StrOptions({"ICP", "GICP", "PLANE_ICP"})],
        "downsampling": [Interval(Real, 0, None, closed="neither")],
        "coarse_distance": [Interval(Real, 0, None, closed="left")],
        "coarse": [StrOptions({"always", "when_poor"})],
        "max_correspondence_distance": [Interval(Real, 0, None, closed="neither")],
        "max_range": [Interval(Real, 0, None, closed="neither")],
        "keyframes": [Interval(Integral, 1, None, closed="left")],
        "keyframe_distance": [Interval(Real, 0, None, closed="left")],
        "keyframe_angle": [Interval(Real, 0, None, closed="left")],
        "min_inlier_ratio": [Interval(Real, 0, 1, closed="both")],
        "max_residual": [Interval(Real, 0, 1, closed="right")],
        "max_correction": [tuple, list],
        "reset_after": [Interval(Integral, 1, None, closed="left")],
        "retry": ["boolean"],
        "max_iterations": [Interval(Integral, 1, None, closed="left")],
        "mount": [tuple, list, None],
    }

    def __init__(
        self,
        *,
        scan=None,
        odometry="odom",
        registration="ICP",
        downsampling=0.05,
        coarse_distance=1.5,
        coarse="always",
        max_correspondence_distance=0.2,
        max_range=30.0,
        keyframes=10,
        keyframe_distance=0.3,
        keyframe_angle=0.1745,
        min_inlier_ratio=0.6,
        max_residual=0.4,
        max_correction=(1.0, 0.6),
        reset_after=3,
        retry=True,
        max_iterations=30,
        mount=None,
    ):
        self.scan = scan
        self.odometry = odometry
        self.registration = registration
        self.downsampling = downsampling
        self.coarse_distance = coarse_distance
        self.coarse = coarse
        self.max_correspondence_distance = max_correspondence_distance
        self.max_range = max_range
        self.keyframes = keyframes
        self.keyframe_distance = keyframe_distance
        self.keyframe_angle = keyframe_angle
        self.min_inlier_ratio = min_inlier_ratio
        self.max_residual = max_residual
        self.max_correction = max_correction
        self.reset_after = reset_after
        self.retry = retry
        self.max_iterations = max_iterations
        self.mount = mount

    def _params(self) -> dict:
        params = {
            name: getattr(self, name)
            for name in self._parameter_constraints
            if name not in ("scan", "odometry")
        }
        params["mount"] = np.zeros(3) if self.mount is None else self.mount_
        return params

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn the laser topic, its geometry and the output columns.

        Parameters
        ----------
        X : pandas.DataFrame
            A synchronized frame (:class:`~seq2seq_pose.SyncTopics`) with the
            laser and odometry topics; the laser geometry in
            ``X.attrs["laser"]``.
        y : None
            Ignored.

        Returns
        -------
        self : ScanMatcher
        """
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "ScanMatcher needs a synchronized pandas.DataFrame (the output of "
                f"SyncTopics), got {type(X).__name__}"
            )
        if len(self.max_correction) != 2:
            raise ConfigError(
                "ScanMatcher: max_correction must be (metres, radians); got "
                f"{self.max_correction!r}"
            )
        if self.mount is not None:
            mount = np.asarray(self.mount, np.float64)
            if mount.shape != (3,) or not np.isfinite(mount).all():
                raise ConfigError(
                    "ScanMatcher: mount must be 3 finite numbers (x, y, yaw); got "
                    f"{self.mount!r}"
                )
            self.mount_ = mount
        _backend()
        lasers = laser_topics(X.columns)
        if self.scan is None:
            if len(lasers) != 1:
                raise RecordingError(
                    f"ScanMatcher: scan=None needs exactly one laser topic in the "
                    f"frame, found {lasers}; name one with scan=..."
                )
            self.scan_ = lasers[0]
        elif self.scan not in lasers:
            raise RecordingError(
                f"ScanMatcher: scan={self.scan!r} is not a laser topic of the "
                f"frame (laser topics: {lasers})"
            )
        else:
            self.scan_ = self.scan
        geometry_ = X.attrs.get("laser", {}).get(self.scan_)
        if geometry_ is None:
            raise RecordingError(
                f"ScanMatcher: no geometry of laser {self.scan_!r} in the frame's "
                "attrs['laser'] (synchronize the recording with SyncTopics)"
            )
        self.geometry_ = dict(geometry_)
        odometry_poses(X.iloc[:1], self.odometry)  # the columns are there
        self.feature_names_in_ = np.asarray(X.columns, dtype=object)
        self.n_features_in_ = len(X.columns)
        names = [
            *([STAMP] if STAMP in X.columns else []),
            *(column(self.odometry, f) for f in INCREMENT_FIELDS),
            *(column(MATCH_TOPIC, f) for f in INCREMENT_FIELDS),
            column(MATCH_TOPIC, "inliers"),
            column(MATCH_TOPIC, "ok"),
        ]
        self.columns_ = np.asarray(names, dtype=object)
        return self

    def transform(self, X):
        """Register every row, in order, from a fresh map.

        Parameters
        ----------
        X : pandas.DataFrame
            A synchronized frame with the columns of ``fit``, rows in time
            order (one run).

        Returns
        -------
        frame : pandas.DataFrame
            The columns of ``get_feature_names_out()``.
        """
        check_is_fitted(self)
        ranges_cols = _beams(X.columns, self.scan_)
        expected = len(_beams(self.feature_names_in_, self.scan_))
        if len(ranges_cols) != expected:
            raise RecordingError(
                f"ScanMatcher: laser {self.scan_!r} has {len(ranges_cols)} beams "
                f"in the frame, {expected} in fit"
            )
        ranges = X[ranges_cols].to_numpy(np.float64)
        odom = geometry.increments(odometry_poses(X, self.odometry))
        registration = _Registration(self._params(), self.geometry_, ranges.shape[1])
        matched = np.zeros((len(X), 3))
        inliers = np.zeros(len(X))
        ok = np.zeros(len(X), dtype=bool)
        for k in range(len(X)):
            matched[k], inliers[k], ok[k] = registration.step(ranges[k], odom[k])
        out = {}
        if STAMP in X.columns:
            out[STAMP] = X[STAMP].to_numpy(np.float64)
        for j, f in enumerate(INCREMENT_FIELDS):
            out[column(self.odometry, f)] = odom[:, j]
        for j, f in enumerate(INCREMENT_FIELDS):
            out[column(MATCH_TOPIC, f)] = matched[:, j]
        out[column(MATCH_TOPIC, "inliers")] = inliers
        out[column(MATCH_TOPIC, "ok")] = ok.astype(np.float64)
        frame = pd.DataFrame(out, index=X.index)
        return frame[list(self.columns_)]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        return tags
