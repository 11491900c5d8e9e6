"""The ``"graph"`` candidate: every source of motion and pose fused in one pose graph.

Odometry wins short time gaps, a map and loop closures win long ones: rather
than choosing one, the graph takes each where it is good, weighted by noise
models learned on the training span (:mod:`._noise`):

- a between-factor per row from the odometry increment,
- a between-factor per row from the scan matcher's increment, where the
  front end trusts its registration,
- a unary factor per row from the registration of the scan to the map of
  the training span (its scans at their target poses), where trusted,
- a between-factor per verified loop closure inside the run
  (:class:`~seq2seq_pose.localization.LoopCloser`).

:class:`FusionRun` adds one row at a time (iSAM2), so the stream and the
offline prediction run the same updates: online each row gets the estimate
of its time, offline the whole run is returned as the graph has it at the
end (smoothed). Without ground truth the same graph runs with default noise
and no map.
"""

from __future__ import annotations

import numpy as np

from .. import geometry
from .._warnings import warn
from ..exceptions import DataWarning
from ._graph import PoseGraph
from ._loops import LOOP_DEFAULTS, LoopCloser
from ._noise import DEFAULT_NOISE, fit_noise_models, step_sigmas
from ._registration import ScanToMap, map_points
from ._trust import apply_front_trust

__all__ = ["SEGMENT", "FusionRun", "GraphCandidate"]

# Refresh the cached keyframe estimates this often (in keyframes) between
# loop closures: they move little without one.
_REFRESH = 50

# Rows one graph holds: 10 minutes of a 10 Hz laser. Then its rows are frozen
# (see FusionRun); the shipped recordings' test spans are shorter.
SEGMENT = 6000

# Sigmas (m, m, rad) of the last pose where a graph goes on after GTSAM
# failed: held loosely, so that the next registrations to a map move it.
_RESTART_SIGMAS = (0.1, 0.1, 0.05)


def _rows_of(array, rows):
    """``array[rows]``, a view where the rows are consecutive (a whole run:
    a copy of a long recording's beams is hundreds of MiB)."""
    rows = np.asarray(rows)
    if len(rows) and np.array_equal(rows, np.arange(rows[0], rows[0] + len(rows))):
        return array[rows[0] : rows[0] + len(rows)]
    return array[rows]


