"""Issue 24, readers: gzip bombs, numbers Python reads but no file means,
values no robot produces, special files and empty topics; each a one-line
ReaderError naming the file (and topic and message), or the documented
DataWarning."""

import gzip
import os
import shutil
import struct
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from bad_input import cases
from hypothesis import given
from strategies import gzip_bomb, non_physical_value

from seq2seq_pose import DataWarning, ReaderError
from seq2seq_pose.io import (
    describe_recording,
    read_bag,
    read_carmen,
    read_optiodom,
    read_recording,
    read_topic_csv,
    write_bag,
)
from seq2seq_pose.io._files import INFLATE_FLOOR, MAX_LINE, text_lines

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "seq2seq_pose" / "datasets" / "data"


def bomb(path, unit: bytes, inflated: int) -> Path:
    """A multi-member gzip file of ``unit`` repeated to ``inflated`` bytes."""
    chunk = unit * ((1 << 20) // len(unit))
    member = gzip.compress(chunk, 9)
    path.write_bytes(member * (inflated // len(chunk)))
    return path


# ------------------------------------------------------------------ gzip bombs
SMALL_FLOOR = 1 << 20  # in-process tests refuse bombs past 1 MiB: faster


@pytest.fixture
def small_floor(monkeypatch):
    monkeypatch.setattr("seq2seq_pose.io._files.INFLATE_FLOOR", SMALL_FLOOR)


BOMBS = {
    "zeros": (b"\0", "(a gzip bomb|longer than)"),
    "newlines": (b"\n", "inflates more than 1?0+ times"),
    "lines": (b"ODOM 0 0 0 0 0 0 1.0 host 1.0\n", "inflates more than 1?0+ times"),
}


@pytest.mark.parametrize("kind", sorted(BOMBS))
def test_carmen_gzip_bomb_is_a_reader_error(tmp_path, kind, small_floor):
    unit, words = BOMBS[kind]
    path = bomb(tmp_path / "run.log.gz", unit, 2 << 30)  # 2 GiB inflated
    assert path.stat().st_size < 10 << 20
    with pytest.raises(ReaderError, match=f"run.log.gz: .*{words}"):
        read_carmen(path)
    with pytest.raises(ReaderError, match="run.log.gz: .*gzip bomb|longer than"):
        describe_recording(path)


def test_csv_and_optiodom_gzip_bombs(tmp_path, small_floor):
    csv = bomb(tmp_path / "scan.csv.gz", b"0,", 4 << 30)
    with pytest.raises(ReaderError, match=r"scan.csv.gz: .*a gzip bomb\?"):
        read_recording(csv)
    run = bomb(tmp_path / "s_run-01.csv.gz", b"0,0,0,0,0,0,0,0\n", 4 << 30)
    with pytest.raises(ReaderError, match=r"s_run-01.csv.gz: .*a gzip bomb\?"):
        read_optiodom(run)
    with pytest.raises(ReaderError, match=r"s_run-01.csv.gz: .*a gzip bomb\?"):
        read_optiodom(run.open("rb"))  # a file object too


def test_real_gzipped_files_are_within_the_bounds():
    for path in sorted(DATA.glob("*/*.gz")):
        with gzip.open(path) as fh:
            inflated = len(fh.read())
        assert inflated < 5 * path.stat().st_size  # the bound is 10 times
    assert len(read_carmen(DATA / "mit_csail" / "mit-csail.clf.gz")["scan"]) == 1988


def test_a_small_gzip_file_may_inflate_well(tmp_path):
    # below INFLATE_FLOOR any ratio is fine: short logs of repeated lines
    path = tmp_path / "still.log.gz"
    line = b"ODOM 1.0 2.0 0.5 0.0 0.0 0.0 {t} host {t}\n"
    text = b"".join(line.replace(b"{t}", b"%d" % t) for t in range(50_000))
    assert len(text) < INFLATE_FLOOR
    path.write_bytes(gzip.compress(text))
    assert len(read_carmen(path)["odom"]) == 50_000


def test_long_lines_and_blank_lines(tmp_path):
    path = tmp_path / "long.log"
    path.write_text("# a log\n" + "9" * (MAX_LINE + 1) + "\n")
    with pytest.raises(ReaderError, match="long.log: line 2 is longer than"):
        read_carmen(path)
    blank = tmp_path / "blank.log"
    blank.write_text("\n \n\t\nODOM 0 0 0 0 0 0 1.0 host 1.0\n\n")
    assert [n for n, _ in text_lines(blank)] == [4]


@pytest.mark.parametrize("kind", sorted(BOMBS))
def test_gzip_bomb_memory_in_a_fresh_process(tmp_path, kind):
    """Peak memory of refusing a 2 GiB bomb stays far below 600 MB."""
    path = bomb(tmp_path / "run.log.gz", BOMBS[kind][0], 2 << 30)
    # The peak of the child's own memory (VmHWM: reset by exec, unlike
    # ru_maxrss, which counts the forked image of a large test worker).
    code = textwrap.dedent(
        f"""
        from seq2seq_pose import ReaderError
        from seq2seq_pose.io import read_recording
        try:
            read_recording({str(path)!r})
        except ReaderError as exc:
            print(exc)
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                print("peak", line.split()[1])
        """
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env
    )
    out = proc.stdout
    assert proc.returncode == 0 and "run.log.gz" in out, out
    peak = [int(ln.split()[1]) for ln in out.splitlines() if ln.startswith("peak ")]
    assert peak and peak[0] < 600 * 1024, out  # KiB


@given(bomb=gzip_bomb(min_inflated=2 * SMALL_FLOOR))
@cases(12)
def test_property_gzip_bombs_are_refused(tmp_path_factory, bomb):
    path = tmp_path_factory.mktemp("bomb") / "run.log.gz"
    path.write_bytes(bomb.data)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("seq2seq_pose.io._files.INFLATE_FLOOR", SMALL_FLOOR)
        with pytest.raises(ReaderError, match=r"run.log.gz: .*(gzip bomb|longer)"):
            read_carmen(path)


# ------------------------------------------------------------------ underscores
def test_optiodom_underscore_names_file_line_and_column(tmp_path):
    run = tmp_path / "s_run-01.csv"
    run.write_text("0.0,0.1,0,0,0,0,0,0\n0.1,0_4,0,0,0,0,0,0\n")
    with pytest.raises(
        ReaderError, match=r"s_run-01.csv, line 2: non-numeric field '0_4' in column 2"
    ):
        read_optiodom(run)
    meta = tmp_path / "s_metadata.csv"
    meta.write_text("type,omni4\nLi,0_2,0.2\nDi,0.1,0.1,0.1,0.1\n")
    with pytest.raises(ReaderError, match=r"s_metadata.csv, line 2: non-numeric"):
        read_optiodom(DATA / "optiodom" / "080920201715_run-01.csv.gz", meta)


@pytest.mark.parametrize("token", ["0_4", "١٢", "1e1_0"])
def test_carmen_refuses_separators_and_other_digits(tmp_path, token):
    path = tmp_path / "u.log"
    path.write_text(f"ODOM {token} 0 0 0 0 0 1.0 host 1.0\n")
    with pytest.raises(ReaderError, match=r"u.log: line 1: ODOM field .* not a number"):
        read_carmen(path)


# ------------------------------------------------- values no robot produces
def bag_recording(k_range=2, k_quat=3):
    """Scans at 1000 + k s (exact), odometry at 1000.5 + k s, with one
    distinctive range (message k_range) and orientation (message k_quat), so
    that their bytes can be found in the written bag."""
    stamps = 1000.0 + np.arange(5)
    ranges = np.tile([1.0, 2.0, 3.0, 4.0], (5, 1))
    ranges[k_range, 1] = 7.125
    scan = pd.DataFrame(ranges, columns=[f"range_{i:04d}" for i in range(4)])
    scan.insert(0, "stamp", stamps)
    scan.attrs.update(angle_min=-1.5, angle_increment=0.5, range_min=0.0, range_max=30)
    odom = pd.DataFrame(
        {"stamp": stamps + 0.5, "x": 0.0, "y": 0.0, "qx": 0.0, "qy": 0.0,
         "qz": 0.6, "qw": 0.8, "vx": 0.0, "vy": 0.0, "wz": 0.0}
    )  # fmt: skip
    odom.loc[k_quat, ["qz", "qw"]] = [0.28, 0.96]
    return {"scan": scan, "odom": odom}


def flipped_bag(folder, version, field, message, value):
    """A bag with one value changed in its bytes, as a flipped bit would."""
    path = folder / ("run.bag" if version == 1 else "run")
    shutil.rmtree(path, ignore_errors=True)
    if path.is_file():
        path.unlink()
    write_bag(bag_recording(message, message), path, version=version)
    file = path if version == 1 else next(path.glob("*.mcap"))
    sec = 1000 + message
    if field in ("sec", "sec_far", "nanosec"):
        # ROS 1: seq, sec, nsec (seq tells the message from the bag's indexes)
        old = struct.pack("<II", sec, 0)
        old = struct.pack("<I", message) + old if version == 1 else old
        new_sec = int(value) if field == "sec" else sec | int(value)
        new_ns = int(value) if field == "nanosec" else 0
        new = old[:-8] + struct.pack("<iI" if new_sec < 0 else "<II", new_sec, new_ns)
    elif field == "range":
        old, new = struct.pack("<f", 7.125), struct.pack("<f", value)
    else:
        old, new = struct.pack("<d", 0.96), struct.pack("<d", value)
    data = file.read_bytes()
    assert data.count(old) == 1, (field, version)
    file.write_bytes(data.replace(old, new))
    return path


@pytest.mark.parametrize("version", [1, 2])
def test_bag_header_sec_0xffffffff(tmp_path, version):
    path = flipped_bag(tmp_path, version, "sec", 2, -1)
    with pytest.raises(
        ReaderError, match=r"run(.bag)?: topic '/scan', message 2: header stamp sec=-1"
    ):
        read_bag(path)


@pytest.mark.parametrize("version", [1, 2])
def test_bag_negative_ranges_warn_once_and_read_as_nan(tmp_path, version):
    path = flipped_bag(tmp_path, version, "range", 2, -2e38)
    with pytest.warns(DataWarning, match=r"'/scan': 1 negative range .* message 2"):
        scan = read_bag(path)["scan"]
    assert np.isnan(scan.iloc[2, 2]) and np.isfinite(scan.iloc[:, 1:]).sum().sum() == 19


@pytest.mark.parametrize("version", [1, 2])
def test_bag_quaternion_of_no_rotation(tmp_path, version):
    path = flipped_bag(tmp_path, version, "quaternion", 3, -5.5e303)
    with pytest.raises(ReaderError, match=r"topic '/odom', message 3: orientation"):
        read_bag(path)


def test_real_bags_pass_the_checks():
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)  # no negative range there
        rec = read_bag(DATA / "mit_csail" / "mit-csail.orig.bag")
    assert len(rec["scan"]) == 1988


@given(bad=non_physical_value())
@cases(40)
def test_property_non_physical_values(tmp_path_factory, bad):
    folder = tmp_path_factory.mktemp("flip")
    path = flipped_bag(folder, 1, bad.field, bad.message, bad.value)
    if bad.field == "range":
        with pytest.warns(DataWarning, match=f"message {bad.message} "):
            scan = read_bag(path)["scan"]
        assert np.isnan(scan.iloc[bad.message, 2])
        return
    topic = "/odom" if bad.field == "quaternion" else "/scan"
    with pytest.raises(ReaderError, match=f"run.bag: topic '{topic}', message"):
        read_bag(path)


def test_angle_increment_zero(tmp_path):
    rec = bag_recording()
    rec["scan"].attrs["angle_increment"] = 0.0
    write_bag(rec, tmp_path / "run.bag")
    with pytest.raises(ReaderError, match="run.bag: topic '/scan': angle_increment"):
        read_bag(tmp_path / "run.bag")
    log = tmp_path / "r.log"
    robot = (
        "ROBOTLASER1 0 -1.0 2.0 0.0 30.0 0.01 0 3 7.0 8.0 9.0 0 0.1 0.0 0.0 "
        "0.2 0.1 0.02 0.5 0.1 0.3 0.2 0.1 10.0 host 10.0\n"
    )
    log.write_text(robot)
    with pytest.raises(ReaderError, match="r.log: topic 'scan': angle_increment"):
        read_carmen(log)


def test_csv_quaternion_and_negative_range(tmp_path):
    head = "%time,field.header.seq,field.header.stamp,field.header.frame_id,"
    pose = head + ",".join(
        f"field.pose.{f}" for f in ("position.x", "position.y", "position.z",
        "orientation.x", "orientation.y", "orientation.z", "orientation.w")
    )  # fmt: skip
    path = tmp_path / "gt.csv"
    path.write_text(
        pose + "\n1,0,1000000000,map,0,0,0,0,0,0,1\n2,1,2000000000,map,0,0,0,0,0,0,3\n"
    )
    with pytest.raises(
        ReaderError, match=r"gt.csv: topic 'gt': message 1: orientation"
    ):
        read_topic_csv({"gt": path})


# ------------------------------------------------- special files, empty topics
@pytest.mark.parametrize(
    "make, words",
    [
        (lambda p: os.mkfifo(p), "a FIFO"),
        (lambda p: p.mkdir(), "a folder"),
        (lambda p: p.symlink_to("/dev/zero"), "a character device"),
        (lambda p: p.symlink_to(p), "a symbolic link loop"),
    ],
)
def test_describe_and_optiodom_name_the_kind_of_file(tmp_path, make, words):
    path = tmp_path / "x_run-01.csv"
    make(path)
    with pytest.raises(ReaderError, match=f"x_run-01.csv: {words}"):
        read_optiodom(path)
    if words != "a folder":  # a folder may be a bag or a folder of CSVs
        with pytest.raises(ReaderError, match=f"x_run-01.csv: {words}"):
            describe_recording(path)


def test_empty_laser_topic_is_not_an_unsupported_type(tmp_path):
    from rosbags.rosbag1 import Reader, Writer

    from seq2seq_pose.io._bag import _typestore
    from seq2seq_pose.io._describe import format_description

    write_bag({"odom": bag_recording()["odom"]}, tmp_path / "odom.bag")
    path, store = tmp_path / "empty.bag", _typestore(1)
    with Writer(path) as writer, Reader(tmp_path / "odom.bag") as source:
        writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=store)
        writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        odom = writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=store)
        for _, stamp, raw in source.messages():
            writer.write(odom, stamp, raw)
    info = describe_recording(path)
    why = {t["topic"]: t.get("not_read") for t in info["topics"]}
    assert why == {
        "/chatter": "unsupported type",
        "/odom": None,
        "/scan": "no messages",
    }
    text = format_description(info)
    assert (
        "/scan (sensor_msgs/msg/LaserScan): 0 messages  [not read: no messages]" in text
    )
