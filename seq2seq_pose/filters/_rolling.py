"""The median and slope filters of the thesis (sections 4.1-4.2) on arrays.

Definitions (the thesis states them in words; these are the exact rules)
-----------------------------------------------------------------------
Median
    Centred window of ``w`` (odd) samples, ``median(y[i-h .. i+h])`` with
    ``h = (w - 1) // 2``. Edges are padded with the first / last sample
    (``scipy.ndimage.median_filter(mode="nearest")``), which keeps a ramp
    exact up to the ends (zero padding, as ``scipy.signal.medfilt`` does, would
    pull the ends towards 0; the thesis does not say which it used).
Slope
    A point ``i > 0`` is a *spike* when ``|y[i] - y[i-1]| > max_slope``; the
    first point never is. Flags are computed on the input of the stage (the
    median output), all at once, not sequentially. Each spike is replaced by
    the mean of the window of ``slope_window`` samples centred at ``i``,
    truncated at the ends of the sequence (mean of the samples that exist).
    ``slope_mean="window"`` (thesis) averages every sample of that window, the
    spikes included; ``slope_mean="inliers"`` averages only its non-spike
    samples (more robust: a spike no longer pulls its own replacement; falls
    back to the whole window where every sample is a spike). A single-sample
    spike flags two points, the spike and the sample after it (the way back),
    so both are replaced.
Causal mode
    ``causal=True`` uses trailing windows ``y[i-w+1 .. i]`` (padded with the
    first sample at the start), so no output depends on a later sample. The
    price is a delay: on a trend the trailing median lags ``(w - 1) / 2``
    samples (1.2 s for ``w=25`` at 10 Hz), and so does the trailing mean that
    replaces a spike. Window lengths stay odd, as in centred mode.
Angles
    ``angular="degrees"`` / ``"radians"`` (or one entry per column) makes the
    filters circular: each column is unwrapped (``numpy.unwrap``: consecutive
    differences taken wrapped) before filtering and wrapped into (-180, 180]
    (or (-pi, pi]) after, so a sequence crossing +-180 deg is filtered
    without the jump the thesis saw (section 4.3), and its slope differences
    are the wrapped ones. On the unwrapped (continuous) series the linear
    median is the circular median as long as a window's values span less
    than half a turn; a wider window still yields one of its own angles.
Groups
    With ``groups``, each group's rows (in their order) are filtered as one
    sequence, so no window crosses a recording boundary. Labels may be of
    any hashable type (mixed ones too); a missing label (NaN, None) is an
    error, as such a row belongs to no recording.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np
from scipy import ndimage

from .._angles import angle_periods, wrap_angle
from ..recording import group_codes


# --------------------------------------------------------------------------
# input checks shared by the pure functions
# --------------------------------------------------------------------------
def _as_signal(y, name: str = "y") -> tuple[np.ndarray, bool]:
    """``y`` as a float64 2D (n_samples, n_columns) array, and whether it was 1D."""
    arr = np.asarray(y, dtype=np.float64)
    if arr.ndim not in (1, 2) or arr.shape[0] == 0:
        raise ValueError(
            f"{name} must be 1D (n_samples,) or 2D (n_samples, n_columns) with at "
            f"least one sample, got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        rows = np.unique(np.nonzero(bad)[0])[:5].tolist()
        raise ValueError(
            f"{name} has {int(bad.sum())} non-finite value(s) (rows {rows}); "
            "the filters need finite values"
        )
    return (arr[:, None], True) if arr.ndim == 1 else (arr, False)


def _check_window(window, name: str) -> int:
    if isinstance(window, bool) or not isinstance(window, Integral) or window < 1:
        raise ValueError(f"{name} must be an int >= 1, got {window!r}")
    if window % 2 == 0:
        # Centred windows need a middle; odd in causal mode too, so that one
        # window length means the same median (no "upper median" of two).
        raise ValueError(f"{name} must be odd, got {window}")
    return int(window)


def _max_slopes(max_slope, n_columns: int) -> np.ndarray:
    """Threshold per column (inf disables) from ``max_slope``."""
    if max_slope is None:
        return np.full(n_columns, np.inf)
    slopes = np.asarray(max_slope, dtype=np.float64)
    if slopes.ndim == 0:
        slopes = np.full(n_columns, float(slopes))
    if slopes.shape != (n_columns,):
        raise ValueError(
            f"max_slope must be a float or one value per column ({n_columns}), "
            f"got shape {slopes.shape}"
        )
    if np.any(np.isnan(slopes) | (slopes <= 0)):
        raise ValueError(f"max_slope must be > 0 (or None), got {max_slope!r}")
    return slopes


def _per_group(func, y: np.ndarray, groups: np.ndarray | None) -> np.ndarray:
    """Apply ``func`` to each group's rows as one sequence (all rows if None);
    ``groups`` are the codes of :func:`~seq2seq_pose.recording.group_codes`."""
    if groups is None:
        return func(y)
    out = None
    for g in range(int(groups.max()) + 1):
        rows = np.flatnonzero(groups == g)
        part = func(y[rows])
        if out is None:
            out = np.empty((len(y),) + part.shape[1:], dtype=part.dtype)
        out[rows] = part
    return out


def _unwrap(y: np.ndarray, periods: np.ndarray) -> np.ndarray:
    """Unwrap the circular columns of ``y`` (a copy when any is circular)."""
    circular = np.flatnonzero(~np.isnan(periods))
    if circular.size == 0:
        return y
    y = y.copy()
    for j in circular:
        y[:, j] = np.unwrap(y[:, j], period=periods[j])
    return y


def _wrap(y: np.ndarray, periods: np.ndarray) -> np.ndarray:
    for j in np.flatnonzero(~np.isnan(periods)):
        y[:, j] = wrap_angle(y[:, j], degrees=periods[j] == 360.0)
    return y


# --------------------------------------------------------------------------
# the two stages, on one sequence (n_samples, n_columns)
# --------------------------------------------------------------------------
def _median(y: np.ndarray, window: int, causal: bool) -> np.ndarray:
    # With edge padding, a window longer than 2n - 1 samples gives the result
    # of 2n - 1 (each extra pair adds one copy of each end sample, which moves
    # no median; trailing windows: every output is already y[0]), so memory
    # stays O(n) whatever the window.
    window = min(window, 2 * len(y) - 1)
    if window == 1:
        return y.copy()
    # ndimage's origin shifts the window left: (w - 1) // 2 makes it trailing.
    # One 1D call per column is ~10x faster than one (w, 1) call on the 2D array.
    origin = (window - 1) // 2 if causal else 0
    out = np.empty_like(y)
    for j in range(y.shape[1]):
        out[:, j] = ndimage.median_filter(
            y[:, j], size=window, mode="nearest", origin=origin
        )
    return out


def _window_sums(values: np.ndarray, window: int, causal: bool) -> np.ndarray:
    """Sum of ``values`` over each row's window, truncated at the ends."""
    n = len(values)
    csum = np.zeros((n + 1, values.shape[1]))
    np.cumsum(values, axis=0, out=csum[1:])
    i = np.arange(n)
    if causal:
        lo, hi = np.maximum(i - window + 1, 0), i + 1
    else:
        half = (window - 1) // 2
        lo, hi = np.maximum(i - half, 0), np.minimum(i + half + 1, n)
    return csum[hi] - csum[lo]


