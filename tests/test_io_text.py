"""Text readers: rostopic CSV exports, CARMEN logs, benchmark relations, and
``read_recording``'s choice of reader."""

import gzip
import re
from importlib.resources import files

import numpy as np
import pandas as pd
import pytest
from conftest import make_toy_recording

from seq2seq_pose import ReaderError, RecordingError
from seq2seq_pose.io import (
    read_carmen,
    read_recording,
    read_relations,
    read_topic_csv,
    write_bag,
)
from seq2seq_pose.io._frames import split_stamps
from seq2seq_pose.io._relations import relation_errors
from seq2seq_pose.recording import ENCODER_FIELDS, range_field

DATA = files("seq2seq_pose.datasets") / "data"
MIT_LOG = DATA / "mit_csail" / "mit-csail.clf.gz"
MIT_RELATIONS = DATA / "mit_csail" / "mit-csail.relations"
INTEL_RELATIONS = DATA / "intel" / "intel.relations"
INTEL_CORRECTED = DATA / "intel" / "intel-corrected.log.gz"


# ------------------------------------------------------------------ CSV exports
def _header_columns(frame):
    sec, nanosec = split_stamps(frame["stamp"].to_numpy())
    ns = sec * 1_000_000_000 + nanosec
    return {
        "%time": ns + 1000,  # receive time: never used
        "field.header.seq": np.arange(len(frame)),
        "field.header.stamp": ns,
        "field.header.frame_id": "base_link",
    }


def _export(frame, kind):
    """The table ``rostopic echo -p`` prints for a data-model frame."""
    columns = _header_columns(frame)
    if kind == "laser":
        g = frame.attrs
        n = frame.shape[1] - 1
        columns.update({
            "field.angle_min": g["angle_min"],
            "field.angle_max": g["angle_min"] + (n - 1) * g["angle_increment"],
            "field.angle_increment": g["angle_increment"],
            "field.time_increment": 0.0,
            "field.scan_time": 0.0,
            "field.range_min": g["range_min"],
            "field.range_max": g["range_max"],
        })  # fmt: skip
        columns.update({f"field.ranges{i}": frame[range_field(i)] for i in range(n)})
    elif kind == "odom":
        pose = "field.pose.pose."
        columns.update({
            f"{pose}position.x": frame["x"], f"{pose}position.y": frame["y"],
            f"{pose}position.z": 0.0,
            **{f"{pose}orientation.{a}": frame[f"q{a}"] for a in "xyzw"},
            **{f"field.pose.covariance{i}": 0.0 for i in range(36)},
            "field.twist.twist.linear.x": frame["vx"],
            "field.twist.twist.linear.y": frame["vy"],
            "field.twist.twist.linear.z": 0.0,
            "field.twist.twist.angular.x": 0.0, "field.twist.twist.angular.y": 0.0,
            "field.twist.twist.angular.z": frame["wz"],
        })  # fmt: skip
    elif kind == "pose":
        yaw = frame["yaw"].to_numpy()
        columns.update({
            "field.pose.position.x": frame["x"], "field.pose.position.y": frame["y"],
            "field.pose.position.z": 0.0, "field.pose.orientation.x": 0.0,
            "field.pose.orientation.y": 0.0,
            "field.pose.orientation.z": np.sin(yaw / 2),
            "field.pose.orientation.w": np.cos(yaw / 2),
        })  # fmt: skip
    elif kind == "joint_state":
        angles = frame[list(ENCODER_FIELDS)].to_numpy() * 2 * np.pi / 27592
        columns.update({f"field.name{k}": f"wheel_{k + 1}" for k in range(4)})
        columns.update({f"field.position{k}": angles[:, k] for k in range(4)})
    return pd.DataFrame(columns)


def _write_exports(recording, folder):
    kinds = {"odom": "odom", "scan": "laser", "scan2": "laser",
             "encoders": "joint_state", "ground_truth": "pose"}  # fmt: skip
    folder.mkdir(exist_ok=True)
    for topic, kind in kinds.items():
        _export(recording[topic], kind).to_csv(folder / f"{topic}.csv", index=False)
    return folder


@pytest.fixture(scope="module")
def toy():
    return make_toy_recording(duration=2.0)


