"""The Intel Research Lab recording of the Freiburg SLAM benchmark.

A Pioneer robot with one 180-beam SICK laser and raw wheel odometry, 2691 s
through the Intel Research Lab in Seattle (log by Dirk Hähnel), shipped with
the package with the benchmark relations and 910 SLAM-corrected poses:
see ``data/intel/PROVENANCE.md``. Please cite Kümmerle et al., "On measuring
the accuracy of SLAM algorithms", Autonomous Robots 27(4), 2009.
"""

from __future__ import annotations

import functools
import warnings
from importlib.resources import as_file, files

import numpy as np
import pandas as pd
from sklearn.utils import Bunch

from ..exceptions import DataWarning, ReaderError
from ..io._bag import read_bag
from ..io._carmen import read_carmen
from ..io._ground_truth import anchor_odometry
from ..io._relations import read_relations

# The corrected log counts seconds from this ipc stamp (PROVENANCE.md).
CORRECTED_T0 = 976052857.337
_MATCH_WINDOW = 0.01  # s: the corrected stamps have about 6 significant digits
_MATCH_TOLERANCE = 1e-3  # m: same ranges up to float32 and 2-decimal printing


def intel_model_settings() -> dict:
    """How the demo's :class:`~seq2seq_pose.PoseModel` is set up for this recording.

    One 180-beam laser at 5 Hz and positions within ±20 m: all beams are
    kept (every 2nd), and the position target words cover 30 m at 1 cm. The
    settings are plain values (no estimators), so the data set does not
    depend on the pipelines built from them.

    Returns
    -------
    settings : dict
        ``sync`` (keyword arguments of :class:`~seq2seq_pose.SyncTopics`),
        ``pipelines`` (``set_params`` of both pipelines), ``position`` (of the
        position pipeline only), ``ground_truth`` and ``inputs`` (of
        ``PoseModel``). A new dict at each call.

    Examples
    --------
    >>> intel_model_settings()["sync"]
    {'reference': 'scan', 'method': 'nearest'}
    """
    features = ["scan.range_*", "odom.x", "odom.y", "odom.yaw", "stamp"]
    return {
        "sync": {"reference": "scan", "method": "nearest"},
        "pipelines": {"decimate__steps": {"scan": 2}, "select__features": features},
        "position": {"model__estimator__target_clip": 3000},
        "ground_truth": "ground_truth",
        "inputs": ["scan", "odom"],
    }


def _data_dir():
    return files("seq2seq_pose.datasets") / "data" / "intel"


def match_corrected_scans(scan: pd.DataFrame, corrected: dict) -> np.ndarray:
    """Row of ``scan`` that each corrected ``FLASER`` line was made from.

    Among the scans within 10 ms of the shifted corrected stamp, the one with
    the same ranges (several scans lie only milliseconds apart, closer than
    the printed stamps resolve).

    Parameters
    ----------
    scan : pandas.DataFrame
        The laser frame of the bag.
    corrected : dict of str to pandas.DataFrame
        ``read_carmen(corrected_log, laser_poses=True)``.

    Returns
    -------
    rows : ndarray of int, one per corrected line (in the order of
        ``corrected["scan_pose"]``).
    """
    stamps = scan["stamp"].to_numpy()
    ranges = scan.iloc[:, 1:].to_numpy()
    wanted = corrected["scan"].iloc[:, 1:].to_numpy()
    query = corrected["scan_pose"]["stamp"].to_numpy() + CORRECTED_T0
    lo = np.searchsorted(stamps, query - _MATCH_WINDOW)
    hi = np.searchsorted(stamps, query + _MATCH_WINDOW, side="right")
    rows = np.empty(len(query), dtype=np.intp)
    for k in range(len(query)):
        gap = np.abs(ranges[lo[k] : hi[k]] - wanted[k]).max(axis=1, initial=0.0)
        if hi[k] == lo[k] or gap.min() > _MATCH_TOLERANCE:
            raise ReaderError(
                f"corrected pose {k} (t = {query[k]!r}) matches no scan of the bag"
            )
        rows[k] = lo[k] + int(np.argmin(gap))
    return rows


@functools.cache
def _load() -> tuple:
    """Parse the shipped files once per process."""
    folder = _data_dir()
    with as_file(folder / "intel.orig.bag") as bag:
        recording = read_bag(bag, topics=["/scan", "/odom"])
    with warnings.catch_warnings():
        # The corrected log is out of time order at 4 places and its ODOM
        # lines are unusable; only its FLASER poses are used, matched below.
        warnings.simplefilter("ignore", DataWarning)
        with as_file(folder / "intel-corrected.log.gz") as log:
            corrected = read_carmen(log, laser_poses=True)
    with as_file(folder / "intel.relations") as rel:
        relations = read_relations(rel)
    scan = recording["scan"]
    rows = match_corrected_scans(scan, corrected)
    poses = corrected["scan_pose"]
    anchors = pd.DataFrame(
        {
            "stamp": scan["stamp"].to_numpy()[rows],
            **{c: poses[c].to_numpy() for c in ("x", "y", "yaw")},
        }
    ).sort_values("stamp", ignore_index=True)
    truth = anchor_odometry(anchors, recording["odom"], stamps=scan["stamp"])
    recording["ground_truth"] = truth
    return recording, relations, anchors


def load_intel_lab() -> Bunch:
    """Load the Intel Research Lab recording with dense ground truth.

    The ground truth is built from the 910 SLAM-corrected poses of the
    benchmark's corrected log (every ~15th scan): each is matched to its bag
    scan (same ranges), then :func:`~seq2seq_pose.io.anchor_odometry` anchors
    the raw odometry increments on them, at every scan stamp. Scored against
    the benchmark relations it has 0.043 ± 0.043 m and 1.4 ± 2.0 degrees of
    error (linear interpolation of the same poses: 0.126 ± 0.118 m); the
    best SLAM system of the benchmark table reaches 0.031 ± 0.026 m.
    Parsed once per process (a few seconds), then copied.

    Returns
    -------
    data : sklearn.utils.Bunch
        - ``recording``: dict with ``scan`` (13631 scans of 180 beams,
          geometry in ``attrs``), ``odom`` (26915 raw odometry messages at
          their own stamps: align them with
          :class:`~seq2seq_pose.SyncTopics`) and ``ground_truth`` (``x, y,
          yaw`` at every scan stamp).
        - ``relations``: pandas.DataFrame ``t1, t2, x, y, yaw``, the 2984
          benchmark relations (:func:`~seq2seq_pose.io.read_relations`); score
          poses on them with the benchmark metric.
        - ``anchors``: pandas.DataFrame ``stamp, x, y, yaw``, the 910
          corrected poses at the stamps of their scans.
        - ``DESCR``: str, the provenance note with the citation.

    Examples
    --------
    >>> data = load_intel_lab()
    >>> {k: v.shape for k, v in data.recording.items()}
    {'odom': (26915, 10), 'scan': (13631, 181), 'ground_truth': (13631, 4)}
    >>> data.relations.shape
    (2984, 5)
    """
    recording, relations, anchors = _load()
    return Bunch(
        recording={k: f.copy() for k, f in recording.items()},
        relations=relations.copy(),
        anchors=anchors.copy(),
        DESCR=(_data_dir() / "PROVENANCE.md").read_text(encoding="utf-8"),
    )
