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

    def is_keyframe(self, pose) -> bool:
        if self.last is None:
            return True
        moved = geometry.relative(self.last, pose)
        return bool(
            np.hypot(moved[0], moved[1]) >= self.s["keyframe_distance"]
            or abs(moved[2]) >= self.s["keyframe_angle"]
        )

    def step(self, node, points, pose, estimates, uncertainty=None):
        """Loops of the scan ``points`` (laser frame) of ``node`` at ``pose``.

        ``estimates(nodes)`` gives the current estimates of earlier nodes;
        ``uncertainty()`` the covariance ``(3, 3)`` of ``pose`` and of a loop
        (None: no gate).
        Returns a list of ``(earlier node, relative pose)``: where ``node``
        lies seen from the earlier one. Not a keyframe: no loops.
        """
        if not self.is_keyframe(pose):
            return []
        if len(points) < MIN_POINTS:
            return []
        loops = []
        old = len(self.nodes) - int(self.s["min_separation"])
        if old > 0:
            keys = estimates(self.nodes)
            near = np.hypot(*(keys[:old, :2] - pose[:2]).T)
            order = [int(c) for c in np.argsort(near) if near[c] <= self.s["radius"]]
            for c in order[: int(self.s["candidates"])]:
                found = self._verify(c, keys, points, pose, uncertainty)
                if found is not None:
                    loops.append((self.nodes[c], found))
        self.nodes.append(int(node))
        self.points.append(points)
        self.last = np.asarray(pose, np.float64).copy()
        return loops

    def _verify(self, c, keys, points, pose, uncertainty):
        """The pose of the scan in the frame of keyframe ``c``, or None."""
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
        matched, _, ok = submap.register(points, guess)
        if not ok:
            return None
        if uncertainty is not None:
            e = geometry.relative(guess, matched)
            cov = uncertainty()
            if float(e @ np.linalg.solve(cov, e)) > self.s["gate"]:
                return None
        return matched
