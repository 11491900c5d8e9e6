"""Noise models of the pose graph's factors, fitted on a training span.

The error of a chain of increments grows like a random walk: the variance of
the error over a stretch of rows is the sum of the variances of its steps.
A step's variance is modelled as a floor plus a share per metre and per
radian of its own motion (one model for each translation axis, one for the
rotation), so a standing robot is trusted to stand and a turning one less.
The three coefficients are fitted by non-negative least squares on stretches
of 8 to 64 rows, the squared error of each stretch against the targets'
relative motion regressed on its number of rows, path length and turn, plus
a constant: an error that does not grow with the stretch, the targets' own
noise, which is left out. A scan matcher registered to a local map errs by
a jitter that does not add up from row to row: its factors measure the
motion from the map's keyframe (:func:`fit_anchor_noise`). A per-row target
that follows the odometry between sparse corrections (a dense ground truth)
would hide the odometry's per-row error; over stretches of several rows it
shows.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from .. import geometry

__all__ = [
    "DEFAULT_NOISE",
    "fit_anchor_noise",
    "fit_motion_noise",
    "fit_noise_models",
    "fit_pose_noise",
    "step_sigmas",
]

# Variances (m^2 or rad^2 per axis) of a step: [floor, per metre, per radian];
# row 0 translation, row 1 rotation. Used where nothing was learned (no
# ground truth): a wheel odometry and a laser matcher of common quality.
DEFAULT_NOISE = {
    "odometry": np.array([[0.01**2, 0.05**2, 0.02**2], [0.005**2, 0.01**2, 0.05**2]]),
    "matcher": np.array([[0.01**2, 0.02**2, 0.01**2], [0.003**2, 0.005**2, 0.02**2]]),
    # Sigmas (m, rad) of a pose from a registration to the map or a loop.
    "map": np.array([0.05, 0.03]),
    "loop": np.array([0.05, 0.02]),
}
# Smallest sigmas of a step: a learned floor of zero would make a factor
# infinitely sure of itself.
_MIN_SIGMA = np.array([1e-4, 1e-4])
# Stretches of 8 to 64 rows: a dense target that follows the odometry between
# corrected poses some rows apart hides the odometry's error over fewer.
_STRETCHES = (8, 16, 32, 64)


def step_sigmas(coef, steps) -> np.ndarray:
    """Sigmas ``(n, 3)`` (x, y, yaw) of body-frame ``steps`` under a noise model.

    Parameters
    ----------
    coef : array-like of shape (2, 3)
        Variances ``[floor, per metre, per radian]`` of the translation (each
        axis) and of the rotation.
    steps : array-like of shape (n, 3)
        Increments ``dx, dy, dyaw``.

    Examples
    --------
    >>> import numpy as np
    >>> coef = np.array([[1e-4, 0.0, 0.0], [1e-6, 0.0, 1e-2]])
    >>> step_sigmas(coef, [[1.0, 0.0, 1.0]]).round(3).tolist()
    [[0.01, 0.01, 0.1]]
    """
    coef = np.asarray(coef, np.float64).reshape(2, 3)
    steps = np.atleast_2d(np.asarray(steps, np.float64))
    motion = np.column_stack(
        [np.ones(len(steps)), np.hypot(steps[:, 0], steps[:, 1]), np.abs(steps[:, 2])]
    )
    var = motion @ coef.T  # (n, 2)
    sig = np.sqrt(np.maximum(var, _MIN_SIGMA**2))
    return np.column_stack([sig[:, 0], sig[:, 0], sig[:, 1]])


def fit_motion_noise(steps, truth, valid=None, cap=10.0, constant=False):
    """The noise model ``(2, 3)`` of a source of increments, from its errors.

    Parameters
    ----------
    steps : array-like of shape (n, 3)
        The source's body-frame increments of consecutive rows (row 0 unused).
    truth : array-like of shape (n, 3)
        Target poses of the same rows.
    valid : array-like of bool of shape (n,) or None, default=None
        Rows whose increment the source gave (e.g. trusted registrations);
        stretches containing another row are left out.
    cap : float, default=10.0
        Squared errors above ``cap`` times their median count as that much.

    constant : bool, default=False
        Also return the variances that do not grow with the stretch.

    Returns
    -------
    coef : ndarray of shape (2, 3)
        Variances ``[floor, per metre, per radian]`` of the translation (per
        axis) and the rotation, for :func:`step_sigmas`.
    const : ndarray of shape (2,)
        The constant variances (translation per axis, rotation), when
        ``constant``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> truth_steps = np.tile([0.1, 0.0, 0.0], (2000, 1))
    >>> noisy = truth_steps + rng.normal(0, [0.01, 0.01, 0.002], (2000, 3))
    >>> truth = geometry.integrate(np.zeros(3), truth_steps)
    >>> coef = fit_motion_noise(noisy, truth)
    >>> bool(0.005 < step_sigmas(coef, truth_steps[:1])[0, 0] < 0.02)
    True
    """
    steps = np.asarray(steps, np.float64)
    truth = np.asarray(truth, np.float64)
    n = len(steps)
    valid = np.ones(n, bool) if valid is None else np.asarray(valid, bool)
    rows, err_t, err_r = [], [], []
    motion = np.column_stack([np.hypot(steps[:, 0], steps[:, 1]), np.abs(steps[:, 2])])
    for w in _STRETCHES:
        for a in range(0, n - w, w):
            b = a + w
            if not valid[a + 1 : b + 1].all():
                continue
            have = geometry.integrate(np.zeros(3), steps[a : b + 1])[-1]
            want = geometry.relative(truth[a], truth[b])
            e = geometry.relative(want, have)
            err_t.append(0.5 * (e[0] ** 2 + e[1] ** 2))
            err_r.append(e[2] ** 2)
            rows.append([w, *motion[a + 1 : b + 1].sum(axis=0), 1.0])
    coef, const = np.zeros((2, 3)), np.zeros(2)
    if len(rows) >= 20:
        design = np.asarray(rows)
        for c, target in enumerate((np.asarray(err_t), np.asarray(err_r))):
            sol = _nnls(design, target, cap)
            coef[c], const[c] = sol[:3], sol[3]
    coef[:, 0] = np.maximum(coef[:, 0], _MIN_SIGMA**2)
    return (coef, const) if constant else coef


def _nnls(design, target, cap):
    """Non-negative least squares of squared errors, each capped at ``cap``
    times their median: the few gross errors are the robust kernel's job,
    not the noise model's (dropping them instead would bias it low)."""
    target = np.minimum(target, cap * np.median(target))
    scale = np.abs(design).max(axis=0)
    scale[scale == 0] = 1.0
    return nnls(design / scale, target)[0] / scale


