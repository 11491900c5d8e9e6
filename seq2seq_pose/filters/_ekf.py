"""The recursion of :class:`~seq2seq_pose.PoseFusion` on one sequence: the
extended Kalman filter on SE(2) with gating and resets, and the
Rauch-Tung-Striebel smoother; covariances as ``(p00, p01, p02, p11, p12,
p22)``.

The per-row loop works on Python floats (the state and its six covariance
entries), which is several times faster than numpy on 3-vectors; see the
model in :mod:`seq2seq_pose.filters._fusion`.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

import numpy as np

from ..exceptions import RecordingError
from ..geometry import angle_difference, wrap_angle

_PI = math.pi
_TWO_PI = 2.0 * math.pi

_GATING_CODES = {None: 0, "reject": 1, "huber": 2}


class _Pass(NamedTuple):
    """Filter pass over one sequence, from row ``start`` on."""

    x_filt: np.ndarray  # (m, 3)
    p_filt: np.ndarray  # (m, 6)
    # for the smoother only (None otherwise):
    x_pred: np.ndarray | None  # (m, 3) prediction into each row
    p_pred: np.ndarray | None  # (m, 6)
    ab: np.ndarray | None  # (m, 2) Jacobian entries F[0, 2], F[1, 2] into each row
    outlier: np.ndarray  # (m, 2) bool
    reset: np.ndarray  # (m, 2) bool
    nis: np.ndarray  # (m, 2)
    start: int


class _Noise(NamedTuple):
    """Measurement variances, the two gates and the gating code."""

    r: np.ndarray  # (3,) variances of x, y, yaw
    gate_position: float  # chi-square quantile, 2 degrees of freedom
    gate_yaw: float  # 1 degree of freedom
    gating: int  # _GATING_CODES
    reset_after: int | None  # consecutive outliers that may move the state


def _agreeing_offset(
    run: deque,
    variances: tuple[float, ...],
    gate: float,
    length: int | None,
    angle: bool,
) -> np.ndarray | None:
    """The median of a full run of outlying innovations (rows: ``(*nu, k)``),
    if they agree.

    They agree when each lies within the gate of their median, measured with
    the measurement variances alone: the measurements then say the same thing
    (the robot is elsewhere), as random spikes do not. None otherwise.
    """
    if length is None or len(run) < length:
        return None
    nu = np.asarray(run)[:, :-1]  # the last column is the row
    if angle:  # around the first one, so a run near +-pi has no seam
        ref = nu[0]
        nu = ref + angle_difference(nu, ref)
    median = np.median(nu, axis=0)
    if np.all(np.sum((nu - median) ** 2 / variances, axis=1) <= gate):
        return median
    return None


def _start(
    z: np.ndarray, initial: np.ndarray | None, group: int, rows: np.ndarray
) -> tuple[int, np.ndarray | None]:
    """First row of a sequence's estimate and its pose (None: measurement there)."""
    if initial is not None:
        return 0, initial
    complete = np.flatnonzero(np.isfinite(z).all(axis=1))
    if complete.size == 0:
        raise RecordingError(
            f"group {group} (rows {rows[0]}..{rows[-1]}) has no complete "
            "measurement (x, y, yaw all finite) to start from; pass initial_pose"
        )
    return int(complete[0]), None


