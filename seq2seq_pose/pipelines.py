"""The two thesis pipelines (Fig. 3.3) and the targets they are fitted on.

Both take a synchronized frame (the output of :class:`~seq2seq_pose.SyncTopics`)
as ``X``: they select the thesis input vector themselves and never read
``encoders.*`` or ``ground_truth.*``, so the targets can come from the same
frame through :func:`orientation_target` and :func:`position_target`.

=============  =============================================================
pipeline       steps (names in brackets, for ``set_params``)
=============  =============================================================
orientation    [decimate] LidarDecimator -> [yaw] QuatToYaw ->
               [select] SelectColumns -> [scale] StandardScaler ->
               [weigh] WeightColumns (laser beams x 0.03) ->
               [model] MedianSlopeFilter(LSTMOrientationRegressor(lr=1e-2),
               median_window=15, max_slope=None): yaw in degrees
position       [decimate] LidarDecimator -> [yaw] QuatToYaw ->
               [select] SelectColumns -> [tokenize] CmTokenizer ->
               [model] MedianSlopeFilter(Seq2SeqPositionTranslator(lr=1e-2,
               embedding_init="numeric"),
               median_window=25, slope_window=65, max_slope=0.1): x, y in m
pose           beyond the thesis (§5.2): the position pipeline whose one
               network decodes x, y (cm words) and yaw (whole-degree words);
               yaw filtered on the circle: x, y in m, yaw in degrees
=============  =============================================================

The settings the thesis fixes are the defaults. Some it leaves open were
chosen on validation runs of the simulated room, neither the training nor the
test run (:data:`ORIENTATION_SCAN_WEIGHT`, :data:`ORIENTATION_LR`,
:data:`POSITION_SETTINGS`, :data:`POSITION_FEATURES`; the method page's
Reproduction section has the measurements): ``make_orientation_pipeline(
weigh="passthrough", model__estimator__lr=1e-3)`` and
``make_position_pipeline(select__features="thesis", model__estimator__lr=1e-3,
model__estimator__embedding_init="random")`` are the pipelines without them.

The thesis filters the yaw with the median only (section 4.1) and the
positions with the median and then the slope filter (section 4.2). The
pipelines output pandas between steps, so an error in a late step names the
column at fault.

Examples
--------
>>> from seq2seq_pose.pipelines import make_position_pipeline
>>> pipe = make_position_pipeline(model__estimator__max_epochs=2)
>>> [name for name, _ in pipe.steps]
['decimate', 'yaw', 'select', 'tokenize', 'model']
>>> pipe.get_params()["model__estimator__max_epochs"]
2
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from ._angles import yaw_for_network
from ._relative import OdometryRelative
from ._structure import predict_stages, row_context
from .exceptions import ParameterError, RecordingError
from .filters import MedianSlopeFilter
from .nn import LSTMOrientationRegressor, Seq2SeqPositionTranslator
from .preprocessing import (
    CmTokenizer,
    LidarDecimator,
    QuatToYaw,
    SelectColumns,
    WeightColumns,
)
from .recording import LASER_PREFIX, column, require_columns

__all__ = [
    "ORIENTATION_LR",
    "ORIENTATION_SCAN_WEIGHT",
    "POSITION_FEATURES",
    "POSITION_SETTINGS",
    "odometry_position_last",
    "make_orientation_pipeline",
    "make_pose_pipeline",
    "make_position_pipeline",
    "network_prefixes",
    "orientation_target",
    "pose_target",
    "position_target",
    "predict_stages",
    "row_context",
]


# The orientation network's settings that the thesis leaves open (the weight
# is that of every laser beam column, any topic). After the
# StandardScaler each of the ~190 laser beams has the variance of the odometry
# yaw, and with all of them at weight 1 the LSTM fits the training path from
# the beams (2-7 degrees) and misses a validation path by 40-50 degrees; with
# the beams at 0.03 and Adam at 1e-2 it reads the yaw and reaches 7-9 degrees
# after the median filter (three seeds, two validation runs).
ORIENTATION_SCAN_WEIGHT = 0.03
ORIENTATION_LR = 1e-2
# The translator's: at the Keras lr of 1e-3 and with torch's random embeddings
# it predicts a few memorized positions (x 1.14 m, y 0.36 m, x r 0.07 on a
# validation run); at 1e-2 and with numeric codes of the words it follows them
# (x 0.28 m, y 0.29 m, r 0.95 / 0.90).
POSITION_SETTINGS = {"lr": 1e-2, "embedding_init": "numeric"}
# The order in which the translator's encoder reads the thesis input vector
# (eq. 3.6's values): the odometry position last, so that the encoder's final
# state, all that the decoder gets, has just read it (in eq. 3.6's order the
# yaw, speeds and stamp follow it). On the validation run: x / y 0.13 / 0.19 m
# after the filters, against 0.28 / 0.29 m in eq. 3.6's order.
POSITION_FEATURES = (
    "scan.range_*",
    "scan2.range_*",
    "odom.yaw",
    "odom.vx",
    "odom.vy",
    "stamp",
    "odom.x",
    "odom.y",
)


def make_orientation_pipeline(**params) -> Pipeline:
    """The orientation pipeline of the thesis (§3.3.1, §4.1), yaw in degrees.

    Parameters
    ----------
    **params
        Passed to ``Pipeline.set_params``, e.g.
        ``model__estimator__max_epochs=10`` or ``model__median_window=9``.

    Returns
    -------
    pipeline : sklearn.pipeline.Pipeline
        Unfitted; fit it on a synchronized frame and
        :func:`orientation_target` of it.

    Examples
    --------
    >>> pipe = make_orientation_pipeline(model__median_window=9)
    >>> [name for name, _ in pipe.steps]
    ['decimate', 'yaw', 'select', 'scale', 'weigh', 'model']
    >>> pipe.named_steps["weigh"].weights
    {'*.range_*': 0.03}
    >>> pipe.named_steps["model"].max_slope is None
    True
    """
    pipeline = Pipeline(
        [
            ("decimate", LidarDecimator()),
            ("yaw", QuatToYaw()),
            ("select", SelectColumns()),
            ("scale", StandardScaler()),
            (
                "weigh",
                WeightColumns(weights={f"*.{LASER_PREFIX}*": ORIENTATION_SCAN_WEIGHT}),
            ),
            (
                "model",
                MedianSlopeFilter(
                    LSTMOrientationRegressor(lr=ORIENTATION_LR),
                    median_window=15,
                    max_slope=None,
                ),
            ),
        ]
    )
    return pipeline.set_output(transform="pandas").set_params(**params)


def odometry_position_last(features) -> list[str]:
    """``features`` (names or patterns) with the odometry position moved to the
    end, in the order of :data:`POSITION_FEATURES`: the ``*.x`` and ``*.y``
    entries last, everything else as it was.

    Examples
    --------
    >>> odometry_position_last(["scan.range_*", "wheels.x", "wheels.y", "stamp"])
    ['scan.range_*', 'stamp', 'wheels.x', 'wheels.y']
    """
    features = [str(f) for f in features]
    position = [f for f in features if f.endswith((".x", ".y"))]
    return [f for f in features if f not in position] + position


def make_position_pipeline(**params) -> Pipeline:
    """The position pipeline of the thesis (§3.3.2, §4.2), x and y in metres.

    Parameters
    ----------
    **params
        Passed to ``Pipeline.set_params``, e.g.
        ``model__estimator__max_epochs=10`` or
        ``model__estimator__target_clip=3000`` (a 30 m building).

    Returns
    -------
    pipeline : sklearn.pipeline.Pipeline
        Unfitted; fit it on a synchronized frame and :func:`position_target`
        of it.

    Examples
    --------
    >>> pipe = make_position_pipeline(model__estimator__hidden_size=32)
    >>> pipe.named_steps["model"].estimator.hidden_size
    32
    >>> pipe.named_steps["model"].estimator.embedding_init
    'numeric'
    """
    pipeline = Pipeline(
        [
            ("decimate", LidarDecimator()),
            ("yaw", QuatToYaw()),
            ("select", SelectColumns(features=list(POSITION_FEATURES))),
            ("tokenize", CmTokenizer()),
            (
                "model",
                MedianSlopeFilter(
                    Seq2SeqPositionTranslator(**POSITION_SETTINGS),
                    median_window=25,
                    slope_window=65,
                    max_slope=0.1,
                ),
            ),
        ]
    )
    return pipeline.set_output(transform="pandas").set_params(**params)


def make_pose_pipeline(*, relative: bool = False, **params):
    """One sequence-to-sequence network for the whole pose ``x, y, yaw``.

    The joint pose model the thesis names as future work (§5.2): the
    position pipeline, whose translator decodes three words per row (x and y
    in centimetres, yaw in whole degrees: ``target_scale=(100, 100, 1)``),
    so one encoder reading one sentence serves the whole pose. The filter
    works per column: median 25 on all three (yaw on the circle, so the
    ±180° crossing is no jump), the slope filter on x and y only (0.1 m per
    step).

    Parameters
    ----------
    relative : bool, default=False
        Learn the correction to the odometry pose instead of the pose: the
        pipeline wrapped in :class:`~seq2seq_pose.OdometryRelative` (base
        ``odom.x, odom.y, odom.yaw``, the yaw wrapped), with unclipped target
        words (``target_clip=None``: the training corrections, so no size
        limit). Its parameters are then ``estimator__...``.
    **params
        Passed to the pipeline's ``set_params``, e.g.
        ``model__estimator__front_end_stride=8`` (a learned front end: 8×
        fewer encoder steps).

    Returns
    -------
    pipeline : sklearn.pipeline.Pipeline or OdometryRelative
        Unfitted; fit it on a synchronized frame and :func:`pose_target` of
        it. ``predict`` returns ``(n, 3)``: x, y in metres, yaw in degrees.

    Examples
    --------
    >>> pipe = make_pose_pipeline(model__estimator__front_end_stride=8)
    >>> pipe.named_steps["model"].estimator.target_scale
    (100, 100, 1)
    >>> pipe.named_steps["model"].angular
    [None, None, 'degrees']
    >>> make_pose_pipeline(relative=True).base
    ('odom.x', 'odom.y', 'odom.yaw')
    """
    pipeline = make_position_pipeline(
        # Its own translator settings: the Keras lr and torch's embeddings, with
        # which its variants were compared (benchmarks/bench_architectures.py).
        select__features="thesis",
        model__estimator__lr=1e-3,
        model__estimator__embedding_init="random",
        model__estimator__target_scale=(100, 100, 1),
        model__max_slope=[0.1, 0.1, np.inf],
        model__angular=[None, None, "degrees"],
    )
    if not relative:
        return pipeline.set_params(**params)
    pipeline.set_params(**{"model__estimator__target_clip": None, **params})
    return OdometryRelative(
        pipeline, base=("odom.x", "odom.y", "odom.yaw"), angular=[None, None, "degrees"]
    )


def _target_columns(frame, columns: list[str], where: str) -> np.ndarray:
    if not isinstance(frame, pd.DataFrame):
        raise RecordingError(
            f"{where} needs a synchronized frame (pandas.DataFrame), got "
            f"{type(frame).__name__}"
        )
    require_columns(frame, columns, where)
    values = frame[columns].to_numpy(dtype=np.float64)
    bad = ~np.isfinite(values)
    if bad.any():
        col = columns[int(np.flatnonzero(bad.any(axis=0))[0])]
        raise RecordingError(
            f"{where}: column {col!r} has {int(bad.sum())} non-finite value(s); "
            "targets must be finite (drop those rows or resynchronize)"
        )
    return values


def orientation_target(frame, topic="ground_truth", degrees=True) -> np.ndarray:
    """The yaw of ``topic`` in a synchronized frame: the orientation target.

    Parameters
    ----------
    frame : pandas.DataFrame
        A synchronized frame with the column ``"{topic}.yaw"`` (radians).
    topic : str, default="ground_truth"
        The topic holding the reference poses.
    degrees : bool, default=True
        Return degrees (the thesis target) rather than radians.

    Returns
    -------
    yaw : ndarray of float64 of shape (n_samples,)

    Examples
    --------
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"stamp": [0.0], "ground_truth.yaw": [3.14159265]})
    >>> orientation_target(frame).round(3).tolist()
    [180.0]
    """
    yaw = _target_columns(frame, [column(topic, "yaw")], "orientation_target")[:, 0]
    return yaw_for_network(yaw) if degrees else yaw


def position_target(frame, topic="ground_truth") -> np.ndarray:
    """The ``x, y`` of ``topic`` in a synchronized frame: the position target.

    Parameters
    ----------
    frame : pandas.DataFrame
        A synchronized frame with the columns ``"{topic}.x"``, ``"{topic}.y"``.
    topic : str, default="ground_truth"
        The topic holding the reference poses.

    Returns
    -------
    xy : ndarray of float64 of shape (n_samples, 2)
        Metres.

    Examples
    --------
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"ground_truth.x": [1.0], "ground_truth.y": [2.0]})
    >>> position_target(frame).tolist()
    [[1.0, 2.0]]
    """
    return _target_columns(
        frame, [column(topic, "x"), column(topic, "y")], "position_target"
    )


def pose_target(frame, topic="ground_truth") -> np.ndarray:
    """``x, y`` (m) and yaw (degrees) of ``topic``: the joint pose target.

    Parameters
    ----------
    frame : pandas.DataFrame
        A synchronized frame with ``"{topic}.x"``, ``"{topic}.y"`` and
        ``"{topic}.yaw"`` (radians).
    topic : str, default="ground_truth"
        The topic holding the reference poses.

    Returns
    -------
    pose : ndarray of float64 of shape (n_samples, 3)

    Examples
    --------
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"ground_truth.x": [1.0], "ground_truth.y": [2.0],
    ...                       "ground_truth.yaw": [-1.57079633]})
    >>> pose_target(frame).round(3).tolist()
    [[1.0, 2.0, -90.0]]
    """
    columns = [column(topic, f) for f in ("x", "y", "yaw")]
    x, y, yaw = _target_columns(frame, columns, "pose_target").T
    return np.column_stack([x, y, yaw_for_network(yaw)])


def make_motion_pipeline(network="lstm", **params) -> Pipeline:
    """A thesis network that learns motion, not places: the correction of the
    odometry increment from consecutive scans.

    Decimated lasers (:class:`~seq2seq_pose.LidarDecimator`) become
    consecutive-scan features (:class:`~seq2seq_pose.motion.MotionFeatures`:
    beam changes since the previous row and the odometry increment), and the
    network predicts ``(n, 3)`` corrections ``dx, dy, dyaw`` (m, rad) of the
    odometry increments (:func:`~seq2seq_pose.motion.motion_targets` with the
    odometry). Give it to :class:`~seq2seq_pose.localization.PoseTracker` as
    ``network=``, which integrates the corrected increments from a start pose.

    Parameters
    ----------
    network : {"lstm", "seq2seq"}, default="lstm"
        ``"lstm"``: standardized features, one thesis orientation LSTM
        (7-row window, LSTM 11-5-1 + dense) per output column
        (``MultiOutputRegressor``). ``"seq2seq"``: features in millimetre
        words (``CmTokenizer(scale=1000)``), the thesis translator decoding
        three words per row at millimetre (and milliradian) resolution.
    **params
        Passed to ``set_params``, e.g. ``decimate__steps={"scan": 2}``,
        ``model__estimator__max_epochs=5`` (lstm) or
        ``model__max_epochs=5`` (seq2seq).

    Returns
    -------
    pipeline : sklearn.pipeline.Pipeline

    Examples
    --------
    >>> pipe = make_motion_pipeline("seq2seq", decimate__steps={"scan": 4})
    >>> [name for name, _ in pipe.steps]
    ['decimate', 'motion', 'tokenize', 'model']
    """
    from sklearn.multioutput import MultiOutputRegressor

    from .motion import MotionFeatures

    if network == "lstm":
        tail = [
            ("scale", StandardScaler()),
            ("model", MultiOutputRegressor(LSTMOrientationRegressor())),
        ]
    elif network == "seq2seq":
        tail = [
            ("tokenize", CmTokenizer(scale=1000, clip=1000)),
            (
                "model",
                Seq2SeqPositionTranslator(target_scale=1000, target_clip=None),
            ),
        ]
    else:
        raise ParameterError(
            f"make_motion_pipeline: network must be 'lstm' or 'seq2seq'; got "
            f"{network!r}"
        )
    pipeline = Pipeline(
        [("decimate", LidarDecimator()), ("motion", MotionFeatures()), *tail]
    )
    return pipeline.set_output(transform="pandas").set_params(**params)


def network_prefixes(model) -> list[str]:
    """``set_params`` prefixes of the networks of a model's pipelines.

    Parameters
    ----------
    model : PoseModel
        With the pipelines of this module (``pose``, or ``orientation`` and
        ``position``), each possibly inside an
        :class:`~seq2seq_pose.OdometryRelative`.

    Returns
    -------
    prefixes : list of str
        E.g. ``"position__model__estimator__"`` (one level deeper,
        ``"position__estimator__model__estimator__"``, inside an
        ``OdometryRelative``).

    Examples
    --------
    >>> from seq2seq_pose import PoseModel
    >>> network_prefixes(PoseModel(pose=make_pose_pipeline(relative=True)))
    ['pose__estimator__model__estimator__']
    """
    names = ("pose",) if model.pose is not None else ("orientation", "position")
    prefixes = []
    for name in names:
        wrapped = isinstance(getattr(model, name), OdometryRelative)
        prefixes.append(f"{name}__{'estimator__' if wrapped else ''}model__estimator__")
    return prefixes
