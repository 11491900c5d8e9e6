"""Split a recording in time, for train/test spans of one run."""

from __future__ import annotations

from ..recording import STAMP, check_recording


def split_recording(recording, fraction: float = 0.6, reference: str | None = None):
    """Cut a recording at a time: the first ``fraction`` of it, and the rest.

    Parameters
    ----------
    recording : dict of str to pandas.DataFrame
        The recording.
    fraction : float, default=0.6
        Share of the reference topic's time span that goes to the first part.
    reference : str or None, default=None
        Topic whose span is cut; None uses the common span of all topics.

    Returns
    -------
    first, second : dict of str to pandas.DataFrame
        Messages stamped before the cut, and at or after it. ``attrs`` kept.

    Examples
    --------
    >>> import pandas as pd
    >>> rec = {"odom": pd.DataFrame({"stamp": [0.0, 1.0, 2.0, 3.0, 4.0]})}
    >>> a, b = split_recording(rec, 0.5)
    >>> len(a["odom"]), len(b["odom"])
    (2, 3)
    """
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction must be in (0, 1), got {fraction!r}")
    rec = check_recording(recording, require=[reference] if reference else ())
    if reference is not None:
        stamps = rec[reference][STAMP].to_numpy()
        start, end = stamps[0], stamps[-1]
    else:
        start = max(f[STAMP].iloc[0] for f in rec.values())
        end = min(f[STAMP].iloc[-1] for f in rec.values())
    cut = start + fraction * (end - start)
    first, second = {}, {}
    for topic, frame in rec.items():
        before = frame[STAMP].to_numpy() < cut
        for part, mask in ((first, before), (second, ~before)):
            piece = frame.loc[mask].reset_index(drop=True)
            piece.attrs = dict(frame.attrs)
            part[topic] = piece
    return first, second
