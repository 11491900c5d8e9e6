"""read_bag / write_bag: the real Intel bag, round trips, and bad input."""

import shutil
from importlib.resources import files

import numpy as np
import pandas as pd
import pytest
from conftest import make_toy_recording

from seq2seq_pose import DataWarning, ReaderError, RecordingError
from seq2seq_pose.io import _bag, _bag_write, read_bag, read_recording, write_bag
from seq2seq_pose.recording import ODOM_FIELDS, range_field

INTEL_BAG = files("seq2seq_pose.datasets") / "data" / "intel" / "intel.orig.bag"


@pytest.fixture(scope="module")
def intel():
    return read_bag(INTEL_BAG)


@pytest.fixture(scope="module")
def toy():
    return make_toy_recording(duration=3.0)


# ----------------------------------------------------------------- the Intel bag
def test_intel_topics_and_shapes(intel):
    assert sorted(intel) == ["odom", "scan"]  # /tf, /tf_static skipped
    assert intel["scan"].shape == (13631, 1 + 180)
    assert intel["odom"].shape == (26915, 1 + len(ODOM_FIELDS))
    assert list(intel["odom"].columns) == ["stamp", *ODOM_FIELDS]
    assert list(intel["scan"].columns[1:3]) == [range_field(0), range_field(1)]
    assert all(f.dtypes.eq(np.float64).all() for f in intel.values())


def test_intel_laser_geometry_in_attrs(intel):
    attrs = intel["scan"].attrs
    assert attrs["angle_min"] == pytest.approx(-np.pi / 2)
    assert attrs["angle_increment"] == pytest.approx(np.pi / 179)
    assert attrs["range_max"] == 80.0
    assert attrs["range_min"] == pytest.approx(0.1)


def test_intel_header_stamps_and_values(intel):
    odom, scan = intel["odom"], intel["scan"]
    # The first odometry header: sec=976052857, nanosec=337283969.
    assert odom["stamp"].iloc[0] == 976052857 + 337283969e-9
    assert np.all(np.diff(odom["stamp"]) > 0) and np.all(np.diff(scan["stamp"]) > 0)
    assert odom["qz"].iloc[0] == pytest.approx(-0.0012289996906113586)
    assert (odom[["vx", "vy", "wz"]] == 0).all().all()  # twist is zero in this bag
    norm = np.linalg.norm(odom[["qx", "qy", "qz", "qw"]].to_numpy(), axis=1)
    np.testing.assert_allclose(norm, 1.0, atol=1e-6)
    ranges = scan.iloc[:, 1:].to_numpy()
    # float32 in ROS: the float64 values are exactly float32 values.
    np.testing.assert_array_equal(ranges.astype(np.float32).astype(np.float64), ranges)
    assert scan["range_0000"].iloc[0] == np.float32(1.07)


def test_topics_selection_rename_and_slashes():
    rec = read_bag(INTEL_BAG, topics=["odom"], rename={"/odom": "wheel_odom"})
    assert list(rec) == ["wheel_odom"]
    assert len(rec["wheel_odom"]) == 26915


def test_missing_topic_lists_the_topics_present():
    with pytest.raises(ReaderError, match=r"no topic '/scan2'.*/odom .*/scan "):
        read_bag(INTEL_BAG, topics=["/scan2"])


def test_unsupported_type_requested_is_named():
    with pytest.raises(ReaderError, match="tf2_msgs/msg/TFMessage"):
        read_bag(INTEL_BAG, topics=["/tf"])


def test_rename_of_absent_topic_is_an_error():
    with pytest.raises(ReaderError, match="rename names topic"):
        read_bag(INTEL_BAG, topics=["/odom"], rename={"/odometry": "odom"})


# ------------------------------------------------------------------- round trips
def _assert_round_trip(original, back):
    assert sorted(back) == sorted(original)
    for topic, frame in original.items():
        got = back[topic]
        assert list(got.columns) == list(frame.columns), topic
        # ROS time has nanosecond resolution.
        np.testing.assert_allclose(got["stamp"], frame["stamp"], rtol=0, atol=5e-10)
        values = frame.drop(columns="stamp").to_numpy(np.float64)
        if topic.startswith("scan"):
            # Ranges and laser geometry are float32 in ROS.
            expected = values.astype(np.float32).astype(np.float64)
            np.testing.assert_array_equal(got.drop(columns="stamp"), expected)
            for key, value in frame.attrs.items():
                assert got.attrs[key] == float(np.float32(value))
        elif topic == "odom":
            np.testing.assert_array_equal(got.drop(columns="stamp"), values)
        else:  # encoders (radians <-> counts), ground truth (yaw <-> quaternion)
            np.testing.assert_allclose(got.drop(columns="stamp"), values, rtol=1e-14)


@pytest.mark.parametrize(
    "version, options",
    [
        (1, {}),
        (1, {"encoders": "omni_delta"}),
        (2, {"storage": "mcap"}),
        (2, {"storage": "sqlite3", "encoders": "omni_delta"}),
    ],
)
def test_write_read_round_trip(tmp_path, toy, version, options):
    path = tmp_path / ("run.bag" if version == 1 else "run")
    assert write_bag(toy, path, version, **options) == path
    _assert_round_trip(toy, read_bag(path))