def _forward(
    u: np.ndarray,
    q: np.ndarray,
    z: np.ndarray,
    noise: _Noise,
    x0: np.ndarray | None,
    start: int,
    keep: bool,
) -> _Pass:
    """EKF over rows ``start..m-1`` of one sequence.

    ``u``, ``q``, ``z``: increments, their variances and the measurements of
    each row. It starts at ``x0`` then updates with ``z[start]``, or (``x0``
    None) at ``z[start]``. ``keep``: store the predictions for the smoother.
    Plain Python floats, the covariance as its six distinct entries and 2x2
    inverses in closed form: numpy calls on 3x3 matrices cost several times
    more per row.
    """
    m = len(u)
    rx, ry, rt = noise.r.tolist()
    g2, gating = noise.gate_position, noise.gating
    nan = math.nan
    # Columns as lists of floats: no per-row containers for the garbage
    # collector to track (nested lists made the loop 2x slower).
    cols = np.hstack([u, q, z])[start:].T.tolist()
    nis_p, nis_y = [nan] * m, [nan] * m
    out_p, out_y, resets_p, resets_y = [], [], [], []
    reset_after = noise.reset_after
    # the innovations of the latest consecutive outliers
    run_p, run_y = deque(maxlen=reset_after or 1), deque(maxlen=reset_after or 1)
    yaw_track = (nis_y, out_y, run_y, resets_y)
    xf, pf, xp, pp, ab = _buffers(m, keep)
    update_first = x0 is not None
    X, Y, T = (z[start] if x0 is None else x0).tolist()
    p00, p01, p02, p11, p12, p22 = rx, 0.0, 0.0, ry, 0.0, rt
    sqrt = math.sqrt
    rows = zip(range(start, m), *cols)
    for k, dx, dy, dt, qx, qy, qt, zx, zy, zt in rows:
        if k > start:
            a, b, X, Y, T, p00, p01, p02, p11, p12, p22 = _predict(
                (X, Y, T), (p00, p01, p02, p11, p12, p22), (dx, dy, dt), (qx, qy, qt)
            )
            if keep:
                ab[0][k], ab[1][k] = a, b
                xp[0][k], xp[1][k], xp[2][k] = X, Y, T
                pp[0][k], pp[1][k], pp[2][k] = p00, p01, p02
                pp[3][k], pp[4][k], pp[5][k] = p11, p12, p22
        elif not update_first:
            zx = zt = nan  # the start is this measurement: no update with it
        # -- position update (H = [I2 0]); NaN compares False, so skipped
        if zx == zx and zy == zy:
            vx, vy = zx - X, zy - Y
            s00, s01, s11 = p00 + rx, p01, p11 + ry
            det = s00 * s11 - s01 * s01
            i00, i01, i11 = s11 / det, -s01 / det, s00 / det
            d2 = i00 * vx * vx + 2.0 * i01 * vx * vy + i11 * vy * vy
            nis_p[k] = d2
            w = 1.0
            if gating and d2 > g2:
                out_p.append(k)
                w = 0.0 if gating == 1 else sqrt(g2 / d2)
                run_p.append((vx, vy, k))
                jump = _agreeing_offset(run_p, (rx, ry), g2, reset_after, False)
                if jump is not None:  # the run agrees on a new position
                    X, Y, w = X + jump[0], Y + jump[1], 0.0
                    p00, p01, p02, p11, p12 = rx, 0.0, 0.0, ry, 0.0
                    _position_reset(k, jump, run_p, resets_p, xp, xf)
            elif run_p:
                run_p.clear()
            if w > 0.0:
                X, Y, T, p00, p01, p02, p11, p12, p22 = _position_gain(
                    (X, Y, T),
                    (p00, p01, p02, p11, p12, p22),
                    (i00, i01, i11),
                    vx,
                    vy,
                    w,
                )
        # -- yaw update (H = [0 0 1]), innovation wrapped
        if zt == zt:
            X, Y, T, p00, p01, p02, p11, p12, p22 = _yaw_update(
                k, zt, (X, Y, T), (p00, p01, p02, p11, p12, p22), noise, yaw_track, xp
            )
        xf[0][k], xf[1][k], xf[2][k] = X, Y, T
        pf[0][k], pf[1][k], pf[2][k] = p00, p01, p02
        pf[3][k], pf[4][k], pf[5][k] = p11, p12, p22
    return _Pass(
        np.array(xf).T,
        np.array(pf).T,
        np.array(xp).T if keep else None,
        np.array(pp).T if keep else None,
        np.array(ab).T if keep else None,
        _flags(m, out_p, out_y),
        _flags(m, resets_p, resets_y),
        np.column_stack([nis_p, nis_y]),
        start,
    )


def _yaw_update(k: int, zt: float, x, p, noise: _Noise, track, xp) -> tuple:
    """State and covariance entries after the yaw measurement ``zt`` of row
    ``k`` (H = [0 0 1], the innovation wrapped), gated as ``noise`` says.
    ``track`` holds the lists of the yaw's NIS, outliers, latest run of
    outliers and resets; ``xp`` the predictions kept for the smoother."""
    X, Y, T = x
    p00, p01, p02, p11, p12, p22 = p
    nis, outliers, run, resets = track
    rt = noise.r.tolist()[2]  # a Python float, as in the loop
    g1, gating = noise.gate_yaw, noise.gating
    vt = _PI - (_PI - zt + T) % _TWO_PI
    st = p22 + rt
    d2 = vt * vt / st
    nis[k] = d2
    w = 1.0
    if gating and d2 > g1:
        outliers.append(k)
        w = 0.0 if gating == 1 else math.sqrt(g1 / d2)
        run.append((vt, k))
        jump = _agreeing_offset(run, (rt,), g1, noise.reset_after, True)
        if jump is not None:  # the run agrees on a new heading: turn there
            T, w = _PI - (_PI - T - jump[0]) % _TWO_PI, 0.0
            p02, p12, p22 = 0.0, 0.0, rt
            resets.append(k)
            if xp is not None:  # an input at this row (it moves later rows)
                xp[2][k] = _PI - (_PI - xp[2][k] - jump[0]) % _TWO_PI
            run.clear()
    elif run:
        run.clear()
    if w > 0.0:
        return _yaw_gain((X, Y, T), (p00, p01, p02, p11, p12, p22), st, vt, w)
    return X, Y, T, p00, p01, p02, p11, p12, p22