def test_csv_folder_reads_every_message_type(tmp_path, toy):
    rec = read_topic_csv(_write_exports(toy, tmp_path / "csv"))
    assert sorted(rec) == sorted(toy)
    for topic, frame in toy.items():
        got = rec[topic]
        assert list(got.columns) == list(frame.columns)
        np.testing.assert_allclose(got["stamp"], frame["stamp"], rtol=0, atol=5e-10)
        np.testing.assert_allclose(
            got.drop(columns="stamp"), frame.drop(columns="stamp"), rtol=1e-14
        )
    assert rec["scan"].attrs == pytest.approx(toy["scan"].attrs)


def test_csv_mapping_and_agreement_with_the_bag(tmp_path, toy):
    _write_exports(toy, tmp_path)
    rec = read_topic_csv(
        {"/odom": tmp_path / "odom.csv", "/front/scan": tmp_path / "scan.csv"}
    )
    assert sorted(rec) == ["front_scan", "odom"]
    bag = read_recording(write_bag(toy, tmp_path / "run.bag"))
    pd.testing.assert_frame_equal(rec["odom"], bag["odom"])


def test_csv_four_wheel_omni_delta(tmp_path):
    frame = pd.DataFrame({"stamp": [1.0, 1.05, 1.1]})
    table = _header_columns(frame)
    deltas = np.array([[0.1, 0.2, 0.3, 0.4]] * 3)
    table.update({f"field.dtheta{k + 1}": deltas[:, k] for k in range(4)})
    pd.DataFrame(table).to_csv(tmp_path / "encoders.csv", index=False)
    rec = read_topic_csv(tmp_path)
    ticks = rec["encoders"][list(ENCODER_FIELDS)].to_numpy()
    np.testing.assert_allclose(ticks, np.cumsum(deltas, axis=0) * 27592 / (2 * np.pi))


@pytest.mark.parametrize(
    "kind, dropped",
    [
        ("laser", ["field.range_max"]),
        ("laser", ["field.angle_increment", "field.range_min"]),
        ("omni", ["field.dtheta3"]),
    ],
)
def test_csv_layout_lacking_a_column_it_needs(tmp_path, toy, kind, dropped):
    if kind == "laser":
        table = _export(toy["scan"].iloc[:3], "laser")
    else:
        table = _header_columns(pd.DataFrame({"stamp": [1.0, 1.05]}))
        table.update({f"field.dtheta{k}": [0.1, 0.2] for k in range(1, 5)})
        table = pd.DataFrame(table)
    table.drop(columns=dropped).to_csv(tmp_path / "topic.csv", index=False)
    name = {"laser": "LaserScan", "omni": "FourWheelOmniDelta"}[kind]
    with pytest.raises(
        ReaderError,
        match=rf"topic.csv: topic 'topic': a {name} export needs .*"
        + re.escape(str(dropped)),
    ):
        read_topic_csv(tmp_path)


def test_csv_without_header_stamp(tmp_path, toy):
    table = _export(toy["odom"], "odom").drop(columns="field.header.stamp")
    table.to_csv(tmp_path / "odom.csv", index=False)
    with pytest.raises(ReaderError, match=r"odom.csv: topic 'odom': no 'field.header"):
        read_topic_csv(tmp_path)


def test_csv_short_row_and_non_numbers(tmp_path, toy):
    path = tmp_path / "odom.csv"
    _export(toy["odom"].iloc[:4], "odom").to_csv(path, index=False)
    lines = path.read_text().splitlines()
    path.write_text("\n".join([*lines[:3], lines[3].rsplit(",", 5)[0], lines[4]]))
    with pytest.raises(ReaderError, match=r"data row 3, column 'field.twist"):
        read_topic_csv(tmp_path)
    fields = lines[2].split(",")
    fields[5] = "abc"  # field.pose.pose.position.y
    path.write_text("\n".join([lines[0], lines[1], ",".join(fields)]))
    with pytest.raises(ReaderError, match="data row 2, column '.*position.y': 'abc'"):
        read_topic_csv(tmp_path)
    for row in (1, 3):  # one field too many, in the first or a later row
        extra = [*lines[:row], lines[row] + ",1.0", *lines[row + 1 :]]
        path.write_text("\n".join(extra))
        with pytest.raises(ReaderError, match="odom.csv: topic 'odom': malformed CSV"):
            read_topic_csv(tmp_path)


def test_csv_nan_readings_are_kept(tmp_path, toy):
    scan = toy["scan"].iloc[:3].copy()
    scan.iloc[1, 5] = np.nan
    table = _export(scan, "laser")
    table.to_csv(tmp_path / "scan.csv", index=False, na_rep="nan")
    got = read_topic_csv(tmp_path)["scan"]
    assert np.isnan(got.iloc[1, 5]) and np.isfinite(got.iloc[0, 5])
    assert np.isinf(got.to_numpy()).sum() == np.isinf(scan.to_numpy()).sum()


