"""Issue 16, readers: a precise error or a warning, never quietly wrong data."""

import os

import numpy as np
import pandas as pd
import pytest

from seq2seq_pose import ConfigError, DataWarning, ReaderError
from seq2seq_pose.config import load_config
from seq2seq_pose.io import (
    read_bag,
    read_carmen,
    read_recording,
    read_relations,
    read_topic_csv,
    read_tum,
    write_bag,
)

N_BEAMS = 12
GEOMETRY = ["-1.5", "1.5", "0.25", "0", "0.1", "0.0", "30.0"]
SCAN_HEADER = [
    "%time",
    "field.header.seq",
    "field.header.stamp",
    "field.header.frame_id",
    "field.angle_min",
    "field.angle_max",
    "field.angle_increment",
    "field.time_increment",
    "field.scan_time",
    "field.range_min",
    "field.range_max",
    *(f"field.ranges{i}" for i in range(N_BEAMS)),
]


def scan_rows(n=5):
    return [
        ["1", str(i), str(1_000_000_000 + i * 100_000_000), "laser", *GEOMETRY]
        + ["1.0"] * N_BEAMS
        for i in range(n)
    ]


def write_csv(path, header, rows):
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n")
    return path


def read_scan_csv(path):
    return read_topic_csv({"/scan": path})["scan"]


def test_csv_baseline_reads(tmp_path):
    frame = read_scan_csv(write_csv(tmp_path / "scan.csv", SCAN_HEADER, scan_rows()))
    assert frame.shape == (5, N_BEAMS + 1)


@pytest.mark.parametrize(
    "misspelt", ["field.rangesS", "field.range5", "field.ranges55"]
)
def test_csv_misspelt_ranges_column(tmp_path, misspelt):
    header = list(SCAN_HEADER)
    header[header.index("field.ranges5")] = misspelt
    path = write_csv(tmp_path / "scan.csv", header, scan_rows())
    if misspelt == "field.range5":  # not a ranges column: the rest has a gap
        expected = "column 'field.ranges6': expected field.ranges5"
    else:
        expected = f"column '{misspelt}': expected field.ranges5 after field.ranges4"
    with pytest.raises(ReaderError, match=f"scan.csv: topic 'scan': {expected}"):
        read_scan_csv(path)


@pytest.mark.parametrize("stamp", ["18446744073709551615", "-5", "9223372036854775807"])
def test_csv_stamp_outside_ros_time(tmp_path, stamp):
    rows = scan_rows()
    rows[2][2] = stamp
    path = write_csv(tmp_path / "scan.csv", SCAN_HEADER, rows)
    with pytest.raises(
        ReaderError, match=f"data row 3, column 'field.header.stamp': {stamp} ns"
    ):
        read_scan_csv(path)


@pytest.mark.parametrize("column", ["field.angle_min", "field.angle_increment"])
@pytest.mark.parametrize("row", [0, 3])
def test_csv_nan_laser_geometry(tmp_path, column, row):
    rows = scan_rows()
    rows[row][SCAN_HEADER.index(column)] = "nan"
    path = write_csv(tmp_path / "scan.csv", SCAN_HEADER, rows)
    with pytest.raises(
        ReaderError, match=f"data row {row + 1}, column '{column}': nan; the laser"
    ):
        read_scan_csv(path)


def test_csv_geometry_change_warns(tmp_path):
    rows = scan_rows()
    rows[2][SCAN_HEADER.index("field.angle_min")] = "-1.4"
    path = write_csv(tmp_path / "scan.csv", SCAN_HEADER, rows)
    with pytest.warns(DataWarning, match="geometry changes in 1 row.*data row 3"):
        frame = read_scan_csv(path)
    assert frame.attrs["angle_min"] == -1.5


def laser_recording(angle_min=-1.5):
    stamps = np.arange(5) * 0.1 + 1.0
    frame = pd.DataFrame(
        {"stamp": stamps, **{f"range_{i:04d}": np.ones(5) for i in range(4)}}
    )
    frame.attrs.update(
        angle_min=angle_min, angle_increment=0.5, range_min=0.0, range_max=30.0
    )
    odom = pd.DataFrame(
        {
            "stamp": stamps,
            **dict.fromkeys(["x", "y", "qx", "qy", "qz", "vx", "vy", "wz"], 0.0),
            "qw": 1.0,
        }
    )[["stamp", "x", "y", "qx", "qy", "qz", "qw", "vx", "vy", "wz"]]
    return {"scan": frame, "odom": odom}


@pytest.mark.filterwarnings("ignore:.*geometry changes:seq2seq_pose.DataWarning")
def test_bag_nan_laser_geometry(tmp_path):
    path = tmp_path / "run.bag"
    write_bag(laser_recording(np.nan), path)
    with pytest.raises(ReaderError, match="run.bag: .*angle_min = nan is not finite"):
        read_bag(path)


# ------------------------------------------------------------------ CARMEN
ROBOT = (
    "ROBOTLASER1 0 {start} {fov} {res} 30.0 0.01 0 3 7.0 8.0 9.0 0 0.1 0.0 0.0 "
    "0.2 0.1 0.02 0.5 0.1 0.3 0.2 0.1 {t} host {t}"
)


def robot_log(path, lines):
    path.write_text("\n".join(lines) + "\n")
    return path


