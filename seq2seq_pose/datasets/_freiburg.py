"""Freiburg-benchmark style recordings: a raw run, a SLAM-corrected log of the
same run and benchmark relations, into a recording with dense ground truth.

The recordings of the Freiburg SLAM evaluation benchmark (Kümmerle et al.,
"On measuring the accuracy of SLAM algorithms", Autonomous Robots 27(4),
2009) come as a raw run (a ROS bag with ``/scan`` and ``/odom``, or the
original CARMEN log), a corrected CARMEN log whose ``FLASER`` lines carry
the SLAM poses, and ``.relations``. :func:`load_freiburg` reads any such
triple; :func:`load_intel_lab` and :func:`load_mit_csail` read the shipped
ones.
"""

from __future__ import annotations

import functools
import os
from importlib.resources import as_file, files
from pathlib import Path

from sklearn.utils import Bunch

from ..exceptions import ReaderError
from ..io import (
    anchor_odometry,
    anchors_from_corrected,
    read_recording,
    read_relations,
)
from ..recording import is_laser_frame


def _laser_key(recording: dict, scan: str, path) -> str:
    if scan in recording:
        return scan
    lasers = [k for k, f in recording.items() if is_laser_frame(f)]
    if len(lasers) == 1:
        return lasers[0]
    raise ReaderError(
        f"{path}: no laser topic {scan!r} (topics: {sorted(recording)}); "
        "name the laser with scan="
    )


def load_freiburg(
    log_or_bag,
    corrected=None,
    relations=None,
    *,
    scan: str = "scan",
    odom: str = "odom",
    tolerance: float = 0.01,
) -> Bunch:
    """Read a Freiburg-benchmark style recording, with dense ground truth.

    The corrected log's laser lines are paired with the recording's scans by
    their ranges (:func:`~seq2seq_pose.io.match_scans`: robust to another
    clock, a varying offset and stamps printed with too few digits), their
    poses become anchors at those scans' stamps, and
    :func:`~seq2seq_pose.io.anchor_odometry` anchors the raw odometry
    increments on them: a ground-truth pose at every scan stamp.

    Parameters
    ----------
    log_or_bag : str or path-like
        The raw run: a ROS 1 / ROS 2 bag, a CARMEN log (``.log``, ``.clf``,
        gzipped or not) or anything :func:`~seq2seq_pose.io.read_recording`
        reads, with a laser and an odometry topic.
    corrected : str or path-like, default=None
        A SLAM-corrected CARMEN log of the same run (``FLASER`` lines with
        the corrected poses); ``None``: no ground truth.
    relations : str or path-like, default=None
        A benchmark ``.relations`` file (:func:`~seq2seq_pose.io.read_relations`).
    scan, odom : str, default="scan", "odom"
        The laser and odometry topics (frame keys) of the recording; a
        recording with one laser topic uses it whatever its name.
    tolerance : float, default=0.01
        Largest beam difference (m) of a matched pair.

    Returns
    -------
    data : sklearn.utils.Bunch
        - ``recording``: the topics read, plus ``ground_truth`` (``stamp, x,
          y, yaw`` at every scan stamp) when ``corrected`` is given;
        - ``relations``: ``t1, t2, x, y, yaw`` or ``None``;
        - ``anchors``: the matched corrected poses ``stamp, x, y, yaw`` (or
          ``None``);
        - ``n_matched``, ``n_corrected``: corrected lines that matched a scan,
          and all of them (0 and 0 without ``corrected``).

    Raises
    ------
    ReaderError
        A file that cannot be read (named), a recording without a laser or
        odometry topic, or a corrected log none of whose lines matches a scan.

    Examples
    --------
    >>> from importlib.resources import files
    >>> folder = files("seq2seq_pose.datasets") / "data" / "mit_csail"
    >>> data = load_freiburg(folder / "mit-csail.orig.bag",
    ...                      folder / "csail-corrected.log.gz",
    ...                      folder / "mit-csail.relations")
    >>> data.n_matched, data.n_corrected, data.recording["ground_truth"].shape
    (406, 406, (1988, 4))
    """
    path = Path(os.fspath(log_or_bag))
    recording = read_recording(path)
    key = _laser_key(recording, scan, path)
    if odom not in recording:
        raise ReaderError(
            f"{path}: no odometry topic {odom!r} (topics: {sorted(recording)})"
        )
    anchors, n_matched, n_corrected = None, 0, 0
    if corrected is not None:
        anchors, match = anchors_from_corrected(
            recording[key], corrected, tolerance=tolerance
        )
        n_matched, n_corrected = match.n_matched, match.n_corrected
        recording["ground_truth"] = anchor_odometry(
            anchors, recording[odom], stamps=recording[key]["stamp"]
        )
    return Bunch(
        recording=recording,
        relations=None if relations is None else read_relations(relations),
        anchors=anchors,
        n_matched=int(n_matched),
        n_corrected=int(n_corrected),
    )


def _data_dir(name: str):
    return files("seq2seq_pose.datasets") / "data" / name


@functools.cache
def load_shipped(name: str, bag: str, corrected: str, relations: str) -> Bunch:
    folder = _data_dir(name)
    with (
        as_file(folder / bag) as b,
        as_file(folder / corrected) as c,
        as_file(folder / relations) as r,
    ):
        data = load_freiburg(b, c, r)
    data.DESCR = (folder / "PROVENANCE.md").read_text(encoding="utf-8")
    return data


def copy_bunch(data: Bunch) -> Bunch:
    return Bunch(
        recording={k: f.copy() for k, f in data.recording.items()},
        relations=data.relations.copy(),
        anchors=data.anchors.copy(),
        n_matched=data.n_matched,
        n_corrected=data.n_corrected,
        DESCR=data.DESCR,
    )


def load_mit_csail() -> Bunch:
    """Load the MIT CSAIL recording of the Freiburg benchmark, with ground truth.

    A robot with one 361-beam laser (0.5° over 180°) and raw wheel odometry,
    424 s through the MIT CSAIL building (log by Cyrill Stachniss), shipped
    as a ROS 1 bag, with the 406 SLAM-corrected poses of a corrected log
    (every 5th scan; every stamp in it is printed ``1.13486e+09``, so they are
    paired with the scans by ranges) and the 1172 benchmark relations: see
    ``data/mit_csail/PROVENANCE.md``. Please cite Kümmerle et al., "On
    measuring the accuracy of SLAM algorithms", Autonomous Robots 27(4), 2009.

    Returns
    -------
    data : sklearn.utils.Bunch
        As :func:`load_freiburg`, plus ``DESCR``: ``recording`` with ``scan``
        (1988 scans of 361 beams), ``odom`` (1988 raw odometry poses) and
        ``ground_truth``; ``relations``; ``anchors``; ``n_matched``,
        ``n_corrected``.

    Examples
    --------
    >>> data = load_mit_csail()
    >>> {k: v.shape for k, v in data.recording.items()}
    {'odom': (1988, 10), 'scan': (1988, 362), 'ground_truth': (1988, 4)}
    >>> data.relations.shape, data.n_matched
    ((1172, 5), 406)
    """
    return copy_bunch(
        load_shipped(
            "mit_csail",
            "mit-csail.orig.bag",
            "csail-corrected.log.gz",
            "mit-csail.relations",
        )
    )


__all__ = ["anchors_from_corrected", "load_freiburg", "load_mit_csail"]
