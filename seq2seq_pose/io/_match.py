"""Pair the laser lines of a second log (e.g. SLAM-corrected) with the scans of
a recording by their ranges, not their stamps."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pandas as pd

from ..exceptions import RecordingError
from ..recording import is_range_field

_N_PROBES = 16  # beams compared first, to rule out most scans cheaply


class ScanMatch(NamedTuple):
    """Result of :func:`match_scans`.

    Attributes
    ----------
    rows : ndarray of int, shape (n_corrected,)
        Row of the recording's scan frame that each corrected line was made
        from, ``-1`` where none matched.
    n_matched : int
        Corrected lines that matched a scan.
    n_corrected : int
        Corrected lines given.
    max_gap : float
        Largest beam difference (m) over the matched pairs (``nan`` if none).
    """

    rows: np.ndarray
    n_matched: int
    n_corrected: int
    max_gap: float

    @property
    def matched(self) -> np.ndarray:
        """Boolean mask of the corrected lines that matched."""
        return self.rows >= 0


def _ranges(values, what: str) -> np.ndarray:
    if isinstance(values, pd.DataFrame):
        columns = [c for c in values.columns if is_range_field(str(c))]
        if not columns:
            raise RecordingError(f"match_scans: {what} has no range_* columns")
        values = values[columns]
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] == 0:
        raise RecordingError(
            f"match_scans: {what} must be a laser frame or an array of shape "
            f"(n, n_beams), got shape {arr.shape}"
        )
    return np.where(np.isfinite(arr), arr, np.inf)  # NaN/inf beams: "no return"


def match_scans(scans, corrected, *, tolerance: float = 0.01) -> ScanMatch:
    """Pair each corrected laser line with the scan it was made from, by ranges.

    A SLAM-corrected log (CARMEN ``FLASER`` lines) repeats the ranges of the
    raw run and changes only the poses; its stamps often cannot pair it with
    the run: another clock (seconds since the start, a varying offset) or too
    few printed digits (``1.13486e+09`` for every line). The ranges can: for
    each corrected line, the scans whose every beam lies within ``tolerance``
    of it are its candidates, and the first candidate after the scan matched
    to the previous line is taken (the lines are in the order of the run; a
    line out of that order takes the latest candidate before). Lines without
    a candidate stay unmatched (``rows == -1``).

    Parameters
    ----------
    scans : pandas.DataFrame or array-like of shape (n_scans, n_beams)
        The recording's laser frame (its ``range_*`` columns) in time order.
    corrected : pandas.DataFrame or array-like of shape (n_corrected, n_beams)
        The corrected lines' ranges in file order, e.g. the ``scan`` frame of
        ``read_carmen(corrected_log)``.
    tolerance : float, default=0.01
        Largest difference (m) on any beam of a pair: ranges printed with 2
        decimals, or float32 in a bag, differ by up to 0.005 m.

    Returns
    -------
    ScanMatch
        ``rows``, ``n_matched``, ``n_corrected``, ``max_gap``.

    Raises
    ------
    RecordingError
        Frames without beams, different beam counts, or a bad ``tolerance``.

    Examples
    --------
    >>> import numpy as np
    >>> scans = np.array([[1.0, 2.0], [1.5, 2.5], [3.0, 3.0], [1.5, 2.5]])
    >>> match = match_scans(scans, [[1.5, 2.504], [1.5, 2.5], [9.0, 9.0]])
    >>> match.rows.tolist(), match.n_matched, match.n_corrected
    ([1, 3, -1], 2, 3)
    """
    if isinstance(tolerance, bool) or not (
        isinstance(tolerance, (int, float, np.floating)) and tolerance >= 0
    ):
        raise RecordingError(
            f"match_scans: tolerance must be a number >= 0 (m), got {tolerance!r}"
        )
    raw = _ranges(scans, "scans")
    lines = _ranges(corrected, "corrected")
    if raw.shape[1] != lines.shape[1]:
        raise RecordingError(
            f"match_scans: the corrected lines have {lines.shape[1]} beams and the "
            f"scans {raw.shape[1]}; they cannot come from the same laser"
        )
    n_beams = raw.shape[1]
    probes = np.unique(np.linspace(0, n_beams - 1, min(_N_PROBES, n_beams)).astype(int))
    raw_probes = raw[:, probes]
    rows = np.full(len(lines), -1, dtype=np.intp)
    gaps = []
    previous = -1
    for k, line in enumerate(lines):
        close = np.abs(raw_probes - line[probes]) <= tolerance
        same = np.isinf(raw_probes) & np.isinf(line[probes])
        candidates = np.flatnonzero((close | same).all(axis=1))
        if candidates.size == 0:
            continue
        diff = np.abs(raw[candidates] - line)
        diff[np.isinf(raw[candidates]) & np.isinf(line)] = 0.0
        gap = diff.max(axis=1)
        ok = gap <= tolerance
        candidates, gap = candidates[ok], gap[ok]
        if candidates.size == 0:
            continue
        after = np.flatnonzero(candidates > previous)
        pick = after[0] if after.size else candidates.size - 1
        rows[k] = previous = candidates[pick]
        gaps.append(gap[pick])
    n_matched = int(np.sum(rows >= 0))
    return ScanMatch(
        rows=rows,
        n_matched=n_matched,
        n_corrected=len(lines),
        max_gap=float(max(gaps)) if gaps else float("nan"),
    )