def _predict(x, p, u, q) -> tuple:
    """The EKF prediction ``x o u``, ``P <- F P F' + G Q G'`` (G: the rotation
    by yaw), with the Jacobian terms ``a, b`` the smoother needs."""
    X, Y, T = x
    p00, p01, p02, p11, p12, p22 = p
    dx, dy, dt = u
    qx, qy, qt = q
    c, s = math.cos(T), math.sin(T)
    a, b = -s * dx - c * dy, c * dx - s * dy
    cc, ss, cs = c * c, s * s, c * s
    return (
        a,
        b,
        X + b,
        Y - a,
        _PI - (_PI - T - dt) % _TWO_PI,
        p00 + 2.0 * a * p02 + a * a * p22 + cc * qx + ss * qy,
        p01 + a * p12 + b * p02 + a * b * p22 + cs * (qx - qy),
        p02 + a * p22,
        p11 + 2.0 * b * p12 + b * b * p22 + ss * qx + cc * qy,
        p12 + b * p22,
        p22 + qt,
    )


def _flags(m: int, position_rows: list, yaw_rows: list) -> np.ndarray:
    """``(m, 2)`` booleans: the rows of the position (column 0) and of yaw."""
    flags = np.zeros((m, 2), dtype=bool)
    flags[position_rows, 0] = True
    flags[yaw_rows, 1] = True
    return flags


def _buffers(m: int, keep: bool) -> tuple:
    """NaN lists of the filtered poses and covariance entries of ``m`` rows
    and, with ``keep``, of the predictions and the Jacobian terms."""
    nan = math.nan
    xf = [[nan] * m for _ in range(3)]
    pf = [[nan] * m for _ in range(6)]
    if not keep:
        return xf, pf, None, None, None
    return (
        xf,
        pf,
        [[nan] * m for _ in range(3)],
        [[nan] * m for _ in range(6)],
        [[nan] * m for _ in range(2)],
    )


def _position_reset(k: int, jump, run, resets: list, xp, xf: list) -> None:
    """Book a position reset at row ``k`` and end the run. For the smoother
    (``xp`` kept) the jump is an input at the run's start (a translation
    commutes with the motion), not an error it would spread over the rows
    before it: the run's predictions (and its filtered poses before ``k``)
    move by ``jump``."""
    resets.append(k)
    if xp is not None:
        jx, jy = jump
        for j in (int(row) for *_, row in run):
            xp[0][j], xp[1][j] = xp[0][j] + jx, xp[1][j] + jy
            if j < k:
                xf[0][j], xf[1][j] = xf[0][j] + jx, xf[1][j] + jy
    run.clear()


def _position_gain(x, p, inverse, vx: float, vy: float, w: float) -> tuple:
    """State and covariance entries after the position update with the
    innovation ``(vx, vy)``, its inverse covariance entries and weight ``w``."""
    X, Y, T = x
    p00, p01, p02, p11, p12, p22 = p
    i00, i01, i11 = inverse
    k00, k01 = (p00 * i00 + p01 * i01) * w, (p00 * i01 + p01 * i11) * w
    k10, k11 = (p01 * i00 + p11 * i01) * w, (p01 * i01 + p11 * i11) * w
    k20, k21 = (p02 * i00 + p12 * i01) * w, (p02 * i01 + p12 * i11) * w
    return (
        X + (k00 * vx + k01 * vy),
        Y + (k10 * vx + k11 * vy),
        _PI - (_PI - T - k20 * vx - k21 * vy) % _TWO_PI,
        p00 - (k00 * p00 + k01 * p01),
        p01 - (k00 * p01 + k01 * p11),
        p02 - (k00 * p02 + k01 * p12),
        p11 - (k10 * p01 + k11 * p11),
        p12 - (k10 * p02 + k11 * p12),
        p22 - (k20 * p02 + k21 * p12),
    )