def test_round_trip_of_epoch_stamps_is_bit_exact(tmp_path, intel):
    part = {k: f.iloc[:300].reset_index(drop=True) for k, f in intel.items()}
    for k in part:
        part[k].attrs = dict(intel[k].attrs)
    path = write_bag(part, tmp_path / "part.bag")
    back = read_bag(path)
    for topic in part:
        pd.testing.assert_frame_equal(back[topic], part[topic])
        assert back[topic].attrs == part[topic].attrs


def test_omni_delta_is_read_as_cumulative_ticks(tmp_path, toy):
    path = write_bag(toy, tmp_path / "run.bag", encoders="omni_delta")
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        (conn,) = [c for c in reader.connections if c.topic == "/encoders"]
        assert conn.msgtype == _bag.OMNI_DELTA
        raws = [raw for _, _, raw in reader.messages(connections=[conn])]
        second = reader.deserialize(raws[1], conn.msgtype)
    ticks = toy["encoders"][["ticks_1", "ticks_2", "ticks_3", "ticks_4"]].to_numpy()
    expected = (ticks[1] - ticks[0]) * 2 * np.pi / 27592
    assert second.dtheta1 == pytest.approx(expected[0])
    assert second.dtheta4 == pytest.approx(expected[3])


def test_bare_ros2_storage_files_are_read(tmp_path, toy):
    for storage, suffix in (("mcap", ".mcap"), ("sqlite3", ".db3")):
        folder = write_bag(toy, tmp_path / storage, 2, storage=storage)
        (inner,) = folder.glob(f"*{suffix}")
        bare = tmp_path / f"alone{suffix}"
        shutil.copyfile(inner, bare)
        in_folder, alone = read_bag(inner), read_recording(bare)
        for topic in toy:
            pd.testing.assert_frame_equal(alone[topic], in_folder[topic])


# ------------------------------------------------------------------ write errors
def test_write_refuses_existing_path(tmp_path, toy):
    (tmp_path / "run.bag").write_bytes(b"keep me")
    with pytest.raises(FileExistsError):
        write_bag(toy, tmp_path / "run.bag")
    assert (tmp_path / "run.bag").read_bytes() == b"keep me"


def test_write_rejects_unknown_layout_and_missing_geometry(tmp_path, toy):
    with pytest.raises(RecordingError, match="'imu'.*match no message layout"):
        write_bag({"imu": pd.DataFrame({"stamp": [0.0], "ax": [1.0]})}, tmp_path / "a")
    scan = toy["scan"].copy()
    scan.attrs = {}
    with pytest.raises(RecordingError, match="'scan'.*angle_min"):
        write_bag({"scan": scan}, tmp_path / "b.bag")
    with pytest.raises(ValueError, match="version"):
        write_bag(toy, tmp_path / "c.bag", version=3)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_nothing(tmp_path, toy, monkeypatch):
    def broken(*args):
        raise OSError("disk full")

    monkeypatch.setattr(_bag_write, "_write", broken)
    with pytest.raises(OSError, match="disk full"):
        write_bag(toy, tmp_path / "run.bag")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------- bad input
@pytest.fixture(scope="module")
def toy_bag_bytes(tmp_path_factory, toy):
    path = write_bag(toy, tmp_path_factory.mktemp("bag") / "toy.bag")
    return path.read_bytes()


@pytest.mark.parametrize("keep", [0.0, 0.001, 0.5, 0.99])
def test_truncated_bag_raises(tmp_path, toy_bag_bytes, keep):
    path = tmp_path / "cut.bag"
    path.write_bytes(toy_bag_bytes[: max(5, int(len(toy_bag_bytes) * keep))])
    with pytest.raises(ReaderError, match="cut.bag: cannot read the bag"):
        read_bag(path)


