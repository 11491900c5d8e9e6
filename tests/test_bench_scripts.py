"""Each ``benchmarks/bench_*.py`` script runs end to end on tiny settings.

No figure is checked (they are timings); the scripts must run, from a
checkout, with the shared preamble, and print their table.
"""

import functools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY = {
    "bench_architectures.py": [
        "--durations", "8", "6", "--epochs", "1", "--variants", "front end, stride 8",
    ],
    "bench_estimators.py": [
        "--duration", "8", "--orientation-epochs", "1", "--position-epochs", "1",
        "--threads", "1",
    ],
    "bench_first_pose.py": ["--repeat", "1", "--train-fraction", "0.1"],
    "bench_fast_demo.py": [
        "--train-s", "8", "--val-s", "6", "--epochs", "1", "--val-seeds", "2",
        "--threads", "1",
    ],
    "bench_io.py": ["--repeat", "1"],
    "bench_orientation.py": [
        "--train-s", "8", "--val-s", "6", "--epochs", "1", "--val-seeds", "2",
        "--threads", "1",
    ],
    "bench_long_recording.py": ["--minutes", "0.1", "--chunk-sizes", "200"],
    "bench_preprocessing.py": ["--minutes", "0.2"],
    "bench_ros.py": ["--window", "5"],
    "bench_streaming.py": ["--fit-duration", "6", "--duration", "5"],
    "bench_thesis_preset.py": ["--variants", "defaults", "--epochs", "1"],
    "bench_tracker_stream.py": ["--simulated", "12"],
}  # fmt: skip


def test_every_script_has_tiny_settings():
    assert sorted(TINY) == sorted(
        p.name for p in (ROOT / "benchmarks").glob("bench_*.py")
    )


@functools.cache
def _run(script: str) -> subprocess.CompletedProcess:
    """One run of ``script`` on its tiny settings (shared by the tests)."""
    return subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *TINY[script]],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        cwd=ROOT,
    )


@pytest.mark.parametrize("script", sorted(TINY))
def test_script_runs_on_tiny_settings(script):
    done = _run(script)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip()


def test_long_recording_predicts_with_the_best_model():
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_long_recording.py"),
         "--model", "best", "--minutes", "0.5", "--fit-seconds", "20",
         "--chunk-sizes", "100", "--tracemalloc", "2"],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    lines = done.stdout.splitlines()
    assert lines[0].startswith("make_model(preset='best') fitted on a simulated 20 s")
    row = lines[2].split()
    # 30 s of the 10 Hz rear laser: one pose per scan (but an edge one the
    # synchronization drops, outside the odometry's span), in chunks of 100
    assert row[:2] == ["0.5", "100"] and 295 <= int(row[2]) <= 300
    assert all(float(v) >= 0 for v in row[3:])
    assert "traced Python peak" in lines[3] and len(lines) == 6


def test_tracker_stream_reports_every_update_and_the_throughput():
    done = _run("bench_tracker_stream.py")
    assert done.returncode == 0, done.stderr[-3000:]
    lines = done.stdout.strip().splitlines()
    r = json.loads(lines[-1])
    # 12 s at the model's laser rate, the last 40 %: one update per test scan
    assert r["updates"] == r["predict_scans"] > 0
    assert r["train_scans"] > r["updates"]
    assert 0 < r["p50_ms"] <= r["p90_ms"] <= r["p99_ms"] <= r["max_ms"]
    assert r["predict_scans_per_s"] > 0 and r["fit_s"] > 0
    assert r["torch_threads"] == 1
    assert len(r["loadavg_before"]) == len(r["loadavg_after"]) == 3
    assert r["selected"] not in ("", "None")
    assert any(line.startswith("stream: ") and "p99" in line for line in lines)
    assert any(line.startswith("machine: ") for line in lines)


@pytest.mark.parametrize("script", sorted(TINY))
def test_script_imports_only_the_public_api(script):
    import ast

    tree = ast.parse((ROOT / "benchmarks" / script).read_text(encoding="utf-8"))
    private = [
        node.module
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom)
        and (node.module or "").startswith("seq2seq_pose")
        and any(part.startswith("_") for part in node.module.split("."))
    ]
    assert private == []


