"""The pose graph of a run, optimized incrementally on GTSAM's iSAM2.

One node per row (``x, y, yaw``); between-factors for the motion of
consecutive rows (odometry, scan matching) and for loop closures; unary
factors for the start pose and for registrations to a map. Every factor but
the start has a robust (Cauchy) loss, so a registration that went wrong
pulls little. The graph is updated once per row, so the online stream and
the offline prediction run the very same updates and agree.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ConfigError

__all__ = ["PoseGraph"]


def _gtsam():
    try:
        import gtsam
    except ImportError as exc:  # pragma: no cover - gtsam is a dependency
        raise ConfigError("the pose graph needs GTSAM (pip install gtsam)") from exc
    return gtsam


class PoseGraph:
    """An incrementally optimized 2D pose graph (iSAM2).

    Parameters
    ----------
    start : array-like of shape (3,)
        Pose of node 0.
    start_sigmas : array-like of shape (3,), default=(1e-4, 1e-4, 1e-4)
        Its prior's sigmas (m, m, rad).
    start_covariance : array-like of shape (3, 3) or None, default=None
        Its prior's full covariance instead (x, y, yaw in its own frame):
        where a graph goes on from another one's marginal of that pose.
    robust : float, default=1.0
        Scale of the Cauchy loss of the other factors, in sigmas, unless a
        factor is given its own.

    Examples
    --------
    >>> import numpy as np
    >>> graph = PoseGraph([0.0, 0.0, 0.0])
    >>> graph.add_node([1.0, 0.0, 0.0])
    1
    >>> graph.between(0, 1, [1.0, 0.0, 0.0], [0.01, 0.01, 0.01])
    >>> graph.update().round(6).tolist()
    [1.0, 0.0, 0.0]
    """

    def __init__(
        self, start, start_sigmas=(1e-4, 1e-4, 1e-4), robust=1.0, start_covariance=None
    ):
        self.gtsam = gtsam = _gtsam()
        params = gtsam.ISAM2Params()
        # GTSAM's default: relinearize every 10th update. Every update costs
        # a third more time per scan and was no more accurate on the
        # training spans' graphs.
        params.relinearizeSkip = 10
        self.isam = gtsam.ISAM2(params)
        self.robust = float(robust)
        self._factors = gtsam.NonlinearFactorGraph()
        self._values = gtsam.Values()
        self.n = 0
        self._last = np.asarray(start, np.float64).reshape(3)
        self.add_node(start)
        if start_covariance is None:
            noise = self._noise(start_sigmas, robust=False)
        else:
            cov = np.asarray(start_covariance, np.float64).reshape(3, 3)
            noise = gtsam.noiseModel.Gaussian.Covariance(0.5 * (cov + cov.T))
        self._factors.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*self._last), noise))

    def _noise(self, sigmas, robust=True):
        """A diagonal noise model; Cauchy with scale ``robust`` (True: the
        graph's, False or inf: none)."""
        gtsam = self.gtsam
        base = gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, np.float64))
        scale = self.robust if robust is True else float(robust or np.inf)
        if not np.isfinite(scale):
            return base
        kernel = gtsam.noiseModel.mEstimator.Cauchy.Create(scale)
        return gtsam.noiseModel.Robust.Create(kernel, base)

    def add_node(self, guess) -> int:
        """A new node with an initial guess; its index."""
        k = self.n
        self._values.insert(k, self.gtsam.Pose2(*np.asarray(guess, np.float64)))
        self.n += 1
        return k

    def between(self, i, j, motion, sigmas, robust=True) -> None:
        """A factor: node ``j`` seen from node ``i`` is ``motion``."""
        self._factors.add(
            self.gtsam.BetweenFactorPose2(
                int(i), int(j), self.gtsam.Pose2(*motion), self._noise(sigmas, robust)
            )
        )

    def prior(self, k, pose, sigmas, robust=True) -> None:
        """A unary factor: node ``k`` is at ``pose``."""
        self._factors.add(
            self.gtsam.PriorFactorPose2(
                int(k), self.gtsam.Pose2(*pose), self._noise(sigmas, robust)
            )
        )

    def update(self, iterations: int = 1) -> np.ndarray:
        """Add the pending nodes and factors, optimize; the newest pose."""
        self.isam.update(self._factors, self._values)
        for _ in range(iterations - 1):
            self.isam.update()
        self._factors = self.gtsam.NonlinearFactorGraph()
        self._values = self.gtsam.Values()
        self._last = self.pose(self.n - 1)
        return self._last

    def pose(self, k) -> np.ndarray:
        """The current estimate of node ``k``."""
        p = self.isam.calculateEstimatePose2(int(k))
        return np.array([p.x(), p.y(), p.theta()])

    def poses(self, nodes) -> np.ndarray:
        """Current estimates ``(len(nodes), 3)`` of several nodes."""
        return np.array([self.pose(k) for k in nodes]).reshape(-1, 3)

    def trajectory(self) -> np.ndarray:
        """The current estimates of every node, ``(n, 3)``."""
        values = self.isam.calculateEstimate()
        return np.array(
            [
                [p.x(), p.y(), p.theta()]
                for p in (values.atPose2(k) for k in range(self.n))
            ]
        ).reshape(-1, 3)

    def covariance(self, k=None) -> np.ndarray:
        """Marginal covariance ``(3, 3)`` of node ``k`` (default the newest), in
        its own frame (x, y, yaw)."""
        k = self.n - 1 if k is None else int(k)
        return np.asarray(self.isam.marginalCovariance(k), np.float64)
