"""The ROS 1 node (issue 25): its callbacks on stand-in messages, and the node
itself under a real ``rosmaster`` with ``rosbag play`` of the MIT CSAIL bag.

The first part needs no ROS. The integration test needs Debian's ROS 1
packages (``.ci/run`` installs them as root); without them it is skipped and
says why.
"""

import math
import subprocess
import sys
import warnings
from pathlib import Path
from types import SimpleNamespace as Msg

import numpy as np
import pytest

from seq2seq_pose import DataWarning, geometry, load_model, make_model
from seq2seq_pose._angles import yaw_to_quat
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.io._frames import split_stamps
from seq2seq_pose.ros import PoseNode, _covariance_6x6, transform_to_odom

ROOT = Path(__file__).resolve().parents[1]
GEOMETRY = ("angle_min", "angle_increment", "range_min", "range_max")


def stamp(t):
    (sec,), (nsec,) = split_stamps(np.array([t]))
    return Msg(secs=int(sec), nsecs=int(nsec))


def scan_msg(t, ranges, attrs, **change):
    fields = {k: float(attrs[k]) for k in GEOMETRY} | change
    return Msg(header=Msg(stamp=stamp(t)), ranges=list(ranges), **fields)


def odom_msg(t, x, y, q, vx=0.0, vy=0.0, wz=0.0):
    qx, qy, qz, qw = q
    return Msg(
        header=Msg(stamp=stamp(t)),
        pose=Msg(
            pose=Msg(position=Msg(x=x, y=y), orientation=Msg(x=qx, y=qy, z=qz, w=qw))
        ),
        twist=Msg(twist=Msg(linear=Msg(x=vx, y=vy), angular=Msg(z=wz))),
    )


@pytest.fixture(scope="module")
def run():
    return make_monarch_run(duration=20.0, random_state=0)


@pytest.fixture(scope="module")
def best(run):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        model = make_model(run, preset="best")
        model.set_params(
            pose__candidates=["graph"], pose__matchers=model.pose.matchers[:1]
        )
        return model.fit(run)


def messages(run):
    """The scans and odometry of ``run`` as stand-in ROS messages, by stamp
    (an odometry message before a scan of the same stamp)."""
    scan, odom = run["scan"], run["odom"]
    out = []
    ranges = scan.filter(like="range_").to_numpy()
    for t, r in zip(scan["stamp"], ranges, strict=True):
        out.append((t, 1, "scan", scan_msg(t, r, scan.attrs)))
    for row in odom.itertuples():
        q = (row.qx, row.qy, row.qz, row.qw)
        msg = odom_msg(row.stamp, row.x, row.y, q, row.vx, row.vy, row.wz)
        out.append((row.stamp, 0, "odom", msg))
    out.sort(key=lambda m: m[:2])
    return [(topic, msg) for _, _, topic, msg in out]


class Recorder:
    def __init__(self, model, **kwargs):
        self.poses, self.warnings = [], []
        self.node = PoseNode(
            model,
            lambda pose, ros_stamp: self.poses.append(pose),
            self.warnings.append,
            **kwargs,
        )

    def feed(self, msgs):
        for topic, msg in msgs:
            if topic == "odom":
                self.node.on_odometry("odom", "/odom", msg)
            else:
                self.node.on_scan(topic, f"/{topic}", msg)
        return self


