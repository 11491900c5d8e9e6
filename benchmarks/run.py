"""Benchmarks against the thesis, real data and peers, from one command.

Sections (``--only`` picks some):

1. ``room``: the simulated thesis room (``make_monarch_run``, train and test
   runs of 600 s): yaw, x, y RMSE at every filter stage and ATE, against the
   training target (wheel odometry of the encoders, as the thesis) and the
   true pose, next to the thesis's x 0.317 m, y 0.283 m.
2. ``intel``: the real Intel Research Lab run, first 60 % to fit, last 40 %
   to test: RMSE against the dense corrected poses and the Freiburg relation
   error over the relations inside the test span, beside the published
   full-run figures (not rerun).
3. ``optiodom``: leave-one-run-out wheel-odometry calibration on OptiOdom.
4. ``speed``: training time of each network, online latency (p50, p99),
   batch throughput, peak RSS of fitting and predicting.
5. ``scaling``: fit and predict time and peak memory at 1x, 4x, 16x a base
   length, with the log-log growth exponent.
6. ``localization``: the held-out protocol through ``make_model``: Intel and
   MIT CSAIL (60 / 40, relation error on the test span, the raw odometry,
   the dense target and the published figures beside) and the simulated room
   trained on the true pose; the recommended ``preset="best"``, what it
   selected, and each of its candidates alone (scan matching alone is the
   scan-to-local-map peer), and the peers with no training (KISS-ICP, the
   pose graph without ground truth); ``--quick``: MIT CSAIL, OptiOdom and a
   120 s room, the recommended model and the peers only. See
   ``_localization.py``.

Sections 1 and 2 run every configuration of :data:`peers.REGISTRY` (wheel
odometry, ICP odometry, kNN, gradient boosting, the thesis pipelines, the
thesis pipelines + PoseFusion) on the same splits.

Run::

    python benchmarks/run.py --quick --out /tmp/bench_quick   # < 10 min, 2 cores
    python benchmarks/run.py --out benchmarks/results          # thesis size
    python benchmarks/run.py --only intel optiodom

Writes ``results.json`` (raw numbers, machine, versions, command, wall time),
``results.md`` (tables), ``accuracy.png`` and, with the localization section,
``localization_<recording>.png`` (test-span trajectories) and
``gap_error_<recording>.png`` (the relation error against its time gap) into
``--out``. A figure that
cannot be measured is ``null`` with a reason; the run goes on.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# Before torch loads libgomp: idle OpenMP threads sleep instead of spinning
# (with 2 threads on 2 shared cores, spinning makes epochs 10-100x slower).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
try:
    import seq2seq_pose  # noqa: F401
except ImportError:  # run from a checkout without installing the package
    sys.path.insert(1, str(HERE.parent))

import _localization  # noqa: E402
import _speed  # noqa: E402
import peers  # noqa: E402
from _data import intel_split, relation_scores, room_split, score  # noqa: E402
from _harness import (  # noqa: E402
    MODES,
    attempt,
    clean,
    loadavg,
    machine_info,
    write_json,
)
from _plot import write_gap_plots, write_plot, write_trajectories  # noqa: E402
from _report import write_markdown  # noqa: E402

SECTIONS = ("room", "intel", "optiodom", "speed", "scaling", "localization")
from seq2seq_pose.experiment import THESIS_RMSE as _THESIS  # noqa: E402

# The thesis's figures (one home: seq2seq_pose.experiment), as the report
# prints them, to the millimetre.
THESIS_RMSE = {f"{axis}_rmse_m": round(_THESIS[axis], 3) for axis in "xy"}
PUBLISHED_INTEL = [  # Kümmerle et al. 2009, Table 1: the full run, all relations
    {"method": "scan matching", "trans_mean_m": 0.220, "trans_std_m": 0.296},
    {
        "method": "GMapping (RBPF, 50 particles)",
        "trans_mean_m": 0.070,
        "trans_std_m": 0.083,
    },
    {"method": "graph mapping", "trans_mean_m": 0.031, "trans_std_m": 0.026},
]
PROBE_TIMEOUT = {"tiny": 120, "quick": 400, "full": 3000}


def _configurations() -> dict:
    return {
        c.name: {"role": c.role, "summary": c.summary, "headline": c.headline}
        for c in peers.REGISTRY.values()
    }


def _room(settings, state) -> dict:
    split = room_split(settings)
    state["room"] = split, {}
    rows, info = peers.evaluate(
        split, score, names=state.get("configs"), cache=state["room"][1]
    )
    train_s, test_s = settings.room_durations
    return {
        "settings": {
            "train_s": train_s,
            "test_s": test_s,
            "epochs": settings.epochs,
            "train_rows": len(split.train),
            "test_rows": len(split.test),
        },
        "thesis": THESIS_RMSE,
        "configurations": _configurations(),
        "rows": rows,
        "info": info,
    }


def _intel(settings, state) -> dict:
    split = intel_split(settings)
    rows, info = peers.evaluate(split, score, names=state.get("configs"))
    return {
        "settings": {
            "split": "first 60 % / last 40 % of the scan span",
            "crop_s": settings.intel_crop,
            "epochs": settings.epochs,
            "train_rows": len(split.train),
            "test_rows": len(split.test),
            "relations": len(split.relations),
        },
        "configurations": _configurations(),
        "rows": rows,
        "info": info,
        "reference_relation_error": relation_scores(split, split.references["target"]),
        "published": PUBLISHED_INTEL,
        "published_source": "Kümmerle et al., Autonomous Robots 27(4), 2009, "
        "Table 1: over all relations of the full run, published, not rerun",
    }


def _optiodom(settings, state) -> dict:
    from seq2seq_pose.experiment import run_optiodom

    result = run_optiodom()
    return {
        "rows": result.table.to_dict(orient="records"),
        "note": "Position: ATE (m, no alignment) of the odometry integrated from "
        "the encoders against the motion-capture pose; calibrated: "
        "calibrate_odometry on the seven other runs. No laser in OptiOdom: the "
        "networks and the scan-matching peers do not apply.",
        "seconds": result.timings["total"],
    }


def _speed_section(settings, state) -> dict:
    if "room" not in state:
        split = room_split(settings)
        state["room"] = split, {}
    split, cache = state["room"]
    model = peers.fitted_thesis(split, cache)["model"]
    out, reasons = {}, {}
    jobs = {
        "training": lambda: _speed.training_times(model, len(split.train)),
        "latency": lambda: _speed.latency(model, split.test, settings.latency_steps),
        "throughput": lambda: _speed.throughput(model, split.test),
        "memory": lambda: _speed.probe(
            *settings.memory_durations,
            (1, 1),
            settings.seed,
            PROBE_TIMEOUT[settings.mode],
        ),
    }
    for key, job in jobs.items():
        out[key], reason = attempt(job)
        if reason:
            reasons[key] = reason
    return {**out, "reasons": reasons, "epochs": settings.epochs}


def _scaling(settings, state) -> dict:
    out = _speed.scaling(settings, PROBE_TIMEOUT[settings.mode])
    out["note"] = (
        f"Simulated thesis-room runs; fit on {settings.scaling_train_base:g} s x size "
        f"(1 epoch each network), predict {settings.scaling_predict_base:g} s x size "
        "from the recording (synchronization included); each size in a fresh "
        "subprocess."
    )
    return out


def _localization_section(settings, state) -> dict:
    return _localization.section(settings, state.setdefault("trajectories", {}))


BUILDERS = {
    "localization": _localization_section,
    "room": _room,
    "intel": _intel,
    "optiodom": _optiodom,
    "speed": _speed_section,
    "scaling": _scaling,
}


def parse(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--quick", action="store_true", help="short runs (< 10 min on 2 cores)"
    )
    mode.add_argument(
        "--tiny", action="store_true", help="seconds-long smoke run (tests)"
    )
    parser.add_argument(
        "--out", type=Path, default=HERE / "results", help="output folder"
    )
    parser.add_argument(
        "--only",
        nargs="+",
        choices=SECTIONS,
        metavar="SECTION",
        help=f"sections to run, of {', '.join(SECTIONS)}",
    )
    parser.add_argument(
        "--configs",
        nargs="+",
        choices=list(peers.REGISTRY),
        metavar="NAME",
        help="configurations to compare (default: all): "
        + "; ".join(repr(n) for n in peers.REGISTRY),
    )
    return parser.parse_args(argv)


def main(argv=None) -> dict:
    args = parse(argv)
    settings = MODES["tiny" if args.tiny else "quick" if args.quick else "full"]
    args.out.mkdir(parents=True, exist_ok=True)
    begin = time.perf_counter()
    results = {
        "meta": {**machine_info(), "settings": settings, "loadavg_start": loadavg()},
        "sections": {},
    }
    state: dict = {"configs": args.configs}
    meta = results["meta"]
    print(
        f"mode {settings.mode}: {meta['cpu_model']}, {meta['usable_cores']} usable "
        f"cores, {meta['torch_threads']} torch threads, load average "
        f"{meta['loadavg_start']}",
        flush=True,
    )
    for name in args.only or SECTIONS:
        start, load = time.perf_counter(), loadavg()
        print(f"[{start - begin:6.0f} s] {name} ... (load average {load})", flush=True)
        value, reason = attempt(BUILDERS[name], settings, state)
        section = (
            {"status": "ok", **value}
            if reason is None
            else {"status": "failed", "reason": reason}
        )
        section.update(wall_s=time.perf_counter() - start, loadavg_start=load)
        results["sections"][name] = clean(section)
        if reason:
            print(f"    failed: {reason}", flush=True)
        write_json(
            args.out / "results.json", results
        )  # partial results survive a crash
    results["meta"].update(wall_s=time.perf_counter() - begin, loadavg_end=loadavg())
    results = clean(results)
    write_json(args.out / "results.json", results)
    write_markdown(results, args.out / "results.md")
    _, reason = attempt(write_plot, results, args.out / "accuracy.png")
    if reason:
        print(f"accuracy.png not written: {reason}", flush=True)
    _, reason = attempt(write_gap_plots, results, args.out)
    if reason:
        print(f"gap_error_*.png not written: {reason}", flush=True)
    for name, paths in state.get("trajectories", {}).items():
        target = args.out / f"localization_{name}.png"
        _, reason = attempt(write_trajectories, name, paths, target)
        if reason:
            print(f"{target.name} not written: {reason}", flush=True)
    meta = results["meta"]
    print(
        f"done in {meta['wall_s']:.0f} s (load average {meta['loadavg_start']} at "
        f"the start, {meta['loadavg_end']} at the end): {args.out}/results.md",
        flush=True,
    )
    return results


if __name__ == "__main__":
    main()
