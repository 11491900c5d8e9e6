"""StreamingPoseEstimator: a fitted PoseModel fed one message at a time (online use).

A ROS node receives one message per callback, topic by topic. The estimator
keeps the last messages of every input topic; each message of the reference
topic is synchronized with them by the model's own ``SyncTopics`` rule (for
``method="previous"`` at once, for the others once a message at or after its
stamp has come), and the synchronized row goes to one of two row consumers:

- a model that integrates motion (``make_model(preset="best")``, a
  :class:`~seq2seq_pose.localization.PoseTracker`): its online form
  ``PoseTracker.stream`` gets the row's scan and odometry pose;
- the thesis networks: the row-wise preprocessing steps of both pipelines,
  then the LSTM from the last ``window`` feature rows (a ring buffer), the
  seq2seq translator from the row itself, and the causal
  :class:`~seq2seq_pose.MedianSlopeFilter` of each pipeline on a ring buffer
  of the last ``median_window + slope_window`` raw predictions.

Those are exactly the rows the offline result of that row depends on, so
every emitted pose equals ``PoseModel.predict`` on the whole recording (up to
float rounding), and memory is bounded, never by the length of the run.
"""

from __future__ import annotations

import warnings
from collections import deque
from collections.abc import Mapping
from numbers import Integral
from typing import NamedTuple

import numpy as np
import pandas as pd
from sklearn.utils.validation import check_is_fitted

from ._angles import wrap_angle, yaw_from_network
from ._relative import OdometryRelative
from ._stream_rows import _Branch, _filters_in, _Gather, _split, _TrackerBranch
from ._warnings import external_stacklevel
from .exceptions import ConfigError, DataWarning, RecordingError
from .preprocessing._sync import match_stamps
from .recording import LASER_ATTRS, QUAT_FIELDS, finite_float, synced_poses


class StreamedPose(NamedTuple):
    """One pose of a stream (:meth:`StreamingPoseEstimator.update`).

    ``stamp`` (s), ``x``, ``y`` (m) and ``yaw`` (rad) in the frame of the
    training targets; ``covariance``: the (3, 3) covariance of ``x, y, yaw``
    where the model gives one, else None; ``odometry``: the odometry pose
    ``x, y, yaw`` of the same row, as synchronized (what a ``map -> odom``
    transform is computed from), or None when the model reads no odometry.
    """

    stamp: float
    x: float
    y: float
    yaw: float
    covariance: np.ndarray | None = None
    odometry: np.ndarray | None = None


def _odometry_topic(sync) -> str | None:
    """The one input topic that is a pose (``x, y`` and a yaw or quaternion)."""
    found = [
        t
        for t in sync.topics_
        if t not in sync.laser_topics_
        and {"x", "y"} <= set(sync.fields_[t])
        and ("yaw" in sync.fields_[t] or set(QUAT_FIELDS) <= set(sync.fields_[t]))
    ]
    return found[0] if len(found) == 1 else None


HISTORY = 256
MAX_PENDING = 100