def _slope(
    y: np.ndarray, window: int, slopes: np.ndarray, mean: str, causal: bool
) -> np.ndarray:
    if window == 1 or np.all(np.isinf(slopes)) or len(y) < 2:
        return y.copy()
    spike = np.zeros(y.shape, dtype=bool)
    spike[1:] = np.abs(np.diff(y, axis=0)) > slopes
    if not spike.any():
        return y.copy()
    # Window means from cumulative sums (O(n) whatever the window), relative to
    # the first sample so the sums stay small; y[0] keeps the causal mode causal
    # even in the last bit (a global mean would mix the future into rounding).
    offset = y[0]
    centred = y - offset
    ones = np.ones_like(y)
    window_mean = _window_sums(centred, window, causal) / _window_sums(
        ones, window, causal
    )
    if mean == "inliers":
        keep = ~spike
        count = _window_sums(keep.astype(np.float64), window, causal)
        total = _window_sums(np.where(keep, centred, 0.0), window, causal)
        with np.errstate(invalid="ignore", divide="ignore"):
            inlier_mean = total / count
        window_mean = np.where(count > 0, inlier_mean, window_mean)
    return np.where(spike, window_mean + offset, y)


# --------------------------------------------------------------------------
# public pure functions
# --------------------------------------------------------------------------
def rolling_median(
    y,
    window: int = 25,
    *,
    causal: bool = False,
    angular=None,
    groups=None,
) -> np.ndarray:
    """Median filter along the rows (time) of each column of ``y``.

    Parameters
    ----------
    y : array-like of shape (n_samples,) or (n_samples, n_columns)
        Finite values, rows in time order.
    window : int, default=25
        Window length in samples, odd; 1 returns a copy.
    causal : bool, default=False
        Trailing windows (past samples only) instead of centred ones.
    angular : None, "radians", "degrees" or sequence of those, default=None
        Circular columns, filtered unwrapped and returned wrapped.
    groups : array-like of shape (n_samples,), default=None
        Rows of each group are filtered as a separate sequence.

    Returns
    -------
    ndarray of the shape of ``y``, float64.

    Examples
    --------
    >>> rolling_median([0.0, 0.0, 9.0, 0.0, 0.0, 1.0, 1.0, 1.0], window=3).tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    >>> rolling_median([170.0, 179.0, -178.0, -170.0], 3, angular="degrees").tolist()
    [170.0, 179.0, -178.0, -170.0]
    """
    arr, flat = _as_signal(y)
    window = _check_window(window, "window")
    periods = angle_periods(angular, arr.shape[1])
    groups = group_codes(groups, len(arr))
    out = _per_group(
        lambda s: _wrap(_median(_unwrap(s, periods), window, causal), periods),
        arr,
        groups,
    )
    return out[:, 0] if flat else out


