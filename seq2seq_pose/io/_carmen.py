"""Read CARMEN logs (``.log``, ``.clf``, plain or gzipped) into recordings.

Lines read (the other message types, ``SYNC``, ``NEFF``, ``RAWLASER*`` ...,
and ``#`` comments are skipped)::

    FLASER n r1 .. rn x y theta odom_x odom_y odom_theta ipc_t host logger_t
    RLASER  (same fields, rear laser)
    ODOM x y theta tv rv accel ipc_t host logger_t
    TRUEPOS true_x true_y true_theta odom_x odom_y odom_theta ipc_t host logger_t
    ROBOTLASER1 type start_angle fov resolution max_range accuracy remission_mode
        n r1 .. rn m e1 .. em laser_x laser_y laser_theta robot_x robot_y
        robot_theta tv rv forward_safety side_safety turn_axis ipc_t host logger_t
    PARAM name value [ipc_t host logger_t]

Stamps are the ``ipc_timestamp`` fields (seconds).
"""

from __future__ import annotations

import math
import os
import warnings
from array import array
from pathlib import Path

import numpy as np

from .._warnings import warn
from ..exceptions import DataWarning, ReaderError, RecordingError
from ..recording import check_recording
from ._files import file_problem, parse_float, parse_int, text_lines
from ._frames import (
    check_laser_geometry,
    laser_frame,
    negative_ranges_to_nan,
    planar_odom_frame,
    pose_frame,
    reader_error,
)

# Printed stamps are unusable when more than this share of the lines repeat
# the stamp of the line before (too few digits printed to tell them apart).
_REPEATED_SHARE = 0.25
ORDER_STEP = 1e-6  # s between lines stamped by file order


def usable_stamps(stamps) -> bool:
    """Whether printed stamps can order a log's lines (few exact repeats).

    A log printed with too few digits (``1.13486e+09`` for every line)
    repeats most stamps; a log with a usable clock repeats few or none.

    Examples
    --------
    >>> usable_stamps([0.0, 0.1, 0.1, 0.2, 0.3]), usable_stamps([1e9, 1e9, 1e9])
    (True, False)
    """
    stamps = np.asarray(stamps, np.float64)
    if len(stamps) < 2:
        return True
    return bool(np.mean(np.diff(stamps) == 0) <= _REPEATED_SHARE)


def _file_order(stamps, topic: str) -> tuple[np.ndarray, bool]:
    """The printed stamps, or, if unusable, file-order stamps (with a warning)."""
    stamps = np.asarray(stamps, np.float64)
    if usable_stamps(stamps):
        return stamps, False
    n_distinct = len(np.unique(stamps))
    warn(
        f"topic {topic!r}: {len(stamps)} lines print only {n_distinct} distinct "
        f"stamp(s) (e.g. {stamps[0]:.6g}), too few digits to order them; kept "
        f"every line in file order, stamped {stamps[0]:.6g} s + "
        f"{ORDER_STEP:g} s per line (pair them by content, e.g. "
        "seq2seq_pose.io.match_scans, not by stamp)"
    )
    return stamps[0] + ORDER_STEP * np.arange(len(stamps)), True


class _Laser:
    """Rows of one laser message type: stamps, ranges, robot and odom poses."""

    def __init__(self, name: str):
        self.name = name
        # flat float64 arrays, not lists of Python floats: a third of the memory
        self.stamps = array("d")
        self.ranges = array("d")  # n_beams per line
        self.poses = array("d")  # robot pose x, y, theta
        self.odom = array("d")  # raw odometry x, y, theta
        self.n_beams: int | None = None
        self.geometry: dict | None = None
        self.changed: list[int] = []  # lines whose geometry differs from the first

    def beams(self, n: int, lineno: int) -> None:
        if n == 0:  # a laser frame needs beams; a scan of none says nothing
            raise ReaderError(
                f"line {lineno}: {self.name} line with 0 readings (a scan needs "
                "at least one beam)"
            )
        if self.n_beams is None:
            self.n_beams = n
        elif n != self.n_beams:
            raise ReaderError(
                f"line {lineno}: {self.name} with {n} beams where the earlier ones "
                f"have {self.n_beams}; a laser frame needs one beam count"
            )


def _floats(tokens, lineno: int, kind: str) -> list[float]:
    joined = "".join(tokens)  # one check of the line, then float() in C
    try:
        if "_" not in joined and joined.isascii():
            return list(map(float, tokens))
        return [parse_float(t) for t in tokens]
    except ValueError:
        bad = next(t for t in tokens if not _is_float(t))
        raise ReaderError(
            f"line {lineno}: {kind} field {bad!r} is not a number"
        ) from None


def _stamp(value: float, lineno: int, kind: str) -> float:
    """An ipc_timestamp, or a ReaderError with the line for NaN or inf."""
    if not math.isfinite(value):
        raise ReaderError(f"line {lineno}: {kind} timestamp {value!r} is not finite")
    return value


def _is_float(token: str) -> bool:
    try:
        parse_float(token)
    except ValueError:
        return False
    return True


