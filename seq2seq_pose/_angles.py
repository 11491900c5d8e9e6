"""Pure angle helpers shared by the transformers, filters and metrics.

Angles are radians everywhere in the data model (see
:mod:`seq2seq_pose.recording`). The one exception the thesis fixes is the
networks' yaw: the orientation network reads and predicts yaw in degrees
(eq. 3.1), and so do the joint pose network's yaw words. The conversions
across that boundary are :func:`yaw_for_network` and :func:`yaw_from_network`,
and every module that crosses it calls them, so that the boundary is written
once.
"""

from __future__ import annotations

import numpy as np

from .geometry import angle_difference, wrap_angle

_PERIODS = {None: np.nan, "radians": 2 * np.pi, "degrees": 360.0}

__all__ = [
    "angle_difference",
    "angle_periods",
    "quat_to_yaw",
    "wrap_angle",
    "yaw_for_network",
    "yaw_from_network",
    "yaw_to_quat",
]


def quat_to_yaw(qx, qy, qz, qw):
    """Yaw (radians, in (-pi, pi]) of quaternions, thesis eq. 3.1.

    ``atan2(2 (qw qz + qx qy), qw^2 + qx^2 - qy^2 - qz^2)``: for a unit
    quaternion the second term is the thesis' ``1 - 2 (qy^2 + qz^2)``, and
    both terms scale with ``|q|^2``, so the quaternions need not be unit
    length. Each is divided by its largest component first, so that no
    square under- or overflows (``|q|`` of 1e-200 or 1e200 works). An
    all-zero or non-finite quaternion gives NaN.

    Examples
    --------
    >>> float(np.degrees(quat_to_yaw(0.0, 0.0, np.sin(0.5), np.cos(0.5)))).__round__(6)
    57.29578
    >>> float(np.degrees(quat_to_yaw(0.0, 0.0, 1e-200, 1e-200)))
    90.0
    """
    q = np.stack(np.broadcast_arrays(qx, qy, qz, qw)).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        x, y, z, w = q / np.max(np.abs(q), axis=0)
    return wrap_angle(np.arctan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z))


def yaw_to_quat(yaw):
    """Quaternions ``(qx, qy, qz, qw)`` of planar rotations by ``yaw`` radians.

    Examples
    --------
    >>> [round(float(v), 4) for v in yaw_to_quat(np.pi / 2)]
    [0.0, 0.0, 0.7071, 0.7071]
    """
    yaw = np.asarray(yaw, dtype=np.float64)
    zero = np.zeros_like(yaw)
    return zero, zero.copy(), np.sin(yaw / 2), np.cos(yaw / 2)


def yaw_for_network(yaw):
    """Yaw of the data model (radians) in the networks' unit (degrees).

    Examples
    --------
    >>> float(yaw_for_network(np.pi / 2))
    90.0
    """
    return np.degrees(yaw)


def yaw_from_network(yaw_degrees):
    """Yaw in the networks' unit (degrees) back in the data model's (radians).

    Examples
    --------
    >>> float(yaw_from_network(180.0)) == np.pi
    True
    """
    return np.radians(yaw_degrees)


def angle_periods(angular, n_columns: int) -> np.ndarray:
    """Period per column (NaN for linear columns) from ``angular``: None,
    ``"radians"`` or ``"degrees"``, for all columns or one per column.

    Examples
    --------
    >>> angle_periods([None, "degrees"], 2).tolist()
    [nan, 360.0]
    """
    if angular is None or isinstance(angular, str):
        if angular not in _PERIODS:
            raise ValueError(
                "angular must be None, 'radians', 'degrees' or one of those per "
                f"column, got {angular!r}"
            )
        return np.full(n_columns, _PERIODS[angular])
    angular = list(angular)
    if len(angular) != n_columns:
        raise ValueError(
            f"angular has {len(angular)} entries but the signal has {n_columns} "
            "column(s); give one of None, 'radians', 'degrees' per column"
        )
    bad = [a for a in angular if a not in _PERIODS]
    if bad:
        raise ValueError(
            f"angular entries must be None, 'radians' or 'degrees', got {bad}"
        )
    return np.array([_PERIODS[a] for a in angular])
