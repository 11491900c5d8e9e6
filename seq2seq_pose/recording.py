"""The data model: names of topics and fields, the frame constructors, and the
checks every stage uses.

A *recording* is a ``dict[str, pandas.DataFrame]`` (topic name -> frame). Every
frame has a float64 column ``stamp`` (seconds, strictly increasing once
checked) and its fields; laser frames keep their geometry in ``frame.attrs``.
A *synchronized frame* has ``stamp`` plus ``"{topic}.{field}"`` columns.

Stamp policy (applied by :func:`check_topic_frame`): non-finite stamps are an
error; out-of-order stamps are sorted (stable) and exact duplicates dropped,
keeping the first message, each with a :class:`~seq2seq_pose.DataWarning`
that counts them.

Units: lengths are metres, times seconds, and angles radians, wrapped into
(-pi, pi] where they are headings: in recordings, synchronized frames, poses
(``x, y, yaw``), the filters and the fusion, the geometry and the metrics.
Degrees appear only where the thesis fixes them, each converted at one place:

- the networks' yaw, which they read and predict in degrees (thesis eq. 3.1):
  :class:`~seq2seq_pose.QuatToYaw` (``degrees=True``, the input words),
  :func:`~seq2seq_pose.pipelines.orientation_target` and
  :func:`~seq2seq_pose.pipelines.pose_target` (the targets) and
  :class:`~seq2seq_pose.PoseModel` (fit and predict) cross that boundary
  through :func:`seq2seq_pose._angles.yaw_for_network` and
  :func:`seq2seq_pose._angles.yaw_from_network`; what a
  :class:`~seq2seq_pose.PoseModel` returns is radians again;
- the report's tables and figures (``yaw RMSE (deg)``, ``rot_deg``), converted
  where they are written.

The metrics take ``degrees=True`` for callers whose angles are degrees; they
do not convert on their own.

The constructors (:func:`laser_frame`, :func:`odom_frame`,
:func:`planar_odom_frame`, :func:`pose_frame`, :func:`encoder_frame`) build
the frames of each message layout from plain arrays; the readers, the
simulator and the tests build frames through them.

The poses of a topic are read in one place: :func:`topic_poses` (a topic
frame), :func:`synced_poses` (a topic in a synchronized frame) and
:func:`yaw_of` (yaw or quaternion); :func:`poses_at` interpolates them at
other stamps and :func:`motion_between` gives the body-frame motion between
two stamps.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np
import pandas as pd

from . import geometry
from ._angles import quat_to_yaw, yaw_to_quat
from ._warnings import warn
from .exceptions import DataWarning, ReaderError, RecordingError

__all__ = [
    "ENCODER_FIELDS",
    "GROUND_TRUTH_FIELDS",
    "LASER_ATTRS",
    "LASER_PREFIX",
    "ODOM_FIELDS",
    "QUAT_FIELDS",
    "STAMP",
    "THESIS_FEATURES",
    "check_recording",
    "check_topic_frame",
    "column",
    "encoder_frame",
    "laser_frame",
    "motion_between",
    "odom_frame",
    "planar_odom_frame",
    "pose_frame",
    "poses_at",
    "range_field",
    "split_column",
    "synced_poses",
    "topic_columns",
    "topic_poses",
    "yaw_of",
]

STAMP = "stamp"
ODOM_FIELDS = ("x", "y", "qx", "qy", "qz", "qw", "vx", "vy", "wz")
QUAT_FIELDS = ("qx", "qy", "qz", "qw")
ENCODER_FIELDS = ("ticks_1", "ticks_2", "ticks_3", "ticks_4")
GROUND_TRUTH_FIELDS = ("x", "y", "yaw")
LASER_PREFIX = "range_"
LASER_ATTRS = ("angle_min", "angle_increment", "range_min", "range_max")

# Thesis input vector (eq. 3.6): [scan, scan2, x, y, yaw, vx, vy, stamp].
THESIS_FEATURES = (
    "scan.range_*",
    "scan2.range_*",
    "odom.x",
    "odom.y",
    "odom.yaw",
    "odom.vx",
    "odom.vy",
    "stamp",
)


def range_field(index: int) -> str:
    """Name of beam ``index`` of a laser frame, e.g. ``range_0005``."""
    return f"{LASER_PREFIX}{index:04d}"


def column(topic: str, field: str) -> str:
    """Column of ``field`` of ``topic`` in a synchronized frame."""
    return f"{topic}.{field}"


def split_column(name: str) -> tuple[str, str]:
    """Split ``"topic.field"`` into ``(topic, field)``; ``("", name)`` if bare."""
    topic, _, field = name.rpartition(".")
    return topic, field


def is_range_field(field: str) -> bool:
    """Whether ``field`` names a laser beam (``range_0000`` ...)."""
    return field.startswith(LASER_PREFIX) and field[len(LASER_PREFIX) :].isdigit()


def is_laser_frame(frame: pd.DataFrame) -> bool:
    """Whether a topic frame holds laser ranges."""
    return any(is_range_field(str(c)) for c in frame.columns)


def topic_columns(columns: Iterable[str], topic: str) -> list[str]:
    """The columns of ``topic`` in a synchronized frame, in their order."""
    prefix = f"{topic}."
    return [c for c in columns if str(c).startswith(prefix)]


def laser_topics(columns: Iterable[str]) -> list[str]:
    """Topics that have ``range_*`` columns in a synchronized frame."""
    seen: dict[str, None] = {}
    for name in columns:
        topic, field = split_column(str(name))
        if topic and is_range_field(field):
            seen.setdefault(topic)
    return list(seen)


def require_columns(frame: pd.DataFrame, columns: Iterable[str], where: str) -> None:
    """Raise :class:`RecordingError` naming every column of ``columns`` missing."""
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        present = ", ".join(map(str, list(frame.columns)[:12]))
        more = "" if frame.shape[1] <= 12 else f", ... ({frame.shape[1]} in all)"
        raise RecordingError(
            f"{where}: missing column(s) {missing}; the frame has {present}{more}"
        )


def finite_float(value) -> float | None:
    """``value`` as a finite float, or None when it is not one (a string, None,
    NaN, inf), so that the caller can name the value in its own error.

    Examples
    --------
    >>> finite_float("2.5"), finite_float("inf"), finite_float(None)
    (2.5, None, None)
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def real_values(values: pd.Series, what: str, unit: str = "") -> np.ndarray:
    """``values`` as float64, or a :class:`RecordingError` that starts with ``what``.

    Numbers of any real dtype and numeric text (``"1.5"``) are converted;
    text that is no number, and booleans, complex numbers, datetimes and
    timedeltas (which :func:`pandas.to_numeric` would turn into 0/1, the real
    part or nanoseconds) are refused. ``unit`` completes the message, e.g.
    ``" in seconds"``.

    Examples
    --------
    >>> real_values(pd.Series(["0.5", 1]), "stamps").tolist()
    [0.5, 1.0]
    >>> real_values(pd.Series([True, False]), "stamps", " in seconds")
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.RecordingError: stamps must be real numbers in ...bool
    """
    dtype = values.dtype
    wrong = f"{what} must be real numbers{unit}, got dtype {dtype}"
    if getattr(dtype, "kind", "O") in "mM":  # to_numeric would give nanoseconds
        raise RecordingError(wrong)
    try:
        numeric = pd.to_numeric(values, errors="raise")
    except (TypeError, ValueError) as exc:
        raise RecordingError(f"{what} must be numeric ({exc})") from None
    if getattr(numeric.dtype, "kind", "O") not in "iuf":  # bool, complex
        if numeric.dtype != dtype:
            wrong += f" (holding {numeric.dtype})"
        raise RecordingError(wrong)
    return numeric.to_numpy(np.float64, na_value=np.nan)


