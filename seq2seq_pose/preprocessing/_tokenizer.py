"""CmTokenizer: real values to integer words to token ids (thesis section 3.3.2.A).

The thesis turns the position problem into translation: every value is a
*word*, ``round(value * 100)`` clipped to ±999 (centimetres for metres), and
one dictionary of the unique words of the training data, plus the ``START_``
and ``_END`` markers of the targets, gives the token ids the embedding layers
read.

Reserved ids (fixed, the same for every fitted tokenizer):

======== ===== ==========================================================
constant  id    word
======== ===== ==========================================================
PAD_ID    0     ``"<PAD>"``: padding, never produced by ``transform``
UNK_ID    1     ``"<UNK>"``: a word not seen in ``fit``
START_ID  2     ``"START_"``: first token of a target sequence
END_ID    3     ``"_END"``: last token of a target sequence
======== ===== ==========================================================

Numeric words follow, from id 4 on, sorted by value.
"""

from __future__ import annotations

import warnings
from fnmatch import fnmatchcase
from numbers import Integral, Real

import numpy as np
from sklearn.base import (
    BaseEstimator,
    OneToOneFeatureMixin,
    TransformerMixin,
    _fit_context,
)
from sklearn.utils._param_validation import (
    Interval,
    InvalidParameterError,
    StrOptions,
)
from sklearn.utils.validation import check_is_fitted, validate_data

from .._warnings import external_stacklevel
from ..base import RowHookMixin
from ..exceptions import DataWarning, RecordingError

PAD_ID = 0
UNK_ID = 1
START_ID = 2
END_ID = 3
PAD = "<PAD>"
UNK = "<UNK>"
START = "START_"
END = "_END"
SPECIAL_WORDS = (PAD, UNK, START, END)
N_SPECIAL = len(SPECIAL_WORDS)

# Named scales. "thesis" saturates yaw in degrees at ±9.99° and stamps at
# ±9.99 s (clip 999 at scale 100), as the thesis did; "cm-deg" keeps
# centimetres for lengths but whole degrees for yaw and whole seconds for
# stamps, so neither saturates (up to ±999 s).
SCALE_PRESETS = {
    "thesis": {"*": 100.0},
    "cm-deg": {"*": 100.0, "*yaw": 1.0, "stamp": 1.0},
}

# Beyond 2**53 float64 no longer holds every integer: words would collide.
_MAX_WORD = 2.0**53


def add_start_end(ids) -> np.ndarray:
    """Frame every row of token ids as ``[START_ID, *row, END_ID]``.

    Parameters
    ----------
    ids : array-like of int of shape (n_samples, n_tokens)
        Token ids, e.g. ``CmTokenizer().fit_transform(y)``.

    Returns
    -------
    framed : ndarray of int64 of shape (n_samples, n_tokens + 2)

    Examples
    --------
    >>> add_start_end([[7, 9]])
    array([[2, 7, 9, 3]])
    """
    ids = _as_ids(ids)
    n = ids.shape[0]
    start = np.full((n, 1), START_ID, dtype=np.int64)
    end = np.full((n, 1), END_ID, dtype=np.int64)
    return np.hstack([start, ids, end])


def strip_start_end(ids) -> np.ndarray:
    """Undo :func:`add_start_end`: drop the first and last column of every row.

    Parameters
    ----------
    ids : array-like of int of shape (n_samples, n_tokens + 2)
        Rows that begin with ``START_ID`` and end with ``END_ID``.

    Returns
    -------
    ids : ndarray of int64 of shape (n_samples, n_tokens)

    Raises
    ------
    ValueError
        A row does not begin with ``START_ID`` or end with ``END_ID``; the
        message counts them. Decoded predictions without markers need no
        stripping.

    Examples
    --------
    >>> strip_start_end([[2, 7, 9, 3]])
    array([[7, 9]])
    """
    ids = _as_ids(ids)
    if ids.shape[1] < 2:
        raise ValueError(
            f"strip_start_end: rows need at least 2 tokens, got shape {ids.shape}"
        )
    bad = (ids[:, 0] != START_ID) | (ids[:, -1] != END_ID)
    if bad.any():
        raise ValueError(
            f"strip_start_end: {int(bad.sum())} of {len(ids)} row(s) do not begin "
            f"with START_ID={START_ID} and end with END_ID={END_ID} "
            f"(first: row {int(np.flatnonzero(bad)[0])})"
        )
    return ids[:, 1:-1].copy()


