"""The row consumers of the streaming estimator: one synchronized row in, a pose out.

:class:`~seq2seq_pose.StreamingPoseEstimator` (``_streaming``) synchronizes
the messages; these run the fitted pipelines on each synchronized row: the
thesis networks (``_Branch``, with the steps' row hooks composed by
``_RowPath``) and a model that integrates motion (``_TrackerBranch``, through
``PoseTracker.stream``). ``_Gather`` is ``SyncTopics``'s interpolation on the
two messages around one stamp.
"""

from __future__ import annotations

import warnings
from collections import deque

import numpy as np
import pandas as pd
from sklearn.pipeline import Pipeline

from ._angles import angle_difference, wrap_angle
from ._relative import OdometryRelative
from ._structure import row_context
from .exceptions import RecordingError
from .filters._median_slope import MedianSlopeFilter, median_slope_filter
from .localization._front_end import _beams
from .preprocessing._sync import _field_kinds, _lerp, _nlerp
from .recording import QUAT_FIELDS, synced_poses


def _split(estimator) -> tuple[Pipeline | None, object]:
    """The row-wise preprocessing (or None) and the final step of a pipeline."""
    if isinstance(estimator, Pipeline):
        return (estimator[:-1] if len(estimator) > 1 else None), estimator[-1]
    return None, estimator


def _filters_in(estimator) -> list[MedianSlopeFilter]:
    """Every MedianSlopeFilter in ``estimator``, itself included."""
    found = [estimator] if isinstance(estimator, MedianSlopeFilter) else []
    if hasattr(estimator, "get_params"):
        found += [
            v
            for v in estimator.get_params(deep=True).values()
            if isinstance(v, MedianSlopeFilter)
        ]
    return found


# Rows on which a compiled row path (_RowPath) is checked against the
# pandas pipeline before it is trusted alone.
ROW_PATH_CHECKS = 3


class _RowPath:
    """The row-wise preprocessing of a pipeline as numpy on one row.

    The pipeline steps (LidarDecimator, QuatToYaw, SelectColumns,
    StandardScaler, WeightColumns, CmTokenizer) transform one-row DataFrames of
    ~1400 columns; their validation and pandas bookkeeping cost more per row
    than the arithmetic, a gather and a few vector operations. Each of the
    package's row-wise steps offers that arithmetic as its row hook,
    ``row_transform(names)``; this composes the hooks of a fitted pipeline
    for the synchronized columns (scikit-learn's ``StandardScaler`` has none:
    :func:`_scaler_row` is its hook). :meth:`from_pipeline` returns None for a
    step without one; a row a hook cannot vouch for (a non-finite value, a bad
    quaternion) goes through the pipeline itself, which raises or warns as
    offline.
    """

    def __init__(self, ops, names):
        self.ops = ops
        self.names = names

    @classmethod
    def from_pipeline(cls, pre, columns) -> _RowPath | None:
        from sklearn.preprocessing import StandardScaler

        names = [str(c) for c in columns]
        ops = []
        for _, step in pre.steps:
            if step == "passthrough" or step is None:
                continue
            if type(step) is StandardScaler:
                hook = _scaler_row(step, names)
            elif hasattr(step, "row_transform"):
                hook = step.row_transform(names)
            else:
                return None
            if hook is None:
                return None
            op, names = hook
            ops.append(op)
        return cls(ops, [str(n) for n in names])

    def __call__(self, values: np.ndarray) -> np.ndarray | None:
        """The features of the synchronized row ``values`` (float64, in the
        streaming estimator's column order); None: use the pipeline."""
        for op in self.ops:
            values = op(values)
            # Invalid laser readings are replaced by the first op; anything
            # else non-finite is for the pipeline to refuse, naming it.
            if values is None or not np.isfinite(values).all():
                return None
        return values


