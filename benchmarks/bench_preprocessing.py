"""Time and memory of the preprocessing chain on a recording of thesis size.

SyncTopics -> LidarDecimator -> QuatToYaw on a recording with the thesis rates
and beam counts: front scan 20 Hz x 689 beams, rear scan 10 Hz x 513 beams,
odometry and wheel encoders at 20 Hz (one hour: 72 000 / 36 000 / 72 000 /
72 000 messages). Values are random but plausible (ranges within the laser
limits with 1 % dropouts, a smooth odometry path, cumulative ticks).

Peak memory is measured with :mod:`tracemalloc`, which traces the Python and
NumPy heaps (pandas data lives in NumPy arrays): the figure is the peak of
what the chain allocates on top of the input frames. Targets (2 cores):
under 5 s, peak extra memory under 2x the input frames.

Run::

    python benchmarks/bench_preprocessing.py            # one hour
    python benchmarks/bench_preprocessing.py --minutes 5
"""

from __future__ import annotations

import argparse
import gc
import time
import tracemalloc

import _preamble  # noqa: F401  (first: before numpy and torch)
import numpy as np
import pandas as pd

from seq2seq_pose import LidarDecimator, QuatToYaw, SyncTopics
from seq2seq_pose.io import laser_frame


def _stamps(rng, n: int, rate: float, offset: float) -> np.ndarray:
    return offset + np.arange(n) / rate + rng.uniform(0, 2e-3, n)


def _laser(rng, n, rate, offset, n_beams, range_min, range_max) -> pd.DataFrame:
    ranges = rng.uniform(range_min, range_max, (n, n_beams))
    ranges[rng.random((n, n_beams)) < 0.01] = np.inf  # no return
    geometry = {
        "angle_min": -np.pi / 2,
        "angle_increment": np.pi / (n_beams - 1),
        "range_min": range_min,
        "range_max": range_max,
    }
    return laser_frame(_stamps(rng, n, rate, offset), ranges, geometry)


def make_recording(minutes: float = 60.0, seed: int = 0) -> dict[str, pd.DataFrame]:
    """A recording of ``minutes`` with the thesis topics, rates and beam counts."""
    rng = np.random.default_rng(seed)
    n20, n10 = int(minutes * 60 * 20), int(minutes * 60 * 10)
    t = _stamps(rng, n20, 20, 0.013)
    yaw = np.cumsum(rng.normal(0, 0.01, n20))
    v = 0.3 + 0.05 * np.sin(t / 30)
    odom = pd.DataFrame(
        {
            "stamp": t,
            "x": np.cumsum(v * np.cos(yaw) / 20),
            "y": np.cumsum(v * np.sin(yaw) / 20),
            "qx": 0.0,
            "qy": 0.0,
            "qz": np.sin(yaw / 2),
            "qw": np.cos(yaw / 2),
            "vx": v,
            "vy": rng.normal(0, 0.01, n20),
            "wz": np.gradient(yaw) * 20,
        }
    )
    ticks = np.cumsum(rng.integers(0, 40, (n20, 4)), axis=0)
    encoders = pd.DataFrame(ticks, columns=[f"ticks_{i}" for i in range(1, 5)])
    encoders.insert(0, "stamp", _stamps(rng, n20, 20, 0.007))
    return {
        "odom": odom,
        "scan": _laser(rng, n20, 20, 0.021, 689, 0.023, 60.0),
        "scan2": _laser(rng, n10, 10, 0.051, 513, 0.019, 5.59),
        "encoders": encoders,
    }


def run_chain(recording, method="next"):
    """The preprocessing chain of the pipelines, each step timed."""
    steps = [SyncTopics(method=method), LidarDecimator(), QuatToYaw()]
    times = []
    X = recording
    for step in steps:
        start = time.perf_counter()
        X = step.fit_transform(X)
        times.append((type(step).__name__, time.perf_counter() - start))
    return X, times


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="recording length")
    parser.add_argument(
        "--method", default="next", choices=["next", "previous", "nearest", "linear"]
    )
    args = parser.parse_args(argv)

    recording = make_recording(args.minutes)
    in_mb = sum(f.memory_usage(index=True).sum() for f in recording.values()) / 1e6
    sizes = ", ".join(f"{t} {f.shape[0]}x{f.shape[1]}" for t, f in recording.items())
    print(f"SyncTopics(method={args.method!r})")
    print(f"input ({args.minutes:g} min): {sizes}; {in_mb:.0f} MB")

    run_chain(make_recording(0.5))  # warm up imports and caches
    start = time.perf_counter()
    out, times = run_chain(recording, args.method)
    total = time.perf_counter() - start
    del out
    gc.collect()
    # A second run for memory: tracemalloc slows allocations, so it is not timed.
    tracemalloc.start()
    out, _ = run_chain(recording, args.method)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    for name, seconds in times:
        print(f"  {name:<15} {seconds:6.2f} s")
    print(f"total {total:.2f} s (target < 5 s)")
    print(
        f"peak extra memory (tracemalloc) {peak / 1e6:.0f} MB = "
        f"{peak / 1e6 / in_mb:.2f}x the input frames (target < 2x)"
    )
    print(f"output {out.shape[0]}x{out.shape[1]}; attrs['sync']: {out.attrs['sync']}")


if __name__ == "__main__":
    main()