def _as_ids(ids) -> np.ndarray:
    """2D int64 array of token ids; integral floats accepted, others refused."""
    arr = np.asarray(ids)
    if arr.ndim != 2:
        raise ValueError(f"token ids must be 2D (n_samples, n_tokens), got {arr.shape}")
    if arr.dtype.kind in "iu":
        return arr.astype(np.int64, copy=False)
    finite = arr.dtype.kind == "f" and np.all(np.isfinite(arr))
    if finite and np.all(arr == np.rint(arr)):
        return arr.astype(np.int64)
    raise ValueError(f"token ids must be integers, got dtype {arr.dtype}")


def _per_column(value, names, param: str) -> list:
    """Resolve a scalar or a ``{name or fnmatch pattern: value}`` dict per column.

    An exact column name wins; otherwise the *last* matching pattern, so
    general patterns (``"*"``) go first and exceptions after them.
    """
    if not isinstance(value, dict):
        return [value] * len(names)
    resolved, unmatched = [], []
    for name in names:
        if name in value:
            resolved.append(value[name])
            continue
        hits = [v for pattern, v in value.items() if fnmatchcase(name, str(pattern))]
        if not hits:
            unmatched.append(name)
        resolved.append(hits[-1] if hits else None)
    if unmatched:
        raise InvalidParameterError(
            f"The {param!r} parameter of CmTokenizer has no entry for column(s) "
            f"{unmatched[:5]}{' ...' if len(unmatched) > 5 else ''}; add a '*' "
            "entry for a default"
        )
    return resolved


def _check_finite(X: np.ndarray, names) -> None:
    bad = ~np.isfinite(X)
    if bad.any():
        counts = bad.sum(axis=0)
        cols = {names[j]: int(counts[j]) for j in np.flatnonzero(counts)[:5]}
        raise RecordingError(
            f"CmTokenizer: non-finite values (NaN or inf) in column(s) {cols}; "
            "replace them first (e.g. invalid laser ranges by range_max)"
        )


