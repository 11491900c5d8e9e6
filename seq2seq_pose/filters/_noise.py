"""Noise fitting of :class:`~seq2seq_pose.PoseFusion`: the odometry correction
matrix and the variances of the motion and of the measurements, fitted on
training poses.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from .. import geometry
from ..geometry import angle_difference

# Smallest standard deviations used (m, rad): keeps the covariances invertible
# when a fit finds no noise at all (perfect simulated data).
_MIN_STD = 1e-6
_MAD_TO_STD = 1.4826

_EYE = np.eye(3)
# The odometry correction is fitted on increments over this many rows: per
# row, timing jitter between the odometry and the reference is a large part
# of each increment, and least squares on noisy regressors shrinks the
# matrix towards zero (errors in variables); over 1 s (10 rows) it is small.
_CORRECTION_SEGMENT = 10


def _robust_std(errors: np.ndarray) -> np.ndarray:
    """1.4826 x the median absolute deviation of each column (NaN ignored)."""
    centre = np.nanmedian(errors, axis=0)
    return _MAD_TO_STD * np.nanmedian(np.abs(errors - centre), axis=0)


def _pose_errors(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``estimate - truth`` per axis, yaw wrapped."""
    err = estimate - truth
    err[:, 2] = angle_difference(estimate[:, 2], truth[:, 2])
    return err


def _fit_correction(odom: np.ndarray, truth: np.ndarray, rows) -> np.ndarray:
    """``M`` with ``truth increments ~ odometry increments @ M`` (least squares)."""
    pairs = [
        (
            geometry.increments(odom[idx[k::_CORRECTION_SEGMENT]])[1:],
            geometry.increments(truth[idx[k::_CORRECTION_SEGMENT]])[1:],
        )
        for idx in rows
        for k in range(_CORRECTION_SEGMENT)  # every phase: all rows count
    ]
    u_odom = np.vstack([p[0] for p in pairs])
    u_true = np.vstack([p[1] for p in pairs])
    if len(u_odom) < 3:
        return np.eye(3)
    return np.linalg.lstsq(u_odom, u_true, rcond=None)[0]


def _motion_regressors(u: np.ndarray) -> np.ndarray:
    """Squared distance, squared turn and 1 per row: the noise model's terms."""
    return np.column_stack([u[:, 0] ** 2 + u[:, 1] ** 2, u[:, 2] ** 2, np.ones(len(u))])


def _fit_variance(terms: np.ndarray, sq_err: np.ndarray) -> np.ndarray:
    """Non-negative coefficients of ``sq_err ~ terms``, refitted without outliers."""
    scale = np.sqrt(np.mean(terms**2, axis=0))
    scale[scale == 0] = 1.0  # the robot never turned, say: that term stays 0
    coef, _ = nnls(terms / scale, sq_err)
    # Beyond 5 standard deviations: a glitch of the truth, not odometry noise.
    keep = sq_err <= 25.0 * np.maximum((terms / scale) @ coef, np.finfo(float).tiny)
    if keep.sum() >= terms.shape[1]:
        coef, _ = nnls(terms[keep] / scale, sq_err[keep])
    return coef / scale


def _process_variances(u: np.ndarray, odometry_std: np.ndarray) -> np.ndarray:
    """Variances (n, 3) of the three body-frame increment errors of each row."""
    variances = _motion_regressors(u) @ (odometry_std**2).T
    return np.maximum(variances, _MIN_STD**2)