class FusionRun:
    """One run through the pose graph: one row in, its pose out.

    The graph holds at most ``segment`` rows. Then its rows are frozen at
    their smoothed estimates and a new graph goes on from the last one, with
    that pose's marginal covariance as its prior: an iSAM2 update (GTSAM
    4.3) takes time in proportion to the rows the graph holds (it walks the
    whole Bayes tree), and every row holds memory. A frozen row is
    no longer smoothed, but it stays a place to close loops on: a loop to a
    frozen keyframe, and a matcher factor from a frozen keyframe, become
    unary factors on the new row, as a map registration is.

    Where GTSAM cannot solve the graph (an indeterminate system: a long run
    with nothing but odometry leaves the pose's uncertainty too large beside
    the start's), the rows so far are frozen at their online poses and a new
    graph goes on from the guess of the row, with a :class:`DataWarning`.

    Parameters
    ----------
    noise : dict
        ``odometry`` and ``matcher`` step models ``(2, 3)``, ``map`` and
        ``loop`` sigmas ``(2,)`` (m, rad).
    start : array-like of shape (3,)
        Pose of the first row.
    points_of : callable
        Scan ranges -> points in the laser frame.
    localizer : ScanToMap or None
        Registration to the training span's map (None: no map).
    loops : LoopCloser or None
        Loop closure inside the run (None: none).
    robust : float, default=3.0
        Cauchy scale (in sigmas) of the motion factors (odometry, matcher);
        the map and loop factors have scale 1: a registration that went wrong
        is a gross error, a motion a few sigmas off is not.
    segment : int, default=SEGMENT
        Rows a graph holds before its rows are frozen (at least 2).
    """

    def __init__(
        self,
        noise,
        start,
        points_of,
        localizer=None,
        loops=None,
        robust=3.0,
        segment=SEGMENT,
    ):
        self.noise, self.points_of = noise, points_of
        self.localizer, self.loops = localizer, loops
        self.robust = robust
        self.segment = max(int(segment), 2)
        self.graph = PoseGraph(start, robust=1.0)
        self.past = np.zeros((0, 3))  # the frozen rows' poses
        self.pose = self.graph.update()
        self.online = [self.pose]  # the graph's rows, each as it was online
        self.keys = np.zeros((0, 3))  # cached estimates of the keyframes
        self.fresh = 0
        self.map_hits: list[tuple[int, np.ndarray]] = []
        self.loop_hits: list[tuple[int, int, np.ndarray]] = []
        self.map_tries: list[tuple] = []  # (row, pose, features, fixed verdict)

    def _poses(self, rows) -> np.ndarray:
        """Current estimates of ``rows`` (frozen or in the graph)."""
        rows = np.asarray(rows, dtype=np.int64)
        out = np.empty((len(rows), 3))
        frozen = rows < len(self.past)
        out[frozen] = self.past[rows[frozen]]
        if not frozen.all():
            out[~frozen] = self.graph.poses(rows[~frozen] - len(self.past))
        return out

    def _estimates(self, nodes):
        if len(self.keys) != len(nodes) or self.fresh >= _REFRESH:
            self.keys, self.fresh = self._poses(nodes), 0
        return self.keys

    def _gate(self, node) -> np.ndarray:
        """Covariance of a loop's correction of the estimate of ``node``: the
        graph's uncertainty of it and the loop's own noise. The newest node
        is not optimized yet: the uncertainty of the one before."""
        s = self.noise["loop"]
        own = np.diag([s[0] ** 2, s[0] ** 2, s[1] ** 2])
        k = min(node - len(self.past), self.graph.n - 2)
        try:
            return self.graph.covariance(max(k, 0)) + own
        except RuntimeError:  # GTSAM: no marginal; the strictest gate
            return own

    def _tie(self, i, k, motion, sigmas, **kw) -> None:
        """Row ``k`` (in the graph) seen from row ``i`` is ``motion``: a
        between-factor, or a unary factor where ``i`` is frozen."""
        off = len(self.past)
        if i >= off:
            self.graph.between(i - off, k - off, motion, sigmas, **kw)
        else:
            pose = geometry.compose(self.past[i], motion)
            self.graph.prior(k - off, pose, sigmas, **kw)

    def _freeze(self) -> None:
        """Freeze the graph's rows but the last; go on from it."""
        graph = self.graph
        try:
            poses = graph.trajectory()
            cov = graph.covariance(graph.n - 1)
        except RuntimeError as exc:  # GTSAM
            self._restart(self.online[-1], exc, keep=len(self.online) - 1)
            return
        self._go_on(poses[:-1], PoseGraph(poses[-1], start_covariance=cov))

    def _go_on(self, frozen, graph) -> None:
        self.past = np.vstack([self.past, frozen])
        self.graph = graph
        self.pose = graph.update()
        self.online = [self.pose]

    def _restart(self, pose, exc, keep) -> None:
        """GTSAM failed: freeze the first ``keep`` rows of the graph at their
        online poses, go on from ``pose``, held loosely."""
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else "failed"
        warn(
            f"PoseTracker: GTSAM could not solve the pose graph at row "
            f"{len(self.past) + keep} ({reason}); the rows before keep their "
            "online poses and a new graph goes on from there",
            DataWarning,
        )
        graph = PoseGraph(pose, start_sigmas=_RESTART_SIGMAS)
        self._go_on(np.array(self.online[:keep]).reshape(-1, 3), graph)

    def first_scan(self, ranges) -> None:
        """The scan of the first row: a keyframe that later ones may close on."""
        if self.loops is not None and ranges is not None:
            self.loops.step(0, self.points_of(ranges), self.pose, self._estimates)
            self.keys = self._poses(self.loops.nodes)

    def update(self, ranges, u_odom, u_match=None, anchor=None) -> np.ndarray:
        """The pose of the next row.

        Parameters
        ----------
        ranges : ndarray of shape (n_beams,) or None
            The row's scan (None: no scan).
        u_odom : array-like of shape (3,)
            Odometry increment since the previous row.
        u_match : array-like of shape (3,) or None
            The front end's increment, where it trusts its registration.
        anchor : (int, array-like of shape (3,)) or None
            Where the front end trusts it: the row of its keyframe (of this
            run) and the motion from it.
        """
        if self.graph.n >= self.segment:
            self._freeze()
        graph, noise = self.graph, self.noise
        u_odom = np.asarray(u_odom, np.float64)
        # Registered from the front end's own motion where it has one.
        step = u_odom if u_match is None else np.asarray(u_match, np.float64)
        guess = geometry.compose(self.pose, step)
        points = None if ranges is None else self.points_of(ranges)
        z, registered, tried = None, False, None
        if self.localizer is not None and points is not None:
            z, _, registered = self.localizer.register(points, guess)
            tried = self.localizer.last
        off = len(self.past)
        k = graph.add_node(guess) + off
        if tried is not None:  # every registration, trusted or not
            self.map_tries.append((k, *tried))
        kw = {"robust": self.robust}
        sigmas = step_sigmas(noise["odometry"], u_odom)[0]
        graph.between(k - off - 1, k - off, u_odom, sigmas, **kw)
        if anchor is not None and 0 <= anchor[0] < k:
            row, motion = anchor
            self._tie(row, k, motion, step_sigmas(noise["matcher"], motion)[0], **kw)
        if registered:
            s = noise["map"]
            graph.prior(k - off, z, (s[0], s[0], s[1]))
            self.map_hits.append((k, z))
        loops = []
        if self.loops is not None and points is not None:
            found = self.loops.step(k, points, guess, self._estimates, self._gate)
            s = noise["loop"]
            for i, j, z in found:
                if j < off:  # found on a row frozen since: too late
                    continue
                self._tie(i, j, z, (s[0], s[0], s[1]))
                self.loop_hits.append((i, j, z))
                loops.append((i, j, z))
        try:
            self.pose = graph.update(iterations=3 if loops else 1)
        except RuntimeError as exc:  # GTSAM: an indeterminate system
            self._restart(guess, exc, keep=graph.n - 1)
            return self.pose
        self.online.append(self.pose)
        if self.loops is not None and self.loops.nodes and self.loops.nodes[-1] == k:
            if loops:  # a loop moves the old keyframes: read them again
                self.keys = self._poses(self.loops.nodes)
                self.fresh = 0
            else:
                self.keys = np.vstack([self.keys, self.pose[None]])
                self.fresh += 1
        return self.pose

    def trajectory(self) -> np.ndarray:
        """Every row's pose as the graph has it now (smoothed; frozen rows as
        they were frozen)."""
        return np.vstack([self.past, self.graph.trajectory()])