def _count(tokens, lineno: int, kind: str, expected: int) -> None:
    if len(tokens) != expected:
        raise ReaderError(
            f"line {lineno}: {kind} line with {len(tokens)} fields, expected {expected}"
        )


def _n_readings(tokens, index: int, lineno: int, kind: str) -> int:
    try:
        n = parse_int(tokens[index])
    except (IndexError, ValueError):
        raise ReaderError(
            f"line {lineno}: {kind} line without a valid number of readings"
        ) from None
    if n < 0:
        raise ReaderError(f"line {lineno}: {kind} line with {n} readings")
    return n


class _Log:
    """The parsed messages of a CARMEN log."""

    def __init__(self):
        self.lasers = {k: _Laser(k) for k in ("FLASER", "RLASER", "ROBOTLASER1")}
        self.odom = array("d")  # stamp, x, y, theta, tv, rv per line
        self.truepos = array("d")  # stamp, x, y, theta per line
        self.params: dict[str, str] = {}

    def parse(self, line: str, lineno: int) -> None:
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            return
        kind = tokens[0]
        if kind in ("FLASER", "RLASER"):
            self._flaser(tokens, lineno, kind)
        elif kind == "ROBOTLASER1":
            self._robotlaser(tokens, lineno)
        elif kind == "ODOM":
            _count(tokens, lineno, kind, 10)
            v = _floats(tokens[1:6] + tokens[7:8], lineno, kind)
            self.odom.extend([_stamp(v[5], lineno, kind), *v[:5]])
        elif kind == "TRUEPOS":
            _count(tokens, lineno, kind, 10)
            v = _floats(tokens[1:4] + tokens[7:8], lineno, kind)
            self.truepos.extend([_stamp(v[3], lineno, kind), *v[:3]])
        elif kind == "PARAM":
            if len(tokens) < 3:
                raise ReaderError(f"line {lineno}: PARAM line without a value")
            self.params[tokens[1]] = tokens[2]

    def _flaser(self, tokens, lineno, kind) -> None:
        n = _n_readings(tokens, 1, lineno, kind)
        _count(tokens, lineno, kind, n + 11)
        laser = self.lasers[kind]
        laser.beams(n, lineno)
        v = _floats(tokens[2 : n + 9], lineno, kind)
        laser.ranges.extend(v[:n])
        laser.poses.extend(v[n : n + 3])
        laser.odom.extend(v[n + 3 : n + 6])
        laser.stamps.append(_stamp(v[n + 6], lineno, kind))

    def _robotlaser(self, tokens, lineno) -> None:
        kind = "ROBOTLASER1"
        n = _n_readings(tokens, 8, lineno, kind)
        m = _n_readings(tokens, 9 + n, lineno, kind)
        _count(tokens, lineno, kind, n + m + 24)
        laser = self.lasers[kind]
        laser.beams(n, lineno)
        head = _floats(tokens[2:6], lineno, kind)  # start, fov, resolution, max
        v = _floats(tokens[9 : 9 + n], lineno, kind)
        tail = _floats(tokens[10 + n + m : 10 + n + m + 6], lineno, kind)
        stamp = _stamp(_floats(tokens[-3:-2], lineno, kind)[0], lineno, kind)
        names = ("start_angle", "fov", "angular_resolution", "maximum_range")
        for name, value in zip(names, head):
            if not math.isfinite(value):
                raise ReaderError(
                    f"line {lineno}: {kind} {name} {value!r} is not finite (the "
                    "laser geometry must be)"
                )
        geometry = {
            "angle_min": head[0],
            "angle_increment": head[2],
            "range_min": 0.0,
            "range_max": head[3],
        }
        if laser.geometry is None:
            laser.geometry = geometry
        elif geometry != laser.geometry:
            laser.changed.append(lineno)
        laser.ranges.extend(v)
        laser.poses.extend(tail[3:6])
        laser.odom.extend(tail[3:6])  # ROBOTLASER1 carries the robot pose only
        laser.stamps.append(stamp)


