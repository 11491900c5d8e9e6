"""Which part of a recording a command works on: its topics under the names a
model knows, and a time window measured from its first scan."""

from __future__ import annotations

from collections.abc import Mapping

from ..exceptions import ConfigError, RecordingError
from ..recording import STAMP, is_laser_frame
from ._frames import topic_key


def select_topics(recording: dict, topics: Mapping[str, str] | None, path) -> dict:
    """The topics of ``recording`` renamed as ``topics`` says (model name ->
    file topic), the others dropped; ``recording`` itself when ``topics`` is
    empty.

    Raises
    ------
    ConfigError
        A file topic that ``recording`` lacks (as the configuration's
        ``[topics]`` table names it).

    Examples
    --------
    >>> import pandas as pd
    >>> rec = {"front_scan": pd.DataFrame({"stamp": [0.0]})}
    >>> list(select_topics(rec, {"scan": "/front/scan"}, "run.bag"))
    ['scan']
    """
    if not topics:
        return recording
    renamed = {}
    for name, source in topics.items():
        key = topic_key(source)
        if key not in recording:
            raise ConfigError(
                f"config: [topics] {name} = {source!r}: {path} has no such topic "
                f"(topics present: {sorted(recording)})"
            )
        renamed[name] = recording[key]
    return renamed


def laser_keys(recording: Mapping) -> list[str]:
    """The topics of ``recording`` that hold laser scans, in its order."""
    return [k for k, f in recording.items() if is_laser_frame(f)]


def scan_span(recording: Mapping, path="recording") -> tuple[float, float]:
    """First and last stamp (s) of the recording's scans (of its topics but
    the ground truth where it has no laser).

    Examples
    --------
    >>> import pandas as pd
    >>> scan_span({"odom": pd.DataFrame({"stamp": [1.0, 3.5]})})
    (1.0, 3.5)
    """
    lasers = laser_keys(recording) or [k for k in recording if k != "ground_truth"]
    if not lasers:
        raise RecordingError(f"{path}: the recording has no laser topic")
    stamps = [recording[k][STAMP] for k in lasers]
    return min(float(t.iloc[0]) for t in stamps), max(float(t.iloc[-1]) for t in stamps)


def time_window(
    recording: dict,
    *,
    fraction: float | None = None,
    head: bool = True,
    start: float | None = None,
    end: float | None = None,
    path="recording",
) -> tuple[dict, tuple[float, float] | None]:
    """The recording cut to a time window, and the window (absolute stamps).

    The window is the first ``fraction`` of the scans' span (``head``) or the
    rest of it (not ``head``), or ``start`` to ``end`` seconds after the first
    scan. Laser topics are cut exactly, the others with a 1 s margin so that
    every scan can still be synchronized. Without any bound the recording is
    returned whole, with the window None.

    Raises
    ------
    RecordingError
        A window that holds no scan of a laser topic.

    Examples
    --------
    >>> import pandas as pd
    >>> rec = {"odom": pd.DataFrame({"stamp": [0.0, 1.0, 2.0, 3.0]})}
    >>> part, window = time_window(rec, fraction=0.5)
    >>> part["odom"]["stamp"].tolist(), window
    ([0.0, 1.0, 2.0], (0.0, 1.5))
    """
    if fraction is None and start is None and end is None:
        return recording, None
    t0, t1 = scan_span(recording, path)
    if fraction is not None:
        cut = t0 + fraction * (t1 - t0)
        lo, hi = (t0, cut) if head else (cut, t1)
    else:
        lo = t0 + (start or 0.0)
        hi = t1 if end is None else t0 + end
    lasers = set(laser_keys(recording))
    out = {}
    for key, frame in recording.items():
        margin = 0.0 if key in lasers else 1.0
        stamps = frame[STAMP].to_numpy()
        keep = (stamps >= lo - margin) & (stamps <= hi + margin)
        part = frame.loc[keep].reset_index(drop=True)
        part.attrs = dict(frame.attrs)
        out[key] = part
    empty = [k for k in lasers if len(out[k]) == 0]
    if empty:
        raise RecordingError(
            f"{path}: the window {lo - t0:.1f} s to {hi - t0:.1f} s (from the first "
            f"scan; the recording spans {t1 - t0:.1f} s) holds no scan of {empty}"
        )
    return out, (lo, hi)