class GraphCandidate:
    """The ``"graph"`` candidate of the tracker (see the module).

    ``fit(data, truth, rows)`` learns the noise of the odometry and of the
    matcher on ``rows`` and builds the map of their scans; ``poses(data,
    rows, start)`` runs the graph over ``rows``. ``truth=None`` or
    ``trained=False``: default noise (and no map without truth). The sigmas
    of the map and loop factors are learned by the tracker from out-of-fold
    registrations (``learned``).
    """

    name = "graph"  # or another of the tracker's graphs
    trained = True  # learns its noise (files of earlier releases: they did)
    segment = SEGMENT  # rows a graph holds (see FusionRun)
    # Learned registration trust (RegistrationTrust, None: the fixed tests)
    # of the front end and of the map; ``record``: keep every map
    # registration's features (``FusionRun.map_tries``). Class defaults, so
    # that files written before them load as the fixed tests.
    front_trust = map_trust = None
    record = False

    def __init__(
        self,
        use_map=True,
        use_loops=True,
        loops=None,
        robust=3.0,
        learned=None,
        map_distance=0.2,
        name=None,
        trained=True,
        segment=SEGMENT,
    ):
        self.use_map, self.use_loops = use_map, use_loops
        self.trained = trained
        self.segment = segment
        self.map_distance = map_distance
        self.loop_settings = {**LOOP_DEFAULTS, **(loops or {})}
        self.robust = robust
        self.noise = {k: np.array(v, np.float64) for k, v in DEFAULT_NOISE.items()}
        for key, value in (learned or {}).items():
            self.noise[key] = np.asarray(value, np.float64)
        self.points = None
        self.name = name or ("graph" if use_map else "graph without map")

    def fit(self, data, truth, rows, stamps=None):
        if truth is None or not self.trained:
            return self
        data = apply_front_trust(self.front_trust, data)
        # Keyframe rows relative to the fitting rows (all before ``rows[-1]``).
        anchors = data["anchor"][rows] - rows[0]
        anchors[(data["anchor"][rows] < rows[0]) | (data["anchor"][rows] < 0)] = -1
        models = fit_noise_models(
            data["odom"][rows], truth[rows], anchors, data["anchor_motion"][rows]
        )
        self.noise.update(odometry=models["odometry"], matcher=models["matcher"])
        if self.use_map:
            matcher = data["matcher"]
            self.points = map_points(
                data["ranges"][rows], truth[rows], matcher._params(), matcher.geometry_
            )
        return self

    def run(self, matcher, n_beams, start) -> FusionRun:
        """A fresh run of the graph for a fitted matcher's laser."""
        params, geometry_ = matcher._params(), matcher.geometry_
        localizer = None
        if self.use_map and self.points is not None and len(self.points):
            localizer = ScanToMap(
                {**params, "max_correspondence_distance": self.map_distance},
                geometry_,
                n_beams,
                self.points,
                trust=self.map_trust,
                record=self.record,
            )
        loops = (
            LoopCloser(params, geometry_, n_beams, self.loop_settings)
            if self.use_loops
            else None
        )
        points_of = ScanToMap(params, geometry_, n_beams, np.zeros((0, 2))).points
        return FusionRun(
            self.noise, start, points_of, localizer, loops, self.robust, self.segment
        )

    def run_rows(self, data, rows, start):
        """Run the graph over ``rows``: the run, and each row's online pose."""
        data = apply_front_trust(self.front_trust, data)
        ranges = _rows_of(data["ranges"], rows)
        odom, match, ok = data["odom"][rows], data["match"][rows], data["ok"][rows]
        anchors, motions = data["anchor"][rows] - rows[0], data["anchor_motion"][rows]
        run = self.run(data["matcher"], ranges.shape[1], np.asarray(start, np.float64))
        run.first_scan(ranges[0])
        online = np.empty((len(rows), 3))
        online[0] = run.pose
        for k in range(1, len(rows)):
            trusted = bool(ok[k])
            anchor = (int(anchors[k]), motions[k]) if trusted else None
            u = match[k] if trusted else None
            online[k] = run.update(ranges[k], odom[k], u, anchor)
        return run, online

    def poses(self, data, rows, start, smooth=True):
        """Poses of ``rows`` from ``start``: smoothed, or each at its time."""
        run, online = self.run_rows(data, rows, start)
        return run.trajectory() if smooth else online

    def summary(self):
        out = {
            "noise": {k: np.round(v, 8).tolist() for k, v in self.noise.items()},
        }
        if self.points is not None:
            out["map_points"] = len(self.points)
        out["trust"] = {
            "front end": "fixed" if self.front_trust is None else "learned",
            "map": "fixed" if self.map_trust is None else "learned",
        }
        return out