def group_codes(groups, n_rows: int, owner: str = "") -> np.ndarray | None:
    """Integer codes ``0 .. k-1`` of one group label per row (or None).

    Labels may be of any hashable type, mixed ones too; a missing label (NaN,
    None) is an error, since such a row belongs to no recording. Errors are
    :class:`RecordingError` s naming ``groups`` (and ``owner``, if given).
    """
    if groups is None:
        return None
    prefix = f"{owner}: " if owner else ""
    # A list as objects: [0, "a"] stays two labels, not the strings "0", "a".
    labels = np.asarray(groups, dtype=object if isinstance(groups, list) else None)
    if labels.shape != (n_rows,):
        raise RecordingError(
            f"{prefix}groups must have shape ({n_rows},), one label per row, "
            f"got {labels.shape}"
        )
    try:
        codes, _ = pd.factorize(labels, use_na_sentinel=True)
    except TypeError as exc:  # unhashable labels
        raise RecordingError(
            f"{prefix}groups must hold hashable labels ({exc})"
        ) from None
    missing = np.flatnonzero(codes < 0)
    if missing.size:
        raise RecordingError(
            f"{prefix}groups has {missing.size} missing label(s) (NaN or None), at "
            f"rows {missing[:5].tolist()}; give every row the group of its recording"
        )
    return codes


