"""Registration of 2D scans on small_gicp: to a local map along a run, to a fixed map.

Each scan becomes 2D points (z = 0) in the laser frame, from its ranges and
the laser geometry (``angle_min``, ``angle_increment``, ``range_min``,
``range_max``). :class:`ScanToLocalMap` registers the scans of one run, in
order, against the last keyframe scans (the front end's matcher);
:class:`ScanToMap` registers single scans against a fixed map of 2D points
(the training span's map, or a submap of keyframes for a loop closure);
:func:`map_points` places scans at known poses to build such a map.

A registration is **trusted** only when it converged, a share of at least
``min_inlier_ratio`` of the scan's points found a map point within the narrow
distance, the residual of those inliers is small, and its correction of the
guess is bounded: a few wrong registrations dominate every long-range error,
so catching them matters as much as the accuracy of the good ones.
"""

from __future__ import annotations

import numpy as np

from .. import geometry
from ..exceptions import ConfigError
from ._trust import TRUST_FEATURES, registration_features

__all__ = ["MIN_POINTS", "ScanToLocalMap", "ScanToMap", "map_points"]

MIN_POINTS = 20  # fewer valid beams than this: too little to register


def _backend():
    try:
        import small_gicp
    except ImportError as exc:  # pragma: no cover - small_gicp is a dependency
        raise ConfigError(
            "ScanMatcher needs small_gicp (pip install small_gicp)"
        ) from exc
    return small_gicp


def _lift(pose) -> np.ndarray:
    """SE(2) pose -> 4x4 SE(3) matrix (a rotation about z)."""
    m = np.eye(4)
    m3 = geometry.to_matrix(pose)
    m[:2, :2], m[:2, 3] = m3[:2, :2], m3[:2, 2]
    return m


