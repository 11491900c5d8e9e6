"""``make_model``: a PoseModel configured from the recording it will be fitted on.

The recording says which topics are lasers (frames with ``range_*``
columns), how many beams each has and how often it fires, which topic is the
odometry, what the ground truth is, and how far the poses reach: a
single-laser robot, a two-laser robot and the thesis robot all get a working
model without hand-set parameters.
"""

from __future__ import annotations

import math

import numpy as np
from sklearn.base import clone

from . import PRESETS
from ._model import PoseModel
from ._warnings import warn
from .base import set_random_state
from .exceptions import DataWarning, ParameterError, RecordingError
from .preprocessing import SyncTopics
from .recording import (
    GROUND_TRUTH_FIELDS,
    LASER_PREFIX,
    QUAT_FIELDS,
    check_recording,
    is_laser_frame,
)

__all__ = ["PRESETS", "make_model"]

# The thesis keeps 138 of 689 front beams and 52 of 513 rear ones: about a
# tenth to a fifth of a laser; other lasers are decimated to ~100 beams.
_THESIS_BEAMS = 100
# The recommended model's candidates: fusions, and the odometry to fall back
# on. A single source (scan matching, the map) is a graph with the other
# factors left out, weighted by nothing learned; where the folds rank one
# within a hair of the graph that holds it, the difference is the folds'
# noise, not evidence that discarding the odometry helps. The single sources
# stay candidates of PoseTracker itself.
BEST_CANDIDATES = (
    "odometry",
    "calibrated odometry",
    "graph",
    "graph without map",
    "gaussian graph",
)


def _beams(frame) -> int:
    return sum(str(c).startswith(LASER_PREFIX) for c in frame.columns)


def _lasers(rec: dict) -> list[str]:
    """Laser topics, the one with most beams first (ties: most messages)."""
    lasers = [t for t, f in rec.items() if is_laser_frame(f)]
    return sorted(lasers, key=lambda t: (-_beams(rec[t]), -len(rec[t])))


def _odometry(rec: dict, exclude) -> str:
    if "odom" in rec:
        return "odom"
    candidates = [
        t
        for t, f in rec.items()
        if t not in exclude
        and {"x", "y"} <= set(f.columns)
        and (set(QUAT_FIELDS) <= set(f.columns) or "yaw" in f.columns)
        and not is_laser_frame(f)
    ]
    if len(candidates) != 1:
        raise RecordingError(
            "make_model: cannot tell the odometry topic: name it 'odom' "
            f"(pose topics found: {candidates}; topics: {list(rec)})"
        )
    return candidates[0]


def _ground_truth(rec: dict, ground_truth, preset: str) -> str:
    if ground_truth is not None:
        if ground_truth != "encoders" and ground_truth not in rec:
            raise RecordingError(
                f"make_model: ground_truth={ground_truth!r} is not a topic of the "
                f"recording (topics: {list(rec)})"
            )
        return ground_truth
    # The thesis trains on the wheel odometry of the encoders (chapter 3).
    order = ("encoders", "ground_truth") if preset == "thesis" else ("ground_truth",)
    for name in order:
        if name in rec:
            return name
    if preset == "best":
        # No ground truth: the untrained localization, in the odometry's frame.
        warn(
            "make_model: the recording has no 'ground_truth' topic: the untrained "
            "pose graph (odometry, scan matching and loop closures with default "
            "noise, no map), with poses in the odometry's frame",
            DataWarning,
        )
        return None
    raise RecordingError(
        f"make_model: the recording has no {' or '.join(map(repr, order))} topic "
        f"to train on (topics: {list(rec)}); pass ground_truth=TOPIC"
    )