def check_topic_frame(frame, topic: str) -> pd.DataFrame:
    """Check one topic frame and return it with clean, strictly increasing stamps.

    Parameters
    ----------
    frame : pandas.DataFrame
        The messages of one topic, with a ``stamp`` column in seconds.
    topic : str
        The topic name, used in error messages.

    Returns
    -------
    frame : pandas.DataFrame
        The same frame (not copied) when it was already clean; otherwise a
        sorted, de-duplicated copy with ``stamp`` as float64. ``attrs`` kept.

    Raises
    ------
    RecordingError
        Not a DataFrame, duplicated column names, no ``stamp`` column, no
        rows, or stamps that are non-finite or not real numbers (see
        :func:`real_values`: booleans, datetimes and complex numbers are
        refused, numeric text is read).

    Examples
    --------
    >>> import pandas as pd
    >>> check_topic_frame(pd.DataFrame({"stamp": [0.0, 0.1], "x": [1, 2]}), "odom")
       stamp  x
    0    0.0  1
    1    0.1  2
    """
    if not isinstance(frame, pd.DataFrame):
        raise RecordingError(
            f"topic {topic!r}: expected a pandas.DataFrame, got {type(frame).__name__}"
        )
    names = pd.Index([str(c) for c in frame.columns])
    if names.has_duplicates:
        twice = list(dict.fromkeys(names[names.duplicated()]))
        raise RecordingError(
            f"topic {topic!r}: duplicated column name(s) {twice[:8]}; every field "
            "needs a name of its own"
        )
    if STAMP not in frame.columns:
        raise RecordingError(
            f"topic {topic!r}: no {STAMP!r} column (columns: {list(frame.columns)[:8]})"
        )
    if len(frame) == 0:
        raise RecordingError(f"topic {topic!r}: the frame has no messages")
    stamps = real_values(frame[STAMP], f"topic {topic!r}: stamps", " in seconds")
    bad = ~np.isfinite(stamps)
    if bad.any():
        rows = np.flatnonzero(bad)[:5].tolist()
        raise RecordingError(
            f"topic {topic!r}: {int(bad.sum())} non-finite stamp(s), at rows {rows}"
        )
    changed = frame[STAMP].dtype != np.float64
    order = None
    if np.any(np.diff(stamps) < 0):
        order = np.argsort(stamps, kind="stable")
        n_back = int(np.sum(np.diff(stamps) < 0))
        warn(
            f"topic {topic!r}: stamps go backwards at {n_back} place(s); "
            "messages sorted by stamp",
            DataWarning,
        )
        stamps = stamps[order]
    duplicated = np.concatenate([[False], np.diff(stamps) == 0])
    if duplicated.any():
        warn(
            f"topic {topic!r}: {int(duplicated.sum())} duplicated stamp(s); "
            "kept the first message of each",
            DataWarning,
        )
    if not (changed or order is not None or duplicated.any()):
        return frame
    attrs = dict(frame.attrs)
    out = frame.iloc[order] if order is not None else frame
    out = out.loc[~duplicated] if duplicated.any() else out.copy()
    out = out.reset_index(drop=True)
    out[STAMP] = stamps[~duplicated]
    out.attrs = attrs
    return out