class ScanToLocalMap:
    """The matcher's state along one run: its local map and last pose.

    ``step(ranges, odometry_increment)`` registers one scan and returns its
    increment, inlier share and trust; used row by row by
    :class:`ScanMatcher` and by streaming. After a trusted step, ``anchor`` is
    ``(row, motion)``: the row of the newest keyframe of the local map and
    the base's motion from it to this row. A scan registered to a map errs
    by a jitter that does not add up from row to row; measured from its
    keyframe, the error is that jitter alone (the pose graph's matcher
    factors).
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
        self.row = -1  # rows registered so far, minus one
        self.key_row = None  # row of the newest keyframe
        self.anchor = None
        # The row's registration whether trusted or not, for a learned trust
        # (``features()``; ``candidate``: its base increment, keyframe row and
        # base motion from that keyframe, as ``anchor`` where trusted).
        self.candidate = None
        self._last = None
        self._chosen = None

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
        self.map = self.prepare(np.vstack(self.keys), target=True)
        self.key_pose = self.pose.copy()
        self.key_row = self.row

    def step(self, ranges: np.ndarray, odometry_increment: np.ndarray):
        """Register one scan: its base-frame increment, inlier share, trust."""
        mount = self.p["mount"]
        laser_guess = geometry.compose(
            geometry.compose(geometry.inverse(mount), odometry_increment), mount
        )
        increment, inliers, ok = self._step(ranges, laser_guess)
        # The laser's motion, seen from the base: mount (+) u (+) mount^-1.
        back = geometry.inverse(mount)
        base = geometry.compose(geometry.compose(mount, increment), back)
        if self.anchor is not None:
            row, motion = self.anchor
            self.anchor = (row, geometry.compose(geometry.compose(mount, motion), back))
        if self.candidate is not None:
            u, row, motion = self.candidate
            self.candidate = (
                geometry.compose(geometry.compose(mount, u), back),
                row,
                geometry.compose(geometry.compose(mount, motion), back),
            )
        return base, inliers, ok

    def prepare(self, points: np.ndarray, target: bool = False):
        """Points ``(m, 3)`` downsampled for registration: a small_gicp cloud,
        and for a ``target`` ``(cloud, tree)``.

        Only what the registration reads is computed: point-to-point ICP
        needs neither normals nor covariances (their estimation costs far
        more than the downsampling, and most of a scan's registration time),
        point-to-plane ICP needs the target's normals, GICP both sides'
        covariances.
        """
        kind, size = self.p["registration"], self.p["downsampling"]
        if kind == "GICP" or (target and kind == "PLANE_ICP"):
            cloud, tree = self.sg.preprocess_points(points, size, num_neighbors=10)
            return (cloud, tree) if target else cloud
        cloud = self.sg.voxelgrid_sampling(points, size)
        return (cloud, self.sg.KdTree(cloud)) if target else cloud

    def features(self):
        """The trust features (:data:`TRUST_FEATURES`) of the last
        registration (of the last ``step``'s row: its trusted one, else the
        one from its odometry guess); NaN where there was none."""
        if self._chosen is None:
            return np.full(len(TRUST_FEATURES), np.nan)
        return registration_features(*self._chosen)

    def _align(self, target, tree, points, guess):
        """Register ``points`` to a preprocessed map from ``guess``.

        Returns the matched pose, the inlier share and whether it is trusted
        (converged, enough inliers, a small residual, a bounded correction).
        """
        p = self.p
        source = self.prepare(points)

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
        # What the trust features need, computed only when asked for.
        self._last = (result, source.size(), tree, points, matched, guess, fine)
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
        self.row += 1
        self.anchor = self.candidate = self._chosen = None
        points = self._points(np.asarray(ranges, np.float64))
        if self.pose is None:  # first row: the map starts here
            self.pose = np.zeros(3)
            if len(points) >= MIN_POINTS:
                self._add_key(points, clear=True)
            return np.zeros(3), 1.0, True
        guess = geometry.compose(self.pose, odometry_increment)
        estimate, inliers, ok = guess, 0.0, False
        chosen = None
        if len(points) >= MIN_POINTS and self.map is not None:
            matched, inliers, ok = self._align(*self.map, points, guess)
            chosen, self._chosen = matched, self._last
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
                        chosen, self._chosen = matched, self._last
                        break
        if chosen is not None and self.key_row is not None:
            self.candidate = (
                geometry.relative(self.pose, chosen),
                self.key_row,
                geometry.relative(self.key_pose, chosen),
            )
        increment = geometry.relative(self.pose, estimate)
        self.last = increment
        self.pose = estimate
        if ok and self.key_row is not None:
            self.anchor = (self.key_row, geometry.relative(self.key_pose, estimate))
        self.streak = 0 if ok else self.streak + 1
        reset = self.streak >= p["reset_after"]
        if len(points) >= MIN_POINTS and (ok or reset):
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
    scans = ScanToLocalMap(params, geometry_, ranges.shape[1])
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
        if len(points) < MIN_POINTS:
            continue
        m = _lift(geometry.compose(poses[k], mount))
        parts.append(points @ m[:3, :3].T + m[:3, 3])
        last = poses[k]
    if not parts:
        return np.zeros((0, 2))
    cloud = scans.sg.voxelgrid_sampling(np.vstack(parts), params["downsampling"])
    return np.ascontiguousarray(cloud.points()[:, :2], dtype=np.float64)


class ScanToMap:
    """Registration of single scans to a fixed map of 2D points.

    ``correct(ranges, pose)`` registers a scan from a base-pose guess and
    returns the registered base pose and whether it is trusted (the same
    tests as the local matcher's: converged, enough inliers, a small
    residual, a bounded correction); the map stays as it is.

    Parameters
    ----------
    params : dict
        The matcher's settings (``ScanMatcher._params()``), with any
        override (e.g. ``max_correspondence_distance``).
    geometry_ : dict
        The laser geometry.
    n_beams : int
        Beams per scan.
    points : array-like of shape (m, 2)
        The map (m), in the frame of the poses given to :meth:`correct`.
    wide : bool, default=False
        Whether a wide first pass (``params["coarse_distance"]``) pulls in a
        poor guess. Off for the training span's map: wide correspondences in
        a known map pull a scan onto the wrong wall more often than they
        rescue a poor guess (time-series CV on the Intel training span). On
        for a loop closure, whose guess has the drift of a whole loop.
    """

    def __init__(
        self,
        params: dict,
        geometry_: dict,
        n_beams: int,
        points,
        wide=False,
        trust=None,
        record=False,
    ):
        params = dict(params) if wide else {**params, "coarse_distance": 0.0}
        # A learned trust (RegistrationTrust) vetoes what the fixed tests
        # trust; with it or ``record``, ``last`` is the last registration's
        # base pose, trust features and the fixed tests' verdict (None: no
        # registration).
        self.trust, self.record, self.last = trust, record, None
        self.registration = ScanToLocalMap(params, geometry_, n_beams)
        points = np.asarray(points, np.float64).reshape(-1, 2)
        self.mount = params["mount"]
        self.map = None
        if len(points) >= MIN_POINTS:
            flat = np.column_stack([points, np.zeros(len(points))])
            self.map = self.registration.prepare(flat, target=True)

    def points(self, ranges) -> np.ndarray:
        """The scan's points in the laser frame, ``(m, 3)`` with z = 0."""
        return self.registration._points(np.asarray(ranges, np.float64))

    def register(self, points, pose):
        """Registered base pose of laser ``points`` from the guess ``pose``.

        Returns the pose, its inlier share and whether it is trusted; the
        guess itself, 0 and False where the map or the scan is too small.
        """
        self.last = None
        if self.map is None or len(points) < MIN_POINTS:
            return pose, 0.0, False
        guess = geometry.compose(pose, self.mount)
        matched, inliers, ok = self.registration._align(*self.map, points, guess)
        base = geometry.compose(matched, geometry.inverse(self.mount))
        if self.trust is not None or self.record:
            features = registration_features(*self.registration._last)
            self.last = (base, features, ok)
            if self.trust is not None and ok:
                ok = self.trust.trusted_one(features)
        if not ok:
            return pose, inliers, False
        return base, inliers, True

    def correct(self, ranges, pose):
        """Registered base pose of one scan from the guess ``pose``, and trust."""
        matched, _, ok = self.register(self.points(ranges), pose)
        return matched, ok
