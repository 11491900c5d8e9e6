"""The bad-input suite on the readers (bags, CARMEN, CSV exports, relations,
TUM, OptiOdom).

What every case must do is in ``bad_input.py``; the regressions the
suite found here are at the end, named by the behaviour they guard.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from bad_input import (
    assert_finite,
    attempt,
    cases,
    fresh,
    silent_wrong,
)
from hypothesis import given
from hypothesis import strategies as st
from strategies import (
    ROS_TIME_LIMIT_NS,
    SPECIAL_FILES,
    carmen_line,
    carmen_log,
    garbage_bytes,
    header_stamp_ns,
    mostly,
    non_finite_token,
    number_line,
    scan_csv_header,
    underscore_number,
)

from seq2seq_pose import (
    ReaderError,
    RecordingError,
    io,
)

pytestmark = pytest.mark.usefixtures("bad_input_counts")


# --------------------------------------------------------------------------
# readers
# --------------------------------------------------------------------------
def check_recording_output(recording) -> None:
    """A reader's output: a non-empty recording whose frames have float64,
    finite, strictly increasing stamps."""
    assert isinstance(recording, dict) and recording
    for topic, frame in recording.items():
        stamps = frame["stamp"].to_numpy()
        assert stamps.dtype == np.float64
        assert_finite(stamps, f"{topic} stamps")
        assert np.all(np.diff(stamps) > 0), f"{topic}: stamps not increasing"


@pytest.fixture(scope="module")
def bags(workdir):
    """A small ROS 1 bag and ROS 2 mcap of a 6 s simulated run: their bytes."""
    from seq2seq_pose.datasets import make_monarch_run

    run = make_monarch_run(duration=6, random_state=0)
    ros1 = io.write_bag(run, workdir / "run.bag")
    ros2 = io.write_bag(run, workdir / "run2", version=2)
    mcap = next(ros2.glob("*.mcap"))
    return {
        ".bag": ros1.read_bytes(),
        ".mcap": mcap.read_bytes(),
        "metadata": (ros2 / "metadata.yaml").read_bytes(),
        "mcap_path": mcap,
        "topics": set(run),
    }


@given(
    suffix=st.sampled_from([".bag", ".mcap", "metadata"]),
    damage=st.sampled_from(["cut", "cut", "flip", "flip", "flip", "garbage", "empty"]),
    where=st.floats(0.0, 1.0),
    noise=st.binary(min_size=1, max_size=4),
)
@cases(50)
def test_read_bag_on_truncated_and_corrupt_bags(
    bags, workdir, suffix, damage, where, noise
):
    good = bags[suffix]
    at = int(where * len(good))
    raw = {
        "cut": good[:at],
        "flip": good[:at] + noise + good[at + len(noise) :],
        "garbage": noise * 64,
        "empty": b"",
    }[damage]
    if suffix == "metadata":  # a ROS 2 bag folder whose metadata.yaml is damaged
        folder = fresh(workdir, "_ros2")
        folder.mkdir()
        (folder / bags["mcap_path"].name).write_bytes(bags[".mcap"])
        (folder / "metadata.yaml").write_bytes(raw)
        path = folder
    else:
        path = fresh(workdir, suffix)
        path.write_bytes(raw)
    rec, _ = attempt(
        "io.read_bag", lambda: io.read_bag(path), [ReaderError], [path.name]
    )
    if rec is not None:
        assert set(rec) <= bags["topics"]
        check_recording_output(rec)


@given(
    drawn=carmen_log(),
    packing=st.sampled_from(["plain", "gzip", "cut_gzip"]),
    cut=st.floats(0.1, 0.9),
)
@cases(150)
def test_read_carmen_on_malformed_logs(drawn, packing, cut, workdir):
    text, defects = drawn
    raw = text.encode("latin-1")
    if packing != "plain":
        raw = gzip.compress(raw)
        if packing == "cut_gzip":
            raw = raw[: max(1, int(cut * len(raw)))]
    path = fresh(workdir, ".log.gz" if packing != "plain" else ".log")
    path.write_bytes(raw)
    # only harmless defects and one laser or ODOM line: it must read
    harmless = set(defects) <= {"none", "comment", "blank", "unknown"}
    readable = any(
        d == "none" and not line.startswith("TRUEPOS")
        for d, line in zip(defects, text.splitlines(), strict=False)
    )
    must = "work" if harmless and readable and packing != "cut_gzip" else None
    # Every error, a NaN or inf stamp's included, is a ReaderError naming the file.
    rec, _ = attempt(
        "io.read_carmen",
        lambda: io.read_carmen(path),
        [ReaderError],
        [path.name],
        must=must,
    )
    if rec is not None:
        check_recording_output(rec)


CSV_HEADER = [
    "%time",
    "field.header.seq",
    "field.header.stamp",
    "field.header.frame_id",
]
# geometry_msgs/Pose, as rostopic echo -p names its columns
POSE_FIELDS = (
    "position.x",
    "position.y",
    "orientation.x",
    "orientation.y",
    "orientation.z",
    "orientation.w",
)
CSV_FIELDS = {
    "odom": [f"field.pose.pose.{f}" for f in POSE_FIELDS]
    + [
        "field.twist.twist.linear.x",
        "field.twist.twist.linear.y",
        "field.twist.twist.angular.z",
    ],
    "pose": [f"field.pose.{f}" for f in POSE_FIELDS],
    "laser": [
        "field.angle_min",
        "field.angle_max",
        "field.angle_increment",
        "field.range_min",
        "field.range_max",
        "field.ranges0",
        "field.ranges1",
    ],
    "joint": [f"field.position{k}" for k in range(4)],
    "omni": [f"field.dtheta{k}" for k in range(1, 5)],
}
GEOMETRY_COLUMNS = (
    "field.angle_min",
    "field.angle_increment",
    "field.range_min",
    "field.range_max",
)


@given(
    kind=st.sampled_from(sorted(CSV_FIELDS)),
    n=st.integers(1, 4),
    mutation=mostly(
        st.sampled_from(["none", "nan_value", "drop"]),
        st.sampled_from(
            [
                "text",
                "empty_cell",
                "extra_cell",
                "float_stamp",
                "text_stamp",
                "garbage",
                "empty",
                "header_only",
            ]
        ),
        2,
    ),
    data=st.data(),
)
@cases(120)
def test_read_topic_csv_on_malformed_exports(kind, n, mutation, data, workdir):
    fields = CSV_FIELDS[kind]
    header = CSV_HEADER + fields
    rows = []
    for i in range(n):
        values = ["0.5"] * len(fields)
        if kind in ("odom", "pose"):  # a unit quaternion: the others are refused
            prefix = fields[0][:-10]
            for axis, value in zip("xyzw", ("0.0", "0.0", "0.6", "0.8")):
                values[fields.index(f"{prefix}orientation.{axis}")] = value
        rows.append([str(10**9 * i), str(i), str(10**9 + 10**8 * i), "base", *values])
    j = data.draw(st.integers(len(CSV_HEADER), len(header) - 1))
    culprit = header[j]
    if mutation == "drop":
        header = header[:j] + header[j + 1 :]
        rows = [r[:j] + r[j + 1 :] for r in rows]
    elif mutation in ("text", "empty_cell", "nan_value"):
        rows[data.draw(st.integers(0, n - 1))][j] = {
            "text": "abc",
            "empty_cell": "",
            "nan_value": "nan",
        }[mutation]
    elif mutation == "extra_cell":
        rows[data.draw(st.integers(0, n - 1))].append("1.0")
    elif mutation == "float_stamp":
        rows[0][2] = "1.5"
    elif mutation == "text_stamp":
        rows[0][2] = "noon"
    text = "\n".join(",".join(r) for r in [header, *rows]) + "\n"
    raw = {
        "garbage": data.draw(garbage_bytes),
        "empty": b"",
        "header_only": ",".join(header).encode(),
    }.get(mutation, text.encode())
    path = fresh(workdir, ".csv")
    path.write_bytes(raw)
    must = "work" if mutation in ("none", "nan_value") else None
    if (
        mutation == "nan_value"
        and kind in ("odom", "pose")
        and "orientation" in culprit
    ):
        must = None  # NaN quaternion -> NaN yaw, from the file's own NaN
    if mutation == "nan_value" and culprit in GEOMETRY_COLUMNS:
        must = "error"  # NaN laser geometry: every beam angle would be NaN
    rec, _ = attempt(
        "io.read_topic_csv",
        lambda: io.read_topic_csv({"topic": path}),
        [ReaderError],
        [path.name],
        must=must,
    )
    if rec is not None:
        check_recording_output(rec)


def _numbers_of(line: str, sep=None):
    tokens = (
        line.replace(",", " ").split()
        if sep == "tum"
        else (line.split(",") if sep == "," else line.split())
    )
    try:
        return [float(t) for t in tokens]
    except ValueError:
        return None


@given(
    lines=st.lists(
        st.one_of(number_line(8), st.sampled_from(["", "# comment"])), max_size=5
    )
)
@cases(100)
def test_read_relations_on_malformed_lines(lines, workdir):
    path = fresh(workdir, ".relations")
    path.write_text("\n".join(lines), encoding="latin-1")
    data = [ln for ln in lines if ln.split() and not ln.split()[0].startswith("#")]
    ok = data and all(
        (v := _numbers_of(ln)) is not None and len(v) == 8 and np.isfinite(v).all()
        for ln in data
    )
    rel, _ = attempt(
        "io.read_relations",
        lambda: io.read_relations(path),
        [ReaderError],
        [path.name],
        must="work" if ok else "error",
    )
    if rel is not None:
        assert list(rel.columns) == ["t1", "t2", "x", "y", "yaw"] and len(rel) == len(
            data
        )


@given(
    lines=st.lists(
        st.one_of(
            number_line(8),
            number_line(8, ","),
            st.sampled_from(["", "# timestamp tx ty"]),
        ),
        max_size=5,
    )
)
@cases(100)
def test_read_tum_on_malformed_lines(lines, workdir):
    path = fresh(workdir, ".tum")
    path.write_text("\n".join(lines), encoding="utf-8")
    rec, _ = attempt(
        "io.read_tum", lambda: io.read_tum(path), [ReaderError], [path.name]
    )
    data = [ln.strip() for ln in lines if ln.strip() and not ln.strip().startswith("#")]
    parsed = [_numbers_of(ln, "tum") for ln in data]
    valid = data and all(
        v is not None and len(v) == 8 and np.isfinite(v).all() and any(v[4:])
        for v in parsed
    )
    assert (rec is not None) == bool(valid)
    if rec is not None:
        check_recording_output({"tum": rec})
        assert_finite(rec[["x", "y", "yaw"]], "read_tum poses")


@given(
    lines=st.lists(st.one_of(number_line(8, ","), st.just("")), max_size=5),
    packing=st.sampled_from(["plain", "gzip", "garbage"]),
    data=st.data(),
)
@cases(100)
def test_read_optiodom_on_malformed_runs(lines, packing, data, workdir):
    raw = "\n".join(lines).encode()
    if packing == "gzip":
        raw = gzip.compress(raw)
    elif packing == "garbage":
        raw = data.draw(garbage_bytes)
    path = fresh(workdir, "_run-01.csv")
    path.write_bytes(raw)
    rec, _ = attempt(
        "io.read_optiodom",
        lambda: io.read_optiodom(path),
        [ReaderError, RecordingError],
        [path.name, "encoders", "ground_truth"],
    )
    if rec is not None:
        assert sorted(rec) == ["encoders", "ground_truth"]
        check_recording_output(rec)
        for frame in rec.values():
            assert_finite(frame, "read_optiodom")


@given(
    suffix=st.sampled_from(
        [".bag", ".mcap", ".db3", ".csv", ".csv.gz", ".log", ".clf", ".gz", ".txt", ""]
    ),
    content=garbage_bytes,
)
@cases(60)
def test_read_recording_on_garbage_files(suffix, content, workdir):
    path = fresh(workdir, suffix)
    path.write_bytes(content)
    rec, _ = attempt(
        "io.read_recording", lambda: io.read_recording(path), [ReaderError], [path.name]
    )
    if rec is not None:
        check_recording_output(rec)


# --------------------------------------------------------------------------
# malformed scan headers, extreme stamps, NaN laser geometry, underscore
# literals, special files
# --------------------------------------------------------------------------
LASER_GEOMETRY_VALUES = ["-1.5", "0.25", "0.0", "30.0"]


def _scan_export(columns, stamps, geometry_rows=None) -> str:
    header = CSV_HEADER + list(GEOMETRY_COLUMNS) + columns
    rows = []
    for i, stamp in enumerate(stamps):
        geometry = (geometry_rows or {}).get(i, LASER_GEOMETRY_VALUES)
        rows.append(
            [str(i), str(i), str(stamp), "laser", *geometry] + ["1.5"] * len(columns)
        )
    return "\n".join(",".join(r) for r in [header, *rows]) + "\n"


@given(n_beams=st.integers(2, 12), data=st.data())
@cases(60)
def test_read_topic_csv_on_malformed_scan_headers(n_beams, data, workdir):
    columns, defect = data.draw(scan_csv_header(n_beams))
    path = fresh(workdir, ".csv")
    stamps = [10**9 + 10**8 * i for i in range(3)]
    path.write_text(_scan_export(columns, stamps))
    must = "work" if defect in ("none", "swap") else "error"
    rec, _ = attempt(
        "io.read_topic_csv header",
        lambda: io.read_topic_csv({"scan": path}),
        [ReaderError],
        ["field.ranges"] if must == "error" else [],
        must=must,
    )
    if rec is not None:
        check_recording_output(rec)
        n = len([c for c in columns if c.startswith("field.ranges")])
        silent_wrong(
            "io.read_topic_csv header",
            rec["scan"].shape[1] - 1 == n,
            "beams lost",
        )


@given(stamp=header_stamp_ns, row=st.integers(0, 2))
@cases(60)
def test_read_topic_csv_on_extreme_stamps(stamp, row, workdir):
    stamps = [10**9 + 10**8 * i for i in range(3)]
    stamps[row] = stamp
    path = fresh(workdir, ".csv")
    path.write_text(_scan_export(["field.ranges0", "field.ranges1"], stamps))
    valid = 0 <= stamp < ROS_TIME_LIMIT_NS
    rec, _ = attempt(
        "io.read_topic_csv stamps",
        lambda: io.read_topic_csv({"scan": path}),
        [ReaderError],
        ["field.header.stamp"],
        must="work" if valid else "error",
    )
    if rec is not None:
        check_recording_output(rec)
        got = rec["scan"]["stamp"].to_numpy()
        silent_wrong(
            "io.read_topic_csv stamps",
            np.isclose(got, stamp / 1e9, rtol=0, atol=1e-6).any(),
            f"stamp {stamp} read as {got}",
        )


@given(
    reader=st.sampled_from(["csv", "carmen", "bag"]),
    field=st.integers(0, 3),
    value=non_finite_token,
    row=st.integers(0, 2),
)
@cases(40)
def test_readers_refuse_non_finite_laser_geometry(reader, field, value, row, workdir):
    component = f"laser geometry ({reader})"
    if reader == "csv":
        path = fresh(workdir, ".csv")
        geometry = list(LASER_GEOMETRY_VALUES)
        geometry[field] = value
        stamps = [10**9 + 10**8 * i for i in range(3)]
        path.write_text(_scan_export(["field.ranges0"], stamps, {row: geometry}))
        read = lambda: io.read_topic_csv({"scan": path})  # noqa: E731
        mentions = [GEOMETRY_COLUMNS[field]]
    elif reader == "carmen":
        path = fresh(workdir, ".log")
        lines = []
        for i in range(3):
            tokens = carmen_line("ROBOTLASER1", 3, 10.0 + 0.1 * i)
            if i == row:
                tokens[2 + field] = value  # start, fov, resolution, max range
            lines.append(" ".join(tokens))
        path.write_text("\n".join(lines) + "\n")
        read = lambda: io.read_carmen(path)  # noqa: E731
        mentions = [f"line {row + 1}"]
    else:
        path = fresh(workdir, ".bag")
        frame = pd.DataFrame({"stamp": [1.0, 1.1, 1.2], "range_0000": [1.0, 1.0, 1.0]})
        frame.attrs.update(
            angle_min=-1.5, angle_increment=0.25, range_min=0.0, range_max=30.0
        )
        frame.attrs[sorted(frame.attrs)[field]] = float(value)
        io.write_bag({"scan": frame}, path)
        read = lambda: io.read_bag(path)  # noqa: E731
        mentions = [path.name]
    attempt(component, read, [ReaderError], mentions, must="error")


@given(
    fmt=st.sampled_from(["tum", "relations", "carmen"]),
    token=underscore_number,
    data=st.data(),
)
@cases(60)
def test_readers_refuse_underscore_literals(fmt, token, data, workdir):
    if fmt == "carmen":  # FLASER: count, ranges, 6 pose fields and the stamp
        tokens = carmen_line("FLASER", 3, 10.0)
        tokens[data.draw(st.integers(1, 3 + 8))] = token
        read, suffix = io.read_carmen, ".log"
    else:
        tokens = ["1.0", "2.0", *["0.0"] * 5, "1.0"]
        tokens[data.draw(st.integers(0, 7))] = token
        read = io.read_tum if fmt == "tum" else io.read_relations
        suffix = f".{fmt}"
    path = fresh(workdir, suffix)
    path.write_text(" ".join(tokens) + "\n")
    attempt(
        f"underscores ({fmt})",
        lambda: read(path),
        [ReaderError],
        [path.name],
        must="error",
    )


def _special_file(kind: str, folder: Path, suffix: str) -> Path:
    import os

    path = fresh(folder, suffix)
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "zero":
        path.symlink_to("/dev/zero")
    elif kind == "loop":
        path.symlink_to(path)
    else:
        path.mkdir()
    return path


SPECIAL_READERS = {
    ".tum": io.read_tum,
    ".relations": io.read_relations,
    ".log": io.read_carmen,
    ".bag": io.read_bag,
    ".csv": lambda p: io.read_topic_csv({"topic": p}),
    "recording.log": io.read_recording,
}


@given(
    kind=st.sampled_from(SPECIAL_FILES),
    suffix=st.sampled_from(sorted(SPECIAL_READERS)),
)
@cases(40)
def test_readers_on_special_files(kind, suffix, workdir):
    if kind == "folder" and suffix in (".bag", "recording.log"):
        return  # a folder may be a ROS 2 bag or a folder of CSVs
    path = _special_file(kind, workdir, suffix.removeprefix("recording"))
    attempt(
        f"special files ({kind})",
        lambda: SPECIAL_READERS[suffix](path),
        [ReaderError],
        [path.name],
        must="error",
    )


# --------------------------------------------------------------------------
# regressions: minimal reproductions of the bugs the bad-input suite found
# --------------------------------------------------------------------------
def test_carmen_zero_readings(tmp_path):
    path = tmp_path / "zero.log"
    path.write_text("FLASER 0 0 0 0 0 0 0 1.0 h 1.0\nFLASER 0 0 0 0 0 0 0 2.0 h 2.0\n")
    with pytest.raises(ReaderError, match="zero.log"):
        io.read_carmen(path)


def test_carmen_corrupt_gzip(tmp_path):
    # a gzip header, then a deflate block of the invalid type 3
    path = tmp_path / "corrupt.log.gz"
    path.write_bytes(b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\xff\xff\xff\xff\xff")
    with pytest.raises(ReaderError, match="corrupt.log.gz"):
        io.read_carmen(path)


def test_carmen_nan_stamp(tmp_path):
    path = tmp_path / "nan.log"
    path.write_text("ODOM 0 0 0 0 0 0 1.0 h 1\nODOM 0 0 0 0 0 0 nan h 2\n")
    with pytest.raises(ReaderError, match="nan.log"):
        io.read_carmen(path)


@pytest.mark.parametrize(
    "kind, dropped",
    [("laser", c) for c in GEOMETRY_COLUMNS[1:]]
    + [("omni", f"field.dtheta{k}") for k in (2, 3, 4)],
)
def test_csv_layout_column_missing(tmp_path, kind, dropped):
    fields = {
        "laser": [*GEOMETRY_COLUMNS, "field.ranges0"],
        "omni": [f"field.dtheta{k}" for k in range(1, 5)],
    }[kind]
    columns = ["field.header.stamp", *(c for c in fields if c != dropped)]
    path = tmp_path / "topic.csv"
    path.write_text(
        ",".join(columns)
        + "\n"
        + ",".join(["1000"] + ["0.5"] * (len(columns) - 1))
        + "\n"
    )
    with pytest.raises(ReaderError, match="topic.csv"):
        io.read_topic_csv({"topic": path})


@pytest.mark.parametrize("what", ["missing", "folder"])
def test_optiodom_missing_file(tmp_path, what):
    path = tmp_path / "none_run-01.csv" if what == "missing" else tmp_path
    with pytest.raises(ReaderError, match=str(path.name)):
        io.read_optiodom(path)