def check_recording(recording, *, require: Iterable[str] = ()) -> dict:
    """Check a recording; return a new dict of checked frames (inputs untouched).

    Parameters
    ----------
    recording : mapping of str to pandas.DataFrame
        Topic name -> frame.
    require : iterable of str, default=()
        Topics that must be present.

    Returns
    -------
    recording : dict of str to pandas.DataFrame

    Raises
    ------
    RecordingError
        Not a mapping, a required topic missing (the message lists the topics
        present), or a frame failing :func:`check_topic_frame`.

    Examples
    --------
    >>> import pandas as pd
    >>> rec = {"odom": pd.DataFrame({"stamp": [0.0, 0.05], "x": [0.0, 0.1]})}
    >>> sorted(check_recording(rec, require=["odom"]))
    ['odom']
    >>> check_recording(rec, require=["scan2"])
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.RecordingError: recording has no topic 'scan2' (...)
    """
    if not isinstance(recording, Mapping):
        raise RecordingError(
            "expected a recording: a dict of topic name -> pandas.DataFrame, "
            f"got {type(recording).__name__}"
        )
    for topic in require:
        if topic not in recording:
            raise RecordingError(
                f"recording has no topic {topic!r} (topics present: {list(recording)})"
            )
    return {str(t): check_topic_frame(f, str(t)) for t, f in recording.items()}


def laser_geometry(frame: pd.DataFrame, topic: str) -> dict:
    """The ``attrs`` geometry of a laser frame (``angle_min`` ... ``range_max``).

    Missing keys are simply absent; callers decide whether they need them.
    Values are floats where they convert, else kept as they are, for the
    stage that needs them to report (e.g. :class:`~seq2seq_pose.LidarDecimator`).
    """
    geometry = {}
    for key in LASER_ATTRS:
        if key in frame.attrs:
            try:
                geometry[key] = float(frame.attrs[key])
            except (TypeError, ValueError):
                geometry[key] = frame.attrs[key]
    return geometry


def laser_changes(before: dict, after: dict) -> list[str]:
    """The fields in which two descriptions of a laser differ, ``"key a -> b"``.

    ``before`` and ``after`` map fields (the geometry of
    :func:`laser_geometry`, and e.g. ``beams`` or ``mount``) to values; a
    field missing from either is not compared, and numbers equal to float32
    precision are the same (a bag stores them as float32).

    Examples
    --------
    >>> laser_changes({"angle_increment": 0.01, "beams": 361},
    ...               {"angle_increment": 0.01000000001, "beams": 181})
    ['beams 361 -> 181']
    """

    def show(value):
        return f"{value:g}" if isinstance(value, float) else str(value)

    changes = []
    for key in sorted(set(before) & set(after)):
        a, b = before[key], after[key]
        if not np.allclose(a, b, rtol=1e-6, atol=1e-9):
            changes.append(f"{key} {show(a)} -> {show(b)}")
    return changes


