"""The single-source candidates of the tracker
(:class:`~seq2seq_pose.localization.PoseTracker`): one way each to get the
increments of a run (the fused one is the graph of :mod:`._fusion`)."""

from __future__ import annotations

import numpy as np
from sklearn.base import clone

from .. import geometry
from ..metrics import relation_score
from ._registration import ScanToMap, map_points

__all__ = ["NEEDS_MATCHING", "SINGLE_SOURCES", "Method"]

SINGLE_SOURCES = (
    "odometry",
    "calibrated odometry",
    "scan matching",
    "learned",
    "fused",
    "map",
)
NEEDS_MATCHING = {
    "scan matching",
    "learned",
    "fused",
    "map",
    "graph",
    "graph without map",
    "gaussian graph",
    "untrained graph",
}


def _fit_correction(base, features, truth, window, alpha):
    """``A`` (3 x p) so that ``base + features @ A.T`` moves like ``truth``.

    Over each block of ``window`` rows, the relative motion of ``truth`` is
    compared with that of the integrated ``base`` increments; a correction
    ``delta_k = A f_k`` of row ``k`` moves the block's end (in the frame of
    its start) by ``J_k delta_k`` to first order, with ``J_k = [[R(phi),
    perp(p_end - p_k)], [0, 0, 1]]``: linear in ``A``.
    """
    n, p = features.shape
    rows, rhs = [], []
    for a in range(0, n - window, window):
        b = a + window
        local = geometry.integrate(np.zeros(3), base[a : b + 1])  # frame of row a
        want = geometry.relative(truth[a], truth[b])
        have = local[-1]
        e = np.array(
            [*(want[:2] - have[:2]), geometry.angle_difference(want[2], have[2])]
        )
        k = np.arange(1, window + 1)
        phi = local[k - 1, 2]  # heading before each step
        c, s = np.cos(phi), np.sin(phi)
        lever = local[-1, :2] - local[k, :2]
        J = np.zeros((window, 3, 3))
        J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1] = c, -s, s, c
        J[:, 0, 2], J[:, 1, 2] = -lever[:, 1], lever[:, 0]
        J[:, 2, 2] = 1.0
        design = np.einsum("kij,kq->ijq", J, features[a + 1 : b + 1]).reshape(3, 3 * p)
        rows.append(design)
        rhs.append(e)
    if not rows:
        return np.zeros((3, p))
    D, e = np.vstack(rows), np.concatenate(rhs)
    scale = np.sqrt((D**2).mean(axis=0))
    scale[scale < 1e-12] = 1.0  # a feature that never moves (dy of a diff drive)
    Ds = D / scale
    gram = Ds.T @ Ds + alpha * len(e) * np.eye(Ds.shape[1])
    coef = np.linalg.lstsq(gram, Ds.T @ e, rcond=None)[0]
    return (coef / scale).reshape(3, p)


_GAINS = (0.01, 0.03, 0.1, 0.3)  # of the complementary filter ("fused")


def _complementary(odom, match, ok, gain):
    """Increments of a complementary filter: odometry at short range, matching at long.

    Each row moves the pose by the odometry increment, then pulls it by
    ``gain`` of the way towards the matched chain (both chains start at the
    same pose; rows whose registration was not trusted pull nothing): the
    odometry's smooth short-range motion, the matcher's long-range drift.
    """
    n = len(odom)
    fused, matched = np.zeros((n, 3)), geometry.integrate(np.zeros(3), match)
    pose = np.zeros(3)
    for k in range(1, n):
        pose = geometry.compose(pose, odom[k])
        if ok[k]:
            pose = geometry.compose(pose, gain * geometry.relative(pose, matched[k]))
        fused[k] = pose
    return geometry.increments(fused)


class _Method:
    """One way to get increments: ``fit(data, truth, rows)``, then
    ``increments(data, rows)``."""

    # Defaults of attributes added later: a method in an older model file
    # has none of them.
    points = None
    map_distance = 0.2

    def __init__(
        self,
        name,
        window,
        alpha,
        horizons=(1.0, 10.0),
        network=None,
        map_distance=0.2,
    ):
        self.name, self.window, self.alpha = name, window, alpha
        self.map_distance = map_distance
        self.horizons = horizons
        self.A, self.gain = None, None
        self.network, self.net = network, None
        self.points = None  # of the "map" candidate: (m, 2)

    def _parts(self, data, rows):
        odom, match = data["odom"][rows], data.get("match")
        match = None if match is None else match[rows]
        if self.name == "odometry":
            return odom, None
        if self.name == "calibrated odometry":
            return odom, odom
        if self.name == "scan matching":
            return match, None
        if self.name == "learned":
            return match, np.hstack([match, odom])
        return odom, None  # fused: the filter below

    def fit(self, data, truth, rows, stamps=None):
        if self.name == "map":
            matcher = data["matcher"]
            self.points = map_points(
                data["ranges"][rows], truth[rows], matcher._params(), matcher.geometry_
            )
            return self
        if self.name == "network":
            # The network learns the correction of the odometry increment.
            target = geometry.increments(truth[rows]) - data["odom"][rows]
            target[0] = 0.0
            target[:, 2] = geometry.wrap_angle(target[:, 2])
            self.net = clone(self.network).fit(data["X"].iloc[rows], target)
            return self
        if self.name == "fused":
            # The gain that scores best on the fitting rows themselves.
            t = np.arange(len(rows), dtype=float) if stamps is None else stamps[rows]
            scores = {}
            for gain in _GAINS:
                self.gain = gain
                poses = geometry.integrate(truth[rows[0]], self.increments(data, rows))
                scores[gain] = relation_score(t, truth[rows], poses, self.horizons)[
                    "score"
                ]
            self.gain = min(scores, key=scores.get)
            return self
        base, features = self._parts(data, rows)
        if features is not None:
            self.A = _fit_correction(
                base, features, truth[rows], self.window, self.alpha
            )
        return self

    def poses(self, data, rows, start):
        """Poses of ``rows`` from the pose ``start`` of the first."""
        if self.name != "map":
            return geometry.integrate(start, self.increments(data, rows))
        localizer = self.localizer(data["matcher"], data["ranges"].shape[1])
        ranges, match = data["ranges"][rows], data["match"][rows]
        poses = np.empty((len(rows), 3))
        poses[0] = pose = np.asarray(start, np.float64)
        for k in range(1, len(rows)):
            pose, _ = localizer.correct(ranges[k], geometry.compose(pose, match[k]))
            poses[k] = pose
        return poses

    def localizer(self, matcher, n_beams) -> ScanToMap:
        params = {**matcher._params(), "max_correspondence_distance": self.map_distance}
        return ScanToMap(params, matcher.geometry_, n_beams, self.points)

    def increments(self, data, rows):
        if self.name == "map":  # the chain it corrects
            return data["match"][rows]
        if self.name == "network":
            correction = np.asarray(self.net.predict(data["X"].iloc[rows]), float)
            return data["odom"][rows] + correction.reshape(len(rows), 3)
        if self.name == "fused":
            return _complementary(
                data["odom"][rows], data["match"][rows], data["ok"][rows], self.gain
            )
        base, features = self._parts(data, rows)
        if features is None:
            return base
        return base + features @ self.A.T

    def summary(self):
        if self.points is not None:
            return {"map_points": len(self.points)}
        if self.gain is not None:
            return {"gain": self.gain}
        return None if self.A is None else {"A": np.round(self.A, 6).tolist()}


Method = _Method  # the public name; _Method is the class path of model files