def test_truncated_mcap_raises(tmp_path, toy):
    folder = write_bag(toy, tmp_path / "run", 2)
    (inner,) = folder.glob("*.mcap")
    data = inner.read_bytes()
    inner.write_bytes(data[: len(data) // 2])
    with pytest.raises(ReaderError, match="truncated or corrupt"):
        read_bag(folder)


def test_corrupt_chunk_raises(tmp_path):
    data = bytearray((INTEL_BAG).read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)  # inside a BZ2 chunk
    path = tmp_path / "corrupt.bag"
    path.write_bytes(bytes(data))
    with pytest.raises(ReaderError, match="corrupt.bag: cannot read past message"):
        read_bag(path)


def test_missing_empty_and_foreign_files(tmp_path):
    with pytest.raises(ReaderError, match="no such file"):
        read_bag(tmp_path / "nope.bag")
    (tmp_path / "empty.bag").touch()
    with pytest.raises(ReaderError, match="empty"):
        read_bag(tmp_path / "empty.bag")
    with pytest.raises(ReaderError, match="not a ROS 2 bag"):
        read_bag(tmp_path)
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(ReaderError, match="not a bag"):
        read_bag(tmp_path / "notes.txt")


# Bags that write_bag cannot make: written message by message with rosbags.
def _custom_bag(path, topic, msgtype, messages):
    from rosbags.rosbag1 import Writer

    store = _bag._typestore(1)
    with Writer(path) as writer:
        conn = writer.add_connection(topic, msgtype, typestore=store)
        for i, msg in enumerate(messages):
            writer.write(conn, 1_000_000_000 + i, store.serialize_ros1(msg, msgtype))
    return path


def _header(store, i):
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=1, nanosec=i)
    return t["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="x")


def _scan(store, i, n_beams, angle_min=-1.0):
    return store.types[_bag.LASER_SCAN](
        header=_header(store, i), angle_min=angle_min, angle_max=1.0,
        angle_increment=0.1, time_increment=0.0, scan_time=0.0, range_min=0.1,
        range_max=10.0, ranges=np.ones(n_beams, np.float32),
        intensities=np.empty(0, np.float32),
    )  # fmt: skip


def test_varying_beam_count_is_resampled_to_the_first_geometry(tmp_path):
    # a driver alternating 21 and 20 beams over the same start angle
    store = _bag._typestore(1)
    msgs = [_scan(store, i, 21 - (i % 2)) for i in range(5)]
    for i, msg in enumerate(msgs):
        msg.ranges[:] = np.arange(len(msg.ranges), dtype=np.float32) + i
    path = _custom_bag(tmp_path / "beams.bag", "/front/scan", _bag.LASER_SCAN, msgs)
    with pytest.warns(DataWarning, match=r"21 beams in 3, 20 beams in 2") as caught:
        rec = read_bag(path)
    assert len([w for w in caught if "beam count" in str(w.message)]) == 1
    scan = rec["front_scan"]
    assert scan.shape == (5, 22)
    np.testing.assert_array_equal(scan.iloc[1, 1:21], np.arange(20) + 1.0)
    assert np.isnan(scan.iloc[1, 21]) and scan.iloc[2, 21] == 22.0
    assert scan.attrs["angle_increment"] == pytest.approx(0.1)


def test_varying_beam_count_with_another_increment_takes_the_nearest_beam(tmp_path):
    store = _bag._typestore(1)
    first, other = _scan(store, 0, 5), _scan(store, 1, 9)
    other.angle_increment = 0.05  # twice as fine: every other beam is ours
    other.ranges[:] = np.arange(9, dtype=np.float32)
    path = _custom_bag(tmp_path / "b.bag", "/scan", _bag.LASER_SCAN, [first, other])
    with pytest.warns(DataWarning, match="5 beams in 1, 9 beams in 1"):
        scan = read_bag(path)["scan"]
    assert scan.iloc[1, 1:].tolist() == [0.0, 2.0, 4.0, 6.0, 8.0]


def test_geometry_change_warns(tmp_path):
    store = _bag._typestore(1)
    msgs = [_scan(store, i, 5, angle_min=-1.0 - 0.1 * (i == 2)) for i in range(4)]
    path = _custom_bag(tmp_path / "geom.bag", "/scan", _bag.LASER_SCAN, msgs)
    with pytest.warns(DataWarning, match="geometry changes in 1 message"):
        rec = read_bag(path)
    assert rec["scan"].attrs["angle_min"] == pytest.approx(-1.0)


def test_joint_state_needs_four_wheels(tmp_path):
    store = _bag._typestore(1)
    msg = store.types[_bag.JOINT_STATE](
        header=_header(store, 0), name=["a", "b", "c"], position=np.zeros(3),
        velocity=np.empty(0), effort=np.empty(0),
    )  # fmt: skip
    path = _custom_bag(tmp_path / "js.bag", "/joints", _bag.JOINT_STATE, [msg])
    with pytest.raises(ReaderError, match="'/joints'.*3 positions"):
        read_bag(path)


def test_zero_quaternion_pose_is_an_error(tmp_path):
    store = _bag._typestore(1)
    t = store.types
    pose = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=0.0),
    )
    msg = t[_bag.POSE_STAMPED](header=_header(store, 0), pose=pose)
    path = _custom_bag(tmp_path / "pose.bag", "/truth", _bag.POSE_STAMPED, [msg])
    with pytest.raises(ReaderError, match="'/truth'.*zero quaternion"):
        read_bag(path)


def test_topic_without_messages(tmp_path):
    path = _custom_bag(tmp_path / "none.bag", "/scan", _bag.LASER_SCAN, [])
    with pytest.raises(ReaderError, match="have no messages"):
        read_bag(path, topics=["/scan"])


def test_bag_with_only_unsupported_topics(tmp_path):
    path = _custom_bag(tmp_path / "s.bag", "/chatter", "std_msgs/msg/String", [])
    with pytest.raises(ReaderError, match="no topic of a supported message type"):
        read_bag(path)