class StreamingPoseEstimator:
    """Run a fitted :class:`~seq2seq_pose.PoseModel` online, message by message.

    The one streaming entry point of both kinds of model: the thesis networks
    and the recommended :class:`~seq2seq_pose.localization.PoseTracker` of
    ``make_model(preset="best")``. Call :meth:`update` (or :meth:`push`)
    from each topic's callback, as a ROS subscriber would. A message of the
    reference topic (``model.sync_.reference``) is synchronized with the other
    input topics as the model's :class:`~seq2seq_pose.SyncTopics` does
    offline, and its pose is returned; messages of the other topics are
    stored. Each pose equals the one ``model.predict`` gives for that row of
    the whole recording (up to float rounding), from the first row on.

    With ``method="previous"`` (the causal rule) a reference message gets its
    pose at once. With ``"linear"`` (the recommended model), ``"next"`` or
    ``"nearest"``, which need the first message of every other topic at or
    after the reference stamp, it waits for it: a bounded wait of about one
    message period of the slowest other topic, after which that message
    releases the pose (or several).

    Parameters
    ----------
    model : PoseModel
        Fitted. Either a model that integrates motion (``pose`` a
        :class:`~seq2seq_pose.localization.PoseTracker`, streamed through
        its ``stream``), or networks whose every
        :class:`~seq2seq_pose.MedianSlopeFilter` is ``causal=True`` (a centred
        filter needs later rows) and the final step of its pipeline, the
        steps before it row-wise (those of :mod:`seq2seq_pose.pipelines`
        are). A pipeline may be wrapped in
        :class:`~seq2seq_pose.OdometryRelative`. Anything else is a
        :class:`~seq2seq_pose.ConfigError`.
    history : int or None, default=None
        Length in synchronized rows of the networks' ring buffers; None is
        the least that keeps the output equal to the offline one
        (``history_min_``, 90 rows for the thesis filters). Smaller is a
        ConfigError.
    start : array-like of shape (3,) or None, default=None
        For a model that integrates motion: the pose ``x, y, yaw`` (m, rad)
        of the first row, in the frame of the training targets; None is the
        odometry pose of the first row (the poses are then in the
        odometry's frame). A model of absolute poses refuses it.

    Attributes
    ----------
    reference_ : str
        The reference topic.
    topics_ : tuple of str
        The input topics, in the order of the synchronized columns.
    fields_ : dict of str to tuple of str
        Fields expected in each topic's messages.
    odometry_ : str or None
        The odometry topic (whose pose ``StreamedPose.odometry`` gives).
    history_min_ : int
        The least ``history`` equal to the offline result.
    n_poses_ : int
        Poses returned since the start or :meth:`reset`.
    n_skipped_ : dict of str to int
        Reference messages skipped because that topic had no message to
        synchronize with (none before, or with the sync ``tolerance`` none
        close enough), or because more than ``MAX_PENDING`` waited for it.
    n_dropped_ : dict of str to int
        Messages dropped for a stamp not after the last one of their topic
        (each drop raises a :class:`~seq2seq_pose.DataWarning`).
    n_data_warnings_ : int
        DataWarnings of the pipelines while predicting (e.g. tokens clipped
        by :class:`~seq2seq_pose.CmTokenizer`): the first is shown, the
        others only counted, as they would repeat at every row.

    Examples
    --------
    >>> import pandas as pd
    >>> from sklearn.pipeline import make_pipeline
    >>> from sklearn.linear_model import LinearRegression
    >>> from seq2seq_pose import (
    ...     MedianSlopeFilter, PoseModel, SelectColumns, StreamingPoseEstimator,
    ...     SyncTopics)
    >>> t = [0.0, 0.1, 0.2, 0.3]
    >>> run = {"odom": pd.DataFrame({"stamp": t, "x": [0.0, 1.0, 2.0, 3.0]}),
    ...        "truth": pd.DataFrame({"stamp": t, "x": [0.0, 1.0, 2.0, 3.0],
    ...                               "y": 0.0, "yaw": 0.0})}
    >>> def line():
    ...     return make_pipeline(SelectColumns(["odom.x"]), MedianSlopeFilter(
    ...         LinearRegression(), median_window=3, max_slope=None, causal=True))
    >>> model = PoseModel(sync=SyncTopics("odom", method="previous"),
    ...                   orientation=line(), position=line(),
    ...                   ground_truth="truth").fit(run)
    >>> stream = StreamingPoseEstimator(model)
    >>> stream.push("odom", 0.0, {"x": 0.0})
    (0.0, 0.0, 0.0, 0.0)
    >>> poses = [stream.push("odom", t, [x]) for t, x in [(0.1, 1.0), (0.2, 2.0)]]
    >>> [round(pose[1], 6) for pose in poses]  # the causal median lags
    [0.0, 1.0]
    >>> stream.n_poses_, stream.n_buffered
    (3, 3)

    The recommended model waits for the odometry after each scan:

    >>> from seq2seq_pose import make_model
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> run = make_monarch_run(duration=20.0, random_state=0)
    >>> best = make_model(run, preset="best").set_params(
    ...     pose__candidates=["odometry"]).fit(run)
    >>> stream = StreamingPoseEstimator(best, start=(0.0, 0.0, 0.0))
    >>> scans, odom = run[stream.reference_], run["odom"]
    >>> scan = {**scans.iloc[1].to_dict(), **scans.attrs}
    >>> def message(frame, rows):
    ...     return frame[rows].iloc[[0, -1]].to_dict("records")
    >>> before, after = message(odom, odom["stamp"] <= scan["stamp"])[1], message(
    ...     odom, odom["stamp"] >= scan["stamp"])[0]
    >>> stream.update("odom", before["stamp"], before)
    []
    >>> stream.update(stream.reference_, scan["stamp"], scan)  # waits
    []
    >>> [p.stamp for p in stream.update("odom", after["stamp"], after)] == [
    ...     scan["stamp"]]
    True
    """

    def __init__(self, model, history=None, start=None):
        self.model = model
        self.history = history
        self.start = start
        self._setup()

    # -- configuration --------------------------------------------------------
    def _setup(self) -> None:
        model = self.model
        check_is_fitted(model, ["sync_"])
        estimators = model.estimators_
        sync = model.sync_
        history = self.history
        if history is not None and (
            isinstance(history, bool) or not isinstance(history, Integral)
        ):
            raise ConfigError(f"history must be an int or None, got {history!r}")
        self._columns = sync.columns_
        pose = estimators.get("pose_")
        if getattr(pose, "predicts_from_start", False):
            self._branches = [_TrackerBranch(pose, self._columns)]
            self._tracker = self._branches[0]
            self.odometry_ = pose.odometry
        else:
            if self.start is not None:
                raise ConfigError(
                    "StreamingPoseEstimator: start= is for models that integrate "
                    "motion from a start pose (make_model(preset='best')); this "
                    "model predicts absolute poses"
                )
            for name, estimator in estimators.items():
                self._check_filters(name, estimator)
            self._branches = [
                _Branch(name, estimator, history)
                for name, estimator in estimators.items()
            ]
            for branch in self._branches:
                branch.compile(self._columns)
            self._tracker = None
            self.odometry_ = _odometry_topic(sync)
        self.history_min_ = max(b.required for b in self._branches)
        if history is not None and history < self.history_min_:
            raise ConfigError(
                f"history={history} rows is too short: the pipelines read the "
                f"last {self.history_min_} rows (LSTM window and filter windows); "
                f"use history >= {self.history_min_} or None"
            )
        self.reference_ = sync.reference
        self.topics_ = tuple(sync.topics_)
        self.fields_ = {t: tuple(sync.fields_[t]) for t in self.topics_}
        self._laser = set(sync.laser_topics_)
        self._tolerance = sync.tolerance
        self._method = sync.method
        self._waits = sync.method != "previous"
        self._gather = {
            t: _Gather(t, self.fields_[t], sync.method)
            for t in self.topics_
            if t != self.reference_
        }
        self.reset(self.start)

    @staticmethod
    def _check_filters(name: str, estimator) -> None:
        if isinstance(estimator, OdometryRelative):
            estimator = estimator.estimator_
        _, final = _split(estimator)
        for found in _filters_in(estimator):
            if not found.causal:
                raise ConfigError(
                    f"StreamingPoseEstimator: model.{name} has a MedianSlopeFilter "
                    "with causal=False, whose centred windows need later rows; "
                    "refit with causal=True (e.g. model__causal=True)"
                )
            if found is not final:
                raise ConfigError(
                    f"StreamingPoseEstimator: model.{name} has a MedianSlopeFilter "
                    "that is not the final step of its pipeline; only a final "
                    "filter can be run on a ring buffer of predictions"
                )

    def reset(self, start=None):
        """Forget every message and buffered row (a new run starts).

        Parameters
        ----------
        start : array-like of shape (3,) or None, default=None
            For a model that integrates motion: the pose of the next row
            (e.g. a ROS ``/initialpose``); None keeps the current start.

        Returns
        -------
        self : StreamingPoseEstimator
        """
        if start is not None:
            start = finite_pose(start)
            if self._tracker is None:
                raise ConfigError(
                    "StreamingPoseEstimator.reset: start= is for models that "
                    "integrate motion from a start pose; this model predicts "
                    "absolute poses"
                )
            self._tracker.start = start
        self._latest = {}  # topic -> (stamp, values): the last message of each
        # non-reference topic -> (stamps, values) of its last HISTORY messages
        self._history = {
            t: (deque(maxlen=HISTORY), deque(maxlen=HISTORY)) for t in self._gather
        }
        self._pending: deque = deque()  # reference (stamp, values) waiting
        self._geometry = {}  # laser topic -> geometry dict
        for branch in self._branches:
            branch.reset()
        self.n_poses_ = 0
        self.n_data_warnings_ = 0
        self.n_skipped_ = dict.fromkeys(self.topics_, 0)
        self.n_dropped_ = dict.fromkeys(self.topics_, 0)
        return self

    @property
    def n_buffered(self) -> int:
        """Synchronized rows held now by the largest ring buffer."""
        if self._tracker is not None:
            return self._tracker.n_buffered
        return max(max(len(b.features), len(b.raw)) for b in self._branches)

    @property
    def n_pending(self) -> int:
        """Reference messages waiting for a later message of another topic."""
        return len(self._pending)

    # -- messages -------------------------------------------------------------
    def _values(self, topic: str, fields) -> np.ndarray:
        expected = self.fields_[topic]
        if isinstance(fields, Mapping):
            if topic in self._laser:
                geometry = {k: fields[k] for k in LASER_ATTRS if k in fields}
                if geometry:
                    self._geometry[topic] = {
                        **self._geometry.get(topic, {}),
                        **geometry,
                    }
            missing = [f for f in expected if f not in fields]
            if missing:
                shown = missing[:6] + (["..."] if len(missing) > 6 else [])
                raise RecordingError(
                    f"StreamingPoseEstimator.push: message of topic {topic!r} lacks "
                    f"{len(missing)} field(s) seen in fit: {shown}"
                )
            values = [fields[f] for f in expected]
        else:
            values = fields
        try:
            array = np.asarray(values, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise RecordingError(
                f"StreamingPoseEstimator.push: fields of topic {topic!r} must be "
                f"numbers, got {values!r:.80}"
            ) from None
        if array.size != len(expected):
            raise RecordingError(
                f"StreamingPoseEstimator.push: a row of topic {topic!r} must have "
                f"{len(expected)} values in the order of fields_[{topic!r}]; got "
                f"{array.size}"
            )
        return array

    def push(self, topic, stamp, fields):
        """Store one message; return the pose it releases, if any.

        The same as :meth:`update`, for one pose: with ``method="previous"``
        a reference message releases its own pose at once. With a method
        that waits, a message of another topic may release several; this
        returns the last of them (:meth:`update` returns them all).

        Parameters
        ----------
        topic, stamp, fields
            As :meth:`update`.

        Returns
        -------
        pose : tuple of float or None
            ``(stamp, x, y, yaw)`` (metres, radians); None when the message
            released no pose.
        """
        poses = self.update(topic, stamp, fields)
        return tuple(poses[-1][:4]) if poses else None

    def update(self, topic, stamp, fields) -> list[StreamedPose]:
        """Store one message; return the poses it releases, oldest first.

        Parameters
        ----------
        topic : str
            One of ``topics_``.
        stamp : float
            Seconds, the message's header stamp. Messages of one topic must
            come in increasing stamp order. With ``method="previous"``, the
            messages of other topics stamped at or before a reference stamp
            must be pushed before it to be used.
        fields : dict of str to float, or sequence of float
            The message: a dict with (at least) the fields ``fields_[topic]``
            (others are ignored; the laser geometry ``angle_min``,
            ``angle_increment``, ``range_min``, ``range_max`` is read from it
            when present, and needed once per laser topic), or a row of
            values in the order of ``fields_[topic]``.

        Returns
        -------
        poses : list of StreamedPose
            One per reference message synchronized by this message: none, or
            (when the wait for a later message ends) one or several.

        Raises
        ------
        RecordingError
            Unknown topic, non-finite stamp, missing fields or a row of the
            wrong length, or no laser geometry yet for a laser topic.
        """
        if topic not in self.fields_:
            raise RecordingError(
                f"StreamingPoseEstimator.push: unknown topic {topic!r}; the model "
                f"reads {list(self.topics_)}"
            )
        stamp = finite_float(stamp)
        if stamp is None:
            raise RecordingError(
                f"StreamingPoseEstimator.push: topic {topic!r}: the stamp must be a "
                "finite number of seconds"
            )
        values = self._values(topic, fields)
        last = self._latest.get(topic)
        if last is not None and stamp <= last[0]:
            self.n_dropped_[topic] += 1
            warnings.warn(
                f"StreamingPoseEstimator: dropped a message of topic {topic!r} at "
                f"stamp {stamp} not after its last one ({last[0]}); "
                f"{self.n_dropped_[topic]} dropped on this topic so far",
                DataWarning,
                stacklevel=external_stacklevel(),
            )
            return []
        self._latest[topic] = (stamp, values)
        if topic == self.reference_:
            self._pending.append((stamp, values))
            if len(self._pending) > MAX_PENDING:  # the wait is bounded
                old, _ = self._pending.popleft()
                for other in self._not_ready(old):
                    self.n_skipped_[other] += 1
        else:
            stamps, rows = self._history[topic]
            stamps.append(stamp)
            rows.append(values)
        return self._drain()

    def _not_ready(self, stamp: float) -> list[str]:
        """The topics whose messages cannot synchronize ``stamp`` yet."""
        if not self._waits:
            return []
        return [
            t
            for t, (stamps, _) in self._history.items()
            if not stamps or stamps[-1] < stamp
        ]

    def _drain(self) -> list[StreamedPose]:
        """Poses of the waiting reference messages that can be synchronized."""
        poses = []
        while self._pending and not self._not_ready(self._pending[0][0]):
            stamp, values = self._pending.popleft()
            row = self._synchronized(stamp, values)
            if row is not None:
                poses.append(self._pose(*row))
        return poses

    def _synchronized(self, stamp: float, own: np.ndarray):
        """The synchronized row of a reference message, as ``SyncTopics``
        builds it; None (counted in ``n_skipped_``) when a topic has none."""
        parts = {self.reference_: own}
        for topic, (stamps, rows) in self._history.items():
            if not stamps:
                self.n_skipped_[topic] += 1
                return None
            match = match_stamps(
                np.fromiter(stamps, np.float64, len(stamps)),
                np.array([stamp]),
                self._method,
                self._tolerance,
            )
            if not match.valid[0]:
                self.n_skipped_[topic] += 1
                return None
            weight = 0.0 if match.weight is None else float(match.weight[0])
            parts[topic] = self._gather[topic](
                rows[int(match.lo[0])], rows[int(match.hi[0])], weight
            )
        missing = [t for t in self._laser if not self._geometry.get(t)]
        if missing:
            raise RecordingError(
                f"StreamingPoseEstimator: no laser geometry for topic(s) {missing}; "
                f"pass {list(LASER_ATTRS)} in the fields of (at least) their "
                "first message"
            )
        values = np.concatenate([np.array([stamp])] + [parts[t] for t in self.topics_])
        row = pd.DataFrame(values[None, :], columns=self._columns)
        row.attrs = {"laser": {t: dict(self._geometry[t]) for t in self._laser}}
        return stamp, row, values

    def _pose(self, stamp: float, row: pd.DataFrame, values: np.ndarray):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DataWarning)
            if self._tracker is not None:
                (x, y, yaw), covariance, odometry = self._tracker.step(row, values)
            else:
                outputs = [
                    np.reshape(branch.step(row, values), -1)
                    for branch in self._branches
                ]
                if len(outputs) == 1:  # one pose estimator: x, y, yaw (degrees)
                    x, y, yaw_degrees = outputs[0]
                else:  # the thesis's two pipelines: yaw (degrees), then x, y
                    (yaw_degrees,), (x, y) = outputs
                yaw = yaw_from_network(yaw_degrees)
                covariance = None
                odometry = None
                if self.odometry_ is not None:
                    odometry = synced_poses(row, self.odometry_)[0]
        self._report(caught)
        self.n_poses_ += 1
        yaw = float(wrap_angle(yaw))
        return StreamedPose(stamp, float(x), float(y), yaw, covariance, odometry)

    def _report(self, caught) -> None:
        """Count the DataWarnings of the pipelines (one row each, so one per
        call, e.g. the tokenizer's clipping); warn on the first only."""
        for record in caught:
            if not issubclass(record.category, DataWarning):
                warnings.warn_explicit(
                    record.message, record.category, record.filename, record.lineno
                )
                continue
            self.n_data_warnings_ += 1
            if self.n_data_warnings_ == 1:
                warnings.warn(
                    f"{record.message} (StreamingPoseEstimator: further data "
                    "warnings of the pipelines are only counted, in "
                    "n_data_warnings_)",
                    DataWarning,
                    stacklevel=external_stacklevel(),
                )

    def __repr__(self) -> str:
        return (
            f"StreamingPoseEstimator(model={self.model!r}, history={self.history!r}, "
            f"start={self.start!r})"
        )


def finite_pose(pose) -> np.ndarray:
    """``pose`` as 3 finite float64 (x, y, yaw), or a ConfigError."""
    try:
        array = np.asarray(pose, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        array = np.full(0, np.nan)
    if array.shape != (3,) or not np.isfinite(array).all():
        raise ConfigError(
            "StreamingPoseEstimator: a start pose must be 3 finite numbers (x, y, "
            f"yaw in m, m, rad); got {pose!r:.80}"
        )
    return array