def make_model(recording, preset="best", *, ground_truth=None, random_state=None):
    """An unfitted :class:`~seq2seq_pose.PoseModel` for ``recording``'s robot.

    Parameters
    ----------
    recording : dict of str to pandas.DataFrame
        The recording the model will be fitted on (it is only read here).
    preset : {"best", "thesis"}, default="best"
        - ``"best"``: the recommended configuration, a
          :class:`~seq2seq_pose.localization.PoseTracker` on the laser with
          most beams and the odometry: a pose graph fusing the odometry, scan
          matching, registrations to the map of the training span and loop
          closures, with noise learned on the training span, kept where the
          time-series cross-validation finds it no worse than the raw
          odometry at every time horizon (else the best single source;
          ``model.selected_`` says which). Its poses are integrated from the
          first ground-truth pose of the predicted recording. A recording
          without a laser gets the odometry or its calibration.
        - ``"thesis"``: the faithful method — the orientation LSTM and the
          position seq2seq network with their median/slope filters, on the
          thesis input vector (every laser decimated to about 100 beams, the
          odometry pose and velocities, and the stamp, thesis eq. 3.6), synchronized
          onto the slowest laser; the position words cover the ground
          truth's extent.
    ground_truth : str or None, default=None
        Topic of the training targets (``x, y, yaw``), or ``"encoders"``; None
        is, for ``"thesis"``, ``encoders`` if the recording has them (the
        thesis's targets), else ``ground_truth``; for ``"best"``,
        ``ground_truth`` if the recording has it, else none: the untrained
        pose graph with default noise (said in a warning), whose poses are in
        the odometry's frame.
    random_state : int or None, default=None
        Seed of every random part of the model, nested ones too (the networks
        of ``"thesis"``), through :func:`~seq2seq_pose.base.set_random_state`.

    Returns
    -------
    model : PoseModel
        Unfitted; ``fit(recording)`` then ``predict(recording)`` give
        ``stamp, x, y, yaw`` (radians) in the frame of the ground truth.

    Examples
    --------
    >>> from seq2seq_pose import make_model
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> run = make_monarch_run(duration=60.0, random_state=0)
    >>> model = make_model(run, preset="best").fit(run)
    >>> model.pose_.selected_ in model.pose_.cv_results_
    True
    >>> list(model.predict(run).columns)
    ['stamp', 'x', 'y', 'yaw']
    """
    if preset not in PRESETS:
        raise ParameterError(
            f"make_model: preset must be one of {PRESETS}; got {preset!r}"
        )
    rec = check_recording(recording)
    lasers = _lasers(rec)
    if not lasers and preset == "thesis":
        raise RecordingError(
            "make_model: the recording has no laser topic (a frame with "
            f"{LASER_PREFIX}* columns), which the thesis networks read; topics: "
            f"{list(rec)}"
        )
    truth = _ground_truth(rec, ground_truth, preset)
    odom = _odometry(rec, exclude={truth, "encoders", *lasers} - {None})
    if preset == "best":
        model = _best(rec, lasers[0] if lasers else None, odom, truth)
    else:
        model = _thesis(rec, lasers, odom, truth)
    return set_random_state(model, random_state)


def _best(rec, laser, odom, truth) -> PoseModel:
    from .localization import PoseTracker, ScanMatcher

    if laser is None:
        # No laser: the odometry, or its calibration where it validates.
        return PoseModel(
            sync=SyncTopics(reference=odom, method="linear"),
            pose=PoseTracker(
                candidates=["odometry", "calibrated odometry"], odometry=odom
            ),
            ground_truth=truth,
            inputs=[odom],
        )

    attrs = rec[laser].attrs
    mount = attrs.get("mount")
    matcher = ScanMatcher(
        scan=laser,
        odometry=odom,
        max_range=min(30.0, float(attrs.get("range_max", 30.0))),
        mount=None if mount is None else tuple(float(v) for v in mount),
    )
    # Two settings, chosen on the training span: wide-then-narrow (0.2 m)
    # registration suits a building seen across metres with poor odometry;
    # narrow (0.1 m) registration from the odometry guess a small room seen
    # closely with good odometry.
    close = {"max_correspondence_distance": 0.1, "coarse": "when_poor"}
    matchers = [("wide", matcher), ("close", clone(matcher).set_params(**close))]
    return PoseModel(
        # The odometry interpolated to each scan stamp, as in the benchmark.
        sync=SyncTopics(reference=laser, method="linear"),
        pose=PoseTracker(
            matchers=matchers, odometry=odom, candidates=list(BEST_CANDIDATES)
        ),
        ground_truth=truth,
        inputs=[laser, odom],
    )


def _extent(rec, truth) -> float:
    """Largest |x| or |y| of the targets (m); 0 when they come from encoders."""
    if truth == "encoders" or truth not in rec:
        return 0.0
    frame = rec[truth]
    values = frame[[c for c in GROUND_TRUTH_FIELDS[:2] if c in frame]].to_numpy(float)
    return float(np.nanmax(np.abs(values))) if values.size else 0.0


def _thesis(rec, lasers, odom, truth) -> PoseModel:
    from .pipelines import (
        make_orientation_pipeline,
        make_position_pipeline,
        odometry_position_last,
    )

    if set(lasers) == {"scan", "scan2"} and odom == "odom":
        # The thesis robot itself: every default is the pipelines'.
        common, clip, order = {}, {}, {}
    else:
        steps = {
            t: max(
                1,
                round(
                    sum(str(c).startswith(LASER_PREFIX) for c in rec[t]) / _THESIS_BEAMS
                ),
            )
            for t in lasers
        }
        fields = [f for f in ("vx", "vy") if f in rec[odom].columns]
        features = [
            *(f"{t}.{LASER_PREFIX}*" for t in lasers),
            *(f"{odom}.{f}" for f in ("x", "y", "yaw", *fields)),
            "stamp",
        ]
        common = {
            "decimate__steps": steps,
            "yaw__topics": (odom,),
            "select__features": features,
        }
        # The translator reads the odometry position last, as by default.
        order = {"select__features": odometry_position_last(features)}
        # Words of 1 cm covering the targets' extent with a margin (the
        # thesis's +-9.99 m is the default).
        clip = {
            "model__estimator__target_clip": max(
                999, int(math.ceil(1.2 * 100 * _extent(rec, truth)))
            )
        }
    slowest = min(lasers, key=lambda t: len(rec[t]))
    return PoseModel(
        sync=SyncTopics(reference=slowest),
        orientation=make_orientation_pipeline(**common),
        position=make_position_pipeline(**(common | order), **clip),
        ground_truth=truth,
        inputs=[*lasers, odom],
    )
