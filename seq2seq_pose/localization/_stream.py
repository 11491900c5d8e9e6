"""TrackerStream: a fitted PoseTracker run online, one scan at a time."""

from __future__ import annotations

import itertools

import numpy as np

from .. import geometry
from .._warnings import warn
from ..exceptions import DataWarning, ParameterError, RecordingError
from ._front_end import _beams, odometry_poses
from ._graph import _gtsam
from ._registration import ScanToLocalMap
from ._trust import trusted_step

__all__ = ["TrackerStream", "stream_frames"]


def _finite_pose(value, what: str) -> np.ndarray:
    pose = np.asarray(value, np.float64)
    if pose.shape != (3,) or not np.isfinite(pose).all():
        raise RecordingError(
            f"TrackerStream: {what} must be 3 finite numbers (x, y, yaw); got "
            f"{np.asarray(value).tolist()!r}"
        )
    return pose


class TrackerStream:
    """A fitted :class:`PoseTracker` run online, row by row (see ``stream``).

    Each ``update`` registers the scan against the matcher's local map (when
    the kept candidate matches) and moves the pose by the candidate's
    increment; for the graph it adds the row's factors (odometry, matching,
    map, loops) and returns the optimized pose of the row. What a ROS laser
    callback calls with the odometry pose at the scan. The ``"network"``
    candidate reads windows of rows and is not streamed.

    Attributes
    ----------
    pose : ndarray of shape (3,)
        The last pose.
    covariance : ndarray of shape (3, 3) or None
        The graph's marginal covariance of the last pose (x, y, yaw in its
        own frame); None for the other candidates.

    Examples
    --------
    >>> import numpy as np
    >>> from seq2seq_pose import SyncTopics
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> from seq2seq_pose.localization import PoseTracker, odometry_poses
    >>> run = make_monarch_run(duration=20.0, random_state=0)
    >>> X = SyncTopics(reference="scan2", method="linear").fit_transform(
    ...     {t: run[t] for t in ("scan2", "odom", "ground_truth")})
    >>> y = X[["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]].to_numpy()
    >>> tracker = PoseTracker(candidates=["odometry"], horizons=(1.0,)).fit(X, y)
    >>> stream = tracker.stream(start=y[0])
    >>> odom = odometry_poses(X)
    >>> ranges = X.filter(like="scan2.range_").to_numpy()
    >>> poses = [stream.update(r, o) for r, o in zip(ranges, odom)]
    >>> bool(np.allclose(poses, tracker.predict(X, start=y[0])))
    True
    """

    def __init__(self, tracker, start, _fitted=None):
        # _fitted: (candidate, matcher) other than the tracker's, e.g. for
        # another laser (PoseTracker.predict_chunks).
        method, matcher = _fitted or (tracker.method_, tracker.matcher_)
        if method.name == "network":
            raise ParameterError(
                "PoseTracker.stream: the 'network' candidate reads windows of "
                "rows; predict offline, or refit with other candidates"
            )
        self.method = method
        self.start = _finite_pose(start, "the start pose")
        self.matcher = matcher
        self.n_beams = None
        if self.matcher is not None:
            columns = self.matcher.feature_names_in_
            self.n_beams = len(_beams(columns, self.matcher.scan_))
        self._map = None  # built on the first scan
        if hasattr(method, "run_rows"):
            _gtsam()  # imported now, not in the first scan's update
        self.reset()

    def reset(self, start=None) -> TrackerStream:
        """Start again (a new run), at ``start`` or the first start pose."""
        if start is not None:
            self.start = _finite_pose(start, "the start pose")
        self.pose = self.start.copy()
        self.fused = np.zeros(3)  # the complementary filter's chain
        self.matched = np.zeros(3)  # the matcher's chain
        self.odometry = None
        self.rows = 0
        self._matcher = None
        self._run = None
        return self

    @property
    def covariance(self):
        if self._run is None:
            return None
        return self._run.graph.covariance()

    def _check_ranges(self, ranges) -> np.ndarray:
        ranges = np.asarray(ranges, np.float64).reshape(-1)
        if self.n_beams is not None and len(ranges) != self.n_beams:
            raise RecordingError(
                f"TrackerStream: laser {self.matcher.scan_!r} gave {len(ranges)} "
                f"beams, the model was fitted on {self.n_beams}"
            )
        return ranges

    def update(self, ranges, odometry_pose) -> np.ndarray:
        """The pose after one more row: its scan ranges and odometry pose.

        Parameters
        ----------
        ranges : array-like of shape (n_beams,)
            The scan of the matcher's laser (ignored when no matching is
            kept). NaN and inf are no-return beams.
        odometry_pose : array-like of shape (3,)
            ``x, y, yaw`` (radians) of the odometry at the scan.

        Returns
        -------
        pose : ndarray of shape (3,)
            ``x, y, yaw`` (radians).
        """
        odom = _finite_pose(odometry_pose, "the odometry pose")
        u_odom = (
            np.zeros(3)
            if self.odometry is None
            else geometry.relative(self.odometry, odom)
        )
        u_match, ok, anchor = np.zeros(3), False, None
        if self.matcher is not None:
            ranges = self._check_ranges(ranges)
            if self._matcher is None:
                self._matcher = ScanToLocalMap(
                    self.matcher._params(), self.matcher.geometry_, len(ranges)
                )
            u_match, _, ok = self._matcher.step(ranges, u_odom)
            anchor = self._matcher.anchor
            trust = getattr(self.method, "front_trust", None)  # learned trust
            ok, u_match, anchor = trusted_step(
                trust, self._matcher, u_match, ok, anchor
            )
        self.odometry = odom
        first = self.rows == 0
        self.rows += 1
        name = self.method.name
        if hasattr(self.method, "run_rows"):  # a pose graph
            if first:
                self._run = self.method.run(self.matcher, len(ranges), self.start)
                self._run.first_scan(ranges)
            else:
                self.pose = self._run.update(
                    ranges, u_odom, u_match if ok else None, anchor
                )
            return self.pose.copy()
        if name == "map":
            if self._map is None:
                self._map = self.method.localizer(self.matcher, len(ranges))
            if not first:  # row 0 is the start pose
                guess = geometry.compose(self.pose, u_match)
                self.pose, _ = self._map.correct(ranges, guess)
            return self.pose.copy()
        if name == "fused":
            self.matched = geometry.compose(self.matched, u_match)
            self.fused = geometry.compose(self.fused, u_odom)
            if ok:
                pull = self.method.gain * geometry.relative(self.fused, self.matched)
                self.fused = geometry.compose(self.fused, pull)
            self.pose = geometry.compose(self.start, self.fused)
        else:
            data = {"odom": u_odom[None], "match": u_match[None], "ok": np.array([ok])}
            step = self.method.increments(data, np.arange(1))[0]
            self.pose = geometry.compose(self.pose, step)
        return self.pose.copy()


