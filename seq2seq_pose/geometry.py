"""SE(2) geometry: the one home of pose composition, inverses, relative poses,
body-frame increments and angle wrapping.

A pose is ``(x, y, yaw)`` with yaw in radians; arrays of poses have shape
``(n, 3)`` (a single pose may be given as shape ``(3,)``). ``compose(a, b)``
is the pose ``b`` expressed in the frame of ``a`` carried into the frame
``a`` is expressed in, ``a ⊕ b``; ``relative(a, b)`` is its inverse,
``a⁻¹ ⊕ b``: where ``b`` lies seen from ``a``.

Examples
--------
>>> import numpy as np
>>> from seq2seq_pose import geometry
>>> a = np.array([1.0, 0.0, np.pi / 2])
>>> b = geometry.compose(a, [1.0, 0.0, 0.0])
>>> b.round(6).tolist()
[1.0, 1.0, 1.570796]
>>> geometry.relative(a, b).round(6).tolist()
[1.0, 0.0, 0.0]
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "angle_difference",
    "compose",
    "from_matrix",
    "increments",
    "integrate",
    "inverse",
    "relative",
    "to_matrix",
    "wrap_angle",
]


def wrap_angle(angle, degrees: bool = False):
    """Wrap angles into (-pi, pi] (or (-180, 180] with ``degrees=True``).

    Examples
    --------
    >>> wrap_angle([np.pi, -np.pi, 3 * np.pi / 2]).round(4).tolist()
    [3.1416, 3.1416, -1.5708]
    >>> wrap_angle(190.0, degrees=True)
    -170.0
    """
    half = 180.0 if degrees else np.pi
    a = np.asarray(angle, dtype=np.float64)
    wrapped = half - np.mod(half - a, 2 * half)
    return wrapped if wrapped.ndim else float(wrapped)


def angle_difference(a, b, degrees: bool = False):
    """Signed smallest difference ``a - b``, wrapped into (-pi, pi].

    Examples
    --------
    >>> angle_difference(179.0, -179.0, degrees=True)
    -2.0
    >>> bool(np.isfinite(angle_difference(1e308, -1e308)))  # no overflow
    True
    """
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    with np.errstate(over="ignore"):
        d = a - b
    # Finite angles whose difference overflows (beyond ~9e307): the same
    # difference modulo a turn, from the wrapped angles.
    over = np.isinf(d) & np.isfinite(a) & np.isfinite(b)
    if over.any():
        d = np.where(over, wrap_angle(a, degrees) - wrap_angle(b, degrees), d)
    return wrap_angle(d, degrees)


_TURN = 2.0 * math.pi


def _wrap1(a: float) -> float:
    # wrap_angle of one float, by the same formula (Python's % on floats is
    # numpy's mod: the sign of the divisor).
    return math.pi - (math.pi - a) % _TURN


def _one(a, b) -> bool:
    """Both single poses (float64 arrays of 3): the loops of the matcher, the
    filters and streaming compose one pose at a time, where numpy's per-call
    overhead is most of the cost; plain floats are several times faster."""
    return (
        type(a) is np.ndarray
        and type(b) is np.ndarray
        and a.shape == (3,)
        and b.shape == (3,)
        and a.dtype == np.float64
        and b.dtype == np.float64
    )


def _poses(p) -> np.ndarray:
    p = np.asarray(p, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise ValueError(f"poses must have 3 columns (x, y, yaw); got shape {p.shape}")
    return p


def compose(a, b) -> np.ndarray:
    """``a ⊕ b``: pose ``b``, given in the frame of ``a``, in that of ``a``'s parent.

    Broadcasts over leading dimensions; yaw is wrapped.

    Examples
    --------
    >>> compose([0.0, 0.0, np.pi / 2], [1.0, 0.0, 0.0]).round(6).tolist()
    [0.0, 1.0, 1.570796]
    """
    if _one(a, b):
        ax, ay, at = a.tolist()
        bx, by, bt = b.tolist()
        c, s = math.cos(at), math.sin(at)
        return np.array([ax + c * bx - s * by, ay + s * bx + c * by, _wrap1(at + bt)])
    a, b = _poses(a), _poses(b)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], axis=-1)


def inverse(p) -> np.ndarray:
    """``p⁻¹``, so that ``compose(p, inverse(p))`` is the identity.

    Examples
    --------
    >>> inverse([1.0, 0.0, np.pi / 2]).round(6).tolist()
    [-0.0, 1.0, -1.570796]
    """
    p = _poses(p)
    c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
    x = -c * p[..., 0] - s * p[..., 1]
    y = s * p[..., 0] - c * p[..., 1]
    return np.stack([x, y, wrap_angle(-p[..., 2])], axis=-1)


def relative(a, b) -> np.ndarray:
    """``a⁻¹ ⊕ b``: pose ``b`` seen from pose ``a`` (the benchmark relation).

    Examples
    --------
    >>> relative([1.0, 1.0, np.pi / 2], [1.0, 2.0, np.pi]).round(6).tolist()
    [1.0, 0.0, 1.570796]
    """
    if _one(a, b):
        ax, ay, at = a.tolist()
        bx, by, bt = b.tolist()
        # Huge or non-finite angles take the general path (its overflow care).
        if abs(at) < 1e300 and abs(bt) < 1e300:
            c, s = math.cos(at), math.sin(at)
            dx, dy = bx - ax, by - ay
            return np.array([c * dx + s * dy, -s * dx + c * dy, _wrap1(bt - at)])
    a, b = _poses(a), _poses(b)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    return np.stack(
        [c * dx + s * dy, -s * dx + c * dy, angle_difference(b[..., 2], a[..., 2])],
        axis=-1,
    )


def increments(poses) -> np.ndarray:
    """Body-frame motion between consecutive poses, ``p[k-1]⁻¹ ⊕ p[k]``.

    Parameters
    ----------
    poses : array-like of shape (n, 3)
        ``x, y, yaw`` (radians) in time order.

    Returns
    -------
    ndarray of shape (n, 3)
        ``dx`` (forward), ``dy`` (left), ``dyaw`` (wrapped) of each row; zero
        for row 0.

    Examples
    --------
    >>> p = np.array([[0.0, 0.0, np.pi / 2], [0.0, 1.0, np.pi]])
    >>> increments(p).round(6).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 1.570796]]
    """
    p = _poses(poses).reshape(-1, 3)
    out = np.zeros_like(p)
    out[1:] = relative(p[:-1], p[1:])
    return out


def integrate(start, steps) -> np.ndarray:
    """Poses reached from ``start`` by composing body-frame ``steps``.

    The inverse of :func:`increments`: row ``k`` is
    ``start ⊕ u_1 ⊕ ... ⊕ u_k`` (the step of row 0 is ignored). Vectorized:
    each step is turned into the world frame by the heading reached before it.

    Examples
    --------
    >>> u = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, np.pi / 2], [1.0, 0.0, 0.0]])
    >>> integrate([0.0, 0.0, 0.0], u).round(6).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 1.570796], [1.0, 1.0, 1.570796]]
    """
    u = _poses(steps).reshape(-1, 3)
    start = _poses(start).reshape(3)
    yaw = start[2] + np.concatenate([[0.0], np.cumsum(u[1:, 2])])
    c, s = np.cos(yaw[:-1]), np.sin(yaw[:-1])
    step = np.column_stack([c * u[1:, 0] - s * u[1:, 1], s * u[1:, 0] + c * u[1:, 1]])
    xy = start[:2] + np.vstack([np.zeros((1, 2)), np.cumsum(step, axis=0)])
    return np.column_stack([xy, wrap_angle(yaw)])


def to_matrix(p) -> np.ndarray:
    """Homogeneous ``3 x 3`` matrices of poses (shape ``(..., 3, 3)``).

    Examples
    --------
    >>> to_matrix([1.0, 2.0, 0.0]).tolist()
    [[1.0, -0.0, 1.0], [0.0, 1.0, 2.0], [0.0, 0.0, 1.0]]
    """
    p = _poses(p)
    c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
    m = np.zeros(p.shape[:-1] + (3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2] = c, -s, p[..., 0]
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2] = s, c, p[..., 1]
    m[..., 2, 2] = 1.0
    return m


def from_matrix(m) -> np.ndarray:
    """Poses of homogeneous ``3 x 3`` (or the planar part of ``4 x 4``) matrices.

    Examples
    --------
    >>> from_matrix(to_matrix([1.0, 2.0, 0.5])).round(6).tolist()
    [1.0, 2.0, 0.5]
    """
    m = np.asarray(m, dtype=np.float64)
    t = m[..., :2, -1]
    return np.concatenate(
        [t, np.arctan2(m[..., 1, 0], m[..., 0, 0])[..., None]], axis=-1
    )