def _scaler_row(step, names):
    """The row hook of a fitted scikit-learn ``StandardScaler``."""
    mean = step.mean_ if step.with_mean else None
    scale = step.scale_ if step.with_std else None

    def op(values):
        values = np.array(values, dtype=np.float64)
        if mean is not None:
            values -= mean
        if scale is not None:
            values /= scale
        return values

    return op, list(names)


class _Branch:
    """One pipeline run row by row: its feature window and raw-prediction ring."""

    def __init__(self, name: str, estimator, history: int | None):
        self.name = name
        # An OdometryRelative pipeline: its pipeline streams the correction,
        # the odometry of the same row is added back.
        self.relative = estimator if isinstance(estimator, OdometryRelative) else None
        if self.relative is not None:
            estimator = estimator.estimator_
        self.pre, final = _split(estimator)
        self.filter = final if isinstance(final, MedianSlopeFilter) else None
        # The filter's validated keywords per ndim of the ring: checked once,
        # not for every row.
        self.filter_params: dict[int, dict] = {}
        self.net = final.estimator_ if self.filter is not None else final
        # Feature rows the network reads (its row and the history before it),
        # and raw predictions the causal filter reads for the newest row.
        self.window = row_context(self.net)[0] + 1
        self.n_raw = 1 if self.filter is None else self.filter.filter_reach()[0] + 1
        self.required = max(self.window, self.n_raw)
        length = self.required if history is None else history
        self.features: deque = deque(maxlen=self.window)
        self.raw: deque = deque(maxlen=length if self.filter is not None else 1)

    def compile(self, columns) -> None:
        """Build the numpy row path for the synchronized ``columns``."""
        self.path = None
        self.n_checked = 0
        if self.pre is not None:
            try:
                self.path = _RowPath.from_pipeline(self.pre, columns)
            except (AttributeError, KeyError, TypeError, ValueError):
                self.path = None  # an unusual fitted step: the pipeline alone

    def _features(self, row: pd.DataFrame, values: np.ndarray | None):
        """The feature row as a 1-D array (row path) or a one-row DataFrame."""
        if self.pre is None:
            return row
        fast = None
        path = getattr(self, "path", None)
        if path is not None and values is not None:
            fast = path(values)
        if fast is not None and self.n_checked >= ROW_PATH_CHECKS:
            return fast
        features = self.pre.transform(row)
        if fast is not None:
            # Trusted only once it gave the pipeline's own values.
            same = list(map(str, features.columns)) == path.names and np.array_equal(
                features.to_numpy()[0], fast
            )
            self.n_checked += 1
            if not same:
                self.path = None
        return features

    def step(self, row: pd.DataFrame, values: np.ndarray | None = None) -> np.ndarray:
        """The filtered prediction for the newest synchronized ``row``
        (``values``: the same row as one float64 array)."""
        features = self._features(row, values)
        if isinstance(features, pd.DataFrame) and self.pre is not None:
            features = features.to_numpy()[0]
        if isinstance(features, pd.DataFrame):  # no preprocessing: the row itself
            self.features.append(features)
            if self.window > 1 and len(self.features) > 1:
                features = pd.concat(self.features, ignore_index=True)
            out = np.asarray(self.net.predict(features), dtype=np.float64)[-1]
        else:
            self.features.append(features)
            out = self._predict(np.stack(self.features))
        if self.filter is not None:
            self.raw.append(out)
            raw = np.stack(self.raw)
            params = self.filter_params.get(raw.ndim)
            if params is None:
                params = self.filter._filter_params(raw.ndim)
                self.filter_params[raw.ndim] = params
            out = np.asarray(median_slope_filter(raw, **params))[-1]
        if self.relative is not None:
            out = self.relative.add_odometry(out, row)
        return out

    def _predict(self, features: np.ndarray) -> np.ndarray:
        """The network's prediction for the last of the feature rows.

        The rows are an array in the columns of fit (the row path's or the
        pipeline's, the same values), without the DataFrame's names: those
        cost more to check than the prediction, and sklearn's notice that
        they are missing says nothing here.
        """
        with warnings.catch_warnings():
            warnings.filterwarnings(
                "ignore", message="X does not have valid feature names"
            )
            return np.asarray(self.net.predict(features), dtype=np.float64)[-1]

    def reset(self) -> None:
        self.features.clear()
        self.raw.clear()