class CmTokenizer(RowHookMixin, OneToOneFeatureMixin, TransformerMixin, BaseEstimator):
    """Turn real values into integer token ids, the words of thesis section 3.3.2.A.

    Each value becomes the word ``round(value * scale)`` (half to even),
    clipped to ``[-clip, clip]``: with the defaults, metres become whole
    centimetres within ±9.99 m. ``fit`` builds *one* vocabulary over all
    columns, as the thesis did; ``transform`` returns the word ids, and
    ``inverse_transform`` turns ids back into values (``word / scale``).

    Parameters
    ----------
    scale : float, dict or {"thesis", "cm-deg"}, default=100
        Multiplier applied before rounding. A dict maps column names or
        :mod:`fnmatch` patterns to multipliers (an exact name wins, otherwise
        the last matching pattern, so put ``"*"`` first); every column must be
        matched. Arrays without column names are matched as ``x0, x1, ...``.
        ``"thesis"`` (the same as 100) reproduces the thesis, which saturates
        the yaw in degrees at ±9.99° and the stamp at ±9.99 s; ``"cm-deg"`` is
        ``{"*": 100, "*yaw": 1, "stamp": 1}``: centimetres, whole degrees and
        whole seconds, so only ranges beyond 9.99 m and stamps beyond 999 s
        saturate (yaw columns must then be in degrees, as
        :class:`~seq2seq_pose.QuatToYaw` writes them by default).
    clip : int, dict or None, default=999
        Largest absolute word; larger ones are clipped, counted in
        ``n_clipped_`` and reported by a :class:`~seq2seq_pose.DataWarning`.
        A dict is resolved per column like ``scale``; ``None`` does not clip.

    Attributes
    ----------
    vocabulary_ : dict
        Word -> token id. Words are the strings ``"<PAD>"``, ``"<UNK>"``,
        ``"START_"``, ``"_END"`` (ids 0-3, see ``PAD_ID`` ... ``END_ID``) and
        the Python ints seen in ``fit``, with ids from 4 on in increasing
        order of value.
    words_ : ndarray of object of shape (n_words,)
        Token id -> word; ``len(words_)`` is the vocabulary size.
    scales_ : ndarray of float64 of shape (n_features_in_,)
        The multiplier of each column.
    clips_ : ndarray of float64 of shape (n_features_in_,)
        The clip of each column (``inf`` for none).
    n_clipped_ : ndarray of int64 of shape (n_features_in_,)
        Values clipped in each column during ``fit``.
    n_features_in_ : int
        Number of columns seen in ``fit``.
    feature_names_in_ : ndarray of str
        Column names seen in ``fit``, when ``X`` had them.

    Notes
    -----
    ``transform`` maps words not seen in ``fit`` to ``UNK_ID`` and warns with
    their count; ``inverse_transform`` turns ``UNK_ID`` and the other reserved
    ids into NaN. Values round-trip within ``0.5 / scale`` unless clipped.
    NaN or inf input is an error naming the columns. The output is integer
    ids, so the transformer does not preserve float dtypes. Use
    :func:`add_start_end` and :func:`strip_start_end` to frame target rows.

    Examples
    --------
    >>> import numpy as np
    >>> tok = CmTokenizer().fit([[0.12, -1.5], [0.3, 0.12]])
    >>> tok.words_.tolist()
    ['<PAD>', '<UNK>', 'START_', '_END', -150, 12, 30]
    >>> tok.transform([[0.3, 0.123], [7.0, -1.5]])  # 700 cm was not seen
    array([[6, 5],
           [1, 4]])
    >>> tok.inverse_transform([[6, 5], [1, 4]])
    array([[ 0.3 ,  0.12],
           [  nan, -1.5 ]])
    """

    _parameter_constraints = {
        "scale": [
            Interval(Real, 0, None, closed="neither"),
            StrOptions(set(SCALE_PRESETS)),
            dict,
        ],
        "clip": [Interval(Integral, 0, None, closed="left"), dict, None],
    }

    def __init__(self, scale=100, clip=999):
        self.scale = scale
        self.clip = clip

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Build the vocabulary of the words of ``X``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Finite real values (a DataFrame keeps its column names).
        y : None
            Ignored.

        Returns
        -------
        self : CmTokenizer
        """
        self._fit(X)
        return self

    @_fit_context(prefer_skip_nested_validation=True)
    def fit_transform(self, X, y=None):
        """Fit, then return the token ids of ``X`` (words computed once)."""
        words = self._fit(X)
        return self._ids(words)

    def _row_hook(self, names):
        """The row hook of :meth:`row_transform`."""

        def row(values):
            if not np.isfinite(values).all():
                return None  # transform names the column
            words, n_clipped = self._words(np.asarray(values, np.float64)[None, :])
            self._warn_clipped(n_clipped, "transform")
            ids = self._ids(words)
            self._warn_unknown(ids == UNK_ID)
            return ids[0]

        return row, [str(n) for n in names]

    def transform(self, X):
        """Token ids of ``X``; words unseen in ``fit`` become ``UNK_ID``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features_in_)

        Returns
        -------
        ids : ndarray of int64 of shape (n_samples, n_features_in_)
        """
        check_is_fitted(self)
        X = self._check_X(X, reset=False)
        words, n_clipped = self._words(X)
        self._warn_clipped(n_clipped, "transform")
        ids = self._ids(words)
        self._warn_unknown(ids == UNK_ID)
        return ids

    def inverse_transform(self, X):
        """Values ``word / scale`` of token ids; reserved ids and UNK give NaN.

        Parameters
        ----------
        X : array-like of int of shape (n_samples, n_features_in_)
            Token ids (integral floats are accepted).

        Returns
        -------
        values : ndarray of float64 of shape (n_samples, n_features_in_)
        """
        check_is_fitted(self)
        ids = _as_ids(X)
        if ids.shape[1] != self.n_features_in_:
            raise ValueError(
                f"CmTokenizer.inverse_transform: expected {self.n_features_in_} "
                f"column(s) of ids, got {ids.shape[1]} (strip START_/_END first "
                "with strip_start_end)"
            )
        n_words = len(self.words_)
        if ids.size and (ids.min() < 0 or ids.max() >= n_words):
            raise ValueError(
                f"CmTokenizer.inverse_transform: ids must lie in [0, {n_words}), "
                f"got values in [{ids.min()}, {ids.max()}]"
            )
        value_of_id = np.concatenate(
            [np.full(N_SPECIAL, np.nan), self._numeric_words().astype(np.float64)]
        )
        return value_of_id[ids] / self.scales_

    # -- internals --------------------------------------------------------------

    def _fit(self, X) -> np.ndarray:
        X = self._check_X(X, reset=True)
        names = self._names()
        scale = SCALE_PRESETS[self.scale] if isinstance(self.scale, str) else self.scale
        self.scales_ = np.asarray(
            [_valid_scale(s) for s in _per_column(scale, names, "scale")], np.float64
        )
        self.clips_ = np.asarray(
            [_valid_clip(c) for c in _per_column(self.clip, names, "clip")], np.float64
        )
        words, self.n_clipped_ = self._words(X)
        self._warn_clipped(self.n_clipped_, "fit")
        numeric = np.unique(words)
        self.words_ = np.array([*SPECIAL_WORDS, *numeric.tolist()], dtype=object)
        self.vocabulary_ = {w: i for i, w in enumerate(self.words_.tolist())}
        return words

    def _check_X(self, X, reset: bool) -> np.ndarray:
        # sklearn's own finiteness check would not name the column.
        X = validate_data(
            self, X, reset=reset, dtype=np.float64, ensure_all_finite=False
        )
        _check_finite(X, self._names())
        return X

    def _names(self) -> list[str]:
        if hasattr(self, "feature_names_in_"):
            return [str(n) for n in self.feature_names_in_]
        return [f"x{i}" for i in range(self.n_features_in_)]

    def _words(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer words of ``X`` and the number clipped in each column."""
        scaled = np.rint(X * self.scales_)
        over = np.abs(scaled) > self.clips_
        too_big = np.abs(scaled) >= _MAX_WORD
        if too_big.any():
            col = self._names()[int(np.flatnonzero(too_big.any(axis=0))[0])]
            raise RecordingError(
                f"CmTokenizer: column {col!r} has words beyond ±2**53 "
                "(set clip or a smaller scale)"
            )
        words = np.clip(scaled, -self.clips_, self.clips_).astype(np.int64)
        return words, over.sum(axis=0).astype(np.int64)

    def _numeric_words(self) -> np.ndarray:
        return np.asarray(self.words_[N_SPECIAL:].tolist(), dtype=np.int64)

    def _ids(self, words: np.ndarray) -> np.ndarray:
        numeric = self._numeric_words()  # sorted, never empty after fit
        pos = np.minimum(np.searchsorted(numeric, words), len(numeric) - 1)
        known = numeric[pos] == words
        return np.where(known, pos + N_SPECIAL, UNK_ID).astype(np.int64)

    def _warn_clipped(self, n_clipped: np.ndarray, where: str) -> None:
        if not n_clipped.any():
            return
        names = self._names()
        parts = [
            f"{names[j]!r}: {int(n_clipped[j])} (beyond ±"
            f"{self.clips_[j] / self.scales_[j]:g})"
            for j in np.flatnonzero(n_clipped)
        ]
        more = f", ... ({len(parts)} columns)" if len(parts) > 8 else ""
        warnings.warn(
            f"CmTokenizer.{where}: clipped {int(n_clipped.sum())} value(s) to "
            f"±clip: {', '.join(parts[:8])}{more}",
            DataWarning,
            stacklevel=external_stacklevel(),
        )

    def _warn_unknown(self, unknown: np.ndarray) -> None:
        if not unknown.any():
            return
        counts = unknown.sum(axis=0)
        names = self._names()
        cols = {names[j]: int(counts[j]) for j in np.flatnonzero(counts)[:8]}
        warnings.warn(
            f"CmTokenizer.transform: {int(counts.sum())} value(s) not in the "
            f"vocabulary mapped to UNK_ID={UNK_ID}, by column: {cols}",
            DataWarning,
            stacklevel=external_stacklevel(),
        )

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.transformer_tags.preserves_dtype = []  # the output is int64 ids
        return tags


def _valid_scale(value) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, Real)
        or not np.isfinite(value)
        or value <= 0
    ):
        raise InvalidParameterError(
            f"The 'scale' parameter of CmTokenizer must give finite positive "
            f"numbers, got {value!r}"
        )
    return float(value)


def _valid_clip(value) -> float:
    if value is None:
        return np.inf
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 0:
        raise InvalidParameterError(
            f"The 'clip' parameter of CmTokenizer must give non-negative integers "
            f"or None, got {value!r}"
        )
    return float(value)