def test_csv_bad_files(tmp_path):
    with pytest.raises(ReaderError, match="no such file"):
        read_topic_csv({"odom": tmp_path / "missing.csv"})
    (tmp_path / "empty.csv").touch()
    with pytest.raises(
        ReaderError, match="empty.csv: topic 'empty': the file is empty"
    ):
        read_topic_csv(tmp_path)
    (tmp_path / "empty.csv").write_text("%time,field.header.stamp,field.data\n1,2,3\n")
    with pytest.raises(ReaderError, match="no supported message type"):
        read_topic_csv(tmp_path)
    with pytest.raises(ReaderError, match="not a folder"):
        read_topic_csv(tmp_path / "nowhere")
    with pytest.raises(ReaderError, match="no .csv files"):
        read_topic_csv((tmp_path / "sub").mkdir() or tmp_path / "sub")


# ------------------------------------------------------------------ CARMEN logs
@pytest.fixture(scope="module")
def mit():
    return read_carmen(MIT_LOG)


def test_mit_csail_log(mit):
    assert sorted(mit) == ["odom", "scan"]
    scan, odom = mit["scan"], mit["odom"]
    assert scan.shape == (1988, 1 + 361)
    assert scan.attrs["angle_min"] == pytest.approx(-np.pi / 2)
    assert scan.attrs["angle_increment"] == pytest.approx(np.radians(0.5))
    assert scan["range_0000"].iloc[0] == 1.40
    # No ODOM lines: the raw odometry of each laser line, at the laser stamps.
    np.testing.assert_array_equal(odom["stamp"], scan["stamp"])
    assert odom[["x", "y"]].iloc[0].tolist() == [576.536523, 0.106594]
    yaw = 2 * np.arctan2(odom["qz"], odom["qw"])
    assert yaw.iloc[0] == pytest.approx(-2.255213)
    assert (odom[["vx", "vy", "wz"]] == 0).all().all()


def test_mit_csail_raw_odometry_scores_the_published_figure(mit):
    # Kümmerle et al. (2009): raw odometry on MIT CSAIL, 1.681 +- 5.292 m, 5.1 deg.
    odom = mit["odom"]
    yaw = 2 * np.arctan2(odom["qz"], odom["qw"])
    poses = np.column_stack([odom["x"], odom["y"], yaw])
    trans, rot = relation_errors(odom["stamp"], poses, read_relations(MIT_RELATIONS))
    assert trans.mean() == pytest.approx(1.681, abs=0.001)
    assert trans.std() == pytest.approx(5.292, abs=0.001)
    assert np.degrees(rot.mean()) == pytest.approx(5.1, abs=0.05)


def test_corrected_intel_log_laser_poses():
    from seq2seq_pose import DataWarning

    with pytest.warns(DataWarning):  # out of time order at 4 places
        rec = read_carmen(INTEL_CORRECTED, laser_poses=True)
    assert rec["scan"].shape == (910, 181) and rec["scan_pose"].shape == (910, 4)
    assert list(rec["scan_pose"].columns) == ["stamp", "x", "y", "yaw"]
    assert rec["scan"].attrs["carmen_params"]["robot_frontlaser_offset"] == "0.0"


LOG = """\
# a hand-written log
PARAM robot_frontlaser_offset 0.0 nohost 0
SYNC whatever 1 2 3
ODOM 0.0 0.0 0.0 0.5 0.1 0.0 10.00 host 10.01
FLASER 3 1.0 2.0 3.0 0.1 0.2 0.3 0.0 0.0 0.0 10.05 host 10.06
RLASER 2 4.0 5.0 0.1 0.2 0.3 0.0 0.0 0.0 10.07 host 10.08
ODOM 0.1 0.0 0.01 0.5 0.1 0.0 10.10 host 10.11
TRUEPOS 0.1 0.0 0.01 0.1 0.0 0.01 10.10 host 10.11
ROBOTLASER1 0 -1.0 2.0 1.0 30.0 0.01 0 3 7.0 8.0 9.0 0 0.1 0.0 0.0 0.2 0.1 0.02 0.5 0.1 0.3 0.2 0.1 10.12 host 10.13
FLASER 3 1.5 2.5 3.5 0.2 0.2 0.3 0.1 0.0 0.0 10.15 host 10.16
"""  # noqa: E501