def slope_filter(
    y,
    window: int = 65,
    max_slope=0.1,
    *,
    mean: str = "window",
    causal: bool = False,
    angular=None,
    groups=None,
) -> np.ndarray:
    """Replace the points after a step larger than ``max_slope`` by a window mean.

    Parameters
    ----------
    y : array-like of shape (n_samples,) or (n_samples, n_columns)
        Finite values, rows in time order.
    window : int, default=65
        Length (odd) of the window whose mean replaces a spike, truncated at
        the ends; 1 returns a copy.
    max_slope : float, array-like of shape (n_columns,) or None, default=0.1
        Largest plausible difference between consecutive samples, in the unit
        of the column (the thesis: 0.1 m, 1 m/s at 10 Hz); None disables.
    mean : {"window", "inliers"}, default="window"
        Average the whole window (thesis) or only its non-spike samples.
    causal : bool, default=False
        Trailing windows (past samples only) instead of centred ones.
    angular : None, "radians", "degrees" or sequence of those, default=None
        Circular columns: wrapped differences, result wrapped.
    groups : array-like of shape (n_samples,), default=None
        Rows of each group are filtered as a separate sequence.

    Returns
    -------
    ndarray of the shape of ``y``, float64.

    Examples
    --------
    >>> y = [0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
    >>> slope_filter(y, window=5, max_slope=0.5, mean="inliers").tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    >>> slope_filter(y, window=5, max_slope=0.5).tolist()  # the thesis' mean
    [0.0, 0.0, 0.0, 0.6, 0.6, 0.0, 0.0]
    """
    arr, flat = _as_signal(y)
    window = _check_window(window, "window")
    if mean not in ("window", "inliers"):
        raise ValueError(f"mean must be 'window' or 'inliers', got {mean!r}")
    slopes = _max_slopes(max_slope, arr.shape[1])
    periods = angle_periods(angular, arr.shape[1])
    groups = group_codes(groups, len(arr))
    out = _per_group(
        lambda s: _wrap(
            _slope(_unwrap(s, periods), window, slopes, mean, causal), periods
        ),
        arr,
        groups,
    )
    return out[:, 0] if flat else out


def median_slope_filter(
    y,
    *,
    median_window: int = 25,
    slope_window: int = 65,
    max_slope=0.1,
    slope_mean: str = "window",
    angular=None,
    causal: bool = False,
    groups=None,
    return_stages: bool = False,
):
    """The thesis post-processing: :func:`rolling_median` then :func:`slope_filter`.

    Parameters
    ----------
    y : array-like of shape (n_samples,) or (n_samples, n_columns)
        Finite values, rows in time order.
    median_window, slope_window : int, default=25, 65
        Window lengths (odd); 1 disables a stage.
    max_slope : float, array-like of shape (n_columns,) or None, default=0.1
        Spike threshold per step; None disables the slope stage.
    slope_mean : {"window", "inliers"}, default="window"
        See :func:`slope_filter`.
    angular : None, "radians", "degrees" or sequence of those, default=None
        Circular columns.
    causal : bool, default=False
        Trailing windows only.
    groups : array-like of shape (n_samples,), default=None
        Rows of each group are filtered as a separate sequence.
    return_stages : bool, default=False
        Return ``{"median": ..., "filtered": ...}`` instead of the result.

    Returns
    -------
    ndarray of the shape of ``y``, or a dict of two of them.

    Examples
    --------
    >>> y = [0.0, 0.1, 0.2, 5.0, 0.4, 0.5, 0.6]
    >>> median_slope_filter(y, median_window=3, slope_window=3).round(2).tolist()
    [0.0, 0.1, 0.2, 0.4, 0.5, 0.5, 0.6]
    """
    arr, flat = _as_signal(y)
    median_window = _check_window(median_window, "median_window")
    slope_window = _check_window(slope_window, "slope_window")
    if slope_mean not in ("window", "inliers"):
        raise ValueError(
            f"slope_mean must be 'window' or 'inliers', got {slope_mean!r}"
        )
    slopes = _max_slopes(max_slope, arr.shape[1])
    periods = angle_periods(angular, arr.shape[1])
    groups = group_codes(groups, len(arr))

    def stages(s):
        med = _wrap(_median(_unwrap(s, periods), median_window, causal), periods)
        filt = _slope(_unwrap(med, periods), slope_window, slopes, slope_mean, causal)
        return np.hstack([med, _wrap(filt, periods)])

    both = _per_group(stages, arr, groups)
    med, filt = np.split(both, 2, axis=1)
    if flat:
        med, filt = med[:, 0], filt[:, 0]
    return {"median": med, "filtered": filt} if return_stages else filt


# --------------------------------------------------------------------------
# the meta-estimator
# --------------------------------------------------------------------------
