"""LidarDecimator: keep every k-th beam of the laser topics of a synchronized frame.

Thesis section 3.2.1: "only every 5 laser data points" of the front scan and
every 10 of the rear scan enter the network (689 -> 138 and 513 -> 52
beams). The decimator also owns the invalid readings (no return, dropouts),
which the networks must never see as NaN or inf.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from numbers import Integral, Real
from types import MappingProxyType

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, _fit_context
from sklearn.utils._param_validation import InvalidParameterError, StrOptions
from sklearn.utils.validation import _check_feature_names_in, check_is_fitted

from ..base import FrameTransformerMixin, RowHookMixin, check_synchronized
from ..exceptions import RecordingError
from ..recording import is_range_field, laser_topics, split_column, topic_columns

FILLS = ("range_max", "range_min", "nan")


def beam_columns(columns, topic: str) -> list[str]:
    """The ``range_*`` columns of ``topic`` in a synchronized frame, in order."""
    return [
        c for c in topic_columns(columns, topic) if is_range_field(split_column(c)[1])
    ]


def invalid_ranges(values: np.ndarray, range_min: float, range_max: float):
    """Mask of readings that are NaN, +-inf, 0 or outside [range_min, range_max].

    ``range_max=inf`` means no upper limit; an inf reading stays invalid.

    Examples
    --------
    >>> invalid_ranges(np.array([0.0, 0.5, np.nan, np.inf, 70.0]), 0.02, 60.0).tolist()
    [True, False, True, True, True]
    >>> invalid_ranges(np.array([70.0, np.inf]), 0.02, np.inf).tolist()
    [False, True]
    """
    range_max = min(range_max, np.finfo(np.float64).max)  # inf > it: invalid
    with np.errstate(invalid="ignore"):
        return ~(values >= range_min) | (values > range_max) | (values == 0)


def _readings(values: pd.Series, name: str) -> np.ndarray:
    """The readings of one beam column as a numeric array (no copy when it
    is one already), or a :class:`RecordingError` naming the column."""
    dtype = values.dtype
    kind = getattr(dtype, "kind", "O")
    if kind in "iuf":
        if isinstance(dtype, np.dtype):
            return values.to_numpy()
        return values.to_numpy(np.float64, na_value=np.nan)  # nullable Float64 ...
    example = ""
    if kind not in "bcmM":  # objects or text: numbers stored as such are fine
        numeric = pd.to_numeric(values, errors="coerce")
        bad = (numeric.isna() & values.notna()).to_numpy()
        if not bad.any() and numeric.dtype.kind in "iuf":
            return numeric.to_numpy(np.float64)
        example = f" (first: {values[bad].iloc[0]!r})" if bad.any() else ""
    raise RecordingError(
        f"LidarDecimator: column {name!r} holds {dtype} values{example}; laser "
        "ranges must be numbers (NaN or inf for no reading)"
    )


@lru_cache(maxsize=16)  # a stream transforms rows of the same columns
def _output_runs(names: tuple[str, ...], first: tuple) -> tuple:
    """The output in order: ``(None, slice)`` for a run of passed-through
    columns, ``(topic, None)`` where the kept beams of a topic go.

    ``first`` pairs each laser topic with its first kept beam column.
    """
    owner = {b: t for t, _ in first for b in beam_columns(names, t)}
    firsts = dict(first)
    runs, start = [], 0
    for i, name in enumerate(names):
        topic = owner.get(name)
        if topic is None:
            continue
        if start < i:
            runs.append((None, slice(start, i)))
        start = i + 1
        if name == firsts[topic]:
            runs.append((topic, None))
    if start < len(names):
        runs.append((None, slice(start, len(names))))
    return tuple(runs)


def _same_columns(X: pd.DataFrame, estimator) -> bool:
    """Whether ``X`` has exactly the columns ``estimator`` saw in ``fit``."""
    names = getattr(estimator, "feature_names_in_", None)
    return (
        names is not None
        and len(X.columns) == len(names)
        and bool((X.columns.astype(str) == names).all())
    )


THESIS_STEPS = MappingProxyType({"scan": 5, "scan2": 10})
"""The beams the thesis keeps: every 5th of the front laser, every 10th of the rear."""


class LidarDecimator(RowHookMixin, FrameTransformerMixin, BaseEstimator):
    """Keep every k-th beam of each laser topic; replace invalid readings.

    Beams ``0, k, 2k, ...`` of the ``range_*`` columns of each topic in
    ``steps`` are kept (in column order); every other column passes through,
    in its place. Invalid readings of the kept beams (NaN, +-inf, 0, and
    values outside ``[range_min, range_max]``) are replaced by ``fill``.
    Laser topics not in ``steps`` pass through untouched (give them step 1 to
    keep all beams and replace their invalid readings).

    Parameters
    ----------
    steps : dict of str to int or None, default=None
        Laser topic -> keep every ``step``-th beam (``step >= 1``). None is
        the thesis steps ``THESIS_STEPS``, ``{"scan": 5, "scan2": 10}``: 689 ->
        138 front beams, 513 -> 52 rear beams. With an empty dict, any 2D
        array passes through unchanged.
    fill : {"range_max", "range_min", "nan"} or float, default="range_max"
        Replacement of invalid readings: ``range_max`` reads as "no return"
        (the usual meaning of a dropout), ``range_min`` as "blocked", ``"nan"``
        keeps them visible, a float is used as is.
    range_limits : dict of str to (float, float), default=None
        Topic -> ``(range_min, range_max)`` in metres, ``0 <= range_min <
        range_max``. Topics not given here use ``X.attrs["laser"][topic]``,
        which :class:`SyncTopics` fills from the laser frames' ``attrs``.
        ``range_max`` may be ``inf`` (no upper limit) except with
        ``fill="range_max"``, which writes it into the frame: an error then,
        never an inf reading.

    Attributes
    ----------
    feature_names_in_ : ndarray of str
        Columns seen in ``fit`` (DataFrame input).
    n_features_in_ : int
        Number of columns seen in ``fit``.
    n_beams_ : dict of str to int
        Number of beams of each topic in ``steps``, as seen in ``fit``.
    range_limits_ : dict of str to (float, float)
        ``(range_min, range_max)`` used for each topic in ``steps``.
    beams_ : dict of str to ndarray of str
        The kept beam columns of each topic in ``steps``.
    columns_ : ndarray of str
        Output columns (DataFrame input), as :meth:`get_feature_names_out`.

    See Also
    --------
    SyncTopics : Produces the synchronized frame and its laser geometry.

    Notes
    -----
    The output ``attrs`` are those of ``X``, with the ``angle_increment`` of
    each decimated topic in ``attrs["laser"]`` multiplied by its step (the
    geometry of the kept beams) and ``attrs["lidar"] = {"steps", "fill",
    "n_replaced": {topic: n}, "n_readings": {topic: n}}``. Invalid readings
    are normal (no return beyond the range, dropouts), so they are counted,
    not warned about.

    Examples
    --------
    >>> import pandas as pd
    >>> X = pd.DataFrame({"stamp": [0.0, 0.1], "odom.x": [1.0, 1.1],
    ...                   **{f"scan.range_{i:04d}": [1.0 + i, 0.0] for i in range(4)}})
    >>> dec = LidarDecimator(steps={"scan": 2}, range_limits={"scan": (0.1, 3.5)})
    >>> dec.fit_transform(X)
       stamp  odom.x  scan.range_0000  scan.range_0002
    0    0.0     1.0              1.0              3.0
    1    0.1     1.1              3.5              3.5
    >>> dec.transform(X).attrs["lidar"]["n_replaced"]
    {'scan': 2}
    """

    _parameter_constraints = {
        "steps": [dict, None],
        "fill": [StrOptions(set(FILLS)), Real],
        "range_limits": [dict, None],
    }

    def __init__(self, steps=None, fill="range_max", range_limits=None):
        self.steps = steps
        self.fill = fill
        self.range_limits = range_limits

    def _steps(self) -> dict:
        """``steps``, None resolved to the thesis steps (a new dict)."""
        return dict(THESIS_STEPS) if self.steps is None else self.steps

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn the beams to keep and the range limits of each laser topic.

        Parameters
        ----------
        X : pandas.DataFrame
            A synchronized frame (any 2D array when ``steps`` is empty).
        y : None
            Ignored.

        Returns
        -------
        self : LidarDecimator
        """
        self._check_steps()
        X = check_synchronized(self, X, reset=True, active=bool(self._steps()))
        self.n_beams_, self.range_limits_, self.beams_ = {}, {}, {}
        if not isinstance(X, pd.DataFrame):
            self.columns_ = _check_feature_names_in(self, None)
            return self
        names = [str(c) for c in X.columns]
        present = laser_topics(names)
        unknown = [
            t for t in [*self._steps(), *(self.range_limits or {})] if t not in present
        ]
        if unknown:
            raise RecordingError(
                f"LidarDecimator: no laser columns for topic(s) {unknown} "
                f"(steps / range_limits); laser topics present: {present}"
            )
        for topic, step in self._steps().items():
            beams = beam_columns(names, topic)
            self.n_beams_[topic] = len(beams)
            self.beams_[topic] = np.asarray(beams[::step], dtype=object)
            self.range_limits_[topic] = self._limits(X, topic)
            self._fill_value(topic)  # a fill that cannot be written fails here
        kept = {b for beams in self.beams_.values() for b in beams}
        dropped = {
            b for t in self._steps() for b in beam_columns(names, t) if b not in kept
        }
        self.columns_ = np.asarray([n for n in names if n not in dropped], dtype=object)
        return self

    def _check_steps(self) -> None:
        for topic, step in self._steps().items():
            if not isinstance(step, Integral) or isinstance(step, bool) or step < 1:
                raise InvalidParameterError(
                    f"The 'steps' parameter of LidarDecimator must map laser topics "
                    f"to integers >= 1; got {step!r} for topic {topic!r}"
                )

    def _limits(self, X: pd.DataFrame, topic: str) -> tuple[float, float]:
        if self.range_limits is not None and topic in self.range_limits:
            limits, source = self.range_limits[topic], f"range_limits[{topic!r}]"
        else:
            laser = X.attrs.get("laser", {})
            geometry = laser.get(topic, {}) if isinstance(laser, Mapping) else laser
            if not isinstance(geometry, Mapping):
                problem = f"is malformed (a {type(geometry).__name__}, not a dict)"
            elif not {"range_min", "range_max"} <= set(geometry):
                problem = "lacks range_min/range_max"
            else:
                problem = None
            if problem:
                where = "X.attrs['laser']"
                where += f"[{topic!r}]" if isinstance(laser, Mapping) else ""
                raise RecordingError(
                    f"LidarDecimator: no range limits for laser topic {topic!r}: "
                    f"{where} (set by SyncTopics from the laser frame's attrs) "
                    f"{problem}; pass "
                    f"range_limits={{{topic!r}: (range_min, range_max)}}"
                )
            limits = (geometry["range_min"], geometry["range_max"])
            source = f"X.attrs['laser'][{topic!r}]"
        try:
            lo, hi = (float(v) for v in limits)
        except (TypeError, ValueError):
            raise RecordingError(
                f"LidarDecimator: {source} must be (range_min, range_max); "
                f"got {limits!r}"
            ) from None
        if not (0 <= lo < hi):
            raise RecordingError(
                f"LidarDecimator: {source} must satisfy 0 <= range_min < range_max; "
                f"got {(lo, hi)}"
            )
        return lo, hi

    def _fill_value(self, topic: str) -> float:
        lo, hi = self.range_limits_[topic]
        if self.fill == "range_max" and not np.isfinite(hi):
            raise RecordingError(
                f"LidarDecimator: range_max of laser topic {topic!r} is {hi}, so "
                "fill='range_max' would write it for every invalid reading; pass "
                f"range_limits={{{topic!r}: (range_min, range_max)}} with the "
                "sensor's finite maximum, or another fill"
            )
        return {"range_max": hi, "range_min": lo, "nan": np.nan}.get(
            self.fill, self.fill
        )

    def _row_hook(self, names):
        """The row hook of :meth:`row_transform`."""
        position = {str(n): i for i, n in enumerate(names)}
        out = [str(n) for n in self.columns_]
        if any(n not in position for n in out):
            return None
        index = np.asarray([position[n] for n in out])
        beams = []
        for topic in self._steps():
            kept = {str(b) for b in self.beams_[topic]}
            where = np.asarray([i for i, n in enumerate(out) if n in kept])
            lo, hi = self.range_limits_[topic]
            beams.append((where, lo, hi, self._fill_value(topic)))

        def row(values):
            values = values[index]  # a new array: the caller's stays
            for where, lo, hi, fill in beams:
                readings = values[where]
                readings[invalid_ranges(readings, lo, hi)] = fill
                values[where] = readings
            return values

        return row, out

    def transform(self, X):
        """Keep every k-th beam and replace invalid readings.

        Parameters
        ----------
        X : pandas.DataFrame
            A synchronized frame with the columns seen in ``fit``.

        Returns
        -------
        frame : pandas.DataFrame
            Columns :attr:`columns_`, the index of ``X``.

        Raises
        ------
        RecordingError
            ``X`` is not a DataFrame (with ``steps``), a laser topic has another
            number of beams than in ``fit``, or other columns.
        """
        check_is_fitted(self)
        # The usual case, a frame with the columns of fit (one row at a time
        # when streaming): their beam counts and layout are those of fit.
        same = isinstance(X, pd.DataFrame) and _same_columns(X, self)
        if isinstance(X, pd.DataFrame) and not same:
            self._check_beam_counts(X)
        X = check_synchronized(self, X, reset=False, active=bool(self._steps()))
        if not isinstance(X, pd.DataFrame):
            return X
        n_replaced, n_readings = {}, {}
        if not self._steps():
            out = X.copy(deep=False)  # nothing to do: a lazy copy (CoW)
        else:
            plain = X.copy(deep=False)  # lazy (CoW); no attrs to copy per column
            plain.attrs = {}
            pieces = []
            for topic, run in self._runs(tuple(str(c) for c in X.columns)):
                if topic is None:  # passed through; copied so X can be freed
                    pieces.append(plain.iloc[:, run].copy())
                    continue
                block, n_replaced[topic] = self._clean(plain, topic)
                n_readings[topic] = block.size
                beams = list(self.beams_[topic])
                pieces.append(pd.DataFrame(block.T, X.index, beams, copy=False))
            out = pd.concat(pieces, axis=1)
            if list(out.columns) != list(self.columns_):  # beams not contiguous
                out = out[list(self.columns_)]
        out.attrs = self._attrs(X.attrs, n_replaced, n_readings)
        return out

    def _runs(self, names: tuple[str, ...]):
        """See :func:`_output_runs`."""
        first = tuple((t, str(self.beams_[t][0])) for t in self._steps())
        return _output_runs(names, first)

    def _clean(self, X: pd.DataFrame, topic: str) -> tuple[np.ndarray, int]:
        """The kept beams of ``topic`` as a ``(n_beams, n_rows)`` block with
        invalid readings replaced, and how many were replaced."""
        names = list(self.beams_[topic])
        columns = X[names]
        dtypes = set(columns.dtypes)
        if (
            len(dtypes) == 1
            and isinstance(d := dtypes.pop(), np.dtype)
            and d.kind in "iuf"
        ):
            # one plain numeric dtype (every frame SyncTopics makes): one copy
            dtype = np.result_type(d, np.float32)
            # a fresh (n_rows, n_beams) array in pandas' column-major layout:
            # its transpose is the C-ordered block, no further copy
            block = columns.to_numpy(dtype, copy=True).T
        else:  # mixed or odd dtypes: column by column, naming a bad one
            beams = [_readings(X[b], b) for b in names]
            dtype = np.result_type(*(b.dtype for b in beams), np.float32)
            block = np.empty((len(beams), len(X)), dtype=dtype)
            for row, values in zip(block, beams, strict=True):
                row[...] = values
        bad = invalid_ranges(block, *self.range_limits_[topic])
        block[bad] = self._fill_value(topic)
        return block, int(np.count_nonzero(bad))

    def _check_beam_counts(self, X: pd.DataFrame) -> None:
        names = [str(c) for c in X.columns]
        for topic, n_fit in self.n_beams_.items():
            n = len(beam_columns(names, topic))
            if n != n_fit:
                raise RecordingError(
                    f"LidarDecimator: laser topic {topic!r} has {n} beams, but "
                    f"{n_fit} in fit (laser topics present: {laser_topics(names)})"
                )

    def _attrs(self, attrs: dict, n_replaced: dict, n_readings: dict) -> dict:
        attrs = dict(attrs)
        laser = attrs.get("laser", {})
        if isinstance(laser, Mapping):  # anything else is no geometry: kept as is
            laser = {
                t: dict(g) if isinstance(g, Mapping) else g for t, g in laser.items()
            }
            for topic, step in self._steps().items():
                geometry = laser.get(topic)
                if isinstance(geometry, dict) and isinstance(
                    geometry.get("angle_increment"), Real
                ):
                    geometry["angle_increment"] *= step
            attrs["laser"] = laser
        attrs["lidar"] = {
            "steps": dict(self._steps()),
            "fill": self.fill,
            "n_replaced": n_replaced,
            "n_readings": n_readings,
        }
        return attrs