# -- the localization harness's pieces, in process ------------------------------
@pytest.fixture
def localization(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    import _localization

    return _localization


def _independent_errors(relations, stamps, poses):
    """Per-relation translational error, written apart from the library."""

    def at(t):
        yaw = np.unwrap(poses[:, 2])
        return np.column_stack(
            [np.interp(t, stamps, poses[:, i]) for i in (0, 1)]
            + [np.interp(t, stamps, yaw)]
        )

    p1, p2 = at(relations["t1"].to_numpy()), at(relations["t2"].to_numpy())
    c, s = np.cos(p1[:, 2]), np.sin(p1[:, 2])
    dx, dy = p2[:, 0] - p1[:, 0], p2[:, 1] - p1[:, 1]
    est = np.column_stack([c * dx + s * dy, -s * dx + c * dy])
    return np.hypot(*(est - relations[["x", "y"]].to_numpy()).T)


def test_per_gap_relation_errors_pool_to_the_overall_mean(localization):
    import pandas as pd

    rng = np.random.default_rng(0)
    stamps = np.arange(0.0, 300.0, 0.1)
    # A robot turning all the time (yaw up to several radians): reading the
    # yaw in the wrong unit turns every relative translation.
    truth = np.column_stack(
        [5 * np.cos(stamps / 20), 4 * np.sin(stamps / 30), stamps / 15]
    )
    drift = np.cumsum(rng.normal(0, 0.003, (len(stamps), 3)), axis=0)
    est = truth + drift
    gaps = np.concatenate([rng.uniform(0.1, 0.9, 40), rng.uniform(1, 9, 30)])
    gaps = np.concatenate([gaps, rng.uniform(11, 90, 20), rng.uniform(110, 250, 10)])
    t1 = rng.uniform(0, 300 - gaps)
    rows = []
    for a, b in zip(t1, t1 + gaps):
        p1, p2 = (np.array([np.interp(t, stamps, truth[:, i]) for i in range(3)])
                  for t in (a, b))  # fmt: skip
        c, s = np.cos(p1[2]), np.sin(p1[2])
        d = p2 - p1
        rows.append([a, b, c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
    relations = pd.DataFrame(rows, columns=["t1", "t2", "x", "y", "yaw"])
    # one relation outside the poses' span: left out of every figure
    relations.loc[len(relations)] = [-5.0, 1.0, 0.0, 0.0, 0.0]
    poses = pd.DataFrame({"stamp": stamps, "x": est[:, 0], "y": est[:, 1],
                          "yaw": est[:, 2]})  # fmt: skip
    # a non-default index on both frames must not change the pairing
    poses.index += 1000
    relations.index = relations.index[::-1]

    out = localization._relations(poses, relations)

    assert out["n_rel"] == 100
    assert list(out["by_gap"]) == ["<1s", "1-10s", "10-100s", ">=100s"]
    assert [b["n"] for b in out["by_gap"].values()] == [40, 30, 20, 10]
    pooled = sum(b["n"] * b["trans_m"] for b in out["by_gap"].values()) / 100
    assert pooled == pytest.approx(out["rel_trans_m"], abs=1e-4)
    inside = relations[relations["t1"] >= 0]
    expected = _independent_errors(inside, stamps, est)
    # the library takes the nearest pose within 1 ms where this interpolates
    assert out["rel_trans_m"] == pytest.approx(expected.mean(), rel=1e-4)
    gap = (inside["t2"] - inside["t1"]).to_numpy()
    for label, lo, hi in localization.GAPS:
        want = expected[(gap >= lo) & (gap < hi)].mean()
        assert out["by_gap"][label]["trans_m"] == pytest.approx(want, abs=1e-4)
    fine = out["by_gap_fine"]  # the plot's bins: every relation once, in order
    assert sum(b["n"] for b in fine) == 100
    assert all(b["lo_s"] <= b["median_gap_s"] < b["hi_s"] for b in fine)
    assert [b["lo_s"] for b in fine] == sorted(b["lo_s"] for b in fine)
    for b in fine:
        want = expected[(gap >= b["lo_s"]) & (gap < b["hi_s"])].mean()
        assert b["trans_m"] == pytest.approx(want, abs=1e-4)


def _fake_rows():
    """Rows as the localization section writes them, with made-up errors."""
    rows = []
    for k, method in enumerate(
        (
            "dense target (metric floor)",
            "raw odometry",
            "make_model preset=best",
            "scan matching",  # not in the figure
            "graph (untrained)",
            "KISS-ICP (odometry prediction)",
        )
    ):
        fine = [
            {"lo_s": lo, "hi_s": hi, "median_gap_s": (lo + hi) / 2 or 0.1, "n": 3,
             "trans_m": 0.01 * (k + 1) * (1 + lo), "rot_deg": 0.5}
            for lo, hi in ((0.0, 0.5), (0.5, 1.0), (1.0, 2.0), (100.0, 200.0))
        ]  # fmt: skip
        by_gap = {"<1s": {"n": 6, "trans_m": 0.02, "rot_deg": 0.5}}
        rows.append({"method": method, "rel_trans_m": 0.03, "n_rel": 12,
                     "by_gap": by_gap, "by_gap_fine": fine})  # fmt: skip
    rows[-1]["by_gap_fine"][0]["trans_m"] = None  # a bin with no figure
    return rows


def test_gap_plot_is_written_per_recording(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    import _plot
    import _report

    section = {
        "status": "ok",
        "intel": {"rows": _fake_rows()},
        "mit_csail": {"rows": _fake_rows()},
        "room": {"rows": [{"method": "raw odometry", "x_rmse_m": 0.1}]},
    }
    written = _plot.write_gap_plots({"sections": {"localization": section}}, tmp_path)
    assert [p.name for p in written] == [
        "gap_error_intel.png",
        "gap_error_mit_csail.png",
    ]
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # nothing to draw: no file, no exception
    assert not _plot.write_gap_plot(
        "intel", [{"method": "raw odometry"}], tmp_path / "x.png"
    )
    assert not (tmp_path / "x.png").exists()
    failed = {"sections": {"localization": {"status": "failed", "reason": "r"}}}
    assert _plot.write_gap_plots(failed, tmp_path / "none") == []
    # the report's per-gap table has a column per gap and a row per method
    table = _report._by_gap_md(section["intel"]["rows"])
    assert any("<1s (m)" in line for line in table)
    assert sum("KISS-ICP" in line for line in table) == 1