def stream_frames(tracker, fitted, start, first, frames, smooth=True):
    """The poses of consecutive frames of one run through one stream (what
    :meth:`PoseTracker.predict_chunks` returns).

    ``fitted``: the ``(candidate, matcher)`` for the frames' laser; ``first``
    the first frame, ``frames`` the rest. ``smooth``: a pose graph's rows as
    it has them at the end (else each at its time). A graph that gives
    non-finite poses falls back to the odometry, with a warning.
    """
    method, matcher = fitted
    stream = TrackerStream(tracker, start, _fitted=fitted)
    online, odometry = [], []
    for X in itertools.chain([first], frames):
        tracker._check_X(X)
        odom = odometry_poses(X, tracker.odometry)
        odometry.append(odom)
        if matcher is None:
            ranges = [None] * len(X)
        else:
            ranges = X[_beams(X.columns, matcher.scan_)].to_numpy(np.float64)
        online.extend(stream.update(r, o) for r, o in zip(ranges, odom))
    poses = np.array(online).reshape(-1, 3)
    if stream._run is None:
        return poses
    if smooth:
        poses = stream._run.trajectory()
    if not np.isfinite(poses).all():
        warn(
            "PoseTracker: the pose graph gave non-finite poses (a "
            "degenerate graph); falling back to the odometry",
            DataWarning,
        )
        poses = geometry.integrate(
            stream.start, geometry.increments(np.vstack(odometry))
        )
    return poses