def read_carmen(
    path,
    *,
    laser_poses=False,
    fov=np.pi,
    range_min=0.0,
    range_max=80.0,
):
    """Read a CARMEN log (plain or gzipped) into a recording.

    Parameters
    ----------
    path : str or path-like
        A ``.log`` / ``.clf`` file, or its gzipped ``.gz`` (detected from the
        content).
    laser_poses : bool, default=False
        Also return the pose written with each laser line (``x y theta``; in
        a SLAM-corrected log, the corrected pose) as topics ``scan_pose`` /
        ``scan_rear_pose`` with fields ``x, y, yaw``.
    fov : float, default=pi
        Field of view (rad) of ``FLASER`` / ``RLASER`` scans, which do not
        carry their geometry: ``angle_min = -fov / 2``, ``angle_increment =
        fov / (n - 1)`` (``ROBOTLASER1`` lines carry their own).
    range_min, range_max : float, default=0.0, 80.0
        Range limits in the ``attrs`` of ``FLASER`` / ``RLASER`` frames (80 m:
        the SICK LMS; readings of about 81.9 m mean "no return").

    Returns
    -------
    recording : dict of str to pandas.DataFrame
        - ``scan``: ``FLASER`` lines (or ``ROBOTLASER1`` lines when the log has
          no ``FLASER``; otherwise those are ``scan_robotlaser1``);
        - ``scan_rear``: ``RLASER`` lines;
        - ``odom``: ``ODOM`` lines (``vx`` = tv, ``wz`` = rv, ``vy`` = 0); a
          log without them gets the raw odometry pose of each front laser
          line (``odom_x odom_y odom_theta``; ROBOTLASER1: the robot pose)
          with zero velocities, as the Freiburg ROS conversions have;
        - ``ground_truth``: ``TRUEPOS`` lines, if any.

        ``PARAM`` values are in ``frame.attrs["carmen_params"]`` of the laser
        frames (a dict of str).

    Raises
    ------
    ReaderError
        A missing, empty, truncated or corrupt (gzip) file, gzip data that
        inflates more than 10 times (and past 8 MiB: a gzip bomb), a line
        of over a million characters, a malformed line
        (its line number: a field that is no number, a NaN or inf
        timestamp, a laser line with 0 readings), a laser whose beam count
        changes, or a log without laser or odometry lines.

    Examples
    --------
    >>> from importlib.resources import files
    >>> log = files("seq2seq_pose.datasets") / "data/mit_csail/mit-csail.clf.gz"
    >>> rec = read_carmen(log)
    >>> rec["scan"].shape, rec["odom"].shape
    ((1988, 362), (1988, 10))
    """
    path = Path(os.fspath(path))
    problem = file_problem(path)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        raise reader_error(path, problem)
    if path.stat().st_size == 0:
        raise reader_error(path, "the file is empty")
    log = _Log()
    try:  # bounded: a gzip bomb or an endless line is a ReaderError
        for lineno, line in text_lines(path):
            log.parse(line, lineno)
    except ReaderError as exc:
        raise reader_error(path, str(exc)) from None
    for laser in log.lasers.values():
        if laser.changed:
            warnings.warn(
                f"{path}: the {laser.name} geometry (start angle, field of view, "
                f"resolution, maximum range) changes in {len(laser.changed)} "
                f"line(s), first at line {laser.changed[0]}; kept that of the first",
                DataWarning,
                stacklevel=2,
            )
    try:
        return check_recording(_recording(log, laser_poses, fov, range_min, range_max))
    except RecordingError as exc:  # ReaderError included: name the file
        raise reader_error(path, str(exc)) from None


def _recording(log: _Log, laser_poses, fov, range_min, range_max) -> dict:
    flaser, rlaser, robot = (log.lasers[k] for k in ("FLASER", "RLASER", "ROBOTLASER1"))
    names = {"FLASER": "scan", "RLASER": "scan_rear"}
    names["ROBOTLASER1"] = "scan_robotlaser1" if flaser.stamps else "scan"
    recording = {}
    for kind, laser in log.lasers.items():
        if not laser.stamps:
            continue
        n = laser.n_beams
        geometry = laser.geometry or {
            "angle_min": -fov / 2,
            "angle_increment": fov / (n - 1) if n > 1 else 0.0,
            "range_min": range_min,
            "range_max": range_max,
        }
        stamps, ordered = _file_order(laser.stamps, names[kind])
        check_laser_geometry(geometry, n, names[kind])
        ranges = negative_ranges_to_nan(
            np.frombuffer(laser.ranges).reshape(-1, n), names[kind]
        )
        frame = laser_frame(stamps, ranges, geometry)
        frame.attrs["carmen_params"] = dict(log.params)
        if ordered:
            frame.attrs["stamps"] = "file order"
        recording[names[kind]] = frame
        if laser_poses:
            poses = np.frombuffer(laser.poses).reshape(-1, 3)
            recording[f"{names[kind]}_pose"] = pose_frame(stamps, poses)
    if log.odom:
        t, x, y, theta, tv, rv = np.frombuffer(log.odom).reshape(-1, 6).T
        t, _ = _file_order(t, "odom")
        recording["odom"] = planar_odom_frame(t, x, y, theta, vx=tv, wz=rv)
    else:
        front = next((la for la in (flaser, robot, rlaser) if la.stamps), None)
        if front is not None:
            x, y, theta = np.frombuffer(front.odom).reshape(-1, 3).T
            t, _ = _file_order(front.stamps, "odom")
            recording["odom"] = planar_odom_frame(t, x, y, theta)
    if log.truepos:
        truth = np.frombuffer(log.truepos).reshape(-1, 4)
        t, _ = _file_order(truth[:, 0], "ground_truth")
        recording["ground_truth"] = pose_frame(t, truth[:, 1:])
    if not recording:
        raise ReaderError(
            "no FLASER, RLASER, ROBOTLASER1 or ODOM lines: not a CARMEN log?"
        )
    return recording
