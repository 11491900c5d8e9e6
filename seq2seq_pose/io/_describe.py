"""What a recording file holds: topics or message types, counts, rates, laser
geometry and time span (``seq2seq-pose info``)."""

from __future__ import annotations

import math
import os
import warnings
from collections import Counter
from pathlib import Path

import numpy as np

from ..exceptions import DataWarning, ReaderError
from ..recording import is_laser_frame, laser_geometry
from ._carmen import ORDER_STEP
from ._dispatch import _reader, read_recording
from ._files import file_problem, text_lines
from ._frames import reader_error, topic_key


def _span(stamps) -> dict:
    stamps = np.asarray(stamps, np.float64)
    if stamps.size == 0:
        return {"start": None, "end": None, "duration": 0.0, "rate_hz": None}
    duration = float(stamps[-1] - stamps[0])
    rate = (len(stamps) - 1) / duration if duration > 0 else None
    return {
        "start": float(stamps[0]),
        "end": float(stamps[-1]),
        "duration": duration,
        "rate_hz": rate,
    }


def _frame_entry(key: str, frame) -> dict:
    entry = {"key": key, "messages": int(len(frame)), **_span(frame["stamp"])}
    if frame.attrs.get("stamps") == "file order" or _file_order(frame):
        entry.update(start=None, end=None, duration=None, rate_hz=None)
        entry["stamps"] = "file order (printed stamps unusable)"
    if is_laser_frame(frame):
        geometry = laser_geometry(frame, key)
        entry["laser"] = {"beams": int(frame.shape[1] - 1), **geometry}
    entry["fields"] = [str(c) for c in frame.columns if c != "stamp"][:12]
    return entry


def _file_order(frame) -> bool:
    """Stamps that :func:`read_carmen` made up from the file order."""
    step = np.diff(frame["stamp"].to_numpy())
    return step.size > 0 and bool(np.allclose(step, ORDER_STEP, rtol=0.5, atol=0))


def _carmen_kinds(path: Path) -> Counter:
    kinds: Counter = Counter()
    for _, line in text_lines(path):  # read_carmen has read it within bounds
        word = line.split(maxsplit=1)[:1]
        if word and not word[0].startswith("#"):
            kinds[word[0]] += 1
    return kinds


def _bag_topics(path: Path) -> dict:
    """topic -> (message type, count) of every topic of a bag (any type)."""
    from rosbags.highlevel import AnyReader

    from ._bag import _bag_location, _typestore

    try:
        with (
            _bag_location(path) as location,
            AnyReader([location], default_typestore=_typestore(2)) as reader,
        ):
            return {
                topic: (info.msgtype, int(info.msgcount))
                for topic, info in reader.topics.items()
            }
    except ReaderError as exc:
        raise reader_error(path, str(exc)) from None
    except Exception as exc:
        raise reader_error(path, f"cannot read the bag ({type(exc).__name__})") from exc