def first_non_numeric(values) -> tuple | None:
    """``(column, row, value)`` of the first entry of a 1D or 2D array-like
    that is no number (text such as ``"far"``; numeric text passes), or None."""
    frame = pd.DataFrame(values) if np.ndim(values) <= 2 else None
    if frame is None:
        return None
    for column in frame.columns:
        entries = frame[column]
        if entries.dtype.kind in "biufc":
            continue
        numeric = pd.to_numeric(entries, errors="coerce")
        bad = np.flatnonzero(numeric.isna().to_numpy() & entries.notna().to_numpy())
        if bad.size:
            return column, int(bad[0]), entries.iloc[bad[0]]
    return None


# --------------------------------------------------------------------------
# frame constructors
# --------------------------------------------------------------------------
def _frame(stamps, values, fields) -> pd.DataFrame:
    """One float64 frame ``stamp, *fields`` built from a single 2D block."""
    stamps = np.asarray(stamps, np.float64)
    values = np.asarray(values, np.float64).reshape(len(stamps), len(fields))
    data = np.empty((len(stamps), len(fields) + 1))
    data[:, 0] = stamps
    data[:, 1:] = values
    return pd.DataFrame(data, columns=[STAMP, *fields])


def laser_frame(stamps, ranges, geometry: Mapping[str, float]) -> pd.DataFrame:
    """Laser frame: ``stamp, range_0000 ...`` with ``geometry`` in ``attrs``.

    Parameters
    ----------
    stamps : array-like of shape (n,)
    ranges : array-like of shape (n, n_beams)
    geometry : mapping
        ``angle_min, angle_increment, range_min, range_max`` (floats).
    """
    bad = {k: geometry[k] for k in LASER_ATTRS if not np.isfinite(geometry[k])}
    if bad:  # NaN geometry would make every beam angle NaN downstream
        name, value = next(iter(bad.items()))
        raise ReaderError(
            f"laser geometry {name} = {float(value)} is not finite "
            f"({len(bad)} of {', '.join(LASER_ATTRS)})"
        )
    ranges = np.asarray(ranges)
    n_beams = ranges.shape[1] if ranges.ndim == 2 else 0
    frame = _frame(stamps, ranges, [range_field(i) for i in range(n_beams)])
    frame.attrs.update({k: float(geometry[k]) for k in LASER_ATTRS})
    return frame


def odom_frame(stamps, values) -> pd.DataFrame:
    """Odometry frame ``stamp, x, y, qx, qy, qz, qw, vx, vy, wz``."""
    return _frame(stamps, values, ODOM_FIELDS)


def planar_odom_frame(stamps, x, y, yaw, vx=0.0, vy=0.0, wz=0.0) -> pd.DataFrame:
    """Odometry frame of planar poses (yaw -> quaternion about z)."""
    n = len(stamps)
    qx, qy, qz, qw = yaw_to_quat(np.asarray(yaw, np.float64))
    columns = [x, y, qx, qy, qz, qw, vx, vy, wz]
    return odom_frame(stamps, np.column_stack([np.broadcast_to(c, n) for c in columns]))


def pose_frame(stamps, values) -> pd.DataFrame:
    """Planar pose frame ``stamp, x, y, yaw`` (the ground-truth layout)."""
    return _frame(stamps, values, GROUND_TRUTH_FIELDS)


def encoder_frame(stamps, ticks) -> pd.DataFrame:
    """Encoder frame ``stamp, ticks_1 ... ticks_4`` (cumulative counts)."""
    return _frame(stamps, ticks, ENCODER_FIELDS)


def frame_layout(frame: pd.DataFrame) -> str | None:
    """Which message layout a topic frame has: ``"laser"``, ``"odom"``,
    ``"encoders"``, ``"pose"`` or ``None``."""
    fields = [str(c) for c in frame.columns if c != STAMP]
    if fields and fields == [range_field(i) for i in range(len(fields))]:
        return "laser"
    for layout, expected in (
        ("odom", ODOM_FIELDS),
        ("encoders", ENCODER_FIELDS),
        ("pose", GROUND_TRUTH_FIELDS),
    ):
        if sorted(fields) == sorted(expected):
            return layout
    return None


