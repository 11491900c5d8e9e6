"""results.json -> results.md: Markdown tables, and how the figures were obtained."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from seq2seq_pose.report import format_table

HONESTY = """\
## How the figures were obtained

- Every figure comes from this run of the harness; `results.json` keeps the raw
  numbers (per stage, per reference, with the settings and the machine).
- No tuning on a test span. The networks use the thesis defaults (quick: fewer
  epochs, fixed up front). The kNN and gradient-boosting peers use
  scikit-learn's defaults, on the features of the thesis pipelines, with yaw
  regressed as (cos, sin). The ICP variant (point-to-point on flat points, or
  GICP on points extruded to z = 0.2 m; 5 or 10 cm voxels; correspondences
  within 0.5 m) is chosen by its ATE on the first rows of the training span
  (`info` in `results.json` has every candidate's figure). "thesis +
  PoseFusion" fits its noise on the networks' predictions on the training
  span (in-sample: their errors are smaller than on new data, so it trusts
  the networks more than it should); "joint seq2seq + PoseFusion" fits it on
  predictions for the last 30 % of the training span by a network trained
  on the first 70 % (held out), and calibrates the odometry there too.
  "calibrated odometry" fits its 3x3 increment correction on the training
  span. The joint network's settings (`peers.JOINT`: front end of 8 tokens,
  20 epochs) were chosen on a validation run of another trajectory
  (`benchmarks/bench_architectures.py`), never on a test span.
- Rows are those of the thesis synchronization (room: every rear scan, 10 Hz;
  Intel: every scan); the room's true pose is the nearest ground-truth message
  (20 Hz, so up to 25 ms away).
- Dead reckoning (wheel odometry, ICP) starts at the training target's pose at
  the first test row; RMSE and ATE compare raw frames (no alignment), as the
  thesis did. The relation error does not depend on the start pose.
- Filters: `median` / `filtered` are the thesis post-processing (yaw median 15;
  x, y median 25 then slope 65 / 0.1 m), applied to the peers too; PoseFusion
  replaces them (`smooth (RTS)` is offline, `filter (EKF, causal)` online).
- Peak memory: the kernel's high-water mark (`VmHWM`) of a fresh subprocess, reset
  before each phase; `ru_maxrss` is not used, because a child's `ru_maxrss`
  starts at its parent's peak (carried over fork and exec).