def test_synthetic_log_every_message_type(tmp_path):
    path = tmp_path / "run.log"
    path.write_text(LOG)
    rec = read_carmen(path, laser_poses=True)
    assert sorted(rec) == [
        "ground_truth", "odom", "scan", "scan_pose", "scan_rear", "scan_rear_pose",
        "scan_robotlaser1", "scan_robotlaser1_pose",
    ]  # fmt: skip
    assert rec["scan"]["stamp"].tolist() == [10.05, 10.15]
    assert rec["scan"].iloc[1, 1:].tolist() == [1.5, 2.5, 3.5]
    assert rec["scan"].attrs["angle_increment"] == pytest.approx(np.pi / 2)
    assert rec["scan_rear"].shape == (1, 3)
    odom = rec["odom"]  # from the ODOM lines, velocities tv and rv
    assert odom["stamp"].tolist() == [10.0, 10.1]
    assert odom[["vx", "vy", "wz"]].iloc[0].tolist() == [0.5, 0.0, 0.1]
    robot = rec["scan_robotlaser1"]
    assert robot.iloc[0, 1:].tolist() == [7.0, 8.0, 9.0]
    assert robot.attrs["angle_min"] == -1.0 and robot.attrs["range_max"] == 30.0
    assert rec["scan_robotlaser1_pose"][["x", "y", "yaw"]].iloc[0].tolist() == [
        0.2, 0.1, 0.02]  # fmt: skip
    assert rec["ground_truth"][["x", "y", "yaw"]].iloc[0].tolist() == [0.1, 0.0, 0.01]
    gz = tmp_path / "run.log.gz"
    gz.write_bytes(gzip.compress(LOG.encode()))
    for topic, frame in read_carmen(gz, laser_poses=True).items():
        pd.testing.assert_frame_equal(frame, rec[topic])


def test_robotlaser_alone_is_the_scan(tmp_path):
    lines = [ln for ln in LOG.splitlines() if ln.startswith("ROBOTLASER1")]
    (tmp_path / "r.log").write_text("\n".join(lines))
    rec = read_carmen(tmp_path / "r.log")
    assert sorted(rec) == ["odom", "scan"]
    assert rec["odom"]["x"].tolist() == [0.2]  # the robot pose of the line


@pytest.mark.parametrize(
    "bad, message",
    [
        (
            "FLASER 3 1.0 2.0 0.1 0.2 0.3 0.0 0.0 0.0 10.05 host 10.06",
            "fields, expected 14",
        ),
        ("FLASER x 1.0", "number of readings"),
        ("FLASER 3 1.0 2.0 oops 0.1 0.2 0.3 0.0 0.0 0.0 10.05 host 10.06", "'oops'"),
        ("FLASER 2 1.0 2.0 0.1 0.2 0.3 0.0 0.0 0.0 10.05 host 10.06", "2 beams"),
        ("ODOM 0.0 0.0 0.0 0.5 0.1 10.00 host 10.01", "ODOM line with 9 fields"),
        ("ROBOTLASER1 0 -1.0 2.0 1.0 30.0 0.01 0 3 7.0", "ROBOTLASER1"),
        ("FLASER 0 0.1 0.2 0.3 0.0 0.0 0.0 10.05 host 10.06", "FLASER .*0 readings"),
        ("ODOM 0.0 0.0 0.0 0.5 0.1 0.0 nan host 10.01", "ODOM timestamp nan is not"),
        ("RLASER 1 1.0 0.1 0.2 0.3 0.0 0.0 0.0 inf host 1", "RLASER timestamp inf"),
        ("TRUEPOS 0 0 0 0 0 0 -inf host 1", "TRUEPOS timestamp -inf"),
    ],
)
def test_malformed_line_names_its_number(tmp_path, bad, message):
    lines = LOG.splitlines()
    lines.insert(5, bad)
    (tmp_path / "bad.log").write_text("\n".join(lines))
    with pytest.raises(ReaderError, match=rf"bad.log: line 6: .*{message}"):
        read_carmen(tmp_path / "bad.log")


