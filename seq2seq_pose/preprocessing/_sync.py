"""SyncTopics: put the topics of a recording on the stamps of one reference topic.

Thesis section 3.2.1: the topics have different rates (odometry and the front
scan at 20 Hz, the rear scan at 10 Hz), so every topic is matched to the
stamps of ``scan2``; for each of them the first message at or after it is
kept. :class:`SyncTopics` implements that rule (``method="next"``) and three
others, vectorized: one :func:`numpy.searchsorted` per topic, then one gather
per column into a preallocated block, so a one-hour recording costs about the
size of its output in extra memory.

The module also holds :func:`check_synchronized`, the input check shared by
the transformers that take a synchronized frame.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from numbers import Real
from typing import NamedTuple

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context
from sklearn.utils._param_validation import (
    Interval,
    InvalidParameterError,
    StrOptions,
)
from sklearn.utils.validation import (
    check_is_fitted,
)

from .._angles import angle_difference, wrap_angle
from .._warnings import external_stacklevel
from ..exceptions import DataWarning, RecordingError
from ..recording import (
    QUAT_FIELDS,
    STAMP,
    check_recording,
    column,
    is_laser_frame,
    is_range_field,
    laser_geometry,
)

METHODS = ("next", "previous", "nearest", "linear")

# Fields interpolated as angles (radians) by ``method="linear"``: through the
# shortest arc, so that a turn through +-pi is not read as a full turn back.
ANGLE_FIELDS = ("yaw", "theta", "heading")


class Match(NamedTuple):
    """Messages of one topic matched to each reference stamp.

    ``lo`` and ``hi`` are message indices (equal except for ``"linear"``, where
    they bracket the stamp), ``weight`` the interpolation weight of ``hi``
    (``None`` except for ``"linear"``), ``valid`` whether the row can be kept
    and ``inside`` whether the reference stamp lies within the topic's span.
    """

    lo: np.ndarray
    hi: np.ndarray
    weight: np.ndarray | None
    valid: np.ndarray
    inside: np.ndarray


def match_stamps(
    stamps: np.ndarray,
    reference: np.ndarray,
    method: str,
    tolerance: float | None = None,
) -> Match:
    """Match sorted ``stamps`` to each of the sorted ``reference`` stamps.

    ``"next"``: the first message at or after; ``"previous"``: the last at or
    before; ``"nearest"``: the closest (the earlier on a tie); ``"linear"``: the
    two bracketing messages (the same one twice on an exact hit). With
    ``tolerance``, a match farther than ``tolerance`` seconds (for ``"linear"``:
    either bracketing message) is not valid.

    Examples
    --------
    >>> m = match_stamps(np.array([0.0, 1.0, 2.0]), np.array([0.5, 2.5]), "next")
    >>> m.lo.tolist(), m.valid.tolist()
    ([1, 2], [True, False])
    """
    n = len(stamps)
    after = np.searchsorted(stamps, reference, side="left")
    before = np.searchsorted(stamps, reference, side="right") - 1
    has_after, has_before = after < n, before >= 0
    after, before = np.minimum(after, n - 1), np.maximum(before, 0)
    to_after = stamps[after] - reference
    to_before = reference - stamps[before]
    weight = None
    if method == "next":
        lo = hi = after
        valid, distance = has_after, to_after
    elif method == "previous":
        lo = hi = before
        valid, distance = has_before, to_before
    elif method == "nearest":
        pick_before = has_before & (~has_after | (to_before <= to_after))
        lo = hi = np.where(pick_before, before, after)
        valid = np.ones(len(reference), dtype=bool)
        distance = np.where(pick_before, to_before, to_after)
    elif method == "linear":
        lo, hi = before, after
        valid = has_before & has_after
        span = stamps[after] - stamps[before]
        with np.errstate(invalid="ignore", divide="ignore"):
            weight = np.where(span > 0, to_before / span, 0.0)
        distance = np.maximum(to_before, to_after)
    else:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    if tolerance is not None:
        valid = valid & (np.abs(distance) <= tolerance)
    inside = (reference >= stamps[0]) & (reference <= stamps[-1])
    return Match(lo, hi, weight, valid, inside)


def _summary(names: Sequence[str], limit: int = 6) -> str:
    """``[a, b, c, ... (n in all)]`` for error messages about many columns."""
    names = list(names)
    shown = ", ".join(map(repr, names[:limit]))
    more = "" if len(names) <= limit else f", ... ({len(names)} in all)"
    return f"[{shown}{more}]"


def _is_numpy_numeric(dtype) -> bool:
    return isinstance(dtype, np.dtype) and dtype.kind in "iuf"


def _field_kinds(frame: pd.DataFrame, fields, method: str, exact: bool) -> list:
    """How each field is gathered: ``take`` one message, or interpolate it.

    ``"linear"`` interpolates numeric fields (``lerp``), :data:`ANGLE_FIELDS`
    (``angle``) and complete quaternions (``quat``); laser ranges and
    non-numeric fields take the nearest of the two bracketing messages
    (``nearest``): averaging ranges of two scans would make up geometry.
    """
    if method != "linear" or exact:
        return ["take"] * len(fields)
    has_quat = all(q in fields for q in QUAT_FIELDS)
    kinds = []
    for field in fields:
        dtype = frame[field].dtype
        if is_range_field(str(field)) or not _is_numpy_numeric(dtype):
            kinds.append("nearest")
        elif field in ANGLE_FIELDS:
            kinds.append("angle")
        elif has_quat and field in QUAT_FIELDS:
            kinds.append("quat")
        else:
            kinds.append("lerp")
    return kinds


def _unit(q: np.ndarray) -> np.ndarray:
    """Rows of ``q`` scaled to unit norm; scaled by their largest component
    first, so that no norm under- or overflows (1e-200 and 1e200 work).
    All-zero rows come out NaN."""
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / np.max(np.abs(q), axis=1, keepdims=True)
        return q / np.linalg.norm(q, axis=1, keepdims=True)


def _nlerp(q: np.ndarray, lo, hi, weight) -> np.ndarray:
    """Normalized lerp of quaternion rows, ``hi`` flipped to ``lo``'s hemisphere.

    Both ends are normalized first: ``q`` and ``c q`` are the same rotation,
    and a lerp of unequal norms would lean towards the longer one.
    """
    q0, q1 = _unit(q[lo]), _unit(q[hi])
    sign = np.where(np.sum(q0 * q1, axis=1) < 0, -1.0, 1.0)
    out = q0 + weight[:, None] * (sign[:, None] * q1 - q0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return out / np.linalg.norm(out, axis=1, keepdims=True)


def _check_quaternions(frame, topic: str, q: np.ndarray, used) -> None:
    """A :class:`RecordingError` for all-zero quaternions among the ``used``
    messages: no rotation can be interpolated from them (NaN stays NaN)."""
    zero = np.zeros(len(q), dtype=bool)
    zero[used] = True
    zero &= ~(q != 0).any(axis=1)
    if zero.any():
        stamps = frame[STAMP].to_numpy()[zero][:5].tolist()
        raise RecordingError(
            f"SyncTopics(method='linear'): topic {topic!r} has "
            f"{int(zero.sum())} all-zero quaternion(s) (qx = qy = qz = qw = 0, "
            f"no orientation) among the messages to interpolate, at stamps {stamps}"
        )


def _lerp(v0: np.ndarray, v1, weight: np.ndarray) -> np.ndarray:
    """``v0 + weight (v1 - v0)``: exact where ``v0 == v1``; where the
    difference of finite values overflows (near the float64 range), the
    equivalent ``v0 (1 - weight) + v1 weight``."""
    with np.errstate(over="ignore", invalid="ignore"):
        step = v1 - v0
        out = v0 + weight * step
    over = np.isinf(step) & np.isfinite(v0) & np.isfinite(v1)
    if over.any():
        w = weight[over]
        out[over] = v0[over] * (1.0 - w) + v1[over] * w
    return out


def _gather_topic(frame, topic, fields, kinds, lo, hi, weight) -> list[pd.DataFrame]:
    """The matched rows of ``fields``, as frames of consecutive same-dtype columns.

    ``lo``, ``hi`` and ``weight`` are those of :class:`Match`, for the kept rows.

    Each run of fields that share an output dtype is gathered column by column
    into one ``(n_fields, n_rows)`` block and wrapped without a copy, so the
    output costs its own size and nothing more.
    """
    nearest = lo if weight is None else np.where(weight <= 0.5, lo, hi)
    # A lazy copy (CoW) without attrs, which every column access would deep-copy.
    frame = frame.copy(deep=False)
    frame.attrs = {}
    quat = None
    if "quat" in kinds:
        q = frame[list(QUAT_FIELDS)].to_numpy(np.float64)
        _check_quaternions(frame, topic, q, np.concatenate([lo, hi]))
        quat = _nlerp(q, lo, hi, weight)
    out_dtypes = [
        frame[f].dtype if k in ("take", "nearest") else np.dtype(np.float64)
        for f, k in zip(fields, kinds, strict=True)
    ]
    pieces = []
    start = 0
    while start < len(fields):
        stop = start + 1
        while stop < len(fields) and out_dtypes[stop] == out_dtypes[start]:
            stop += 1
        run = range(start, stop)
        names = [column(topic, fields[j]) for j in run]
        if not isinstance(out_dtypes[start], np.dtype):  # pandas extension dtype
            piece = frame[list(fields[start:stop])].take(nearest).reset_index(drop=True)
            pieces.append(piece.set_axis(names, axis=1))
            start = stop
            continue
        block = np.empty((stop - start, len(lo)), dtype=out_dtypes[start])
        for row, j in enumerate(run):
            kind, values = kinds[j], frame[fields[j]].to_numpy()
            # mode="clip": the indices are in range; "raise" would buffer ``out``
            if kind == "take":
                np.take(values, lo, out=block[row], mode="clip")
            elif kind == "nearest":
                np.take(values, nearest, out=block[row], mode="clip")
            elif kind == "quat":
                block[row] = quat[:, QUAT_FIELDS.index(fields[j])]
            elif kind == "angle":
                a0 = values[lo].astype(np.float64)
                block[row] = wrap_angle(a0 + weight * angle_difference(values[hi], a0))
            else:  # lerp
                block[row] = _lerp(values[lo].astype(np.float64), values[hi], weight)
        pieces.append(pd.DataFrame(block.T, columns=names, copy=False))
        start = stop
    return pieces


class SyncTopics(TransformerMixin, BaseEstimator):
    """Synchronize the topics of a recording on the stamps of a reference topic.

    The output has one row per reference stamp: the column ``stamp`` (the
    reference stamp) then ``"{topic}.{field}"`` for every field of every
    selected topic, the reference included, in the order of the recording.
    The input is a recording (``dict`` of topic name -> frame), not an array,
    so this is the first step, before any pipeline.

    Rows that cannot be matched are dropped, never filled: a reference stamp
    with no message after it (``"next"``), before it (``"previous"``) or on
    either side (``"linear"``), or whose match is farther than ``tolerance``.
    Drops at the edges, where the reference stamp is outside a topic's time
    span, are expected (topics start and stop at slightly different times);
    drops inside a topic's span (a gap longer than ``tolerance``) also raise a
    :class:`~seq2seq_pose.DataWarning`. The counts are in
    ``out.attrs["sync"]``.

    Parameters
    ----------
    reference : str, default="scan2"
        Topic whose stamps define the rows (the slowest topic, the rear laser
        at 10 Hz, in the thesis).
    method : {"next", "previous", "nearest", "linear"}, default="next"
        How a topic is matched to a reference stamp ``t``:

        - ``"next"``: the first message at or after ``t`` (thesis 3.2.1);
        - ``"previous"``: the last message at or before ``t``; causal, so the
          one to use online;
        - ``"nearest"``: the closest message (the earlier one on a tie);
        - ``"linear"``: interpolated between the messages just before and just
          after ``t`` (the message itself on an exact hit). Numeric fields are
          interpolated linearly and come out as float64 (encoder ticks
          included); the angle fields ``yaw``, ``theta``, ``heading``
          (radians) along the shortest arc, wrapped to (-pi, pi], so never
          through a turn across +-pi; the quaternion ``qx, qy, qz, qw`` by
          normalized lerp of the two normalized quaternions, after flipping
          the later one into the hemisphere of the earlier (an all-zero
          quaternion is an error). Laser ranges and non-numeric fields take
          the nearest of the two messages: averaging two scans would make up
          geometry.

    topics : list of str, default=None
        Topics to keep; ``None`` keeps all. The reference is always kept.
    tolerance : float, default=None
        Maximal distance in seconds between a reference stamp and a matched
        message (for ``"linear"``: each of the two); rows beyond it are
        dropped. ``None``: no limit.

    Attributes
    ----------
    topics_ : tuple of str
        Selected topics, in output order.
    fields_ : dict of str to tuple of str
        Fields of each selected topic, as seen in ``fit``.
    laser_topics_ : tuple of str
        Selected topics holding laser ranges.
    columns_ : ndarray of str
        Output columns, as :meth:`get_feature_names_out` returns them.

    See Also
    --------
    LidarDecimator : Keep every k-th beam of the synchronized laser columns.
    QuatToYaw : Replace the odometry quaternion by a yaw angle.

    Notes
    -----
    The output ``attrs`` hold ``"sync"``: ``{"method", "reference",
    "tolerance", "n_reference", "n_kept", "dropped": {topic: rows},
    "dropped_inside": {topic: rows}}`` (rows a topic could not match, all of
    them and those inside its span; a row may be counted by several topics),
    and ``"laser"``: ``{topic: {angle_min, angle_increment, range_min,
    range_max}}``, the geometry of each laser topic (read by
    :class:`LidarDecimator`). Stamps are checked first: non-finite stamps are
    an error, out-of-order or duplicated ones are sorted or dropped with a
    :class:`~seq2seq_pose.DataWarning`.

    Examples
    --------
    >>> import pandas as pd
    >>> from seq2seq_pose import SyncTopics
    >>> recording = {
    ...     "scan2": pd.DataFrame({"stamp": [0.10, 0.20], "range_0000": [1.0, 1.1]}),
    ...     "odom": pd.DataFrame({"stamp": [0.05, 0.12, 0.17, 0.26],
    ...                           "x": [0.0, 0.1, 0.2, 0.3]}),
    ... }
    >>> SyncTopics().fit_transform(recording)
       stamp  scan2.range_0000  odom.x
    0    0.1               1.0     0.1
    1    0.2               1.1     0.3
    >>> SyncTopics(method="linear").fit_transform(recording)["odom.x"].round(3).tolist()
    [0.071, 0.233]
    """

    _parameter_constraints = {
        "reference": [str],
        "method": [StrOptions(set(METHODS))],
        "topics": [list, tuple, None],
        "tolerance": [Interval(Real, 0, None, closed="left"), None],
    }

    def __init__(self, reference="scan2", method="next", topics=None, tolerance=None):
        self.reference = reference
        self.method = method
        self.topics = topics
        self.tolerance = tolerance

    def _required(self) -> list[str]:
        if self.topics is None:
            return [self.reference]
        bad = [t for t in self.topics if not isinstance(t, str)]
        if bad:
            raise InvalidParameterError(
                f"The 'topics' parameter of SyncTopics must be a list of topic "
                f"names (str); got {bad!r}"
            )
        return list(dict.fromkeys([self.reference, *self.topics]))

    def _check(self, recording) -> dict[str, pd.DataFrame]:
        """The checked frames of the selected topics, in recording order."""
        required = self._required()
        if not isinstance(recording, Mapping) or any(
            t not in recording for t in required
        ):
            check_recording(recording, require=required)  # raises the standard error
        selected = {
            t: f for t, f in recording.items() if self.topics is None or t in required
        }
        return check_recording(selected, require=required)

    def _learn(self, recording: dict[str, pd.DataFrame]) -> None:
        self.topics_ = tuple(recording)
        self.fields_ = {
            t: tuple(str(c) for c in f.columns if c != STAMP)
            for t, f in recording.items()
        }
        self.laser_topics_ = tuple(t for t, f in recording.items() if is_laser_frame(f))
        self.columns_ = np.asarray(
            [STAMP, *(column(t, f) for t in self.topics_ for f in self.fields_[t])],
            dtype=object,
        )

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn the topics and fields of the recording ``X``.

        Parameters
        ----------
        X : dict of str to pandas.DataFrame
            The recording: topic name -> frame with a ``stamp`` column.
        y : None
            Ignored.

        Returns
        -------
        self : SyncTopics
        """
        self._learn(self._check(X))
        return self

    @_fit_context(prefer_skip_nested_validation=True)
    def fit_transform(self, X, y=None):
        """Fit to the recording ``X`` and synchronize it (checked only once).

        Parameters
        ----------
        X : dict of str to pandas.DataFrame
            The recording.
        y : None
            Ignored.

        Returns
        -------
        frame : pandas.DataFrame
            The synchronized frame.
        """
        recording = self._check(X)
        self._learn(recording)
        return self._synchronize(recording)

    def transform(self, X):
        """Synchronize the recording ``X`` on the stamps of ``reference``.

        Parameters
        ----------
        X : dict of str to pandas.DataFrame
            A recording with the topics and fields seen in ``fit``.

        Returns
        -------
        frame : pandas.DataFrame
            One row per kept reference stamp; columns :attr:`columns_`.

        Raises
        ------
        RecordingError
            A topic missing, a bad stamp, other fields than in ``fit``, or no
            reference stamp that every topic can match.
        """
        check_is_fitted(self)
        recording = self._check(X)
        self._check_same_columns(X, recording)
        return self._synchronize(recording)

    def _check_same_columns(self, X, recording) -> None:
        lost = [t for t in self.fields_ if t not in recording]
        if lost:
            raise RecordingError(
                f"SyncTopics: the recording has no topic(s) {lost} seen in fit "
                f"(topics present: {list(recording)}); pass topics= in fit to "
                "choose the topics"
            )
        problems = []
        extra = [t for t in X if self.topics is None and t not in self.fields_]
        if extra:
            problems.append(
                f"topic(s) {extra} not seen in fit (pass topics= to choose)"
            )
        for topic, fields in self.fields_.items():
            now = [str(c) for c in recording[topic].columns if c != STAMP]
            missing = [f for f in fields if f not in now]
            unexpected = [f for f in now if f not in fields]
            if missing or unexpected:
                problems.append(
                    f"topic {topic!r}: missing {_summary(missing)}, "
                    f"unexpected {_summary(unexpected)}"
                )
            elif now != list(fields):
                problems.append(f"topic {topic!r}: fields in a different order")
        if problems:
            raise RecordingError(
                "SyncTopics: the recording has other columns than in fit: "
                + "; ".join(problems)
            )

    def _synchronize(self, recording: dict[str, pd.DataFrame]) -> pd.DataFrame:
        reference = recording[self.reference][STAMP].to_numpy()
        matches = {
            t: match_stamps(
                recording[t][STAMP].to_numpy(), reference, self.method, self.tolerance
            )
            for t in self.topics_
            if t != self.reference
        }
        keep = np.ones(len(reference), dtype=bool)
        for match in matches.values():
            keep &= match.valid
        kept = np.flatnonzero(keep)
        dropped = {t: int(np.count_nonzero(~m.valid)) for t, m in matches.items()}
        inside = {
            t: int(np.count_nonzero(~m.valid & m.inside)) for t, m in matches.items()
        }
        if len(kept) == 0:
            raise self._no_match_error(recording, dropped)
        pieces = [pd.DataFrame({STAMP: reference[kept]}, copy=False)]
        for topic in self.topics_:
            frame = recording[topic]
            fields = [c for c in frame.columns if c != STAMP]
            if topic == self.reference:  # its own rows, as they are
                rows = (kept, kept, None)
            else:
                m = matches[topic]
                rows = (
                    m.lo[kept],
                    m.hi[kept],
                    None if m.weight is None else m.weight[kept],
                )
            kinds = _field_kinds(frame, fields, self.method, topic == self.reference)
            pieces.extend(_gather_topic(frame, topic, fields, kinds, *rows))
        out = pd.concat(pieces, axis=1) if len(pieces) > 1 else pieces[0]
        out.columns = self.columns_
        self._warn_inside(inside, len(reference))
        out.attrs = {
            "sync": {
                "method": self.method,
                "reference": self.reference,
                "tolerance": self.tolerance,
                "n_reference": len(reference),
                "n_kept": len(kept),
                "dropped": dropped,
                "dropped_inside": inside,
            },
            "laser": {t: laser_geometry(recording[t], t) for t in self.laser_topics_},
        }
        return out

    def _no_match_error(self, recording, dropped: dict[str, int]) -> RecordingError:
        spans = {
            t: (float(f[STAMP].iloc[0]), float(f[STAMP].iloc[-1]))
            for t, f in recording.items()
        }
        return RecordingError(
            f"SyncTopics: no stamp of the reference topic {self.reference!r} "
            f"could be matched with method={self.method!r}, "
            f"tolerance={self.tolerance!r}; rows each topic could not match: "
            f"{dropped}; topic time spans (s): {spans}"
        )

    def _warn_inside(self, inside: dict[str, int], n_reference: int) -> None:
        gaps = {t: n for t, n in inside.items() if n}
        if gaps:
            warnings.warn(
                f"SyncTopics: dropped reference rows inside the time span of "
                f"topic(s) {gaps} (of {n_reference} rows): their messages are more "
                f"than tolerance={self.tolerance} s away (gaps in the recording)",
                DataWarning,
                stacklevel=external_stacklevel(),
            )

    def get_feature_names_out(self, input_features=None):
        """The output columns: ``stamp`` then ``"{topic}.{field}"``.

        Parameters
        ----------
        input_features : None
            Ignored (a recording has no input feature names).

        Returns
        -------
        names : ndarray of str
        """
        check_is_fitted(self)
        return self.columns_.copy()

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.input_tags.dict = True
        tags.input_tags.allow_nan = True
        return tags
