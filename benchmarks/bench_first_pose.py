"""Command to first pose: how long ``seq2seq-pose predict`` takes with a saved
best model before it has a pose (issue 23: target <= 3 s on a quiet 2-core
machine).

A ``make_model(preset="best")`` model is fitted on the first
``--train-fraction`` of the shipped MIT CSAIL bag (``seq2seq-pose fit``, once)
and saved; then, each in a fresh process:

- ``predict`` on the first second of the bag (a handful of scans): the
  command to first pose, written to a CSV;
- ``load_model`` alone (import + load), and ``import skops.io`` alone, which
  is what a model file of format version 1 (a skops payload) adds;
- the same two for the same model saved in format version 1, for comparison
  (``--no-compare`` skips them).

Each figure is the best and the median of ``--repeat`` runs (2 cores: other
load inflates single runs), with the peak resident memory of the runs. The
machine, its load average before and after, and the commands are printed.

Run::

    python benchmarks/bench_first_pose.py
    python benchmarks/bench_first_pose.py --repeat 5
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from importlib.resources import as_file, files
from pathlib import Path

import _preamble  # noqa: F401  (first: before numpy and torch)

ROOT = Path(__file__).resolve().parents[1]

MEASURE = """\
import resource, subprocess, sys, time
start = time.perf_counter()
done = subprocess.run(sys.argv[1:], capture_output=True, text=True)
wall = time.perf_counter() - start
if done.returncode:
    sys.exit(done.stderr[-2000:])
kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
print(wall, kib)
"""


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    python = platform.python_version()
    return f"{platform.node()}: {os.cpu_count()} cores, {model}, Python {python}"


def timed(command: list[str], repeat: int, env: dict) -> tuple[float, float, float]:
    """Best and median wall time (s) and peak RSS (MiB) of ``command``."""
    walls, peaks = [], []
    for _ in range(repeat):
        done = subprocess.run(
            [sys.executable, "-c", MEASURE, *command],
            capture_output=True,
            text=True,
            env=env,
        )
        if done.returncode:
            raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr}")
        wall, kib = done.stdout.split()
        walls.append(float(wall))
        peaks.append(int(kib) / 1024)
    return min(walls), statistics.median(walls), max(peaks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--train-fraction", type=float, default=0.6)
    parser.add_argument("--no-compare", action="store_true")
    args = parser.parse_args()

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cli = [sys.executable, "-m", "seq2seq_pose.cli"]
    data = files("seq2seq_pose.datasets") / "data" / "mit_csail"
    with (
        as_file(data / "mit-csail.orig.bag") as bag,
        as_file(data / "csail-corrected.log.gz") as truth,
        tempfile.TemporaryDirectory() as tmp,
    ):
        tmp = Path(tmp)
        model = tmp / "best.zip"
        fit = [
            *cli, "fit", "--bag", str(bag), "--ground-truth", str(truth),
            "--train-fraction", str(args.train_fraction), "--preset", "best",
            "--model", str(model), "--quiet",
        ]  # fmt: skip
        start = time.perf_counter()
        subprocess.run(fit, check=True, env=env, capture_output=True)
        fit_s = time.perf_counter() - start
        models = {"format 2 (plain)": model}
        if not args.no_compare:
            old = tmp / "best_v1.zip"
            code = (
                "import warnings; warnings.simplefilter('ignore')\n"
                "from seq2seq_pose import load_model, persistence, save_model\n"
                "def unsupported(model):\n"
                "    raise persistence._plain.Unsupported('skops, for comparison')\n"
                "persistence._plain_members = unsupported\n"
                f"meta = persistence.read_metadata({str(model)!r})['user']\n"
                f"save_model(load_model({str(model)!r}), {str(old)!r}, metadata=meta)\n"
            )
            subprocess.run([sys.executable, "-c", code], check=True, env=env)
            models["format 1 (skops)"] = old
        load_before = os.getloadavg()
        rows = []
        for label, path in models.items():
            out = tmp / "poses.csv"
            predict = [
                *cli, "predict", "--model", str(path), "--bag", str(bag),
                "--start", "0", "--end", "1", "--out", str(out), "--force",
                "--quiet",
            ]  # fmt: skip
            load = [
                sys.executable, "-W", "ignore", "-c",
                f"from seq2seq_pose import load_model; load_model({str(path)!r})",
            ]  # fmt: skip
            rows.append(
                (f"predict, first second ({label})", timed(predict, args.repeat, env))
            )
            rows.append(
                (f"import + load_model ({label})", timed(load, args.repeat, env))
            )
        skops = [sys.executable, "-c", "import skops.io"]
        rows.append(("import skops.io alone", timed(skops, args.repeat, env)))
        load_after = os.getloadavg()

    print(f"machine: {machine()}")
    print(
        "load average (1, 5, 15 min): before "
        + ", ".join(f"{v:.2f}" for v in load_before)
        + "; after "
        + ", ".join(f"{v:.2f}" for v in load_after)
    )
    print(f"model: make_model(preset='best') fitted in {fit_s:.1f} s by")
    print("  seq2seq-pose fit --bag mit-csail.orig.bag --ground-truth "
          f"csail-corrected.log.gz --train-fraction {args.train_fraction} "
          "--preset best --model best.zip")  # fmt: skip
    print("first pose: seq2seq-pose predict --model best.zip --bag "
          "mit-csail.orig.bag --start 0 --end 1 --out poses.csv")  # fmt: skip
    print(f"best / median of {args.repeat} runs, peak RSS:")
    width = max(len(label) for label, _ in rows)
    for label, (best, median, peak) in rows:
        print(f"  {label:<{width}}  {best:6.2f} s  {median:6.2f} s  {peak:6.0f} MiB")


if __name__ == "__main__":
    main()
