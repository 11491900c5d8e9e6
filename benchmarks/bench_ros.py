"""Latency of the ROS 1 node under a real master, receipt to publish, per scan.

The recommended model (``make_model(preset="best")``, here restricted to
its ``"graph"`` candidate and first matcher setting so that the fit
stays short) is fitted on
MIT CSAIL's training span (the first 60 % of the scans) and saved; then, on
a free localhost port, ``rosmaster``, the node (``python -m
seq2seq_pose.ros``), ``rosbag record`` and ``rosbag play -r RATE -s START -u
WINDOW`` of the shipped bag run as a robot's would. The figures are the
node's own: for every scan, the wall time from the LaserScan callback to the
publication of its pose (which includes the wait for the odometry message
of the scan's stamp, and rospy's queueing), p50 and p99 in ms, with the
counts of scans played, poses published and the largest difference from
the offline ``PoseModel.predict`` of the same scans.

Needs ROS 1 (Debian: ``apt-get install ros-core python3-rospy
python3-sensor-msgs python3-nav-msgs python3-geometry-msgs python3-rosbag
python3-tf2-ros``). Run::

    python benchmarks/bench_ros.py
    python benchmarks/bench_ros.py --rate 1 --window 120
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from importlib.resources import as_file, files
from pathlib import Path

import _preamble  # noqa: F401  (first: before numpy and torch)
import numpy as np

from seq2seq_pose import geometry, load_model, make_model, save_model
from seq2seq_pose.datasets import load_mit_csail, split_recording
from seq2seq_pose.io import pose_frame_of, read_bag

TOOLS = ("rosmaster", "rosbag")
PROBE = """
from seq2seq_pose.ros import RosUnavailable, import_ros
try:
    import_ros()
except RosUnavailable as exc:
    raise SystemExit(str(exc))
