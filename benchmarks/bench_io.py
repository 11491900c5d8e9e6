"""Speed of the readers and writers on real and simulated recordings.

- ``read_bag`` on the shipped Intel Research Lab bag (ROS 1, BZ2 chunks,
  13631 LaserScan + 26915 Odometry messages), as a ratio to bare ``rosbags``:
  ``AnyReader`` iteration plus deserialization of the same messages, which is
  the floor any reader built on rosbags pays. Target: ratio <= 1.5.
- ``write_bag`` + ``read_bag`` round trip (ROS 1 and ROS 2 mcap) of a
  simulated thesis run (``make_monarch_run``), when the simulator is there.
- ``make_monarch_run(600)``, the 10-minute simulated thesis run.

Each figure is the best of ``--repeat`` runs (2 cores: other load inflates
single runs).

Run::

    python benchmarks/bench_io.py
    python benchmarks/bench_io.py --repeat 5
"""

from __future__ import annotations

import argparse
import tempfile
import time
from importlib.resources import as_file, files
from pathlib import Path

import _preamble  # noqa: F401  (first: before numpy and torch)

from seq2seq_pose.io import read_bag, write_bag

TOPICS = ("/scan", "/odom")


def best_of(repeat, func, *args, **kwargs):
    """Smallest wall time of ``repeat`` calls and the last result."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = func(*args, **kwargs)
        times.append(time.perf_counter() - start)
    return min(times), result


def bare_rosbags(path) -> int:
    """Iterate and deserialize the messages of ``TOPICS``; nothing else."""
    from rosbags.highlevel import AnyReader

    n = 0
    with AnyReader([Path(path)]) as reader:
        connections = [c for c in reader.connections if c.topic in TOPICS]
        for connection, _, raw in reader.messages(connections=connections):
            reader.deserialize(raw, connection.msgtype)
            n += 1
    return n


def bench_intel(repeat: int) -> None:
    resource = files("seq2seq_pose.datasets") / "data" / "intel" / "intel.orig.bag"
    with as_file(resource) as bag:
        t_bare, n = best_of(repeat, bare_rosbags, bag)
        t_read, rec = best_of(repeat, read_bag, bag)
    shapes = ", ".join(f"{k} {f.shape}" for k, f in rec.items())
    print(f"Intel bag: {n} messages ({shapes})")
    print(f"  bare rosbags iterate + deserialize: {t_bare:6.2f} s")
    print(f"  read_bag (frames built, checked):   {t_read:6.2f} s")
    print(f"  ratio: {t_read / t_bare:.2f}x (target <= 1.5x)")


def bench_simulated(repeat: int) -> None:
    try:
        from seq2seq_pose.datasets import make_monarch_run
    except (ImportError, AttributeError):
        print("make_monarch_run(600): not available")
        return
    t_sim, rec = best_of(1, make_monarch_run, 600.0, random_state=0)
    counts = ", ".join(f"{k} {len(f)}" for k, f in rec.items())
    print(f"make_monarch_run(600): {t_sim:6.2f} s ({counts})")
    for version in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / ("run.bag" if version == 1 else "run")
            start = time.perf_counter()
            write_bag(rec, path, version)
            t_write = time.perf_counter() - start
            t_back, _ = best_of(repeat, read_bag, path)
        print(
            f"  ROS {version} bag: write_bag {t_write:6.2f} s, read_bag {t_back:6.2f} s"
        )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    bench_intel(args.repeat)
    bench_simulated(args.repeat)


if __name__ == "__main__":
    main()
