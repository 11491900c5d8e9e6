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

Each figure is the best and the median wall time of ``--repeat`` runs, the
commands taking turns (2 cores: other load inflates single runs), the median
CPU time (user + system: about the wall time on a quiet machine, the commands
being single-threaded) and the peak resident memory. The machine, its load
average before and after, and the commands are printed.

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
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss)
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


def run_once(command: list[str], env: dict) -> tuple[float, float, float]:
    """Wall time (s), CPU time (s, user + system) and peak RSS (MiB) of one
    run of ``command`` in a fresh process."""
    done = subprocess.run(
        [sys.executable, "-c", MEASURE, *command],
        capture_output=True,
        text=True,
        env=env,
    )
    if done.returncode:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr}")
    wall, cpu, kib = done.stdout.split()
    return float(wall), float(cpu), int(kib) / 1024


def timed(commands: dict, repeat: int, env: dict) -> dict:
    """``{label: (best wall, median wall, median CPU, peak RSS)}``; the
    commands take turns, so that load from elsewhere falls on all alike."""
    runs = {label: [] for label in commands}
    for _ in range(repeat):
        for label, command in commands.items():
            runs[label].append(run_once(command, env))
    return {
        label: (
            min(r[0] for r in got),
            statistics.median(r[0] for r in got),
            statistics.median(r[1] for r in got),
            max(r[2] for r in got),
        )
        for label, got in runs.items()
    }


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
        commands = {}
        for label, path in models.items():
            out = tmp / "poses.csv"
            commands[f"predict, first second ({label})"] = [
                *cli, "predict", "--model", str(path), "--bag", str(bag),
                "--start", "0", "--end", "1", "--out", str(out), "--force",
                "--quiet",
            ]  # fmt: skip
            commands[f"import + load_model ({label})"] = [
                sys.executable, "-W", "ignore", "-c",
                f"from seq2seq_pose import load_model; load_model({str(path)!r})",
            ]  # fmt: skip
        commands["import skops.io alone"] = [sys.executable, "-c", "import skops.io"]
        rows = timed(commands, args.repeat, env)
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
    print(
        f"wall time best / median of {args.repeat} runs (taking turns), CPU "
        "time (user + system, median: about a quiet machine's wall time), peak RSS:"
    )
    width = max(len(label) for label in rows)
    for label, (best, median, cpu, peak) in rows.items():
        print(
            f"  {label:<{width}}  {best:6.2f} s  {median:6.2f} s  CPU {cpu:5.2f} s"
            f"  {peak:5.0f} MiB"
        )


if __name__ == "__main__":
    main()