# --------------------------------------------------------------------------
# the poses of a topic
# --------------------------------------------------------------------------
def yaw_of(frame: pd.DataFrame, topic: str | None = None) -> np.ndarray | None:
    """Yaw (radians) of a topic: its ``yaw`` column, else its quaternion's.

    ``topic`` None reads a topic frame (``yaw`` or ``qx, qy, qz, qw``);
    a topic name reads a synchronized frame (``"{topic}.yaw"`` or
    ``"{topic}.qx"`` ...). None when the frame has neither, so that the
    caller can say what it needed. The yaw is not wrapped: a ``yaw`` column
    is returned as it is, a quaternion's yaw lies in (-pi, pi].

    Examples
    --------
    >>> odom = pd.DataFrame({"qx": [0.0], "qy": [0.0], "qz": [1.0], "qw": [0.0]})
    >>> yaw_of(odom).round(4).tolist(), yaw_of(odom, "odom")
    ([3.1416], None)
    """
    name = (lambda field: field) if topic is None else (lambda f: column(topic, f))
    if name("yaw") in frame.columns:
        return frame[name("yaw")].to_numpy(np.float64)
    quat = [name(q) for q in QUAT_FIELDS]
    if all(q in frame.columns for q in quat):
        return quat_to_yaw(*(frame[q].to_numpy(np.float64) for q in quat))
    return None


def topic_poses(frame, what: str = "poses") -> pd.DataFrame:
    """The planar poses ``stamp, x, y, yaw`` of a topic frame.

    Accepts what the toolkit produces and reads: a pose frame (``stamp, x, y,
    yaw``, e.g. a ground-truth or ``PoseStamped`` topic, ``predict`` output,
    :func:`~seq2seq_pose.io.read_tum`) or an ``Odometry`` frame (``x, y`` and
    the quaternion ``qx, qy, qz, qw``): yaw comes from the quaternion (thesis
    eq. 3.1). Other columns are dropped.

    Parameters
    ----------
    frame : pandas.DataFrame
        With ``stamp, x, y`` and ``yaw`` or ``qx, qy, qz, qw``.
    what : str, default="poses"
        The topic or file, for error messages.

    Returns
    -------
    poses : pandas.DataFrame
        Float64 ``stamp, x, y, yaw`` (yaw wrapped into (-pi, pi]), stamps
        strictly increasing (the stamp policy of :func:`check_topic_frame`).

    Raises
    ------
    RecordingError
        No ``stamp``, ``x`` or ``y``; neither ``yaw`` nor a full quaternion;
        non-finite poses.

    Examples
    --------
    >>> odom = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                      "qx": 0.0, "qy": 0.0, "qz": [0.0, 1.0],
    ...                      "qw": [1.0, 0.0]})
    >>> topic_poses(odom, "odom").round(4)
       stamp    x    y     yaw
    0    0.0  0.0  0.0  0.0000
    1    1.0  1.0  0.0  3.1416
    """
    frame = check_topic_frame(frame, what)
    require_columns(frame, ["x", "y"], what)
    yaw = yaw_of(frame)
    if yaw is None:
        raise RecordingError(f"{what}: needs a 'yaw' column or qx, qy, qz, qw")
    poses = np.column_stack([frame[["x", "y"]].to_numpy(np.float64), yaw])
    bad = ~np.isfinite(poses).all(axis=1)
    if bad.any():
        raise RecordingError(
            f"{what}: {int(bad.sum())} non-finite pose(s), first at row "
            f"{int(np.flatnonzero(bad)[0])}"
        )
    poses[:, 2] = geometry.wrap_angle(poses[:, 2])
    return pose_frame(frame[STAMP].to_numpy(np.float64), poses)


