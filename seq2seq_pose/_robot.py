"""Constants of the thesis robot, MOnarCH (from its driver manual and the thesis).

Mecanum base, wheels numbered 1-4 counter-clockwise from the front-left one.
Forward kinematics of the driver manual, with omega_k the wheel speeds (rad/s)
and L = l1 + l2::

    vx  = r/4 * (-w1 - w2 + w3 + w4)
    vy  = r/4 * (-w1 + w2 + w3 - w4)
    wz  = r/4 * ( w1 + w2 + w3 + w4) / L
"""

from __future__ import annotations

import numpy as np

WHEEL_RADIUS = 0.05  # m
LX = 0.14429  # m, l1: x distance from a wheel centre to the robot origin
LY = 0.175  # m, l2: y distance
TICKS_PER_REV = 27592  # 2000 clicks per motor turn x gear ratio 13.795918367
FRONT_LASER_OFFSET = (0.3, 0.0)  # m, lrf01 in the base frame
MAX_SPEED = 1.0  # m/s, thesis section 4.2


def monarch_wheel_matrix(lx: float = LX, ly: float = LY) -> np.ndarray:
    """The 3x4 matrix M with ``[vx, vy, wz] = r * M @ omega`` for MOnarCH.

    Examples
    --------
    >>> monarch_wheel_matrix().shape
    (3, 4)
    """
    inv_l = 1.0 / (lx + ly)
    return 0.25 * np.array(
        [
            [-1.0, -1.0, 1.0, 1.0],
            [-1.0, 1.0, 1.0, -1.0],
            [inv_l, inv_l, inv_l, inv_l],
        ]
    )