def describe_recording(path) -> dict:
    """What a recording file holds, as a JSON-ready dict.

    Parameters
    ----------
    path : str or path-like
        Anything :func:`read_recording` reads: a bag (ROS 1 / ROS 2), a
        CARMEN log, a rostopic CSV export or a folder of them.

    Returns
    -------
    info : dict
        ``path``, ``format``, ``start``, ``end``, ``duration`` (s) and
        ``topics``: one dict per topic (bags: every topic, read or not, with
        its message ``type`` and, if not read, ``not_read``: ``"no messages"``
        or ``"unsupported type"``; CARMEN logs: the frames read, with the count of
        each message type in ``messages_by_type``) with ``key`` (the frame
        name in the recording, ``None`` if not read), ``messages``,
        ``rate_hz``, ``start``, ``end`` and, for lasers, ``laser`` (``beams``,
        ``angle_min``, ``angle_increment``, ``range_min``, ``range_max``).

    Raises
    ------
    ReaderError
        The file cannot be read (named).

    Examples
    --------
    >>> from importlib.resources import files
    >>> log = files("seq2seq_pose.datasets") / "data/mit_csail/mit-csail.clf.gz"
    >>> info = describe_recording(log)
    >>> info["format"], [t["key"] for t in info["topics"]], info["messages_by_type"]
    ('CARMEN log', ['scan', 'odom'], {'FLASER': 1988})
    >>> info["topics"][0]["laser"]["beams"]
    361
    """
    path = Path(os.fspath(path))
    problem = file_problem(path, folder_ok=True)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        raise reader_error(path, problem)
    reader = _reader(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataWarning)
        recording = read_recording(path)
    info: dict = {"path": str(path)}
    topics = []
    name = reader.__name__
    if name == "read_bag":
        from ._bag import _reader_class

        info["format"] = (
            "ROS 2 bag" if path.is_dir() or path.suffix != ".bag" else ("ROS 1 bag")
        )
        for topic, (msgtype, count) in sorted(_bag_topics(path).items()):
            key = topic_key(topic)
            entry = {"topic": topic, "type": msgtype, "messages": count, "key": None}
            if key not in recording:  # say why: an empty topic is no unknown type
                entry["not_read"] = (
                    "no messages" if _reader_class(msgtype) else "unsupported type"
                )
            if key in recording:
                entry.update(_frame_entry(key, recording[key]))
                entry["messages"] = count
            topics.append(entry)
    else:
        info["format"] = "CARMEN log" if name == "read_carmen" else "CSV"
        if name == "read_carmen":
            info["messages_by_type"] = dict(sorted(_carmen_kinds(path).items()))
        for key, frame in recording.items():
            topics.append({"topic": key, **_frame_entry(key, frame)})
    starts = [t["start"] for t in topics if t.get("start") is not None]
    ends = [t["end"] for t in topics if t.get("end") is not None]
    info["start"] = min(starts) if starts else None
    info["end"] = max(ends) if ends else None
    info["duration"] = info["end"] - info["start"] if starts and ends else 0.0
    info["topics"] = topics
    info["warnings"] = [str(w.message) for w in caught]
    return info


def format_description(info: dict) -> str:
    """Human-readable text of :func:`describe_recording` (units on each figure)."""
    lines = [f"{info['path']}: {info['format']}"]
    if info["start"] is not None:
        lines.append(
            f"time span: {info['duration']:.1f} s (stamps {info['start']:.3f} s "
            f"to {info['end']:.3f} s)"
        )
    if "messages_by_type" in info:
        kinds = ", ".join(f"{k} {v}" for k, v in info["messages_by_type"].items())
        lines.append(f"message types: {kinds}")
    lines.append("topics:")
    for t in info["topics"]:
        head = f"  {t['topic']}"
        if t.get("type"):
            head += f" ({t['type']})"
        rate = t.get("rate_hz")
        rate_text = f", {rate:.2f} Hz" if rate else ""
        key = t.get("key")
        why = t.get("not_read", "unsupported type")
        read = f" -> frame '{key}'" if key else f"  [not read: {why}]"
        if key is not None and key == t["topic"]:
            read = ""
        count = int(t["messages"])
        noun = "message" if count == 1 else "messages"
        lines.append(f"{head}: {count} {noun}{rate_text}{read}")
        if "laser" in t:
            g = t["laser"]
            parts = [f"{int(g['beams'])} beams"]
            if "angle_min" in g and "angle_increment" in g:
                first = math.degrees(g["angle_min"])
                step = math.degrees(g["angle_increment"])
                last = first + step * (g["beams"] - 1)
                parts.append(f"{first:.1f} to {last:.1f} deg by {step:.3f} deg")
            if "range_min" in g and "range_max" in g:
                parts.append(f"range {g['range_min']:.2f} to {g['range_max']:.1f} m")
            lines.append("    laser: " + ", ".join(parts))
        elif t.get("fields"):
            lines.append("    fields: " + ", ".join(t["fields"]))
        if t.get("stamps"):
            lines.append(f"    stamps: {t['stamps']}")
    for message in info.get("warnings", []):
        lines.append(f"note: {message}")
    return "\n".join(lines)