def fit_anchor_noise(anchors, motions, truth, cap=10.0, constant=False):
    """The noise model ``(2, 3)`` of a matcher's motions from its keyframes.

    Each trusted row ``k`` was registered to a local map whose newest
    keyframe is row ``anchors[k]``, and moved ``motions[k]`` from it; its
    error against the targets is a jitter (a floor, a share per metre and per
    radian of that motion) plus the targets' own noise, which the floor
    holds too (:func:`fit_noise_models` separates them).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> truth = np.column_stack([np.arange(500) * 0.05, np.zeros(500), np.zeros(500)])
    >>> anchors = np.arange(500) // 6 * 6 - 1
    >>> motions = geometry.relative(truth[np.maximum(anchors, 0)], truth)
    >>> motions += rng.normal(0, 0.004, motions.shape) * [1, 1, 0.1]
    >>> coef = fit_anchor_noise(anchors, motions, truth)
    >>> bool(0.003 < step_sigmas(coef, [[0.0, 0.0, 0.0]])[0, 0] < 0.005)
    True
    """
    anchors = np.asarray(anchors)
    truth = np.asarray(truth, np.float64)
    k = np.flatnonzero(anchors >= 0)
    k = k[k != anchors[k]]
    coef = DEFAULT_NOISE["matcher"].copy()
    if len(k) >= 20:
        motions = np.asarray(motions, np.float64)[k]
        e = geometry.relative(geometry.relative(truth[anchors[k]], truth[k]), motions)
        design = np.column_stack(
            [
                np.ones(len(k)),
                np.hypot(motions[:, 0], motions[:, 1]),
                np.abs(motions[:, 2]),
            ]
        )
        errors = (0.5 * (e[:, 0] ** 2 + e[:, 1] ** 2), e[:, 2] ** 2)
        for c, target in enumerate(errors):
            coef[c] = _nnls(design, target, cap)
    floor = coef[:, 0].copy()
    coef[:, 0] = np.maximum(coef[:, 0], _MIN_SIGMA**2)
    return (coef, floor) if constant else coef


