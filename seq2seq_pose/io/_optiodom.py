"""Reader of OptiOdom runs (Sousa et al. 2022): wheel encoders and mocap pose.

A run file has no header and one row per control cycle::

    time_s, x_gt_m, y_gt_m, yaw_gt_rad, odo1, odo2, odo3, odo4

``odo1..odo4`` are the wheel rotations of the cycle *ending* at that row
(increments, not cumulative counts); the ground truth is the motion-capture
pose on the same clock. A run may be gzipped (detected from its content).
"""

from __future__ import annotations

import math
import os
import re

import numpy as np
import pandas as pd

from .._angles import wrap_angle
from ..exceptions import ReaderError
from ..recording import ENCODER_FIELDS, GROUND_TRUTH_FIELDS, STAMP, check_recording
from ._files import file_problem, gunzip, parse_float

N_FIELDS = 8
_RUN_INDEX = re.compile(r"run-(\d+)")
_GEOMETRY_KEYS = ("type", "Li", "Di")


def _name(source) -> str:
    if isinstance(source, (str, os.PathLike)):
        return os.fspath(source)
    if hasattr(source, "read"):  # a file object
        return str(getattr(source, "name", "<file object>"))
    return str(source)


def _read_text(source) -> str:
    """Text of a plain or gzipped file: a path, a Traversable or a binary file."""
    name = _name(source)
    if isinstance(source, (str, os.PathLike)):
        problem = file_problem(source)
        if problem is not None:  # missing, a FIFO, a device, a symlink loop
            raise ReaderError(f"{name}: {problem}")
    try:
        if hasattr(source, "read"):
            raw = source.read()
        elif hasattr(source, "open"):  # pathlib.Path or a resources Traversable
            with source.open("rb") as fh:
                raw = fh.read()
        else:
            with open(source, "rb") as fh:
                raw = fh.read()
    except FileNotFoundError:
        raise ReaderError(f"{name}: no such file") from None
    except IsADirectoryError:
        raise ReaderError(f"{name}: a folder, not a run file") from None
    except OSError as exc:
        raise ReaderError(f"{name}: cannot read it ({exc.strerror or exc})") from None
    if isinstance(raw, str):
        return raw
    try:  # bounded: a gzip bomb is a ReaderError, not a MemoryError
        raw = gunzip(raw)
    except ReaderError as exc:
        raise ReaderError(f"{name}: {exc}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ReaderError(f"{name}: not a text file ({exc})") from None


def _parse_run(text: str, name: str) -> np.ndarray:
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != N_FIELDS:
            raise ReaderError(
                f"{name}, line {number}: expected {N_FIELDS} comma-separated fields "
                f"(time, x, y, yaw, odo1..odo4), got {len(fields)}"
            )
        values = []
        for column, field in enumerate(fields, start=1):
            try:  # parse_float: "0_4" is no number here, not 4.0
                values.append(parse_float(field))
            except ValueError:
                raise ReaderError(
                    f"{name}, line {number}: non-numeric field "
                    f"{field.strip()[:40]!r} in column {column}"
                ) from None
        if not all(math.isfinite(v) for v in values):
            raise ReaderError(f"{name}, line {number}: non-finite value (NaN or inf)")
        rows.append(values)
    if not rows:
        raise ReaderError(f"{name}: no data lines")
    return np.asarray(rows, dtype=np.float64)


def read_optiodom_metadata(metadata_csv) -> dict:
    """Parse an OptiOdom ``*_metadata.csv``: ``key, value, value, ...`` per line.

    Returns
    -------
    metadata : dict
        ``type`` as a str, every other key as a list of floats (empty cells
        dropped): ``ngear``, ``encRes``, ``Li`` (l1, l2 in m), ``Di`` (wheel
        diameters in m), ``N``, ``gt_ti`` ... ``odo_tf`` (per-run times in s).

    Raises
    ------
    ReaderError
        A malformed line (naming the file and line), or no ``type``, ``Li``
        or ``Di`` entry.
    """
    name = _name(metadata_csv)
    meta: dict = {}
    for number, line in enumerate(_read_text(metadata_csv).splitlines(), start=1):
        if not line.strip():
            continue
        key, *cells = (c.strip() for c in line.split(","))
        cells = [c for c in cells if c]
        if not key:
            raise ReaderError(f"{name}, line {number}: no key in {line[:80]!r}")
        if key == "type":
            meta[key] = cells[0] if cells else ""
            continue
        try:
            meta[key] = [parse_float(c) for c in cells]
        except ValueError:
            raise ReaderError(
                f"{name}, line {number}: non-numeric value for {key!r} "
                f"in {line.strip()[:80]!r}"
            ) from None
    missing = [k for k in _GEOMETRY_KEYS if not meta.get(k)]
    if missing:
        raise ReaderError(f"{name}: no value for {missing} (robot type and geometry)")
    return meta


def _geometry_attrs(meta: dict, run_index: int | None) -> dict:
    attrs = {
        "robot_type": meta["type"],
        "wheel_diameters": tuple(meta["Di"]),
        "wheel_distances": tuple(meta["Li"]),
        "gear_ratio": meta.get("ngear", [1.0])[0],
        "encoder_resolution": meta.get("encRes", [1.0])[0],
    }
    # Counts per wheel revolution: motor counts times the gear ratio.
    attrs["ticks_per_rev"] = attrs["gear_ratio"] * attrs["encoder_resolution"]
    if run_index is not None:
        for key in ("gt_ti", "gt_tf", "odo_ti", "odo_tf"):
            values = meta.get(key, [])
            if 0 < run_index <= len(values):
                attrs[key] = values[run_index - 1]
    return attrs


def read_optiodom(run_csv, metadata_csv=None) -> dict:
    """Read one OptiOdom run into a recording.

    Parameters
    ----------
    run_csv : str, path-like, importlib.resources Traversable or file object
        A run file ``<session>_run-NN.csv`` (or ``.csv.gz``).
    metadata_csv : str, path-like, Traversable or None, default=None
        The session's ``<session>_metadata.csv``. When given, the robot
        geometry goes into ``recording["encoders"].attrs`` (see below).

    Returns
    -------
    recording : dict of str to pandas.DataFrame
        - ``"encoders"``: ``stamp, ticks_1 ... ticks_4``: the wheel rotation
          of the cycle ending at each row, as in the file (wheel revolutions
          for ``ticks_per_rev`` 1), *increments* and not cumulative counts:
          integrate them with ``MecanumOdometry(increments=True)``.
        - ``"ground_truth"``: ``stamp, x, y, yaw``: the motion-capture pose,
          relative to the start of the run; yaw in radians wrapped into
          (-pi, pi] like every yaw of the data model (``numpy.unwrap``
          recovers the file's continuous angle).

        ``encoders.attrs`` holds ``increments=True`` and ``ticks_per_rev``
        (1 without metadata; ``ngear * encRes`` with it) and, with metadata,
        ``robot_type``, ``wheel_diameters`` (m, wheels 1-4),
        ``wheel_distances`` (l1, l2 in m), ``gear_ratio``,
        ``encoder_resolution`` and this run's ``gt_ti, gt_tf, odo_ti,
        odo_tf`` when the file name carries its run number.

    Raises
    ------
    ReaderError
        A missing or unreadable file, a malformed line (wrong field count,
        non-numeric or non-finite value), an empty or corrupt file; the
        message names the file and line.

    Examples
    --------
    >>> from importlib.resources import files
    >>> data = files("seq2seq_pose.datasets") / "data" / "optiodom"
    >>> rec = read_optiodom(data / "080920201715_run-01.csv.gz")
    >>> sorted(rec), rec["encoders"].shape, list(rec["ground_truth"].columns)
    (['encoders', 'ground_truth'], (5834, 5), ['stamp', 'x', 'y', 'yaw'])
    """
    name = _name(run_csv)
    table = _parse_run(_read_text(run_csv), name)
    encoders = pd.DataFrame(table[:, 4:], columns=list(ENCODER_FIELDS))
    encoders.insert(0, STAMP, table[:, 0])
    encoders.attrs.update(increments=True, ticks_per_rev=1.0)
    if metadata_csv is not None:
        match = _RUN_INDEX.search(os.path.basename(name))
        run_index = int(match.group(1)) if match else None
        meta = read_optiodom_metadata(metadata_csv)
        encoders.attrs.update(_geometry_attrs(meta, run_index))
    truth = pd.DataFrame(
        {
            STAMP: table[:, 0],
            GROUND_TRUTH_FIELDS[0]: table[:, 1],
            GROUND_TRUTH_FIELDS[1]: table[:, 2],
            GROUND_TRUTH_FIELDS[2]: wrap_angle(table[:, 3]),
        }
    )
    return check_recording({"encoders": encoders, "ground_truth": truth})
