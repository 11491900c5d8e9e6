"""Vectorized 2D ray casting: laser scans of a polygonal room.

Every scan has evenly spaced beams, so in the sensor's own frame the beam
directions are the same for all scans: only the segments move. For each
(scan, segment) pair the caster computes the contiguous range of beam indices
that can hit the segment (its angular span), and only evaluates those beams,
in blocks of a few consecutive scans x one segment x the union of their beam
ranges. The work is then about (beams x segments seen per beam), not
(beams x all segments), with no Python loop per beam or per scan.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import geometry

TWO_PI = 2.0 * np.pi
_EPS = 1e-9  # rad: a beam through a corner counts for both edges
_CHUNK = 16  # consecutive scans per block: their beam ranges overlap well


def _beam_bounds(
    rho_a: np.ndarray, rho_b: np.ndarray, increment: float, n_beams: int
) -> tuple[np.ndarray, np.ndarray]:
    """First and last beam index with angle (from angle_min) in [rho_a, rho_b]."""
    lo = np.ceil((rho_a - _EPS) / increment)
    hi = np.floor((rho_b + _EPS) / increment)
    lo = np.clip(lo, 0, n_beams).astype(np.int64)
    hi = np.clip(hi, -1, n_beams - 1).astype(np.int64)
    return lo, hi


def _sensor_frame(
    origins: np.ndarray, headings: np.ndarray, segments: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Segment end points in each sensor's frame, shapes (n_scans, n_segments)."""
    sensors = np.column_stack([origins[:, :2], headings])[:, None, :]

    def to_sensor(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # points as poses of yaw 0, broadcast against every sensor pose
        points = np.column_stack([px, py, np.zeros_like(px)])[None, :, :]
        local = geometry.relative(sensors, points)
        return local[..., 0], local[..., 1]

    ax, ay = to_sensor(segments[:, 0], segments[:, 1])
    bx, by = to_sensor(segments[:, 2], segments[:, 3])
    return ax, ay, bx, by


def cast_rays(
    origins: ArrayLike,
    headings: ArrayLike,
    segments: ArrayLike,
    *,
    angle_min: float,
    angle_increment: float,
    n_beams: int,
) -> np.ndarray:
    """Distance along each beam to the first segment hit.

    Parameters
    ----------
    origins : array-like of shape (n_scans, 2)
        Sensor positions.
    headings : array-like of shape (n_scans,)
        Sensor headings (rad); beam ``j`` points at
        ``heading + angle_min + j * angle_increment``.
    segments : array-like of shape (n_segments, 4)
        Edges ``x0, y0, x1, y1`` with the free space on their left, as
        :meth:`Room.segments` gives them. An edge seen from its right (the
        back of an obstacle face) is skipped: from free space the first hit is
        always on a left side.
    angle_min, angle_increment : float
        Beam geometry (rad), ``angle_increment > 0``, at most a full turn.
    n_beams : int

    Returns
    -------
    ranges : ndarray of shape (n_scans, n_beams)
        Exact distances (no noise, no range limits); inf where no segment is
        hit.

    Examples
    --------
    >>> square = [[2, -2, 2, 2], [2, 2, -2, 2], [-2, 2, -2, -2], [-2, -2, 2, -2]]
    >>> cast_rays([[0.0, 0.0]], [0.0], square, angle_min=-np.pi / 4,
    ...           angle_increment=np.pi / 4, n_beams=3).round(4)
    array([[2.8284, 2.    , 2.8284]])
    """
    origins = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
    headings = np.asarray(headings, dtype=np.float64).reshape(-1)
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    beams = angle_min + angle_increment * np.arange(n_beams)
    cos_b, sin_b = np.cos(beams), np.sin(beams)

    ax, ay, bx, by = _sensor_frame(origins, headings, segments)
    ex, ey = bx - ax, by - ay
    # cross(a, e) > 0: the sensor is on the free (left) side; it is also the
    # numerator of the hit distance t = cross(a, e) / cross(d, e).
    area = ax * ey - ay * ex
    phi_a = np.arctan2(ay, ax)
    span = np.mod(np.arctan2(by, bx) - phi_a, TWO_PI)  # a -> b counter-clockwise
    rho_a = np.mod(phi_a - angle_min, TWO_PI)
    rho_b = rho_a + span
    hidden = area <= 0
    # A span reaching past a full turn wraps onto the first beams as well.
    bounds = [
        _beam_bounds(rho_a, rho_b, angle_increment, n_beams),
        _beam_bounds(rho_a - TWO_PI, rho_b - TWO_PI, angle_increment, n_beams),
    ]
    ranges = np.full((len(origins), n_beams), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo, hi in bounds:
            lo = np.where(hidden, n_beams, lo)
            _fill(ranges, lo, hi, area, ex, ey, cos_b, sin_b)
    return ranges


def _fill(ranges, lo, hi, area, ex, ey, cos_b, sin_b) -> None:
    """Lower ``ranges`` with the hits of beams ``lo..hi`` of every (scan, segment)."""
    n_scans, n_segments = lo.shape
    n_blocks = -(-n_scans // _CHUNK)
    pad = n_blocks * _CHUNK - n_scans
    # Per block of scans and segment: the union of their beam ranges.
    lo_b = np.pad(lo, ((0, pad), (0, 0)), constant_values=ranges.shape[1])
    hi_b = np.pad(hi, ((0, pad), (0, 0)), constant_values=-1)
    first = lo_b.reshape(n_blocks, _CHUNK, n_segments).min(axis=1)
    last = hi_b.reshape(n_blocks, _CHUNK, n_segments).max(axis=1)
    for block, seg in zip(*np.nonzero(first <= last)):
        rows = slice(block * _CHUNK, min((block + 1) * _CHUNK, n_scans))
        cols = slice(first[block, seg], last[block, seg] + 1)
        beam = np.arange(cols.start, cols.stop)
        denom = cos_b[cols] * ey[rows, seg, None] - sin_b[cols] * ex[rows, seg, None]
        t = area[rows, seg, None] / denom
        hit = (beam >= lo[rows, seg, None]) & (beam <= hi[rows, seg, None])
        view = ranges[rows, cols]
        np.minimum(view, np.where(hit, t, np.inf), out=view)