class _TrackerBranch:
    """A model that integrates motion (``PoseTracker``) run row by row.

    Its own online form (``PoseTracker.stream``) does the work; this reads
    the row's scan ranges and odometry pose as the offline ``predict`` reads
    them from the synchronized frame.
    """

    name = "pose_"
    required = 1

    def __init__(self, tracker, columns):
        self.tracker = tracker
        self.odometry = tracker.odometry
        scan = getattr(getattr(tracker, "matcher_", None), "scan_", None)
        position = {str(c): i for i, c in enumerate(columns)}
        beams = [] if scan is None else _beams(columns, scan)
        self.ranges = np.asarray([position[str(c)] for c in beams], dtype=np.intp)
        self.stream = None
        self.start = None

    def step(self, row: pd.DataFrame, values: np.ndarray):
        odometry = synced_poses(row, self.odometry)[0]
        if self.stream is None:
            # No start pose: the first row's odometry pose, as predict(start=None).
            start = odometry if self.start is None else self.start
            self.stream = self.tracker.stream(start)
        pose = np.asarray(self.stream.update(values[self.ranges], odometry), float)
        covariance = getattr(self.stream, "covariance", None)
        if covariance is not None:
            covariance = np.array(covariance, dtype=np.float64).reshape(3, 3)
        return pose.reshape(3), covariance, odometry

    def reset(self) -> None:
        self.stream = None  # a new stream, from the start pose, at the next row

    @property
    def n_buffered(self) -> int:
        return 0 if self.stream is None else 1


class _Gather:
    """The values ``SyncTopics`` gives a non-reference topic at one stamp.

    The same rules and arithmetic as offline (``_field_kinds``, ``_lerp``,
    ``_nlerp``), on the two bracketing messages instead of whole columns.
    """

    def __init__(self, topic: str, fields, method: str):
        fields = list(fields)
        kinds = _field_kinds(
            pd.DataFrame(columns=fields, dtype=np.float64), fields, method, False
        )
        self.topic, self.linear = topic, method == "linear"

        def where(kind):
            return np.asarray(
                [i for i, k in enumerate(kinds) if k == kind], dtype=np.intp
            )

        self.lerp, self.angle, self.nearest = (
            where("lerp"),
            where("angle"),
            where("nearest"),
        )
        self.quat = np.asarray(
            [fields.index(q) for q in QUAT_FIELDS] if "quat" in kinds else [],
            dtype=np.intp,
        )

    def __call__(self, v0: np.ndarray, v1: np.ndarray, weight: float) -> np.ndarray:
        if not self.linear:
            return v0
        out = np.empty_like(v0)
        w = np.full(len(self.lerp), weight)
        out[self.lerp] = _lerp(v0[self.lerp], v1[self.lerp], w)
        a0 = v0[self.angle]
        out[self.angle] = wrap_angle(a0 + weight * angle_difference(v1[self.angle], a0))
        out[self.nearest] = (v0 if weight <= 0.5 else v1)[self.nearest]
        if self.quat.size:
            q = np.stack([v0[self.quat], v1[self.quat]])
            if not q.any(axis=1).all():
                raise RecordingError(
                    f"StreamingPoseEstimator: topic {self.topic!r} has an all-zero "
                    "quaternion (qx = qy = qz = qw = 0, no orientation) to interpolate"
                )
            out[self.quat] = _nlerp(
                q, np.array([0]), np.array([1]), np.array([weight])
            )[0]
        return out


# Messages kept per non-reference topic to synchronize with (the reference
# messages may come late), and reference messages waiting for a later one.