"""
POSE_TOPIC = "/seq2seq_pose/pose"


def ros_missing() -> str | None:
    """Why ROS 1 cannot run here (None: it can)."""
    missing = [tool for tool in TOOLS if shutil.which(tool) is None]
    if missing:
        return f"no {', '.join(missing)} on PATH (apt-get install ros-core ...)"
    # In a child process: importing ROS extends sys.path, which this one keeps.
    done = subprocess.run(
        [sys.executable, "-c", PROBE],
        capture_output=True,
        text=True,
        timeout=120,
    )
    if done.returncode:
        return done.stderr.strip().splitlines()[-1]
    return None


def fit_model(path: Path):
    """The recommended model on MIT CSAIL's training span, saved to ``path``."""
    recording = load_mit_csail().recording
    train, test = split_recording(recording, 0.6, reference="scan")
    # The fused pose graph with one matcher setting: the fit runs the matcher
    # over the span once per setting (the full CV adds a minute, and the node
    # streams any candidate alike).
    model = make_model(train, preset="best")
    model.set_params(pose__candidates=["graph"], pose__matchers=model.pose.matchers[:1])
    model.fit(train)
    save_model(model, path, overwrite=True)
    return model, recording, test


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(condition, what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        time.sleep(0.1)


class LocalRos:
    """``rosmaster`` on a free 127.0.0.1 port with its own ROS_HOME, and the
    processes started under it; everything is stopped on exit."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.port = _free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.env = {
            **os.environ,
            "ROS_MASTER_URI": self.uri,
            "ROS_IP": "127.0.0.1",
            "ROS_HOSTNAME": "127.0.0.1",
            "ROS_HOME": str(folder / "ros_home"),
            "ROS_LOG_DIR": str(folder / "ros_home" / "log"),
        }
        self.processes: list[subprocess.Popen] = []

    def start(self, name: str, command: list[str]) -> subprocess.Popen:
        log = open(self.folder / f"{name}.log", "wb")  # noqa: SIM115 (kept open)
        process = subprocess.Popen(
            command,
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,  # its own group: stopped with its children
        )
        self.processes.append(process)
        return process

    def log(self, name: str) -> str:
        return (self.folder / f"{name}.log").read_text(errors="replace")

    def master(self):
        return xmlrpc.client.ServerProxy(self.uri)

    def state(self) -> tuple[dict, dict]:
        """Publishers and subscribers by topic."""
        code, _, (pubs, subs, _) = self.master().getSystemState("/bench")
        return {t: set(n) for t, n in pubs}, {t: set(n) for t, n in subs}

    def __enter__(self):
        self.start("master", ["rosmaster", "--core", "-p", str(self.port)])

        def up():
            try:
                return self.master().getPid("/bench")[0] == 1
            except OSError:
                return False

        _wait(up, f"rosmaster on {self.uri}")
        return self

    @staticmethod
    def stop(process: subprocess.Popen, timeout: float = 20.0) -> None:
        """SIGINT (a ROS node's clean shutdown), then SIGKILL, of its group."""
        if process.poll() is not None:
            return
        for sig in (signal.SIGINT, signal.SIGKILL):
            try:
                os.killpg(process.pid, sig)
            except ProcessLookupError:
                return
            try:
                process.wait(timeout=timeout)
                return
            except subprocess.TimeoutExpired:
                continue

    def __exit__(self, *exc):
        for process in reversed(self.processes):
            self.stop(process)


def replay(model_path, start, folder, *, offset=255.0, window=60.0, rate=5.0):
    """Play a window of the MIT CSAIL bag to the node; what it published.

    Returns a dict: ``played`` (the recording of /scan and /odom as the
    recorder got them), ``poses`` (the node's ~pose, ``stamp, x, y, yaw``),
    ``tf`` (its map -> odom transforms, ``stamp, x, y, yaw``), ``stats``
    (the node's counts and latencies) and ``seconds`` (of the playback).
    """
    folder = Path(folder)
    stats, out = folder / "stats.json", folder / "out.bag"
    bag = files("seq2seq_pose.datasets") / "data" / "mit_csail" / "mit-csail.orig.bag"
    with LocalRos(folder) as ros, as_file(bag) as bag_path:
        node = ros.start(
            "node",
            [
                sys.executable, "-m", "seq2seq_pose.ros", "--model", str(model_path),
                "--start-pose", *map(repr, map(float, start)),
                f"_stats_file:={stats}",
            ],
        )  # fmt: skip
        recorder = ros.start(
            "record",
            ["rosbag", "record", "-O", str(out), "/scan", "/odom", POSE_TOPIC, "/tf",
             "__name:=bench_recorder"],
        )  # fmt: skip

        def ready():
            if node.poll() is not None:
                raise RuntimeError(f"the node exited: {ros.log('node')[-2000:]}")
            pubs, subs = ros.state()
            node_in = all(
                "/seq2seq_pose" in subs.get(t, ()) for t in ("/scan", "/odom")
            )
            recorded = all(
                "/bench_recorder" in subs.get(t, ())
                for t in ("/scan", "/odom", POSE_TOPIC, "/tf")
            )
            return node_in and recorded and "/seq2seq_pose" in pubs.get(POSE_TOPIC, ())

        _wait(ready, "the node and the recorder to subscribe", timeout=120)
        began = time.monotonic()
        subprocess.run(
            ["rosbag", "play", "-q", "-r", str(rate), "-d", "2", "-s", str(offset),
             "-u", str(window), str(bag_path)],
            env=ros.env, check=True, capture_output=True, timeout=600,
        )  # fmt: skip
        seconds = time.monotonic() - began
        # The last messages are in flight for a moment (no timing is measured).
        time.sleep(2.0)
        ros.stop(node)
        ros.stop(recorder)
        if not stats.exists():
            raise RuntimeError(f"the node wrote no stats: {ros.log('node')[-2000:]}")
    played = read_bag(out)  # /scan, /odom and the poses (not /tf)
    poses = played.pop(next(t for t in played if "pose" in t))
    return {
        "played": played,
        "poses": poses,
        "tf": _node_transforms(out),
        "stats": json.loads(stats.read_text()),
        "seconds": seconds,
    }


def _node_transforms(path: Path):
    """``stamp, x, y, yaw`` of the map -> odom transforms in a recorded bag."""
    from rosbags.highlevel import AnyReader

    rows = []
    with AnyReader([Path(path)]) as reader:
        connections = [c for c in reader.connections if c.topic == "/tf"]
        for connection, _, raw in reader.messages(connections=connections):
            for tf in reader.deserialize(raw, connection.msgtype).transforms:
                if (tf.header.frame_id, tf.child_frame_id) != ("map", "odom"):
                    continue
                q, t = tf.transform.rotation, tf.transform.translation
                yaw = 2.0 * np.arctan2(q.z, q.w)
                stamp = tf.header.stamp.sec + tf.header.stamp.nanosec * 1e-9
                rows.append((stamp, t.x, t.y, float(geometry.wrap_angle(yaw))))
    return np.asarray(rows, dtype=np.float64).reshape(-1, 4)


def compare(model, result, start) -> dict:
    """The node's poses against the offline ``predict`` of the played scans
    (each as the graph had it at its time, as published online)."""
    offline = model.predict(result["played"], start=start, smooth=False)
    online = result["poses"]
    n = min(len(offline), len(online))
    same_stamps = np.array_equal(
        online["stamp"].to_numpy()[:n], offline["stamp"].to_numpy()[:n]
    )
    a = online[["x", "y", "yaw"]].to_numpy()[:n]
    b = offline[["x", "y", "yaw"]].to_numpy()[:n]
    position = float(np.hypot(*(a[:, :2] - b[:, :2]).T).max()) if n else np.inf
    yaw = float(np.abs(geometry.angle_difference(a[:, 2], b[:, 2])).max()) if n else 0
    # map -> odom composed with the odometry pose gives the published pose.
    odom = pose_frame_of(result["played"]["odom"], "odom")
    at = odom.set_index("stamp").reindex(online["stamp"])[["x", "y", "yaw"]]
    tf = result["tf"]
    k = min(len(tf), len(online))
    through = np.array(
        [geometry.compose(tf[i, 1:], at.to_numpy()[i]) for i in range(k)]
    ).reshape(-1, 3)
    tf_error = float(np.abs(through[:, :2] - a[:k, :2]).max()) if k else np.inf
    return {
        "offline": len(offline),
        "online": len(online),
        "same_stamps": bool(same_stamps),
        "max_position_m": position,
        "max_yaw_rad": yaw,
        "transforms": len(tf),
        "max_tf_position_m": tf_error,
    }


def played_scans(recording, offset: float, window: float) -> int:
    """Scans of the bag that ``rosbag play -s offset -u window`` plays."""
    stamps = recording["scan"]["stamp"].to_numpy()
    t0 = min(f["stamp"].iloc[0] for f in recording.values())
    inside = (stamps >= t0 + offset) & (stamps <= t0 + offset + window)
    return int(inside.sum())


def first_scan(recording, offset: float) -> float:
    stamps = recording["scan"]["stamp"].to_numpy()
    t0 = min(f["stamp"].iloc[0] for f in recording.values())
    return float(stamps[np.searchsorted(stamps, t0 + offset)])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rate", type=float, default=5.0, help="rosbag play -r")
    parser.add_argument("--offset", type=float, default=255.0, help="play -s (s)")
    parser.add_argument("--window", type=float, default=60.0, help="play -u (s)")
    args = parser.parse_args(argv)
    why = ros_missing()
    if why:
        print(f"bench_ros: skipped: {why}")
        return 0
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        model, recording, _ = fit_model(folder / "model.zip")
        model = load_model(folder / "model.zip")
        start = model.start_pose(recording, first_scan(recording, args.offset))
        result = replay(
            folder / "model.zip",
            start,
            folder,
            offset=args.offset,
            window=args.window,
            rate=args.rate,
        )
        check = compare(model, result, start)
    stats = result["stats"]
    latency = stats["latency_ms"]
    print(
        f"ROS 1 node, MIT CSAIL bag -s {args.offset:g} -u {args.window:g} "
        f"-r {args.rate:g} (scans at {4.76 * args.rate:.1f} Hz), model "
        f"{model.selected_!r}"
    )
    print(
        "| scans played | received | poses | p50 ms | p99 ms | online - offline (m) |"
    )
    print("|---|---|---|---|---|---|")
    print(
        f"| {played_scans(recording, args.offset, args.window)} | {stats['scans']} "
        f"| {stats['poses']} | {latency['p50']:.1f} | {latency['p99']:.1f} "
        f"| {check['max_position_m']:.2e} |"
    )
    print(f"rejected: {stats['rejected']}; skipped by sync: {stats['skipped_by_sync']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
