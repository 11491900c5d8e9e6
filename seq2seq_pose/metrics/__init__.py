"""Trajectory metrics for planar poses ``(x, y, yaw)``, and scorers for grid search.

Pure, typed functions over arrays (evo's ``evo/core/metrics.py`` is the model,
restricted to SE(2)):

- per-axis errors: :func:`rmse`, :func:`euclidean_error`, :func:`yaw_error`,
  :func:`yaw_rmse` (angles wrapped, so 179 deg vs -179 deg is 2 deg off);
- trajectory errors: :func:`align_se2` (closed-form 2D Umeyama / Kabsch),
  :func:`ate` (absolute trajectory error) and :func:`rpe` (relative pose
  error);
- the Freiburg SLAM benchmark metric: :func:`relation_error` (Kümmerle et al.
  2009) over the ``t1, t2, x, y, yaw`` relations of
  :func:`seq2seq_pose.io.read_relations`;
- scores per time horizon (what the pose tracker's CV judges by):
  :func:`relation_score`, :func:`anchor_rows` and :func:`anchor_spacing` (the
  corrected poses of a target anchored on the odometry, and their spacing);
- the figures of an evaluation as JSON-ready dicts: :func:`truth_figures`,
  :func:`relation_figures` (what ``seq2seq-pose evaluate`` prints and writes)
  and :func:`training_figures` (what ``fit`` prints);
- scorers for ``GridSearchCV(scoring=...)``: :data:`rmse_scorer`,
  :data:`ate_scorer`, :data:`yaw_rmse_scorer`, :data:`yaw_rmse_degrees_scorer`
  and :func:`get_scorer` by name.

Conventions: poses are arrays of shape ``(n, 3)`` (``x, y, yaw``, yaw in
radians unless ``degrees=True``) or DataFrames with ``x, y, yaw`` columns;
position-only functions take ``(n, 2)`` or use the first two columns. Every
standard deviation is the population one (``ddof=0``), as evo and the
Freiburg tools report. Errors of the inputs raise ``ValueError`` naming the
argument.
"""

from ._errors import (
    ErrorStats,
    SE2Alignment,
    align_se2,
    ate,
    euclidean_error,
    rmse,
    rpe,
    yaw_error,
    yaw_rmse,
)
from ._figures import relation_figures, training_figures, truth_figures
from ._horizons import anchor_rows, anchor_spacing, relation_score
from ._relations import RELATION_COLUMNS as RELATION_COLUMNS
from ._relations import RelationError, relation_error
from ._scoring import (
    SCORERS,
    ate_scorer,
    get_scorer,
    get_scorer_names,
    poses_at,
    rmse_scorer,
    yaw_rmse_degrees_scorer,
    yaw_rmse_scorer,
)

__all__ = [
    "ErrorStats",
    "RelationError",
    "SCORERS",
    "SE2Alignment",
    "align_se2",
    "anchor_rows",
    "anchor_spacing",
    "ate",
    "ate_scorer",
    "euclidean_error",
    "get_scorer",
    "get_scorer_names",
    "poses_at",
    "relation_error",
    "relation_figures",
    "relation_score",
    "rmse",
    "rmse_scorer",
    "rpe",
    "training_figures",
    "truth_figures",
    "yaw_error",
    "yaw_rmse",
    "yaw_rmse_degrees_scorer",
    "yaw_rmse_scorer",
]