def test_the_node_publishes_the_offline_poses_and_map_to_odom(run, best):
    start = (1.0, -2.0, 0.3)
    node = Recorder(best, start=start).feed(messages(run))
    offline = best.predict(run, start=start, smooth=False)
    assert len(node.poses) == len(offline)
    online = np.array([p[1:4] for p in node.poses])
    # The graph's iSAM2 relinearizes where a step exceeds a threshold: a
    # decision that turns last-bit differences of the stand-in messages'
    # conversions into up to ~1e-6 m on this run; under a real master on the
    # bag the poses agree to 1e-6 m (the test below).
    np.testing.assert_allclose(online, offline[["x", "y", "yaw"]], atol=1e-5)
    assert node.warnings == [] and node.node.stats()["poses"] == len(offline)
    # map -> odom, then the odometry pose: the published pose
    for pose in node.poses[:: len(node.poses) // 5]:
        tf = transform_to_odom(pose[1:4], pose.odometry)
        np.testing.assert_allclose(
            geometry.compose(tf, pose.odometry), pose[1:4], atol=1e-9
        )


@pytest.mark.parametrize(
    "topic, change, field",
    [
        ("scan", lambda m: setattr(m, "ranges", m.ranges[:-1]), "ranges has 688 beams"),
        ("scan", lambda m: setattr(m, "angle_increment", 0.01), "angle_increment"),
        ("scan", lambda m: m.ranges.__setitem__(3, math.nan), "beam 3"),
        (
            "scan",
            lambda m: m.ranges.__setitem__(5, -math.inf),
            "-inf value(s), first at beam 5",
        ),
        ("odom", lambda m: setattr(m.pose.pose.orientation, "w", 2.0), "orientation"),
        ("odom", lambda m: setattr(m.pose.pose.position, "x", math.nan), "position.x"),
        ("odom", lambda m: setattr(m.twist.twist.angular, "z", math.inf), "angular.z"),
    ],
)
def test_a_bad_message_is_skipped_and_warned_once(run, best, topic, change, field):
    msgs = messages(run)[:80]
    node = Recorder(best).feed(msgs[:20])
    good = len(node.poses)
    bad = [m for t, m in msgs[20:40] if t == topic][:2]
    for msg in bad:
        change(msg)
    node.feed([(topic, msg) for msg in bad])
    (text,) = node.warnings  # once for the two
    assert f"/{topic}" in text and field in text, text
    assert list(node.node.n_rejected.values()) == [2]
    node.feed(msgs[40:])  # the node goes on
    assert len(node.poses) > good


def test_inf_ranges_are_no_returns_unless_refused(run, best):
    msgs = messages(run)[:40]
    inf = [i for i, (t, m) in enumerate(msgs) if t == "scan" and math.inf in m.ranges]
    assert inf  # the simulator reports no return as +inf, as REP 117 says
    assert Recorder(best).feed(msgs).warnings == []
    strict = Recorder(best, accept_inf=False).feed(msgs)
    (text,) = strict.warnings
    assert "NaN or inf value(s)" in text
    assert strict.node.n_rejected == {"/scan: ranges": len(inf)}


def test_stamps_out_of_order_are_skipped(run, best):
    msgs = messages(run)[:40]
    node = Recorder(best).feed(msgs[:30])
    n = len(node.poses)
    node.feed([msgs[10], msgs[11]])  # from the past
    assert len(node.poses) == n
    assert len(node.warnings) == 2  # one per topic
    assert all("out of order or from the past" in w for w in node.warnings)
    assert {w.split(":")[1].strip().split()[-1] for w in node.warnings} == {
        "/scan",
        "/odom",
    }


def test_initial_pose_restarts_the_stream_from_it(run, best):
    msgs = messages(run)
    node = Recorder(best).feed(msgs[:50])
    q = [float(v) for v in yaw_to_quat(1.0)]
    initial = Msg(
        pose=Msg(
            pose=Msg(
                position=Msg(x=5.0, y=6.0),
                orientation=Msg(x=q[0], y=q[1], z=q[2], w=q[3]),
            )
        )
    )
    node.node.on_initial_pose(initial)
    n = len(node.poses)
    node.feed(msgs[50:])
    assert node.poses[n][1:4] == pytest.approx((5.0, 6.0, 1.0))
    half = Msg(x=0.0, y=0.0, z=0.0, w=0.5)
    node.node.on_initial_pose(
        Msg(pose=Msg(pose=Msg(position=Msg(x=0.0, y=0.0), orientation=half)))
    )
    assert "not a unit quaternion" in node.warnings[-1]


def test_covariance_is_laid_out_as_ros_6x6():
    cov = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 5.0], [3.0, 5.0, 6.0]])
    out = np.reshape(_covariance_6x6(cov), (6, 6))
    assert out[0, 0] == 1 and out[0, 1] == 2 and out[0, 5] == 3 and out[5, 5] == 6
    assert out[2:5].sum() == 0 and not any(_covariance_6x6(None))


@pytest.mark.parametrize("content", [None, b"not a zip"])
def test_a_model_that_does_not_load_ends_the_node_with_one_line(tmp_path, content):
    path = tmp_path / "m.zip"
    if content is not None:
        path.write_bytes(content)
    done = subprocess.run(
        [sys.executable, "-m", "seq2seq_pose.ros", "--model", str(path), "_x:=1"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert done.returncode == 1
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("seq2seq-pose ros: error: cannot load") and "m.zip" in line


def test_the_cli_runs_the_node(tmp_path):
    from seq2seq_pose.cli import main

    assert main(["ros", "--model", str(tmp_path / "none.zip")]) == 1


# -- under a real ROS master --------------------------------------------------
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_ros  # noqa: E402


def test_the_node_under_a_real_master_publishes_the_offline_poses(tmp_path):
    why_not = bench_ros.ros_missing()  # here, not at collection: it runs Python
    if why_not is not None:
        pytest.skip(f"ROS 1 not available: {why_not}")
    offset, window = 255.0, 60.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        _, recording, _ = bench_ros.fit_model(tmp_path / "model.zip")
    model = load_model(tmp_path / "model.zip")
    start = model.start_pose(recording, bench_ros.first_scan(recording, offset))
    result = bench_ros.replay(
        tmp_path / "model.zip", start, tmp_path, offset=offset, window=window, rate=5
    )
    check = bench_ros.compare(model, result, start)
    played = bench_ros.played_scans(recording, offset, window)
    stats = result["stats"]
    assert played > 250  # a 60 s window at ~4.8 Hz
    assert stats["rejected"] == {}
    assert abs(check["online"] - check["offline"]) <= 1, check
    assert check["online"] >= 0.99 * played, (check, played)
    assert check["same_stamps"], check
    assert check["max_position_m"] <= 1e-6 and check["max_yaw_rad"] <= 1e-6, check
    assert check["transforms"] == check["online"], check
    assert check["max_tf_position_m"] <= 1e-6, check
