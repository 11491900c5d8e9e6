"""The benchmark harness end to end, on tiny settings, in a subprocess.

``benchmarks/run.py --tiny`` runs every section on seconds-long recordings
with one epoch; the test checks the outputs have every section and that each
figure is a number or a stated reason (never a silent gap). No timing is
asserted.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = ("room", "intel", "optiodom", "speed", "scaling", "localization")


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "run.py"),
            "--tiny",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return out, results


def _accounted(section: dict) -> bool:
    return section["status"] == "ok" or bool(section.get("reason"))


def test_every_section_is_there_with_values_or_a_reason(tiny_run):
    _, results = tiny_run
    assert list(results["sections"]) == list(SECTIONS)
    for name, section in results["sections"].items():
        assert _accounted(section), name
        assert section["wall_s"] >= 0


def test_meta_describes_the_machine_and_the_run(tiny_run):
    _, results = tiny_run
    meta = results["meta"]
    for key in ("cores", "torch_threads", "cpu_model", "date", "command", "wall_s"):
        assert meta[key] is not None, key
    for lib in ("python", "numpy", "torch", "scikit-learn", "skorch", "seq2seq_pose"):
        assert meta["versions"][lib], lib
    assert len(meta["loadavg_start"]) == 3
    assert meta["settings"]["mode"] == "tiny"


@pytest.mark.parametrize("name", ["room", "intel"])
def test_accuracy_rows_cover_every_configuration(tiny_run, name):
    _, results = tiny_run
    section = results["sections"][name]
    if section["status"] != "ok":
        pytest.skip(section["reason"])
    rows = section["rows"]
    configs = set(section["configurations"])
    assert {r["config"] for r in rows} == configs
    for row in rows:
        if "error" in row:  # a configuration that could not run says why
            assert row["error"]
            continue
        for key in ("yaw_rmse_deg", "x_rmse_m", "y_rmse_m", "ate_m"):
            assert row[key] is None or row[key] >= 0, (row["config"], key)
    headlines = {r["config"] for r in rows if r.get("headline")}
    assert headlines == {r["config"] for r in rows if "error" not in r}
    # only a peer may fail (an optional library missing); ours must all run
    assert [r["error"] for r in rows if "error" in r and r["role"] != "peer"] == []


def test_room_is_scored_against_target_and_true_pose(tiny_run):
    _, results = tiny_run
    room = results["sections"]["room"]
    assert {r["reference"] for r in room["rows"] if "error" not in r} == {
        "target",
        "true pose",
    }
    assert room["thesis"] == {"x_rmse_m": 0.317, "y_rmse_m": 0.283}


def test_intel_has_relation_errors_and_published_figures(tiny_run):
    _, results = tiny_run
    intel = results["sections"]["intel"]
    odometry = [r for r in intel["rows"] if r["config"] == "wheel odometry"]
    assert odometry and odometry[0]["rel_count"] == intel["settings"]["relations"]
    assert [p["trans_mean_m"] for p in intel["published"]] == [0.220, 0.070, 0.031]
    assert "not rerun" in intel["published_source"]


def test_speed_and_scaling_have_figures_or_reasons(tiny_run):
    _, results = tiny_run
    speed = results["sections"]["speed"]
    for key in ("training", "latency", "throughput", "memory"):
        assert speed[key] is not None or key in speed["reasons"], key
    if speed["latency"] is not None:
        assert speed["latency"]["pose"]["p99_ms"] >= speed["latency"]["pose"]["p50_ms"]
    scaling = results["sections"]["scaling"]
    assert len(scaling["points"]) + len(scaling["errors"]) == 2  # tiny: 1x, 2x
    for phase in ("fit", "predict"):
        assert "time_exponent" in scaling["exponents"][phase]


def test_localization_runs_the_recommended_preset_on_the_true_pose(tiny_run):
    _, results = tiny_run
    section = results["sections"]["localization"]
    assert section["status"] == "ok", section.get("reason")
    rows = {r["method"]: r for r in section["room"]["rows"]}
    assert set(rows) == {"raw odometry", "make_model preset=best"}
    best = rows["make_model preset=best"]
    assert best["selected"]
    for key in ("x_rmse_m", "y_rmse_m", "yaw_rmse_deg", "fit_s", "ms_per_scan"):
        assert best[key] >= 0, key


def test_markdown_and_plot_are_written(tiny_run):
    out, results = tiny_run
    text = (out / "results.md").read_text(encoding="utf-8")
    titles = ("Thesis room", "Intel Research Lab", "OptiOdom", "Speed", "Scaling")
    for title in (*titles, "Held-out localization"):
        assert title in text
    assert "published, not rerun" in text
    assert "How the figures were obtained" in text
    assert (out / "accuracy.png").stat().st_size > 0


def test_only_runs_the_sections_asked_for(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "run.py"),
            "--tiny",
            "--only",
            "optiodom",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    results = json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert list(results["sections"]) == ["optiodom"]


def test_architecture_benchmark_prints_one_row_per_variant():
    variants = ["front end, stride 8", "front end 8, GRU"]
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "bench_architectures.py"),
            "--durations",
            "8",
            "6",
            "--epochs",
            "1",
            "--variants",
            *variants,
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [
        line for line in done.stdout.splitlines() if line.startswith(tuple(variants))
    ]
    assert [r.split()[-9] for r in rows] == ["25", "25"]  # 196 tokens / 8
    for row in rows:  # fit s, s/epoch, 2 x (x, y, yaw): all finite numbers
        assert np.isfinite([float(v) for v in row.split()[-8:]]).all()


# -- the pieces, in process ---------------------------------------------------
@pytest.fixture
def bench_modules(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    import _harness
    import _icp
    import peers

    return _harness, _icp, peers


def _scans(poses, mount, n_beams=361):
    from seq2seq_pose.datasets import thesis_room
    from seq2seq_pose.datasets._raycast import cast_rays

    geometry = {
        "angle_min": -np.pi / 2,
        "angle_increment": np.pi / (n_beams - 1),
        "range_min": 0.02,
        "range_max": 30.0,
    }
    mx, my, myaw = mount
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    origins = poses[:, :2] + np.column_stack([c * mx - s * my, s * mx + c * my])
    ranges = cast_rays(
        origins,
        poses[:, 2] + myaw,
        thesis_room().in_start_frame().segments(),
        angle_min=geometry["angle_min"],
        angle_increment=geometry["angle_increment"],
        n_beams=n_beams,
    )
    return ranges, geometry


def test_icp_recovers_base_motion_through_an_offset_mount(bench_modules):
    _, icp, _ = bench_modules
    if icp.backend()[0] is None:
        pytest.skip(icp.backend()[1])
    truth = np.array([[0.0, 0.0, 0.0], [0.10, 0.03, 0.08], [0.22, 0.05, 0.15]])
    mount = (0.3, 0.0, 0.0)
    ranges, geometry = _scans(truth, mount)
    # Odometry that is 10 % and 0.02 rad off in each step: ICP must correct it.
    # A mount mishandled would leave ~0.3 m x sin(0.08 rad) = 2.4 cm in y.
    odom = truth * [1.1, 1.1, 1.0] + [[0, 0, 0], [0, 0, 0.02], [0, 0, 0.04]]
    for name, variant in icp.CANDIDATES.items():
        poses, info = icp.icp_odometry(
            ranges, odom, truth[0], geometry, mount, **variant
        )
        assert info["scans"] == 3 and info["not_converged"] == 0
        # point-to-point on flat, sparse points slides along walls: looser
        atol = 0.003 if "GICP" in name else 0.02
        np.testing.assert_allclose(poses[:, :2], truth[:, :2], atol=atol, err_msg=name)
        np.testing.assert_allclose(poses[:, 2], truth[:, 2], atol=0.005, err_msg=name)


def test_growth_exponent_is_the_log_log_slope(bench_modules):
    harness, _, _ = bench_modules
    assert harness.growth_exponent([1, 4, 16], [2.0, 8.0, 32.0]) == pytest.approx(1.0)
    assert harness.growth_exponent([1, 4], [3.0, 48.0]) == pytest.approx(2.0)
    assert harness.growth_exponent([1], [1.0]) is None
    assert harness.clean({"a": np.float64("nan"), "b": np.arange(2)}) == {
        "a": None,
        "b": [0, 1],
    }


def test_a_failing_configuration_gives_an_error_row(bench_modules, monkeypatch):
    _, _, peers = bench_modules
    monkeypatch.setattr(peers, "REGISTRY", {})

    @peers.register("works", role="peer", summary="constant")
    def works(split, cache):
        return peers.Estimate({"raw": np.zeros((2, 3))}, {"note": 1})

    @peers.register("breaks", role="peer", summary="raises")
    def breaks(split, cache):
        raise RuntimeError("no laser")

    def score(split, stages):
        return [{"stage": s, "reference": "target", "ate_m": 0.0} for s in stages]

    rows, info = peers.evaluate(None, score)
    assert rows[0] == {
        "config": "works",
        "role": "peer",
        "stage": "raw",
        "reference": "target",
        "ate_m": 0.0,
        "headline": True,
    }
    assert rows[1]["config"] == "breaks"
    assert "RuntimeError: no laser" in rows[1]["error"]
    assert info == {"works": {"note": 1}}
    with pytest.raises(ValueError, match="twice"):
        peers.register("works", role="peer", summary="again")(works)


def test_trajectory_plot_frames_the_target(tmp_path):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        from _plot import write_trajectories
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    t = np.linspace(0, 2 * np.pi, 50)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    paths = {"dense target": circle, "raw odometry": 100 * circle}
    assert write_trajectories("demo", paths, tmp_path / "t.png")
    assert (tmp_path / "t.png").stat().st_size > 0
    assert not write_trajectories("demo", {}, tmp_path / "none.png")
