"""Localization: the recommended estimator of the toolkit and its parts.

- the front end (:class:`ScanMatcher`): scan-to-local-map registration, the
  odometry increment as its prediction;
- registration (:class:`ScanToLocalMap`, :class:`ScanToMap`,
  :func:`map_points`): scans to a local map, to a fixed map;
- loop closure (:class:`LoopCloser`): places seen again inside a run;
- the pose graph (:class:`PoseGraph`, GTSAM's iSAM2) and its noise models
  (:func:`fit_motion_noise`, :func:`step_sigmas`);
- registration trust learned on the training span
  (:class:`RegistrationTrust`, :func:`trust_labels`);
- the tracker (:class:`PoseTracker`), which fuses them (the ``"graph"``
  candidate) or keeps a simpler candidate where time-series
  cross-validation says so, and its online stream (:class:`TrackerStream`).
"""

from ..metrics import anchor_spacing
from ._front_end import INCREMENT_FIELDS, MATCH_TOPIC, ScanMatcher, odometry_poses
from ._fusion import FusionRun, GraphCandidate
from ._graph import PoseGraph
from ._loops import LOOP_DEFAULTS, LoopCloser
from ._noise import (
    DEFAULT_NOISE,
    fit_anchor_noise,
    fit_motion_noise,
    fit_noise_models,
    fit_pose_noise,
    step_sigmas,
)
from ._registration import ScanToLocalMap, ScanToMap, map_points
from ._stream import TrackerStream
from ._tracker import CANDIDATES, PoseTracker, odometry_between, relation_score
from ._trust import TRUST_FEATURES, RegistrationTrust, trust_labels, trust_tolerance

__all__ = [
    "CANDIDATES",
    "DEFAULT_NOISE",
    "INCREMENT_FIELDS",
    "LOOP_DEFAULTS",
    "MATCH_TOPIC",
    "FusionRun",
    "GraphCandidate",
    "LoopCloser",
    "PoseGraph",
    "PoseTracker",
    "RegistrationTrust",
    "ScanMatcher",
    "ScanToLocalMap",
    "ScanToMap",
    "TRUST_FEATURES",
    "TrackerStream",
    "anchor_spacing",
    "fit_anchor_noise",
    "fit_motion_noise",
    "fit_noise_models",
    "fit_pose_noise",
    "map_points",
    "odometry_between",
    "odometry_poses",
    "relation_score",
    "step_sigmas",
    "trust_labels",
    "trust_tolerance",
]
