"""Pose files and ground truth given by name: a CSV or TUM file of poses, a
corrected CARMEN log, another bag (``BAG`` or ``BAG:TOPIC``) or a topic of
the recording, each to a frame ``stamp, x, y, yaw``; and the pose writers
(CSV, TUM, KITTI) by format name."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .._atomic import atomic_write
from ..exceptions import ReaderError, RecordingError, Seq2SeqPoseError
from ..recording import STAMP, poses_at, topic_poses
from ._files import file_problem, parse_float
from ._frames import topic_key
from ._selection import laser_keys, scan_span

POSE_FORMATS = ("csv", "tum", "kitti")


def pose_file_kind(path) -> str:
    """``"csv"``, ``"tum"``, ``"carmen"`` or ``"bag"``, from the file name
    (a folder is a ROS 2 bag); ``"tum"`` for names it does not know."""
    path = Path(path)
    name = path.name.lower()
    if name.endswith((".csv", ".csv.gz")):
        return "csv"
    if name.endswith((".tum", ".txt")):
        return "tum"
    if name.endswith((".log", ".clf", ".log.gz", ".clf.gz", ".gz")):
        return "carmen"
    if name.endswith((".bag", ".mcap", ".db3")) or path.is_dir():
        return "bag"
    return "tum"


def _strict_numbers(frame: pd.DataFrame, path, lines: np.ndarray) -> None:
    """Refuse a text cell that is no number as a data file writes one
    (``float`` reads ``0_4`` as 4.0, :func:`parse_float` does not)."""
    for column in frame.columns:
        if frame[column].dtype.kind in "biuf":
            continue
        for row, cell in enumerate(frame[column].tolist()):
            if isinstance(cell, str):
                try:
                    parse_float(cell.strip())
                except ValueError:
                    raise ReaderError(
                        f"{path}: line {int(lines[row])}, column {column!r}: "
                        f"{cell!r} is not a number"
                    ) from None


def _read_pose_csv(path: Path) -> pd.DataFrame:
    try:
        frame = pd.read_csv(path, skip_blank_lines=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeError) as exc:
        raise ReaderError(f"{path}: not a CSV of poses ({exc})") from None
    lines = np.arange(len(frame)) + 2  # the header is line 1
    blank = frame.isna().all(axis=1).to_numpy()
    frame, lines = frame.loc[~blank].reset_index(drop=True), lines[~blank]
    frame = frame.rename(columns=lambda c: str(c).strip().lstrip("#").strip())
    if STAMP not in frame.columns:
        for alias in ("timestamp", "time", "t", "%time"):
            if alias in frame.columns:
                frame = frame.rename(columns={alias: STAMP})
                break
    _strict_numbers(frame, path, lines)
    try:
        return topic_poses(frame, str(path))
    except Seq2SeqPoseError as exc:
        raise ReaderError(
            f"{exc} (a pose CSV has columns stamp, x, y and yaw (rad) or qx, qy, qz, "
            "qw)"
        ) from None


def read_poses(path, what: str = "poses") -> pd.DataFrame:
    """``stamp, x, y, yaw`` of a CSV (``stamp, x, y, yaw`` or a quaternion) or
    TUM file; ``what`` names the file in the errors.

    Raises
    ------
    ReaderError
        No such file, one that is no regular file (a FIFO, a folder, a device,
        a symlink loop: each named, never opened, so never blocking), a KITTI
        or other file that has no stamps, a file that is no table of poses, or
        a cell that is no number (``0_4`` included: the file, line and column).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp) / "poses.csv"
    ...     _ = path.write_text("stamp,x,y,yaw\\n0.0,1.0,2.0,0.5\\n")
    ...     read_poses(path).to_numpy().tolist()
    [[0.0, 1.0, 2.0, 0.5]]
    """
    from ._tum import read_tum

    path = Path(path)
    problem = file_problem(path)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        if problem == "no such file":
            problem = f"no such {what} file"
        else:
            problem += f" (the {what} must be a CSV or TUM file)"
        raise ReaderError(f"{path}: {problem}")
    kind = pose_file_kind(path)
    if kind == "csv":
        return _read_pose_csv(path)
    if kind == "tum":
        return read_tum(path)
    raise ReaderError(
        f"{path}: {what} must be a CSV (stamp, x, y, yaw) or a TUM file; KITTI files "
        "have no stamps"
    )


def _corrected_log(path: Path, recording: dict | None, bag) -> tuple:
    from ._ground_truth import anchor_odometry, anchors_from_corrected

    if recording is None:
        raise ReaderError(
            f"{path}: a corrected CARMEN log needs the recording to match its "
            "scans: give --bag"
        )
    lasers = laser_keys(recording)
    scan = "scan" if "scan" in lasers else (lasers[0] if lasers else None)
    odom = "odom" if "odom" in recording else None
    if scan is None or odom is None:
        raise ReaderError(
            f"{path}: a corrected log anchors the recording's odometry on its "
            f"scans, but {bag} has topics {sorted(recording)} (needs a laser and "
            "'odom')"
        )
    anchors, match = anchors_from_corrected(recording[scan], path)
    truth = anchor_odometry(anchors, recording[odom], stamps=recording[scan][STAMP])
    note = (
        f"{match.n_matched} of {match.n_corrected} corrected poses of "
        f"{path.name} matched a scan (by ranges); ground truth anchored on "
        f"them at {len(truth)} scan stamps"
    )
    return truth, note, None


def load_ground_truth(spec: str, recording: dict | None = None, bag=None) -> tuple:
    """The ground truth that ``spec`` names, as ``(poses, note, topic)``.

    ``spec`` is a pose file (CSV, TUM), a corrected CARMEN log of the
    recording's run (matched to its scans by ranges, then
    :func:`anchor_odometry`), another bag (``BAG``: its only pose topic;
    ``BAG:TOPIC``), or a topic of ``recording`` (``PoseStamped``,
    ``Odometry``). ``note`` says in one line how the poses were built;
    ``topic`` is the recording topic they came from, else None. ``bag``
    names the recording in the messages.

    Raises
    ------
    ReaderError
        ``spec`` names nothing readable, or a bag without one pose topic.

    Examples
    --------
    >>> import pandas as pd
    >>> rec = {"truth": pd.DataFrame({"stamp": [0.0], "x": 1.0, "y": 2.0, "yaw": 0.0})}
    >>> poses, note, topic = load_ground_truth("truth", rec, "run.bag")
    >>> note, topic
    ('1 ground-truth poses from topic truth', 'truth')
    """
    path = Path(spec)
    if path.exists() or path.is_symlink():  # a symlink loop: read_poses names it
        kind = pose_file_kind(path)
        if kind == "carmen":
            return _corrected_log(path, recording, bag)
        if kind == "bag":
            return _ground_truth_of_bag(path, None)
        truth = read_poses(path, "ground-truth")
        return truth, f"{len(truth)} ground-truth poses from {path.name}", None
    head, sep, topic = spec.rpartition(":")
    if sep and head and Path(head).exists() and pose_file_kind(Path(head)) == "bag":
        return _ground_truth_of_bag(Path(head), topic)
    if recording is not None:
        key = topic_key(spec)
        if key in recording:
            truth = topic_poses(recording[key], f"topic {spec!r}")
            return truth, f"{len(truth)} ground-truth poses from topic {spec}", key
        where = f"and {bag} has no topic {key!r} (topics: {sorted(recording)})"
    else:
        where = "(a topic name needs --bag)"
    raise ReaderError(f"--ground-truth {spec}: no such file, {where}")


def _ground_truth_of_bag(path: Path, topic: str | None) -> tuple:
    """The poses of one topic of another bag (``BAG:TOPIC``, or its only pose
    topic: ``ground_truth`` first, then a single ``PoseStamped`` / ``Odometry``)."""
    from ._dispatch import read_recording

    other = read_recording(path)
    if topic:
        key = topic_key(topic)
        if key not in other:
            raise ReaderError(f"{path}: no topic {topic!r} (topics: {sorted(other)})")
    else:
        poses = [
            k
            for k, f in other.items()
            if k not in laser_keys(other) and {"x", "y"} <= set(f.columns)
        ]
        if "ground_truth" in poses:
            poses = ["ground_truth"]
        if len(poses) != 1:
            raise ReaderError(
                f"{path}: name the ground-truth topic, e.g. --ground-truth "
                f"{path}:/TOPIC (pose topics: {sorted(poses) or 'none'})"
            )
        key = poses[0]
    truth = topic_poses(other[key], f"{path}:{key}")
    return truth, f"{len(truth)} ground-truth poses from {path.name}:{key}", None


def check_overlap(truth: pd.DataFrame, recording: dict, spec, bag) -> None:
    """Raise a :class:`RecordingError` when the poses ``truth`` overlap no
    scan of ``recording`` (another clock or another run); ``spec`` and
    ``bag`` name them in the message."""
    t0, t1 = scan_span(recording, bag)
    stamps = truth[STAMP].to_numpy()
    inside = int(np.sum((stamps >= t0) & (stamps <= t1)))
    if inside == 0 and not (stamps[0] <= t0 and stamps[-1] >= t1):
        raise RecordingError(
            f"{spec}: its {len(stamps)} poses span {stamps[0]:.3f} s to "
            f"{stamps[-1]:.3f} s and overlap no scan of {bag} ({t0:.3f} s to "
            f"{t1:.3f} s): another clock or another run?"
        )


def attach_ground_truth(recording: dict, spec: str, bag) -> str:
    """Load ``spec`` (see :func:`load_ground_truth`) as the ``ground_truth``
    topic of ``recording``, in place, checked to overlap its scans; the
    recording topic it came from (but ``odom``) is no input any more.
    Returns the note on how it was built."""
    truth, note, topic = load_ground_truth(spec, recording, bag)
    if topic is not None and topic != "odom":
        recording.pop(topic)
    check_overlap(truth, recording, spec, bag)
    recording["ground_truth"] = truth
    return note


def write_poses(path, poses: pd.DataFrame, format: str = "csv", *, overwrite=False):
    """Write poses ``stamp, x, y, yaw`` as ``format``, atomically.

    ``csv``: ``stamp, x, y, yaw`` (m, rad); ``tum``: :func:`write_tum`;
    ``kitti``: :func:`write_kitti`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> poses = pd.DataFrame({"stamp": [0.0], "x": [1.0], "y": [2.0], "yaw": [0.0]})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_poses(pathlib.Path(tmp) / "p.csv", poses)
    ...     path.read_text().splitlines()
    ['stamp,x,y,yaw', '0.0,1.0,2.0,0.0']
    """
    from ._tum import write_kitti, write_tum

    if format not in POSE_FORMATS:
        raise ValueError(f"format must be one of {POSE_FORMATS}, got {format!r}")
    path = Path(path)
    if format == "tum":
        write_tum(path, poses, overwrite=overwrite)
    elif format == "kitti":
        write_kitti(path, poses, overwrite=overwrite)
    else:
        with atomic_write(path, "w", overwrite=overwrite, newline="") as fh:
            poses.to_csv(fh, index=False)
    return path


def odometry_at(recording: dict, poses: pd.DataFrame, bag="recording", what="poses"):
    """The recording's ``odom`` topic at the stamps of ``poses`` inside its
    span (interpolated, see :func:`~seq2seq_pose.recording.poses_at`): the
    baseline an estimate is scored beside. ``bag`` and ``what`` name the
    recording and the poses in the errors.

    Examples
    --------
    >>> odom = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                      "yaw": 0.0})
    >>> est = pd.DataFrame({"stamp": [0.5, 2.0], "x": 0.0, "y": 0.0, "yaw": 0.0})
    >>> odometry_at({"odom": odom}, est)["x"].tolist()
    [0.5]
    """
    if "odom" not in recording:
        raise RecordingError(f"{bag}: no odom topic for --baseline odometry")
    raw = topic_poses(recording["odom"], "odom")
    stamps = poses[STAMP]
    inside = (stamps >= raw[STAMP].iloc[0]) & (stamps <= raw[STAMP].iloc[-1])
    if not inside.any():
        raise RecordingError(
            f"{bag}: its odometry overlaps none of the poses of {what}"
        )
    return poses_at(raw, stamps.loc[inside].to_numpy())
