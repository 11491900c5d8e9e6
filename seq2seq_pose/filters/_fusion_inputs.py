"""The input checks of :class:`~seq2seq_pose.PoseFusion`: poses as arrays,
rows by group, noise parameters, and the poses of a topic of a frame."""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.utils._param_validation import InvalidParameterError

from .._angles import quat_to_yaw
from ..exceptions import RecordingError
from ..recording import QUAT_FIELDS, column, real_values, require_columns

_POSE_COLUMNS = ("x", "y", "yaw")


def _as_poses(values, name: str, allow_nan: bool = False) -> np.ndarray:
    """``values`` as a float64 (n, 3) array of ``x, y, yaw`` rows."""
    if isinstance(values, pd.DataFrame) and set(_POSE_COLUMNS) <= set(values.columns):
        values = values[list(_POSE_COLUMNS)]
    try:
        arr = np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise RecordingError(f"{name} must be numeric poses ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise RecordingError(
            f"{name} must have shape (n_samples, 3) (x, y, yaw in radians) with at "
            f"least one row, got shape {arr.shape}"
        )
    bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
    if bad.any():
        rows = np.unique(np.nonzero(bad)[0])[:5].tolist()
        what = "infinite" if allow_nan else "non-finite"
        raise RecordingError(
            f"{name} has {int(bad.sum())} {what} value(s) (rows {rows})"
            + ("; NaN marks a missing measurement" if allow_nan else "")
        )
    return arr


def _same_length(arrays: dict[str, np.ndarray]) -> int:
    lengths = {name: len(a) for name, a in arrays.items()}
    if len(set(lengths.values())) > 1:
        shown = ", ".join(f"{name} {n}" for name, n in lengths.items())
        raise RecordingError(
            f"{', '.join(lengths)} must have one row per time step each, got {shown}"
        )
    return next(iter(lengths.values()))


def _group_rows(groups, n: int) -> list[np.ndarray]:
    """Row indices of each group (sorted labels), rows kept in their order."""
    if groups is None:
        return [np.arange(n)]
    groups = np.asarray(groups)
    if groups.shape != (n,):
        raise RecordingError(
            f"groups must have shape ({n},) like the rows of the poses, got "
            f"{groups.shape}"
        )
    _, inverse = np.unique(groups, return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    bounds = np.flatnonzero(np.diff(inverse[order])) + 1
    return np.split(order, bounds)


def _check_std(value, name: str, shape: tuple[int, ...], positive: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise InvalidParameterError(
            f"The {name!r} parameter of PoseFusion must have shape {shape}, got "
            f"{arr.shape}"
        )
    ok = np.isfinite(arr) & ((arr > 0) if positive else (arr >= 0))
    if not ok.all():
        need = "> 0" if positive else ">= 0"
        raise InvalidParameterError(
            f"The {name!r} parameter of PoseFusion must be finite and {need}, got "
            f"{arr.tolist()}"
        )
    return arr


def _frame_poses(X, topic: str, name: str, allow_nan: bool = False) -> np.ndarray:
    """The ``x, y, yaw`` of ``topic`` in a synchronized frame, as checked poses.

    Yaw is the ``"{topic}.yaw"`` column (radians, the data model's unit) or,
    without it, the yaw of the topic's quaternion: a frame straight out of
    :class:`~seq2seq_pose.SyncTopics` has the quaternion of the odometry.
    """
    xy = [column(topic, "x"), column(topic, "y")]
    yaw = column(topic, "yaw")
    quat = [column(topic, q) for q in QUAT_FIELDS]
    has_quat = yaw not in X.columns and all(q in X.columns for q in quat)
    needed = xy + (quat if has_quat else [yaw])
    require_columns(X, needed, f"PoseFusion {name} (topic {topic!r})")
    values = [real_values(X[c], f"PoseFusion: column {c!r}") for c in needed]
    if has_quat:
        values = [*values[:2], quat_to_yaw(*values[2:])]
    return _as_poses(np.column_stack(values), f"{name} ({topic!r})", allow_nan)
