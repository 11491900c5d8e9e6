"""The Intel Research Lab recording of the Freiburg SLAM benchmark.

A Pioneer robot with one 180-beam SICK laser and raw wheel odometry, 2691 s
through the Intel Research Lab in Seattle (log by Dirk Hähnel), shipped with
the package with the benchmark relations and 910 SLAM-corrected poses:
see ``data/intel/PROVENANCE.md``. Read by
:func:`~seq2seq_pose.datasets.load_freiburg`.
"""

from __future__ import annotations

from sklearn.utils import Bunch

from ._freiburg import copy_bunch, load_shipped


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


def load_intel_lab() -> Bunch:
    """Load the Intel Research Lab recording with dense ground truth.

    A Pioneer robot with one 180-beam SICK laser and raw wheel odometry,
    2691 s through the Intel Research Lab in Seattle (log by Dirk Hähnel),
    shipped with the benchmark relations and 910 SLAM-corrected poses: see
    ``data/intel/PROVENANCE.md``. Please cite Kümmerle et al., "On measuring
    the accuracy of SLAM algorithms", Autonomous Robots 27(4), 2009.

    The ground truth is :func:`load_freiburg` of the shipped files: the 910
    corrected poses (every ~15th scan) are matched to their bag scans (same
    ranges), then :func:`~seq2seq_pose.io.anchor_odometry` anchors the raw
    odometry increments on them, at every scan stamp. Scored against the
    benchmark relations it has 0.043 ± 0.043 m and 1.4 ± 2.0 degrees of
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
        - ``n_matched``, ``n_corrected``: 910 and 910.
        - ``DESCR``: str, the provenance note with the citation.

    Examples
    --------
    >>> data = load_intel_lab()
    >>> {k: v.shape for k, v in data.recording.items()}
    {'odom': (26915, 10), 'scan': (13631, 181), 'ground_truth': (13631, 4)}
    >>> data.relations.shape
    (2984, 5)
    """
    return copy_bunch(
        load_shipped(
            "intel", "intel.orig.bag", "intel-corrected.log.gz", "intel.relations"
        )
    )