def fit_noise_models(odometry, truth, anchors=None, motions=None, cap=10.0) -> dict:
    """Noise models of the odometry and (optionally) the matcher on the same rows.

    The targets' own noise is in the constant error of the odometry over
    stretches and in the floor of the matcher's errors from its keyframes;
    the smaller of the two is taken for it and left out of both. What the
    odometry's constant has beyond it is a jitter of the odometry (e.g.
    messages that lag the scans), carried by the floor of its steps.

    Parameters
    ----------
    odometry : ndarray of shape (n, 3)
        Odometry increments of the rows.
    truth : ndarray of shape (n, 3)
        Target poses of the rows.
    anchors, motions : ndarray of shape (n,) and (n, 3) or None
        The matcher's keyframe row and motion from it per row
        (:meth:`ScanMatcher.register`; -1: untrusted).

    Returns
    -------
    models : dict of str to ndarray
        ``odometry`` and ``matcher`` models ``(2, 3)`` (:func:`step_sigmas`),
        and ``targets``: the sigmas ``(2,)`` (m per axis, rad) of the
        targets' own noise.
    """
    coef, const = fit_motion_noise(odometry, truth, cap=cap, constant=True)
    if anchors is None:
        return {"odometry": coef, "targets": np.sqrt(const)}
    matcher, floor = fit_anchor_noise(anchors, motions, truth, cap, constant=True)
    common = np.minimum(const, floor)
    coef[:, 0] += const - common
    matcher[:, 0] = np.maximum(floor - common, _MIN_SIGMA**2)
    return {"odometry": coef, "matcher": matcher, "targets": np.sqrt(common)}


def fit_pose_noise(measured, truth, cap=10.0, default=None) -> np.ndarray:
    """Sigmas ``(translation, rotation)`` of pose measurements against targets.

    The root mean square of the errors, each squared error capped at ``cap``
    times their median (a registration that went wrong is the robust
    kernel's job); ``default`` where fewer than 10 measurements are given.

    Examples
    --------
    >>> import numpy as np
    >>> truth = np.zeros((100, 3))
    >>> measured = truth + [0.03, 0.0, 0.01]
    >>> fit_pose_noise(measured, truth).round(3).tolist()
    [0.021, 0.01]
    """
    measured = np.asarray(measured, np.float64).reshape(-1, 3)
    truth = np.asarray(truth, np.float64).reshape(-1, 3)
    if len(measured) < 10:
        return np.asarray(DEFAULT_NOISE["map"] if default is None else default)
    e = geometry.relative(truth, measured)
    out = []
    for values in (0.5 * (e[:, 0] ** 2 + e[:, 1] ** 2), e[:, 2] ** 2):
        out.append(np.sqrt(np.minimum(values, cap * np.median(values)).mean()))
    return np.maximum(np.asarray(out), _MIN_SIGMA)