def _yaw_gain(x, p, st: float, vt: float, w: float) -> tuple:
    """State and covariance entries after the yaw update with the wrapped
    innovation ``vt``, its variance ``st`` and weight ``w``."""
    X, Y, T = x
    p00, p01, p02, p11, p12, p22 = p
    k0, k1, k2 = p02 / st * w, p12 / st * w, p22 / st * w
    return (
        X + k0 * vt,
        Y + k1 * vt,
        _PI - (_PI - T - k2 * vt) % _TWO_PI,
        p00 - k0 * p02,
        p01 - k0 * p12,
        p02 - k0 * p22,
        p11 - k1 * p12,
        p12 - k1 * p22,
        p22 - k2 * p22,
    )


def _full(p6: np.ndarray) -> np.ndarray:
    """(m, 6) distinct entries -> (m, 3, 3) symmetric matrices."""
    idx = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]])
    return p6[:, idx]


def _transition(ab: np.ndarray) -> np.ndarray:
    """(m, 3, 3) Jacobians ``F = [[1, 0, a], [0, 1, b], [0, 0, 1]]``."""
    f = np.broadcast_to(np.eye(3), (len(ab), 3, 3)).copy()
    f[:, 0, 2], f[:, 1, 2] = ab[:, 0], ab[:, 1]
    return f


def _smooth(fp: _Pass, return_cov: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """RTS backward pass over rows ``start..m-1`` of a forward pass."""
    s = fp.start
    xs = fp.x_filt.copy()
    m = len(xs)
    cov = _full(fp.p_filt) if return_cov else None
    if m - s < 2:
        return xs, cov
    p_f = _full(fp.p_filt[s:-1])
    p_p = _full(fp.p_pred[s + 1 :])
    f = _transition(fp.ab[s + 1 :])
    # Gains C_k = P_k F' P-_{k+1}^-1 for all rows at once: C' = P-^-1 F P.
    gains = np.linalg.solve(p_p, f @ p_f).transpose(0, 2, 1)
    # Backwards over k = m-2 .. s: prediction into k+1, gain, filtered k.
    cols = np.hstack([fp.x_pred[s + 1 :], gains.reshape(-1, 9), fp.x_filt[s:-1]])
    nx, ny, nt = fp.x_filt[m - 1].tolist()
    sx, sy, st = [nx], [ny], [nt]
    for px, py, pt, c0, c1, c2, c3, c4, c5, c6, c7, c8, fx, fy, ft in zip(
        *cols[::-1].T.tolist()
    ):
        dx, dy = nx - px, ny - py
        dt = _PI - (_PI - nt + pt) % _TWO_PI
        nx = fx + c0 * dx + c1 * dy + c2 * dt
        ny = fy + c3 * dx + c4 * dy + c5 * dt
        nt = _PI - (_PI - ft - c6 * dx - c7 * dy - c8 * dt) % _TWO_PI
        sx.append(nx)
        sy.append(ny)
        st.append(nt)
    xs[s:] = np.column_stack([sx, sy, st])[::-1]
    if return_cov:
        ps = cov[m - 1]
        for k in range(m - 2, s - 1, -1):
            g = gains[k - s]
            ps = cov[k] + g @ (ps - p_p[k - s]) @ g.T
            cov[k] = ps
    return xs, cov


def _backfill(
    xs: np.ndarray,
    cov: np.ndarray | None,
    u: np.ndarray,
    q: np.ndarray,
    start: int,
) -> None:
    """Rows before ``start``: the odometry composed backwards, in place."""
    X, Y, T = xs[start]
    p = cov[start].copy() if cov is not None else None
    for k in range(start - 1, -1, -1):
        dx, dy, dt = u[k + 1]
        T = T - dt
        c, s = math.cos(T), math.sin(T)
        X -= c * dx - s * dy
        Y -= s * dx + c * dy
        xs[k] = (X, Y, T)
        if p is not None:
            # x_k = x_{k+1} o u^-1: Jacobian [[1, 0, -a], [0, 1, -b], [0, 0, 1]]
            j = _transition(-np.array([[-s * dx - c * dy, c * dx - s * dy]]))[0]
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            p = j @ p @ j.T + rot @ np.diag(q[k + 1]) @ rot.T
            cov[k] = p
    xs[:start, 2] = wrap_angle(xs[:start, 2])
