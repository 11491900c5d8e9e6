"""Peak memory of ``PoseModel.predict`` on long recordings, chunked or not.

A simulated 10-minute thesis run (``make_monarch_run(600)``) is repeated with
shifted stamps to reach the requested lengths (default 1 h and 2 h: 36 000
and 72 000 rows of ``scan2``); each length runs in its own process. Printed
per length and ``chunk_size``: the RSS once the recording is in memory (the
input, which the caller holds anyway), the peak RSS during ``predict`` above
it (sampled every 20 ms with psutil), the size of the output and the wall
time. The model is the thesis pipelines with tiny networks (one epoch on a
20 s run): memory is dominated by the synchronized frame, not the networks.

``--model best``: the recommended ``make_model(preset="best")`` (a pose graph
over the odometry, scan matching, the training map and loop closures), fitted
on a simulated ``--fit-seconds`` run (default 300 s) with its ground truth, in
a process of its own, and saved; each length is then predicted by a fresh
process that loads it, from the recording's first true pose. Its recordings
keep the 10 Hz rear laser ``scan2`` only (2 h: 72 000 scans); its chunks go
through one stream of the pose graph (the poses of one pass), and its graph
holds at most ``graph_rows`` rows at a time. Issue 21's target: a 2-hour
recording in <= 1 GB peak memory. ``--tracemalloc N`` also
prints the peak of the Python allocations during ``predict`` and the N
largest still held at its end (GTSAM's C++ memory is not traced: it is in
the RSS peak, not in the traced one).

Run::

    python benchmarks/bench_long_recording.py
    python benchmarks/bench_long_recording.py --minutes 30 60 --chunk-sizes 5000
    python benchmarks/bench_long_recording.py --model best --minutes 120
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

import _preamble  # noqa: F401  (first: before numpy and torch)

BLOCK_SECONDS = 600.0


# The best model's recordings: the 10 Hz rear laser and the odometry (and
# the ground truth: all of it to fit, its first pose to predict from).
BEST_TOPICS = ("scan2", "odom", "ground_truth")


def long_recording(minutes: float, topics=None) -> dict:
    """A ``minutes`` recording: a 10-minute run repeated with shifted stamps
    (``topics``: only those). A run shorter than 10 minutes is one run of
    that length."""
    import pandas as pd

    from seq2seq_pose.datasets import make_monarch_run

    seconds = min(BLOCK_SECONDS, max(5.0, minutes * 60))
    block = make_monarch_run(seconds, "test", random_state=1)
    n_blocks = max(1, round(minutes * 60 / BLOCK_SECONDS))
    recording = {}
    for topic, frame in block.items():
        if topics is not None and topic not in topics:
            continue
        pieces = [
            frame.assign(stamp=frame["stamp"] + i * seconds) for i in range(n_blocks)
        ]
        recording[topic] = pd.concat(pieces, ignore_index=True)
        recording[topic].attrs = frame.attrs
    return recording


def tiny_model():
    from seq2seq_pose import PoseModel
    from seq2seq_pose.datasets import make_monarch_run
    from seq2seq_pose.pipelines import make_orientation_pipeline, make_position_pipeline

    model = PoseModel(
        orientation=make_orientation_pipeline(model__estimator__max_epochs=1),
        position=make_position_pipeline(
            model__estimator__max_epochs=1,
            model__estimator__hidden_size=8,
            model__estimator__embedding_dim=4,
        ),
        ground_truth="ground_truth",
    )
    return model.fit(make_monarch_run(20.0, "train", random_state=0))


class PeakRSS:
    """Largest RSS of this process while the block runs (psutil, sampled)."""

    def __init__(self, interval: float = 0.02):
        import psutil

        self.process = psutil.Process()
        self.interval = interval

    def __enter__(self):
        self.peak = self.process.memory_info().rss
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        return self

    def _sample(self):
        while not self._stop.wait(self.interval):
            self.peak = max(self.peak, self.process.memory_info().rss)

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self.process.memory_info().rss)


def fit_best(seconds: float, path: str) -> dict:
    """Fit ``make_model(preset="best")`` on a simulated run, save it."""
    from seq2seq_pose import make_model, save_model
    from seq2seq_pose.datasets import make_monarch_run

    warnings.simplefilter("ignore")
    run = make_monarch_run(seconds, "train", random_state=0)
    run = {t: run[t] for t in BEST_TOPICS}
    start = time.perf_counter()
    model = make_model(run, preset="best").fit(run)
    fit_s = time.perf_counter() - start
    save_model(model, path, overwrite=True)
    return {"fit_s": fit_s, "selected": str(model.selected_)}


def measure(
    minutes: float, chunk_size: int | None, model_path=None, top: int = 0
) -> dict:
    """One measurement, in this process (``model_path``: the saved best model)."""
    import gc

    import psutil

    warnings.simplefilter("ignore")  # DataWarnings of the simulated data
    if model_path is None:
        model, topics = tiny_model(), None
    else:
        from seq2seq_pose import load_model

        model, topics = load_model(model_path), BEST_TOPICS
    recording = long_recording(minutes, topics)
    if model_path is not None:  # predict from the known start only
        recording["ground_truth"] = recording["ground_truth"].iloc[:1]
    gc.collect()
    base = psutil.Process().memory_info().rss
    if top:
        import tracemalloc

        tracemalloc.start(5)
    start = time.perf_counter()
    with PeakRSS() as peak:
        poses = model.predict(recording, chunk_size=chunk_size)
    seconds = time.perf_counter() - start
    out = {
        "minutes": minutes,
        "chunk_size": chunk_size,
        "rows": len(poses),
        "input_mb": base / 2**20,
        "peak_above_input_mb": (peak.peak - base) / 2**20,
        "output_mb": poses.memory_usage(deep=True).sum() / 2**20,
        "seconds": seconds,
    }
    if top:
        out["traced_peak_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
        stats = tracemalloc.take_snapshot().statistics("traceback")[:top]
        out["top_allocations"] = [
            f"{s.size / 2**20:.1f} MiB in {s.count} blocks at "
            + " <- ".join(f"{f.filename}:{f.lineno}" for f in s.traceback)
            for s in stats
        ]
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[60.0, 120.0])
    parser.add_argument(
        "--chunk-sizes", nargs="+", default=["5000", "none"], help="ints or none"
    )
    parser.add_argument(
        "--model",
        choices=("thesis", "best"),
        default="thesis",
        help="the tiny thesis pipelines, or make_model(preset='best')",
    )
    parser.add_argument(
        "--fit-seconds",
        type=float,
        default=300.0,
        help="--model best: length of the simulated training run (s)",
    )
    parser.add_argument(
        "--tracemalloc",
        type=int,
        default=0,
        metavar="N",
        help="also trace predict's Python allocations: their peak and the N largest "
        "held at its end",
    )
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument("--fit-child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.fit_child:
        print(json.dumps(fit_best(args.fit_seconds, args.fit_child)))
        return
    if args.child:
        chunk = None if args.child[1] == "none" else int(args.child[1])
        path = None if args.child[2] == "-" else args.child[2]
        print(json.dumps(measure(float(args.child[0]), chunk, path, args.tracemalloc)))
        return
    if not args.fit_seconds >= 5:
        parser.error(f"--fit-seconds must be at least 5, got {args.fit_seconds}")

    def child(*extra) -> dict:
        done = subprocess.run(
            [sys.executable, __file__, *extra], capture_output=True, text=True
        )
        if done.returncode:
            sys.exit(f"bench_long_recording: a child failed: {done.stderr[-2000:]}")
        return json.loads(done.stdout.strip().splitlines()[-1])

    with tempfile.TemporaryDirectory() as folder:
        path, chunks = "-", args.chunk_sizes
        if args.model == "best":
            path = str(Path(folder) / "best.s2sp")
            fit = child("--fit-child", path, "--fit-seconds", str(args.fit_seconds))
            print(
                f"make_model(preset='best') fitted on a simulated "
                f"{args.fit_seconds:g} s run in {fit['fit_s']:.1f} s (its own "
                f"process), kept {fit['selected']}"
            )
        print(
            f"{'minutes':>7} {'chunk':>6} {'rows':>7} {'RSS input (MiB)':>16} "
            f"{'peak above (MiB)':>17} {'output (MiB)':>13} {'time (s)':>9}"
        )
        for chunk in chunks:
            for minutes in args.minutes:
                extra = ["--tracemalloc", str(args.tracemalloc)]
                r = child("--child", str(minutes), chunk, path, *extra)
                print(
                    f"{r['minutes']:7g} {str(r['chunk_size']):>6} {r['rows']:7d} "
                    f"{r['input_mb']:16.0f} {r['peak_above_input_mb']:17.0f} "
                    f"{r['output_mb']:13.1f} {r['seconds']:9.1f}"
                )
                if "traced_peak_mb" in r:
                    print(f"    traced Python peak {r['traced_peak_mb']:.0f} MiB; top:")
                    for line in r["top_allocations"]:
                        print(f"      {line}")


if __name__ == "__main__":
    main()