def robot_line(t, start="-1.0", fov="2.0", res="1.0"):
    return ROBOT.format(start=start, fov=fov, res=res, t=t)


@pytest.mark.parametrize(
    "field, kwargs",
    [
        ("start_angle", {"start": "nan"}),
        ("fov", {"fov": "nan"}),
        ("angular_resolution", {"res": "nan"}),
        ("angular_resolution", {"res": "inf"}),
    ],
)
def test_carmen_nan_robotlaser_geometry(tmp_path, field, kwargs):
    lines = [robot_line(10.0), robot_line(10.1, **kwargs)]
    path = robot_log(tmp_path / "r.log", lines)
    with pytest.raises(
        ReaderError, match=f"r.log: line 2: ROBOTLASER1 {field} .* is not finite"
    ):
        read_carmen(path)


def test_carmen_geometry_change_warns(tmp_path):
    lines = [robot_line(10.0), robot_line(10.1), robot_line(10.2, res="0.5")]
    path = robot_log(tmp_path / "r.log", lines)
    with pytest.warns(DataWarning, match="r.log: the ROBOTLASER1 geometry .*line 3"):
        rec = read_carmen(path)
    assert rec["scan"].attrs["angle_increment"] == 1.0


def test_carmen_nan_fov_argument(tmp_path):
    line = "FLASER 3 1.0 2.0 3.0 0.1 0.2 0.3 0.0 0.0 0.0 10.05 host 10.06"
    path = robot_log(tmp_path / "f.log", [line])
    with pytest.raises(ReaderError, match="f.log: .*angle_min = nan is not finite"):
        read_carmen(path, fov=float("nan"))


@pytest.mark.parametrize(
    "line, expected",
    [
        ("FLASER 3 1.0 0_4 3.0 0.1 0.2 0.3 0.0 0.0 0.0 10.05 host 10.06", "'0_4'"),
        ("FLASER 1_1 " + "1.0 " * 11 + "0.1 0.2 0.3 0.0 0.0 0.0 10.05 host 10.06", ""),
        ("ODOM 0.0 0.0 0.0 0.5 0.1 0.0 1_0.00 host 10.01", "'1_0.00'"),
    ],
    ids=["range", "count", "stamp"],
)
def test_carmen_underscore_literals(tmp_path, line, expected):
    path = robot_log(tmp_path / "u.log", [robot_line(9.0), line])
    with pytest.raises(ReaderError, match=f"u.log: line 2: .*{expected}"):
        read_carmen(path)


# ------------------------------------------------------------------ TUM, relations
def test_tum_underscore_literal(tmp_path):
    path = tmp_path / "p.tum"
    path.write_text("0.0 0 0 0 0 0 0 1\n0.1 0_4 0 0 0 0 0 1\n")
    with pytest.raises(ReaderError, match="line 2, field 2: '0_4' is not a number"):
        read_tum(path)


def test_relations_underscore_literal(tmp_path):
    path = tmp_path / "r.relations"
    path.write_text("1.0 2.0 0.1 0.0 0 0 0 0.0\n1.0 2.0 0_4 0.0 0 0 0 0.0\n")
    with pytest.raises(ReaderError, match="line 2: not 8 numbers .*field 3, '0_4'"):
        read_relations(path)


# ------------------------------------------------------------------ special files
READERS = {
    "recording.log": read_recording,
    "recording.bag": read_recording,
    "bag.bag": read_bag,
    "carmen.log": read_carmen,
    "scan.csv": lambda p: read_topic_csv({"/scan": p}),
    "poses.tum": read_tum,
    "r.relations": read_relations,
}


@pytest.fixture
def specials(tmp_path):
    def make(kind, name):
        path = tmp_path / f"{kind}-{name}"
        if kind == "fifo":
            os.mkfifo(path)
        elif kind == "zero":
            path.symlink_to("/dev/zero")
        else:
            path.symlink_to(path)
        return path

    return make


EXPECTED = {
    "fifo": "a FIFO \\(named pipe\\), not a regular file",
    "zero": "a character device, not a regular file",
    "loop": "a symbolic link loop",
}


@pytest.mark.parametrize("kind", sorted(EXPECTED))
@pytest.mark.parametrize("name", sorted(READERS))
def test_special_files(specials, kind, name):
    path = specials(kind, name)
    with pytest.raises(ReaderError, match=f"{path.name}.*{EXPECTED[kind]}"):
        READERS[name](path)


@pytest.mark.parametrize("kind", sorted(EXPECTED))
def test_special_config_files(specials, kind):
    path = specials(kind, "c.toml")
    with pytest.raises(ConfigError, match=f"c.toml.*{EXPECTED[kind]}"):
        load_config(path)


# ------------------------------------------------------------------ configs
def test_config_huge_integer_names_the_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[sync]\ntolerance = " + "9" * 5000 + "\n")
    with pytest.raises(ConfigError, match="c.toml is not a valid config: .*digits"):
        load_config(path)


@pytest.mark.parametrize("opener, closer", [("[", "]"), ("{a=", "}")])
def test_config_nested_too_deeply(tmp_path, opener, closer):
    path = tmp_path / "c.toml"
    path.write_text("x = " + opener * 100_000 + "1" + closer * 100_000 + "\n")
    with pytest.raises(ConfigError, match="c.toml: arrays or tables nested too deeply"):
        load_config(path)