def test_carmen_bad_files(tmp_path):
    with pytest.raises(ReaderError, match="no such file"):
        read_carmen(tmp_path / "none.log")
    (tmp_path / "empty.log").touch()
    with pytest.raises(ReaderError, match="empty"):
        read_carmen(tmp_path / "empty.log")
    (tmp_path / "params.log").write_text("PARAM a 1\n# nothing else\n")
    with pytest.raises(ReaderError, match="no FLASER"):
        read_carmen(tmp_path / "params.log")
    data = MIT_LOG.read_bytes()
    (tmp_path / "cut.clf.gz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ReaderError, match="cut.clf.gz: cannot read past line"):
        read_carmen(tmp_path / "cut.clf.gz")
    # a gzip header, then a deflate block of the invalid type 3 (zlib.error)
    corrupt = b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\xff\xff\xff\xff\xff"
    (tmp_path / "corrupt.log.gz").write_bytes(corrupt)
    with pytest.raises(ReaderError, match="corrupt.log.gz: cannot read past line 0"):
        read_carmen(tmp_path / "corrupt.log.gz")


# -------------------------------------------------------------------- relations
def test_read_relations():
    rel = read_relations(INTEL_RELATIONS)
    assert rel.shape == (2984, 5) and list(rel.columns) == ["t1", "t2", "x", "y", "yaw"]
    first = rel.iloc[0].tolist()
    assert first == [976052905.167303, 976052911.885496, -0.05699, -0.12843, -1.68221]


def test_malformed_relations(tmp_path):
    path = tmp_path / "x.relations"
    path.write_text("# comment\n1 2 0 0 0 0 0 0\n1 2 0 0 0 0 0\n")
    with pytest.raises(ReaderError, match="x.relations: line 3: 7 fields"):
        read_relations(path)
    path.write_text("1 2 0 0 0 0 0 zero\n")
    with pytest.raises(ReaderError, match="line 1: not 8 numbers"):
        read_relations(path)
    for bad in ("nan", "inf", "1e999"):
        path.write_text(f"1 2 0 0 0 0 0 0\n1 2 {bad} 0 0 0 0 0\n")
        with pytest.raises(ReaderError, match="x.relations: line 2: a NaN or inf"):
            read_relations(path)
    path.write_text("\n")
    with pytest.raises(ReaderError, match="no relations"):
        read_relations(path)


def test_relation_errors_in_the_frame_of_t1():
    rel = pd.DataFrame({"t1": [0.0, 0.0], "t2": [1.0, 2.0], "x": [1.0, 2.0],
                        "y": [0.0, 0.0], "yaw": [0.0, 0.5]})  # fmt: skip
    # Facing +y: moving 1 m forward is +1 in y; the second pose is off by 0.3 m
    # sideways and 0.1 rad.
    poses = [[5.0, 5.0, np.pi / 2], [5.0, 6.0, np.pi / 2], [4.7, 7.0, np.pi / 2 + 0.6]]
    trans, rot = relation_errors([0.0, 1.0, 2.0], poses, rel)
    np.testing.assert_allclose(trans, [0.0, 0.3], atol=1e-12)
    np.testing.assert_allclose(rot, [0.0, 0.1], atol=1e-12)
    with pytest.raises(RecordingError, match="no pose within"):
        relation_errors([0.0, 1.0, 2.5], poses, rel)


# ------------------------------------------------------------------ dispatching
def test_read_recording_picks_the_reader(tmp_path, toy):
    log = tmp_path / "run.clf"
    log.write_text(LOG)
    assert "scan_rear" in read_recording(log)
    assert sorted(read_recording(MIT_LOG)) == ["odom", "scan"]
    folder = _write_exports(toy, tmp_path / "csv")
    assert sorted(read_recording(folder)) == sorted(toy)
    assert list(read_recording(folder / "odom.csv")) == ["odom"]
    gz = tmp_path / "wheel_odom.csv.gz"
    gz.write_bytes(gzip.compress((folder / "odom.csv").read_bytes()))
    assert list(read_recording(gz)) == ["wheel_odom"]
    assert sorted(read_recording(write_bag(toy, tmp_path / "a.bag"))) == sorted(toy)
    ros2 = write_bag(toy, tmp_path / "b", version=2)
    assert list(read_recording(ros2, topics=["/odom"])) == ["odom"]
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ReaderError, match="unknown file type"):
        read_recording(tmp_path / "notes.txt")
    with pytest.raises(ReaderError, match="no such file"):
        read_recording(tmp_path / "missing.bag")
    with pytest.raises(ReaderError, match="neither a ROS 2 bag"):
        read_recording((tmp_path / "void").mkdir() or tmp_path / "void")
