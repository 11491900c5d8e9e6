"""PoseModel: a recording in, poses out — the whole thesis method in one estimator.

It synchronizes the input topics (:class:`~seq2seq_pose.SyncTopics`), derives
the training targets (wheel odometry from the encoders through
:class:`~seq2seq_pose.MecanumOdometry`, as the thesis did, or a pose topic),
and fits the orientation and the position pipelines of
:mod:`seq2seq_pose.pipelines` on the same rows.
"""

from __future__ import annotations

import itertools
import re
import time
import warnings
from contextlib import contextmanager
from numbers import Integral

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, _fit_context, clone
from sklearn.utils._param_validation import HasMethods, InvalidParameterError
from sklearn.utils.validation import check_is_fitted

from . import geometry
from ._angles import wrap_angle, yaw_for_network, yaw_from_network
from ._structure import row_context
from ._warnings import warn
from .exceptions import DataWarning, RecordingError, Seq2SeqPoseError
from .recording import (
    GROUND_TRUTH_FIELDS,
    STAMP,
    check_recording,
    column,
    first_non_numeric,
    is_range_field,
    laser_changes,
    laser_geometry,
    motion_between,
    real_values,
    split_column,
    topic_poses,
)

TARGET = "target"  # topic name of the targets inside the synchronized frame
_NOT_INPUTS = ("encoders", "ground_truth", TARGET)