def synced_poses(X: pd.DataFrame, topic: str = "odom", what: str = "") -> np.ndarray:
    """``(n, 3)`` poses ``x, y, yaw`` (radians) of ``topic`` in a synchronized frame.

    Reads ``{topic}.x``, ``{topic}.y`` and ``{topic}.yaw`` or the quaternion
    ``{topic}.qx`` ... ``qw``; ``what`` (default: the topic) starts the
    error messages.

    Raises
    ------
    RecordingError
        Missing columns or non-finite poses.

    Examples
    --------
    >>> X = pd.DataFrame({"odom.x": [0.0, 1.0], "odom.y": [0.0, 0.0],
    ...                   "odom.qx": 0.0, "odom.qy": 0.0,
    ...                   "odom.qz": [0.0, 1.0], "odom.qw": [1.0, 0.0]})
    >>> synced_poses(X).round(4).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 3.1416]]
    """
    what = what or f"odometry topic {topic!r}"
    xy = [column(topic, "x"), column(topic, "y")]
    require_columns(X, xy, what)
    yaw = yaw_of(X, topic)
    if yaw is None:
        quat = [column(topic, q) for q in QUAT_FIELDS]
        raise RecordingError(
            f"{what}: needs a '{topic}.yaw' column or the quaternion {quat} in "
            "the synchronized frame"
        )
    poses = np.column_stack([X[xy].to_numpy(np.float64), yaw])
    bad = ~np.isfinite(poses).all(axis=1)
    if bad.any():
        raise RecordingError(
            f"{what}: {int(bad.sum())} non-finite pose(s) in the synchronized "
            f"frame, first at row {int(np.flatnonzero(bad)[0])}"
        )
    return poses


def poses_at(poses: pd.DataFrame, stamps, *, wrap: bool = True) -> pd.DataFrame:
    """``poses`` (``stamp, x, y, yaw``) interpolated linearly at ``stamps``.

    Yaw is unwrapped before interpolating, so a turn through +-pi does not
    pass through 0, and wrapped again unless ``wrap`` is False (for callers
    that difference it and must keep whole turns); stamps outside the poses'
    span get the first or last pose (held, not extrapolated).

    Examples
    --------
    >>> poses = pose_frame([0.0, 1.0], [[0.0, 0.0, 3.0], [1.0, 0.0, -3.0]])
    >>> poses_at(poses, [0.5, 2.0]).round(4).to_numpy().tolist()
    [[0.5, 0.5, 0.0, 3.1416], [2.0, 1.0, 0.0, -3.0]]
    """
    stamps = np.asarray(stamps, np.float64)
    t = poses[STAMP].to_numpy(np.float64)
    yaw_at = np.interp(stamps, t, np.unwrap(poses["yaw"].to_numpy(np.float64)))
    return pd.DataFrame(
        {
            STAMP: stamps,
            "x": np.interp(stamps, t, poses["x"].to_numpy(np.float64)),
            "y": np.interp(stamps, t, poses["y"].to_numpy(np.float64)),
            "yaw": geometry.wrap_angle(yaw_at) if wrap else yaw_at,
        }
    )


def motion_between(frame: pd.DataFrame, t0: float, t1: float) -> np.ndarray:
    """Body-frame motion ``(dx, dy, dyaw)`` of a topic from ``t0`` to ``t1``.

    The topic (``stamp, x, y`` and ``yaw`` or a quaternion, see
    :func:`topic_poses`) is interpolated linearly, yaw unwrapped, and held at
    its ends.

    Examples
    --------
    >>> odom = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                      "yaw": [0.0, 0.0]})
    >>> motion_between(odom, 0.0, 0.5).tolist()
    [0.5, 0.0, 0.0]
    """
    poses = topic_poses(frame, "odometry")
    stamps = poses[STAMP].to_numpy(np.float64)
    values = poses[["x", "y", "yaw"]].to_numpy(np.float64, copy=True)
    values[:, 2] = np.unwrap(values[:, 2])
    at = np.column_stack([np.interp([t0, t1], stamps, v) for v in values.T])
    return geometry.relative(at[0], at[1])
