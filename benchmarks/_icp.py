"""Scan-to-scan ICP odometry on small_gicp (a maintained C++ registration library).

Each scan becomes 2D points at z = 0 from its ranges and the laser geometry
in ``frame.attrs``; consecutive scans are registered with the odometry
increment as the initial guess, and the increments (moved from the laser to
the base frame through the mount) are composed from the start pose.

Point-to-point ICP works on flat points. GICP and point-to-plane need a
surface: a flat scan has no normal (small_gicp's PLANE_ICP then returns the
initial guess unchanged, and GICP's covariances are degenerate). ``extrude``
copies every point to ``z = extrude``, so a wall seen in 2D becomes a
vertical plane; candidates with and without it are in :data:`CANDIDATES`,
and the harness picks one on the training span.
"""

from __future__ import annotations

import time

import numpy as np

from seq2seq_pose.geometry import increments as body_increments
from seq2seq_pose.geometry import integrate

# Fixed up front; the harness chooses among them on the training span only.
# (Point-to-plane ICP on extruded points was always worse than GICP in trials
# on the training spans, so it is not among them.)
CANDIDATES = {
    "ICP, z=0, 5 cm voxels": {
        "registration_type": "ICP",
        "extrude": 0.0,
        "downsampling_resolution": 0.05,
    },
    "GICP, extruded 0.2 m, 5 cm voxels": {
        "registration_type": "GICP",
        "extrude": 0.2,
        "downsampling_resolution": 0.05,
    },
    "GICP, extruded 0.2 m, 10 cm voxels": {
        "registration_type": "GICP",
        "extrude": 0.2,
        "downsampling_resolution": 0.1,
    },
}
COMMON = {
    "max_correspondence_distance": 0.5,
    "max_iterations": 50,
    "num_threads": 1,
}


def backend() -> tuple[object | None, str | None]:
    """The small_gicp module, or None and why not."""
    try:
        import small_gicp
    except ImportError as exc:
        return None, (
            f"small_gicp is not installed ({exc}); pip install small_gicp "
            "(the 'bench' extra). No kiss-icp fallback: its API registers 3D "
            "frames into its own map, not a scan pair with an initial guess"
        )
    return small_gicp, None


def _matrix(pose) -> np.ndarray:
    """SE(2) pose ``(x, y, yaw)`` as a 3x3 homogeneous matrix."""
    x, y, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def _pose(m: np.ndarray) -> np.ndarray:
    return np.array([m[0, 2], m[1, 2], np.arctan2(m[1, 0], m[0, 0])])


def _lift(m3: np.ndarray) -> np.ndarray:
    """SE(2) matrix -> SE(3) 4x4 (a rotation about z)."""
    m = np.eye(4)
    m[:2, :2], m[:2, 3] = m3[:2, :2], m3[:2, 2]
    return m


class ScanPoints:
    """Ranges of a laser row -> (m, 3) points in the laser frame."""

    def __init__(self, geometry: dict, n_beams: int, extrude: float):
        angles = geometry["angle_min"] + geometry["angle_increment"] * np.arange(
            n_beams
        )
        self.cos, self.sin = np.cos(angles), np.sin(angles)
        self.lo, self.hi = geometry["range_min"], geometry["range_max"]
        self.extrude = extrude

    def __call__(self, ranges: np.ndarray) -> np.ndarray:
        # Readings at range_max and beyond are "no return" (Intel: 81.9 m).
        ok = np.isfinite(ranges) & (ranges > self.lo) & (ranges < self.hi)
        r = ranges[ok]
        pts = np.column_stack([r * self.cos[ok], r * self.sin[ok], np.zeros(r.size)])
        if self.extrude:
            pts = np.vstack([pts, pts + [0.0, 0.0, self.extrude]])
        return pts


def icp_odometry(
    ranges: np.ndarray,
    odometry: np.ndarray,
    start: np.ndarray,
    geometry: dict,
    mount,
    registration_type: str = "ICP",
    extrude: float = 0.0,
    downsampling_resolution: float = 0.05,
) -> tuple[np.ndarray, dict]:
    """Poses of scan-to-scan ICP from ``start``, and its costs.

    Parameters
    ----------
    ranges : ndarray of shape (n, n_beams)
        One scan per row, in time order.
    odometry : ndarray of shape (n, 3)
        Odometry poses on the same rows: their increments are the initial
        guesses (and the fallback where a registration does not converge).
    start : ndarray of shape (3,)
        Pose of row 0.
    geometry : dict
        ``angle_min, angle_increment, range_min, range_max``.
    mount : sequence of 3 float
        Laser pose in the base frame.
    registration_type, extrude, downsampling_resolution
        A variant of :data:`CANDIDATES` (small_gicp's ``align`` arguments,
        and the height of the copy of each point; 0: flat).

    Returns
    -------
    poses : ndarray of shape (n, 3)
    info : dict
        ``ms_per_scan`` (points, registration and composition), ``not_converged``.
    """
    sg, reason = backend()
    if sg is None:
        raise RuntimeError(reason)
    to_points = ScanPoints(geometry, ranges.shape[1], extrude)
    mount_m = _matrix(mount)
    mount_inv = np.linalg.inv(mount_m)
    guesses = body_increments(odometry)
    increments = np.zeros_like(guesses)
    failed = 0
    begin = time.perf_counter()
    previous = to_points(ranges[0])
    for k in range(1, len(ranges)):
        current = to_points(ranges[k])
        guess = mount_inv @ _matrix(guesses[k]) @ mount_m  # laser-frame motion
        if len(previous) < 10 or len(current) < 10:
            result_m, ok = guess, False
        else:
            result = sg.align(
                previous,
                current,
                _lift(guess),
                registration_type=registration_type,
                downsampling_resolution=downsampling_resolution,
                **COMMON,
            )
            m4 = result.T_target_source
            # Projected onto SE(2): roll, pitch and z are ~0 for flat scans.
            result_m = _matrix((m4[0, 3], m4[1, 3], np.arctan2(m4[1, 0], m4[0, 0])))
            ok = bool(result.converged)
        if not ok:
            failed += 1
            result_m = guess
        increments[k] = _pose(mount_m @ result_m @ mount_inv)
        previous = current
    poses = integrate(start, increments)
    seconds = time.perf_counter() - begin
    return poses, {
        "ms_per_scan": 1e3 * seconds / max(len(ranges) - 1, 1),
        "not_converged": failed,
        "scans": len(ranges),
    }