"""


def _fmt(v, digits=3):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _table(records: list[dict], columns: dict[str, str]) -> str:
    frame = pd.DataFrame(
        [{label: r.get(key) for key, label in columns.items()} for r in records]
    )
    frame = frame.map(lambda v: v if isinstance(v, str) else _fmt(v))
    return format_table(frame)


def _failed(section: dict) -> str | None:
    if section.get("status") != "ok":
        return f"**Not measured**: {section.get('reason', 'not run')}"
    return None


ACCURACY = {
    "config": "configuration",
    "stage": "stage",
    "reference": "reference",
    "yaw_rmse_deg": "yaw RMSE (deg, wrapped)",
    "x_rmse_m": "x RMSE (m)",
    "y_rmse_m": "y RMSE (m)",
    "ate_m": "ATE (m)",
}
RELATIONS = {
    "config": "configuration",
    "stage": "stage",
    "rel_trans": "relation error, trans. (m)",
    "rel_rot": "relation error, rot. (deg)",
    "rel_count": "relations",
}


def _scalar(v) -> bool:
    return isinstance(v, str | int | float) or v is None


def _info(info: dict) -> list[str]:
    """One line per configuration with its scalar extras (timings, choices)."""
    lines = []
    for name, extras in info.items():
        parts = []
        for key, v in extras.items():
            if _scalar(v):
                parts.append(f"{key} {_fmt(v)}")
            elif isinstance(v, dict) and all(map(_scalar, v.values())):
                inner = ", ".join(f"{k} {_fmt(x)}" for k, x in v.items())
                parts.append(f"{key} ({inner})")
        if parts:
            lines.append(f"- {name}: " + "; ".join(parts))
    return [*lines, ""] if lines else []


def _errors(rows) -> list[str]:
    return [
        f"- {r['config']}: **not measured** ({r['error']})"
        for r in rows
        if "error" in r
    ]


def room_md(s: dict) -> list[str]:
    out = ["## 1. Thesis room (simulated)", ""]
    if (msg := _failed(s)) is not None:
        return [*out, msg, ""]
    st = s["settings"]
    out += [
        f"Train run {st['train_s']:g} s ({st['train_rows']} rows), test run "
        f"{st['test_s']:g} s ({st['test_rows']} rows), epochs {st['epochs']} "
        "(None: defaults). Thesis (real recordings, after both filters): "
        f"x {s['thesis']['x_rmse_m']} m, y {s['thesis']['y_rmse_m']} m.",
        "",
    ]
    ok = [r for r in s["rows"] if "error" not in r]
    for ref in dict.fromkeys(r["reference"] for r in ok):
        out += [
            f"Against **{ref}**:",
            "",
            _table([r for r in ok if r["reference"] == ref], ACCURACY),
            "",
        ]
    return [*out, *_info(s.get("info", {})), *_errors(s["rows"]), ""]


def intel_md(s: dict) -> list[str]:
    out = ["## 2. Intel Research Lab (real)", ""]
    if (msg := _failed(s)) is not None:
        return [*out, msg, ""]
    st = s["settings"]
    out += [
        f"Fit on the first 60 % ({st['train_rows']} scans), test on the last 40 % "
        f"({st['test_rows']} scans); relation error over the {st['relations']} "
        "benchmark relations with both stamps in the test span.",
        "",
    ]
    ok = [dict(r) for r in s["rows"] if "error" not in r]
    for r in ok:
        r["rel_trans"] = (
            f"{_fmt(r.get('rel_trans_mean_m'))} ± {_fmt(r.get('rel_trans_std_m'))}"
        )
        r["rel_rot"] = (
            f"{_fmt(r.get('rel_rot_mean_deg'), 2)} ± "
            f"{_fmt(r.get('rel_rot_std_deg'), 2)}"
        )
    floor = s.get("reference_relation_error") or {}
    out += [
        _table(ok, ACCURACY),
        "",
        _table(ok, RELATIONS),
        "",
        "The RMSE and ATE columns are against the dense ground truth (the 910 "
        "corrected poses, odometry anchored between them), which itself scores "
        f"{_fmt(floor.get('rel_trans_mean_m'))} ± "
        f"{_fmt(floor.get('rel_trans_std_m'))} m "
        f"and {_fmt(floor.get('rel_rot_mean_deg'), 2)} ± "
        f"{_fmt(floor.get('rel_rot_std_deg'), 2)} deg on these relations: "
        "differences below that are not resolved by it.",
        "",
    ]
    pub = [
        {
            "config": f"{p['method']} (published, not rerun)",
            "stage": "full run",
            "rel_trans": f"{p['trans_mean_m']:.3f} ± {p['trans_std_m']:.3f}",
            "rel_rot": "n/a",
            "rel_count": "all",
        }
        for p in s["published"]
    ]
    out += [
        f"Published, not rerun ({s['published_source']}):",
        "",
        _table(pub, RELATIONS),
        "",
    ]
    return [*out, *_info(s.get("info", {})), *_errors(s["rows"]), ""]


def optiodom_md(s: dict) -> list[str]:
    out = ["## 3. OptiOdom (real): wheel-odometry calibration, leave one run out", ""]
    if (msg := _failed(s)) is not None:
        return [*out, msg, ""]
    cols = {k: k for k in s["rows"][0]}
    return [*out, _table(s["rows"], cols), "", s["note"], ""]


def speed_md(s: dict) -> list[str]:
    out = ["## 4. Speed and memory (thesis-room model)", ""]
    if (msg := _failed(s)) is not None:
        return [*out, msg, ""]
    train = s.get("training") or {}
    rows = [
        {
            "network": k,
            **v,
            "thesis_defaults_s": f"{_fmt(v['thesis_defaults_s'], 1)}"
            + (" (estimate)" if v["thesis_defaults_is_estimate"] else ""),
        }
        for k, v in train.items()
    ]
    cols = {
        "network": "network",
        "fit_s": "fit (s)",
        "epochs": "epochs",
        "rows": "rows",
        "s_per_epoch": "s / epoch",
        "thesis_defaults_s": "at thesis defaults (s)",
        "thesis_hours": "thesis (h)",
    }
    if rows:
        out += ["Training wall time:", "", _table(rows, cols), ""]
    lat = s.get("latency") or {}
    thr = s.get("throughput") or {}
    rows = [
        {"step": k, **lat.get(k, {}), "rows_per_s": thr.get(k, {}).get("rows_per_s")}
        for k in ("orientation", "position", "pose")
    ]
    cols = {
        "step": "prediction",
        "p50_ms": "online p50 (ms)",
        "p99_ms": "online p99 (ms)",
        "steps": "steps",
        "rows_per_s": "batch (rows/s)",
    }
    out += [
        f"Online: one row at a time (orientation: the last {lat.get('window')} rows); "
        "batch: the whole test frame, best of 2.",
        "",
        _table(rows, cols),
        "",
    ]
    mem = s.get("memory")
    if mem:
        rows = [{"phase": k, **mem[k]} for k in ("fit", "predict")]
        cols = {
            "phase": "phase",
            "rows": "rows",
            "seconds": "s",
            "rss_before_mib": "RSS before (MiB)",
            "peak_rss_mib": "peak RSS (MiB)",
            "peak_increase_mib": "peak increase (MiB)",
        }
        out += [
            f"Peak memory in a subprocess ({mem['fit']['memory_method']}; "
            "fit with 1 epoch):",
            "",
            _table(rows, cols),
            "",
        ]
    for key, reason in (s.get("reasons") or {}).items():
        out.append(f"- {key}: **not measured** ({reason})")
    return [*out, ""]


def scaling_md(s: dict) -> list[str]:
    out = ["## 5. Scaling", ""]
    if (msg := _failed(s)) is not None:
        return [*out, msg, ""]
    rows = []
    for p in s["points"]:
        for phase in ("fit", "predict"):
            rows.append(
                {
                    "factor": f"{p['factor']}x",
                    "phase": phase,
                    **p[phase],
                    "run_s": p["train_s"] if phase == "fit" else p["predict_s"],
                }
            )
    cols = {
        "factor": "size",
        "phase": "phase",
        "run_s": "run (s)",
        "rows": "rows",
        "seconds": "time (s)",
        "peak_rss_mib": "peak RSS (MiB)",
        "peak_increase_mib": "peak increase (MiB)",
    }
    exps = [{"phase": k, **v} for k, v in s["exponents"].items()]
    out += [
        s["note"],
        "",
        _table(rows, cols),
        "",
        "Growth exponents (slope of log-log fit; 1 = linear):",
        "",
        _table(
            exps,
            {
                "phase": "phase",
                "time_exponent": "time",
                "memory_exponent": "peak increase",
            },
        ),
        "",
    ]
    out += [f"- {k}x: **not measured** ({v})" for k, v in s["errors"].items()]
    return [*out, ""]


LOCALIZATION_FREIBURG = {
    "method": "method",
    "rel_trans_m": "relation error (m)",
    "rel_trans_std_m": "std (m)",
    "rel_rot_deg": "rotation (deg)",
    "n_rel": "relations",
    "ate_m": "ATE vs dense target (m)",
    "fit_s": "fit (s)",
    "ms_per_scan": "predict (ms/scan)",
    "online_p99_ms": "online p99 (ms/scan)",
    "selected": "selected on the training span",
}
LOCALIZATION_ROOM = {
    "method": "method",
    "x_rmse_m": "x RMSE (m)",
    "y_rmse_m": "y RMSE (m)",
    "yaw_rmse_deg": "yaw RMSE (deg)",
    "fit_s": "fit (s)",
    "ms_per_scan": "predict (ms/scan)",
    "online_p99_ms": "online p99 (ms/scan)",
    "selected": "selected on the training span",
}


def _by_gap_md(rows: list[dict]) -> list[str]:
    """The relation error per time gap between the two poses (a table)."""
    labels = list(dict.fromkeys(k for r in rows for k in r.get("by_gap", {})))
    if not labels:
        return []
    records = [
        {
            "method": r["method"],
            **{f"{k} (m)": r["by_gap"][k]["trans_m"] for k in r.get("by_gap", {})},
            **{f"{k} n": r["by_gap"][k]["n"] for k in r.get("by_gap", {})},
        }
        for r in rows
    ]
    columns = {"method": "method"}
    for k in labels:
        columns[f"{k} (m)"] = f"{k} (m)"
    columns.update({f"{k} n": f"n {k}" for k in labels})
    return [
        "Relation error (translation, m) per time gap between the two poses:",
        "",
        _table(records, columns),
        "",
    ]


def localization_md(s: dict) -> list[str]:
    out = ["## 6. Held-out localization through make_model", ""]
    if (msg := _failed(s)) is not None:
        return [*out, msg, ""]
    for name in ("intel", "mit_csail"):
        if name not in s:
            continue
        d = s[name]
        published = ", ".join(
            f"{k} {v:.3f} m" for k, v in d["published_full_run"].items()
        )
        out += [
            f"### {name}: fit on the first 60 % ({d['train_scans']} scans), "
            f"scored on the last 40 % ({d['test_scans']} scans)",
            "",
            _table(d["rows"], LOCALIZATION_FREIBURG),
            "",
            *_by_gap_md(d["rows"]),
            f"Published (full run, all relations, not rerun): {published}.",
            "",
        ]
    if "optiodom" in s:
        out += [
            "### OptiOdom (no laser), " + s["optiodom"]["split"],
            "",
            _table(
                s["optiodom"]["rows"],
                {
                    "run": "run",
                    "method": "method",
                    "ate_m": "ATE (m)",
                    "selected": "selected on the training span",
                },
            ),
            "",
        ]
    if "room" in s:
        out += [
            "### Simulated room, trained on the true pose",
            "",
            s["room"]["runs"],
            "",
            _table(s["room"]["rows"], LOCALIZATION_ROOM),
            "",
        ]
    return out


def write_markdown(results: dict, path: Path) -> None:
    meta = results["meta"]
    v = meta["versions"]
    lines = [
        "# seq2seq_pose benchmarks",
        "",
        f"`{meta['command']}` — mode **{meta['settings']['mode']}**, {meta['date']}, "
        f"total wall time **{_fmt(meta.get('wall_s'), 0)} s**.",
        "",
        f"Machine: {meta['cpu_model']}, {meta['usable_cores']} usable cores, "
        f"{meta['torch_threads']} torch threads, load average "
        f"{meta['loadavg_start']} at "
        f"start and {meta.get('loadavg_end')} at the end (other processes share the "
        "cores: timings are noisy). Versions: "
        + ", ".join(f"{k} {v[k]}" for k in v)
        + ".",
        "",
        *[f"> {n}" for n in meta["settings"]["notes"]],
        "",
    ]
    builders = {
        "room": room_md,
        "intel": intel_md,
        "optiodom": optiodom_md,
        "speed": speed_md,
        "scaling": scaling_md,
        "localization": localization_md,
    }
    for name, section in results["sections"].items():
        lines += builders[name](section)
        if section.get("wall_s") is not None:
            lines += [
                f"_section wall time {section['wall_s']:.0f} s, load average at its "
                f"start {section.get('loadavg_start')}_",
                "",
            ]
    lines += [HONESTY]
    path.write_text("\n".join(lines), encoding="utf-8")
