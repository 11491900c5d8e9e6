"""Peak memory of ``PoseModel.predict`` on long recordings, chunked or not.

A simulated 10-minute thesis run (``make_monarch_run(600)``) is repeated with
shifted stamps to reach the requested lengths (default 1 h and 2 h: 36 000
and 72 000 rows of ``scan2``); each length runs in its own process. Printed
per length and ``chunk_size``: the RSS once the recording is in memory (the
input, which the caller holds anyway), the peak RSS during ``predict`` above
it (sampled every 20 ms with psutil), the size of the output and the wall
time. The model is the thesis pipelines with tiny networks (one epoch on a
20 s run): memory is dominated by the synchronized frame, not the networks.

Run::

    python benchmarks/bench_long_recording.py
    python benchmarks/bench_long_recording.py --minutes 30 60 --chunk-sizes 5000
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time
import warnings

import _preamble  # noqa: F401  (first: before numpy and torch)

BLOCK_SECONDS = 600.0


def long_recording(minutes: float) -> dict:
    """A ``minutes`` recording: a 10-minute run repeated with shifted stamps."""
    import pandas as pd

    from seq2seq_pose.datasets import make_monarch_run

    block = make_monarch_run(BLOCK_SECONDS, "test", random_state=1)
    n_blocks = max(1, round(minutes * 60 / BLOCK_SECONDS))
    recording = {}
    for topic, frame in block.items():
        pieces = [
            frame.assign(stamp=frame["stamp"] + i * BLOCK_SECONDS)
            for i in range(n_blocks)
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


def measure(minutes: float, chunk_size: int | None) -> dict:
    """One measurement, in this process."""
    import gc

    import psutil

    warnings.simplefilter("ignore")  # DataWarnings of the simulated data
    model = tiny_model()
    recording = long_recording(minutes)
    gc.collect()
    base = psutil.Process().memory_info().rss
    start = time.perf_counter()
    with PeakRSS() as peak:
        poses = model.predict(recording, chunk_size=chunk_size)
    return {
        "minutes": minutes,
        "chunk_size": chunk_size,
        "rows": len(poses),
        "input_mb": base / 2**20,
        "peak_above_input_mb": (peak.peak - base) / 2**20,
        "output_mb": poses.memory_usage(deep=True).sum() / 2**20,
        "seconds": time.perf_counter() - start,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[60.0, 120.0])
    parser.add_argument(
        "--chunk-sizes", nargs="+", default=["5000", "none"], help="ints or none"
    )
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        chunk = None if args.child[1] == "none" else int(args.child[1])
        print(json.dumps(measure(float(args.child[0]), chunk)))
        return
    print(
        f"{'minutes':>7} {'chunk':>6} {'rows':>7} {'RSS input (MiB)':>16} "
        f"{'peak above (MiB)':>17} {'output (MiB)':>13} {'time (s)':>9}"
    )
    for chunk in args.chunk_sizes:
        for minutes in args.minutes:
            out = subprocess.run(
                [sys.executable, __file__, "--child", str(minutes), chunk],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            r = json.loads(out.strip().splitlines()[-1])
            print(
                f"{r['minutes']:7.0f} {str(r['chunk_size']):>6} {r['rows']:7d} "
                f"{r['input_mb']:16.0f} {r['peak_above_input_mb']:17.0f} "
                f"{r['output_mb']:13.1f} {r['seconds']:9.1f}"
            )


if __name__ == "__main__":
    main()