class PoseModel(BaseEstimator):
    """Estimate ``x, y, yaw`` for every reference stamp of a recording.

    Parameters
    ----------
    sync : SyncTopics or None, default=None
        How the input topics are synchronized; None is
        ``SyncTopics()`` (the thesis: onto ``scan2``, ``method="next"``).
        Its ``topics`` is replaced by ``inputs``.
    orientation : estimator or None, default=None
        Synchronized frame -> yaw in degrees; None is
        :func:`~seq2seq_pose.pipelines.make_orientation_pipeline`.
    position : estimator or None, default=None
        Synchronized frame -> ``(x, y)`` in metres; None is
        :func:`~seq2seq_pose.pipelines.make_position_pipeline`.
    pose : estimator or None, default=None
        Beyond the thesis: one estimator for the whole pose, synchronized
        frame -> ``(x, y, yaw)`` in metres and degrees, e.g.
        :func:`~seq2seq_pose.pipelines.make_pose_pipeline` (one network
        decoding x, y and yaw). When given, it replaces the two pipelines:
        ``orientation`` and ``position`` must then be None.
    ground_truth : str or None, default="encoders"
        Source of the training targets: ``"encoders"`` integrates the
        ``encoders`` topic with ``kinematics`` (the thesis); any other value
        names a pose topic with ``x, y, yaw`` (yaw in radians). None: no
        targets, for a ``pose`` estimator that fits without them (the
        untrained pose graph of ``make_model(recording, preset="best")``).
    kinematics : MecanumOdometry or None, default=None
        Used when ``ground_truth="encoders"``; None is MOnarCH's.
    inputs : list of str or None, default=None
        Topics the networks see; None is every topic but ``encoders``,
        ``ground_truth`` and the ``ground_truth`` source.

    Attributes
    ----------
    sync_ : SyncTopics
        Fitted on the input topics; ``predict`` uses it.
    inputs_ : list of str
        The input topics.
    orientation_, position_ : estimator
        The fitted pipelines (without ``pose``).
    pose_ : estimator
        The fitted ``pose`` estimator (with ``pose``).
    fit_seconds_ : dict of str to float
        Wall time of fitting each pipeline.
    selected_ : str
        With a ``pose`` estimator that chooses its method on the training
        span (:class:`~seq2seq_pose.localization.PoseTracker`, the ``"best"``
        preset of :func:`~seq2seq_pose.make_model`): what it chose.

    Examples
    --------
    >>> from seq2seq_pose import PoseModel
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> from seq2seq_pose.pipelines import (
    ...     make_orientation_pipeline, make_position_pipeline)
    >>> run = make_monarch_run(duration=20.0, random_state=0)
    >>> model = PoseModel(
    ...     orientation=make_orientation_pipeline(model__estimator__max_epochs=1),
    ...     position=make_position_pipeline(
    ...         model__estimator__max_epochs=1,
    ...         model__estimator__hidden_size=8,
    ...         model__estimator__embedding_dim=4,
    ...     ),
    ...     ground_truth="ground_truth",
    ... ).fit(run)
    >>> list(model.predict(run).columns)
    ['stamp', 'x', 'y', 'yaw']
    """

    _parameter_constraints = {
        "sync": [HasMethods(["fit", "transform"]), None],
        "orientation": [HasMethods(["fit", "predict"]), None],
        "position": [HasMethods(["fit", "predict"]), None],
        "pose": [HasMethods(["fit", "predict"]), None],
        "ground_truth": [str, None],
        "kinematics": [HasMethods(["transform"]), None],
        "inputs": [list, tuple, None],
    }

    def __init__(
        self,
        *,
        sync=None,
        orientation=None,
        position=None,
        ground_truth="encoders",
        kinematics=None,
        inputs=None,
        pose=None,
    ):
        self.sync = sync
        self.orientation = orientation
        self.position = position
        self.pose = pose
        self.ground_truth = ground_truth
        self.kinematics = kinematics
        self.inputs = inputs

    def _sync(self, topics):
        from .preprocessing import SyncTopics

        sync = SyncTopics() if self.sync is None else clone(self.sync)
        return sync.set_params(topics=list(topics))

    def targets(self, recording) -> pd.DataFrame:
        """The training targets of ``recording``: ``stamp, x, y, yaw`` (radians).

        Wheel odometry of the ``encoders`` topic when ``ground_truth`` is
        ``"encoders"``, else the named pose topic.
        """
        rec = check_recording(recording)
        if self.ground_truth == "encoders":
            from .odometry import MecanumOdometry

            if "encoders" not in rec:
                raise RecordingError(
                    "ground_truth='encoders' needs an 'encoders' topic "
                    f"(topics present: {list(rec)})"
                )
            odometry = MecanumOdometry() if self.kinematics is None else self.kinematics
            return odometry.fit_transform(rec["encoders"])
        if self.ground_truth not in rec:
            raise RecordingError(
                f"ground_truth={self.ground_truth!r}: no such topic "
                f"(topics present: {list(rec)})"
            )
        frame = rec[self.ground_truth]
        if "yaw" not in frame.columns and {"x", "y"} <= set(frame.columns):
            # An Odometry or PoseStamped topic: yaw from its quaternion.
            return topic_poses(frame, f"topic {self.ground_truth!r}")
        missing = [f for f in GROUND_TRUTH_FIELDS if f not in frame.columns]
        if missing:
            raise RecordingError(
                f"topic {self.ground_truth!r}: missing pose column(s) {missing}"
            )
        for field in GROUND_TRUTH_FIELDS:
            what = f"topic {self.ground_truth!r}: column {field!r}"
            bad = np.flatnonzero(~np.isfinite(real_values(frame[field], what)))
            if bad.size:
                raise RecordingError(
                    f"{what} has {bad.size} NaN or inf value(s), first at row "
                    f"{bad[0]}; training targets must be finite (drop those rows)"
                )
        return frame[[STAMP, *GROUND_TRUTH_FIELDS]]

    def _inputs(self, rec) -> list[str]:
        if self.inputs is not None:
            missing = [t for t in self.inputs if t not in rec]
            if missing:
                raise RecordingError(
                    f"inputs: no topic(s) {missing} (topics present: {list(rec)})"
                )
            return list(self.inputs)
        return [t for t in rec if t not in (*_NOT_INPUTS, self.ground_truth)]

    def synchronize(self, recording, with_targets: bool = True):
        """The synchronized input frame, and the targets on the same rows.

        Returns
        -------
        X : pandas.DataFrame
            Synchronized input topics.
        y : pandas.DataFrame or None
            ``x, y, yaw`` (yaw in radians) of the targets at the rows of
            ``X``; None when ``with_targets`` is False.
        """
        rec = check_recording(recording)
        inputs = self.inputs_ if hasattr(self, "inputs_") else self._inputs(rec)
        topics = {t: rec[t] for t in inputs}
        if not with_targets:
            if hasattr(self, "sync_"):
                return self.sync_.transform(topics), None
            return self._sync(inputs).fit_transform(topics), None
        topics[TARGET] = self.targets(rec)
        frame = self._sync([*inputs, TARGET]).fit_transform(topics)
        target_cols = [column(TARGET, f) for f in GROUND_TRUTH_FIELDS]
        y = frame[target_cols].set_axis(list(GROUND_TRUTH_FIELDS), axis=1)
        X = frame.drop(columns=target_cols)
        X.attrs = frame.attrs
        return X, y

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y=None):
        """Fit both pipelines on a recording (``y`` is ignored: see ``ground_truth``).

        Parameters
        ----------
        X : dict of str to pandas.DataFrame
            A recording with the input topics and the target source.
        y : None
            Ignored; the targets come from the recording.

        Returns
        -------
        self : PoseModel
        """
        from .pipelines import make_orientation_pipeline, make_position_pipeline

        for name in ("sync", "orientation", "position", "pose", "kinematics"):
            value = getattr(self, name)
            if isinstance(value, type):  # has the methods, cannot be cloned
                raise InvalidParameterError(
                    f"The {name!r} parameter of PoseModel must be an estimator "
                    f"instance, got the class {value.__name__}; use "
                    f"{value.__name__}()"
                )
        if self.pose is not None and (
            self.orientation is not None or self.position is not None
        ):
            raise InvalidParameterError(
                "PoseModel: give either pose (one estimator for x, y and yaw) or "
                "orientation and position, not both"
            )
        rec = check_recording(X)
        self.inputs_ = self._inputs(rec)
        if self.ground_truth in self.inputs_:
            warn(
                f"PoseModel: the ground truth {self.ground_truth!r} is also an "
                "input: the model learns to copy its input (a training error of "
                "zero says nothing)",
                DataWarning,
            )
        self.lasers_ = _lasers_of(rec, self.inputs_)
        if self.ground_truth is None:
            # No ground truth: only a model that integrates motion from a
            # start pose can fit (untrained, e.g. the pose graph).
            if not _from_start(self.pose):
                raise InvalidParameterError(
                    "PoseModel: ground_truth=None needs a pose estimator that "
                    "fits without targets (make_model(recording, preset='best'))"
                )
            frame, _ = self.synchronize(rec, with_targets=False)
            targets = None
        else:
            frame, targets = self.synchronize(rec)
        self.sync_ = self._sync(self.inputs_).fit({t: rec[t] for t in self.inputs_})
        if targets is None:
            jobs = {"pose": (self.pose, None)}
        elif _from_start(self.pose):  # motion-based: radians, integrated in predict
            jobs = {"pose": (self.pose, targets[list(GROUND_TRUTH_FIELDS)].to_numpy())}
        elif self.pose is not None:
            xy = targets[["x", "y"]].to_numpy()
            yaw_degrees = yaw_for_network(targets["yaw"].to_numpy())
            jobs = {"pose": (self.pose, np.column_stack([xy, yaw_degrees]))}
        else:
            xy = targets[["x", "y"]].to_numpy()
            yaw_degrees = yaw_for_network(targets["yaw"].to_numpy())
            jobs = {
                "orientation": (
                    self.orientation or make_orientation_pipeline(),
                    yaw_degrees,
                ),
                "position": (self.position or make_position_pipeline(), xy),
            }
        for name in ("orientation_", "position_", "pose_"):  # from an earlier fit
            self.__dict__.pop(name, None)
        self.fit_seconds_ = {}
        try:
            for name, (estimator, target) in jobs.items():
                start = time.perf_counter()
                with _name_bad_inputs(frame):
                    setattr(self, f"{name}_", clone(estimator).fit(frame, target))
                self.fit_seconds_[name] = time.perf_counter() - start
        except KeyboardInterrupt:
            from .nn._net import forget_fit

            forget_fit(self)  # a half-fitted PoseModel must not pass as fitted
            raise
        # What a self-selecting estimator chose (PoseTracker), for reports.
        self.__dict__.pop("selected_", None)
        if hasattr(getattr(self, "pose_", None), "selected_"):
            self.selected_ = self.pose_.selected_
        return self

    @property
    def estimators_(self) -> dict:
        """The fitted estimators by attribute name: ``pose_``, or
        ``orientation_`` and ``position_``."""
        check_is_fitted(self)
        names = ("pose_",) if hasattr(self, "pose_") else ("orientation_", "position_")
        return {name: getattr(self, name) for name in names}

    def predict_frame(self, frame: pd.DataFrame) -> pd.DataFrame:
        """Poses ``stamp, x, y, yaw`` (yaw in radians) of a synchronized frame."""
        check_is_fitted(self)
        with _name_bad_inputs(frame):
            if hasattr(self, "pose_"):
                pose = np.asarray(self.pose_.predict(frame), float).reshape(-1, 3)
                xy, yaw_degrees = pose[:, :2], pose[:, 2]
            else:
                yaw_degrees = np.asarray(self.orientation_.predict(frame), float)
                xy = np.asarray(self.position_.predict(frame), float)
        yaw = yaw_from_network(yaw_degrees)
        return pd.DataFrame(
            {
                STAMP: frame[STAMP].to_numpy(),
                "x": xy[:, 0],
                "y": xy[:, 1],
                "yaw": wrap_angle(yaw.reshape(-1)),
            }
        )

    def predict(
        self, X, *, chunk_size=5000, progress=False, start=None, smooth=True
    ) -> pd.DataFrame:
        """Poses for every reference stamp of a recording.

        Parameters
        ----------
        X : dict of str to pandas.DataFrame
            A recording with (at least) the input topics seen in ``fit``.
        chunk_size : int or None, default=5000
            Rows of the reference topic synchronized and predicted at a time,
            so that memory stays bounded on long recordings (the synchronized
            frame of a 2-hour run holds every laser beam of ~72 000 rows).
            Each chunk is predicted with enough rows of history (and, for
            centred filters, of future) around it for the network windows
            and the median/slope filters: the poses equal those of
            ``chunk_size=None`` (everything at once) to rounding. A model
            that integrates motion (``make_model(preset="best")``) runs the
            chunks through one stream of its state (the matcher's map, the
            pose graph): the same poses as one pass. A warning that several
            chunks raise (e.g. the tokenizer's clipping, with each chunk's
            counts) is shown once, with the number of repeats.
        progress : bool, default=False
            Show a tqdm progress bar over the chunks (if tqdm is installed).
        start : array-like of shape (3,) or None, default=None
            For a model that integrates motion (``make_model(preset="best")``):
            the pose ``x, y, yaw`` (m, rad) of the first reference row, in the
            frame of the training targets; None takes it from the recording's
            ground truth (:meth:`start_pose`). A model of absolute poses (the
            thesis networks) has no use for it, and refuses it.
        smooth : bool, default=True
            For a pose graph (``make_model(preset="best")``): every pose as
            the graph has it at the end of the recording (loop closures
            correct the poses before them); False gives each pose as the
            graph had it at its own time, what a stream (a ROS node)
            publishes online. Other models ignore it.

        Returns
        -------
        poses : pandas.DataFrame
            ``stamp, x, y, yaw`` (metres, radians).
        """
        check_is_fitted(self)
        if start is not None:
            start = np.asarray(start, dtype=np.float64)
            if start.shape != (3,) or not np.isfinite(start).all():
                raise InvalidParameterError(
                    "PoseModel.predict: start must be 3 finite numbers (x, y, "
                    f"yaw in m, m, rad); got {start.tolist()!r}"
                )
            if not _from_start(getattr(self, "pose_", None)):
                raise InvalidParameterError(
                    "PoseModel.predict: start= is for models that integrate "
                    "motion from a start pose (make_model(preset='best')); this "
                    "model predicts absolute poses"
                )
        if chunk_size is not None and (
            not isinstance(chunk_size, Integral)
            or isinstance(chunk_size, bool)
            or chunk_size < 1
        ):
            raise InvalidParameterError(
                "PoseModel.predict: chunk_size must be a positive int or None; "
                f"got {chunk_size!r}"
            )
        rec = check_recording(X, require=self.inputs_)
        topics = {t: rec[t] for t in self.inputs_}
        changed = _laser_changes(getattr(self, "lasers_", None), rec, self.inputs_)
        if _from_start(getattr(self, "pose_", None)):
            # Integrated motion carries its state (the pose, the matcher's
            # map) from row to row: one pass, from the known start pose. A
            # laser other than the training one is synchronized as it is:
            # the tracker works in scan-point space and adapts to it.
            sync = self._sync(self.inputs_).fit(topics) if changed else self.sync_
            chunks = getattr(self.pose_, "predict_chunks", None)
            if chunk_size is None or chunks is None:
                frames = iter([sync.transform(topics)])
            else:  # one stream through the chunks: the same poses
                frames = self._synced_chunks(topics, int(chunk_size), sync)
                n = len(topics[sync.reference])
                frames = iter(_progress(frames, -(-n // chunk_size), progress))
            first = next(frames)
            if start is None:
                start = self.start_pose(rec, first[STAMP].iloc[0])
            stamps = []

            def read(frames):
                for frame in frames:
                    stamps.append(frame[STAMP].to_numpy())
                    yield frame

            frames = read(itertools.chain([first], frames))
            smooth = _smooth(self.pose_, smooth)
            if chunks is None:
                poses = self.pose_.predict(next(frames), start=start, **smooth)
            else:
                with _each_warning_once():
                    poses = chunks(frames, start=start, **smooth)
            return pd.DataFrame(
                {
                    STAMP: np.concatenate(stamps),
                    "x": poses[:, 0],
                    "y": poses[:, 1],
                    "yaw": wrap_angle(poses[:, 2]),
                }
            )
        if changed:
            raise RecordingError(
                "PoseModel.predict: the recording's laser differs from the one "
                f"the model was trained on ({'; '.join(changed)}); the networks "
                "read the training laser's beams and cannot predict it"
            )
        if chunk_size is None:
            return self.predict_frame(self.sync_.transform(topics))
        # Both pipelines read the same rows: the wider context serves both.
        contexts = [row_context(est) for est in self.estimators_.values()]
        left, right = (max(c) for c in zip(*contexts))
        frames = _progress(
            self._synced_chunks(topics, int(chunk_size)),
            total=-(-len(topics[self.sync_.reference]) // chunk_size),
            enabled=progress,
        )
        with _each_warning_once():
            poses = list(self._predict_stream(frames, left, right))
        return pd.concat(poses, ignore_index=True)

    def start_pose(self, recording, stamp: float):
        """The pose at ``stamp`` from the recording's ground truth, or None.

        The ground-truth pose nearest ``stamp`` (a test recording may hold
        only its first pose), moved to ``stamp`` along the odometry when the
        two differ. None, with a :class:`DataWarning`, when the recording has
        no ground truth: the poses are then in the odometry's frame.
        """
        if self.ground_truth is None:
            return None  # fitted without one: the odometry's frame, as said
        try:
            truth = self.targets(recording)
        except RecordingError:
            warn(
                f"PoseModel.predict: no {self.ground_truth!r} pose in the "
                "recording to start from; the poses start at the odometry's "
                "pose and are in its frame",
                DataWarning,
            )
            return None
        stamps = truth[STAMP].to_numpy(np.float64)
        k = int(np.argmin(np.abs(stamps - stamp)))
        start = truth[list(GROUND_TRUTH_FIELDS)].to_numpy(np.float64)[k]
        odometry = getattr(self.pose_, "odometry", None)
        if stamps[k] == stamp or odometry not in recording:
            return start
        return geometry.compose(
            start, motion_between(recording[odometry], stamps[k], stamp)
        )

    def _synced_chunks(self, topics: dict, chunk_size: int, sync=None):
        """Synchronized frames of consecutive blocks of ``chunk_size`` reference rows
        (by ``sync``, default the fitted ``sync_``).

        Each block gets, of every other topic, the messages inside its time
        span plus the one just before and the one just after: all that any
        matching method looks at, so the rows equal those of one transform.
        """
        sync = self.sync_ if sync is None else sync
        reference = topics[sync.reference]
        stamps = {t: f[STAMP].to_numpy() for t, f in topics.items()}
        ref_stamps = stamps[sync.reference]
        no_match, produced = None, False
        for start in range(0, len(reference), chunk_size):
            stop = min(start + chunk_size, len(reference))
            t0, t1 = ref_stamps[start], ref_stamps[stop - 1]
            block = {}
            for topic, frame in topics.items():
                if topic == sync.reference:
                    block[topic] = frame.iloc[start:stop]
                    continue
                lo = max(int(np.searchsorted(stamps[topic], t0, "left")) - 1, 0)
                hi = int(np.searchsorted(stamps[topic], t1, "right")) + 1
                block[topic] = frame.iloc[lo:hi]
            try:
                frame = sync.transform(block)
            except RecordingError as exc:
                if "could be matched" not in str(exc):
                    raise
                no_match = exc  # this block only: e.g. past a topic's end
                continue
            produced = True
            yield frame
        if not produced and no_match is not None:
            raise no_match

    def _predict_stream(self, frames, left: int, right: int):
        """Poses of a stream of synchronized frames, each row with its context.

        A row is predicted once ``right`` rows follow it, on a buffer that
        starts ``left`` rows before it (or at the recording's first row); the
        last frame is predicted with the rest of the buffer in one pass.
        """
        buffer, start = None, 0  # start: first buffer row not yet predicted
        for frame, last in _with_last(frames):
            attrs = frame.attrs
            buffer = frame if buffer is None else pd.concat([buffer, frame])
            buffer = buffer.reset_index(drop=True)
            buffer.attrs = attrs
            end = len(buffer) if last else len(buffer) - right
            if end - start < 1:
                continue
            yield self.predict_frame(buffer).iloc[start:end]
            cut = max(end - left, 0)
            buffer, start = buffer.iloc[cut:], end - cut

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.non_deterministic = False
        return tags


def _lasers_of(rec, topics) -> dict:
    """Geometry, beam count and mount of every laser among ``topics``."""
    lasers = {}
    for topic in topics:
        frame = rec[topic]
        beams = sum(is_range_field(str(c)) for c in frame.columns)
        if not beams:
            continue
        info = dict(laser_geometry(frame, topic))
        info["beams"] = beams
        if frame.attrs.get("mount") is not None:
            info["mount"] = [float(v) for v in frame.attrs["mount"]]
        lasers[topic] = info
    return lasers


def _laser_changes(fitted, rec, topics) -> list[str]:
    """How the lasers of ``rec`` differ from those seen in fit (field by field)."""
    if not fitted:
        return []  # a model file of a release that did not record them
    now = _lasers_of(rec, topics)
    return [
        f"laser {topic!r} {change}"
        for topic, was in fitted.items()
        for change in laser_changes(was, now.get(topic, {}))
    ]


def _smooth(estimator, smooth: bool) -> dict:
    """``smooth=`` for the estimators whose predict takes it (PoseTracker)."""
    import inspect

    takes = "smooth" in inspect.signature(estimator.predict).parameters
    return {"smooth": bool(smooth)} if takes else {}


def _from_start(estimator) -> bool:
    """Whether ``estimator`` integrates motion from a start pose (radians)."""
    return bool(getattr(estimator, "predicts_from_start", False))


@contextmanager
def _name_bad_inputs(frame: pd.DataFrame):
    """Name the columns behind a pipeline's failed conversion to numbers.

    scikit-learn's ``could not convert string to float: 'a'`` and ``Input X
    contains infinity`` name no column of the synchronized frame; the input
    columns holding text, or inf outside the laser ranges (which
    LidarDecimator repairs), are the cause.
    """
    try:
        yield
    except ValueError as exc:
        message = str(exc)
        clues = ("convert", "strings", "infinity")
        if isinstance(exc, Seq2SeqPoseError) or not any(c in message for c in clues):
            raise
        culprits = []
        for name in frame.columns:
            values = frame[name]
            if values.dtype.kind not in "biuf":
                if first_non_numeric(values) is not None:
                    culprits.append(f"{name!r} (text)")
                continue
            laser = is_range_field(split_column(str(name))[1])
            if not laser and np.isinf(values.to_numpy(np.float64)).any():
                culprits.append(f"{name!r} (inf)")
        if not culprits:
            raise
        raise RecordingError(
            f"PoseModel: the synchronized input column(s) {', '.join(culprits)} "
            f"are not finite numbers ({message.splitlines()[0]})"
        ) from exc


@contextmanager
def _each_warning_once():
    """Re-emit the warnings of the block once each, with a count of repeats.

    Chunks repeat the same warning with their own counts and columns, so
    warnings of one category whose messages agree up to the first bracket,
    digits aside, count as one; the first is shown.
    """
    caught: list = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            yield
    finally:
        groups: dict = {}
        for record in caught:
            template = re.split(r"[(\[{]", re.sub(r"\d+", "#", str(record.message)))
            groups.setdefault((record.category, template[0]), []).append(record)
        for (category, _), records in groups.items():
            first = records[0]
            message = first.message
            if len(records) > 1:
                message = (
                    f"{message} (PoseModel.predict: {len(records) - 1} more "
                    "warning(s) like this one from later chunks)"
                )
            warnings.warn_explicit(message, category, first.filename, first.lineno)


def _with_last(iterable):
    """``(item, is_last)`` pairs, looking one item ahead."""
    iterator = iter(iterable)
    try:
        previous = next(iterator)
    except StopIteration:
        return
    for item in iterator:
        yield previous, False
        previous = item
    yield previous, True


def _progress(iterable, total: int, enabled: bool):
    """``iterable`` wrapped in a tqdm bar when asked for and tqdm is installed."""
    if not enabled:
        return iterable
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return iterable
    return tqdm(iterable, total=total, desc="PoseModel.predict", unit="chunk")
