"""Loop closures inside a run: a place seen again, verified by registration.

Every ``keyframe_distance`` metres or ``keyframe_angle`` radians the scan
becomes a keyframe. A new keyframe looks for earlier ones within ``radius``
of its estimated pose and at least ``min_separation`` keyframes back (a
loop, not the last few metres); each candidate's neighbourhood (``submap``
keyframes around it, placed at their current estimates) is a small map,
and the new scan is registered to it, wide then narrow, from the estimated
relative pose. A registration trusted by the matcher's tests (converged,
``min_inlier_ratio`` of the points within ``distance``, a small residual)
whose correction of the estimate is consistent with the graph's
uncertainty of the new pose (Mahalanobis distance under ``gate``, with the
loop's own noise added) becomes a between-factor from the candidate to the
new node: a corridor or a row of doors looks the same a few metres on, and
a loop that moves a well-localized estimate further than it can be off is
more likely such a look-alike than a loop.
"""

from __future__ import annotations

import numpy as np

from .. import geometry
from ._registration import MIN_POINTS, ScanToMap, _lift

__all__ = ["LOOP_DEFAULTS", "LoopCloser"]

LOOP_DEFAULTS = {
    "keyframe_distance": 0.3,
    "keyframe_angle": 0.2,
    "radius": 3.0,
    "min_separation": 20,
    "submap": 5,
    "distance": 0.1,
    "min_inlier_ratio": 0.6,
    "candidates": 2,
    "per_scan": 1,  # candidates verified per scan (the rest wait their turn)
    "gate": 11.34,  # chi-square, 3 degrees of freedom, 99 %
}


class LoopCloser:
    """Keyframes of one run and the loops between them.

    Parameters
    ----------
    params : dict
        The matcher's registration settings (``ScanMatcher._params()``).
    geometry_ : dict
        The laser geometry.
    n_beams : int
        Beams per scan.
    settings : dict or None, default=None
        Overrides of :data:`LOOP_DEFAULTS`.
    """

    def __init__(self, params, geometry_, n_beams, settings=None):
        self.s = {**LOOP_DEFAULTS, **(settings or {})}
        radius = float(self.s["radius"])
        self.params = {
            **params,
            "max_correspondence_distance": float(self.s["distance"]),
            "min_inlier_ratio": float(self.s["min_inlier_ratio"]),
            "coarse": "always",
            "coarse_distance": max(float(params["coarse_distance"]), 1.0),
            "max_correction": (radius, 0.8),
        }
        self.mount = np.asarray(params["mount"], np.float64)
        self.geometry, self.n_beams = geometry_, n_beams
        self.nodes: list[int] = []
        self.points: list[np.ndarray] = []
        self.last = None  # estimated pose of the last keyframe
        self.queue: list[tuple[int, int]] = []  # (candidate, keyframe) to verify

    def is_keyframe(self, pose) -> bool:
        if self.last is None:
            return True
        moved = geometry.relative(self.last, pose)
        return bool(
            np.hypot(moved[0], moved[1]) >= self.s["keyframe_distance"]
            or abs(moved[2]) >= self.s["keyframe_angle"]
        )

    def step(self, node, points, pose, estimates, uncertainty=None):
        """Loops found while adding ``node``, the scan ``points`` (laser frame)
        at ``pose``.

        A new keyframe queues its ``candidates`` nearest earlier keyframes;
        each call verifies at most ``per_scan`` queued candidates, oldest
        first, so that a keyframe with several candidates does not make one
        scan's update several times as slow as the others (a stream's
        latency is its slowest scans). The queue keeps the newest
        ``2 * candidates``.

        ``estimates(nodes)`` gives the current estimates of earlier nodes;
        ``uncertainty(node)`` the covariance ``(3, 3)`` of a loop's
        correction of the estimate of ``node`` (None: no gate).
        Returns a list of ``(earlier node, node, relative pose)``: where
        ``node`` (this one or an earlier keyframe) lies seen from the earlier
        one.
        """
        keys = None
        if self.is_keyframe(pose) and len(points) >= MIN_POINTS:
            old = len(self.nodes) - int(self.s["min_separation"])
            if old > 0:
                keys = estimates(self.nodes)
                near = np.hypot(*(keys[:old, :2] - pose[:2]).T)
                order = [c for c in np.argsort(near) if near[c] <= self.s["radius"]]
                new = len(self.nodes)
                self.queue += [
                    (int(c), new) for c in order[: int(self.s["candidates"])]
                ]
                del self.queue[: -2 * int(self.s["candidates"])]
            self.nodes.append(int(node))
            self.points.append(points)
            self.last = np.asarray(pose, np.float64).copy()
        loops = []
        for _ in range(min(len(self.queue), int(self.s["per_scan"]))):
            c, j = self.queue.pop(0)
            if keys is None:  # not a new keyframe: every one is in the graph
                keys = estimates(self.nodes)
            # The newest keyframe is not in the graph's estimates yet: its guess.
            at = pose if j >= len(keys) else keys[j]
            found = self._verify(c, j, keys, at, uncertainty)
            if found is not None:
                loops.append((self.nodes[c], self.nodes[j], found))
        return loops

    def _verify(self, c, k, keys, pose, uncertainty):
        """The pose of keyframe ``k``'s scan (estimated at ``pose``) in the
        frame of keyframe ``c``, or None."""
        half = int(self.s["submap"]) // 2
        lo, hi = max(0, c - half), min(len(self.nodes), c + half + 1)
        parts = []
        for j in range(lo, hi):
            laser = geometry.compose(geometry.relative(keys[c], keys[j]), self.mount)
            m = _lift(laser)
            parts.append(self.points[j] @ m[:3, :3].T + m[:3, 3])
        submap = ScanToMap(
            self.params, self.geometry, self.n_beams, np.vstack(parts)[:, :2], wide=True
        )
        guess = geometry.relative(keys[c], pose)
        matched, _, ok = submap.register(self.points[k], guess)
        if not ok:
            return None
        if uncertainty is not None:
            e = geometry.relative(guess, matched)
            cov = uncertainty(self.nodes[k])
            if float(e @ np.linalg.solve(cov, e)) > self.s["gate"]:
                return None
        return matched
