"""Per-update latency of the recommended model's ``stream``, and its offline
``predict`` throughput on the same span.

``make_model(train, preset="best")`` is fitted on the first 60 % of the scans
of MIT CSAIL (or Intel, ``--recording intel``; or a simulated thesis-room run
with ``--simulated SECONDS``, for the tests), then the last 40 % is fed to
``model.pose_.stream(start=...)`` one scan at a time
(``stream.update(ranges, odometry_pose)``, what a laser callback calls), with
``torch.set_num_threads(1)`` (``--threads``). Printed: the machine, the load
average before and after, the fit, what the model kept (``selected_``), the
number of updates and their p50 / p90 / p99 / max (ms), and the offline
``predict`` of the same span (scans/s); the last line is the same as JSON.
The target of issue 21: p99 <= 20 ms per scan on 1 thread. The timed loop is
``_localization.stream_latencies``, which the harness's online columns use.

Run::

    python benchmarks/bench_tracker_stream.py
    python benchmarks/bench_tracker_stream.py --recording intel
    python benchmarks/bench_tracker_stream.py --simulated 30   # seconds, a smoke run
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

import _preamble  # noqa: F401  (first: before numpy and torch)


def recording_split(args) -> tuple[dict, dict]:
    """The training and test spans: 60 / 40 of the scans."""
    from seq2seq_pose.datasets import (
        load_intel_lab,
        load_mit_csail,
        make_monarch_run,
        split_recording,
    )

    if args.simulated is not None:
        run = make_monarch_run(args.simulated, "train", random_state=args.seed)
        # the thesis room's 10 Hz rear laser, as the room's models use it
        return split_recording(run, args.train_fraction, reference="scan2")
    loader = {"mit_csail": load_mit_csail, "intel": load_intel_lab}[args.recording]
    return split_recording(loader().recording, args.train_fraction, reference="scan")


def measure(args) -> dict:
    import numpy as np
    import torch
    from _harness import machine_info
    from _localization import _blind, stream_latencies

    from seq2seq_pose import make_model

    torch.set_num_threads(args.threads)
    machine = machine_info()
    load_before = [round(v, 2) for v in os.getloadavg()]
    warnings.simplefilter("ignore")  # DataWarnings of the recordings
    train, test = recording_split(args)
    model = make_model(train, preset="best")
    begin = time.perf_counter()
    model.fit(train)
    fit_s = time.perf_counter() - begin
    ms = 1e3 * stream_latencies(model, test)
    begin = time.perf_counter()
    poses = model.predict(_blind(test))
    predict_s = time.perf_counter() - begin
    p50, p90, p99 = np.percentile(ms, [50, 90, 99])
    return {
        "recording": f"simulated {args.simulated:g} s"
        if args.simulated is not None
        else args.recording,
        "train_scans": int(len(train[model.inputs_[0]])),
        "updates": int(ms.size),
        "p50_ms": float(p50),
        "p90_ms": float(p90),
        "p99_ms": float(p99),
        "max_ms": float(ms.max()),
        "predict_scans": int(len(poses)),
        "predict_s": predict_s,
        "predict_scans_per_s": len(poses) / predict_s,
        "fit_s": fit_s,
        "selected": str(getattr(model, "selected_", None)),
        "torch_threads": torch.get_num_threads(),
        "loadavg_before": load_before,
        "loadavg_after": [round(v, 2) for v in os.getloadavg()],
        "cpu_model": machine["cpu_model"],
        "usable_cores": machine["usable_cores"],
        "git_commit": machine["git_commit"],
    }


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--recording", choices=("mit_csail", "intel"), default="mit_csail"
    )
    parser.add_argument(
        "--simulated",
        type=float,
        metavar="SECONDS",
        help="a simulated thesis-room run of this length instead of a recording",
    )
    parser.add_argument("--train-fraction", type=float, default=0.6)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.simulated is not None and not args.simulated >= 5:
        parser.error(f"--simulated must be at least 5 (seconds), got {args.simulated}")
    if not 0 < args.train_fraction < 1:
        parser.error(f"--train-fraction must be in (0, 1), got {args.train_fraction}")
    r = measure(args)
    print(
        f"{r['recording']}: fit on {r['train_scans']} scans in {r['fit_s']:.1f} s, "
        f"kept {r['selected']}"
    )
    print(
        f"machine: {r['cpu_model']}, {r['usable_cores']} usable cores, "
        f"{r['torch_threads']} torch thread(s); load average before "
        f"{r['loadavg_before']}, after {r['loadavg_after']}"
    )
    print(
        f"stream: {r['updates']} updates, p50 {r['p50_ms']:.2f} ms, p90 "
        f"{r['p90_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms, max {r['max_ms']:.1f} ms "
        "(target p99 <= 20 ms)"
    )
    print(
        f"predict: {r['predict_scans']} scans in {r['predict_s']:.1f} s, "
        f"{r['predict_scans_per_s']:.0f} scans/s (target >= 200)"
    )
    print(json.dumps(r))
    return r


if __name__ == "__main__":
    main()
