"""The gallery examples run end to end (small settings) and write their figures."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("plot_*.py"))
FIGURES = {
    "plot_thesis_reproduction.py": [
        "thesis_yaw.png",
        "thesis_x.png",
        "thesis_y.png",
        "thesis_error.png",
        "thesis_trajectory.png",
    ],
    "plot_beyond_the_thesis.py": ["beyond_error.png", "beyond_trajectory.png"],
    "plot_grid_search.py": ["grid_search_scores.png", "grid_search_test.png"],
    "plot_read_bag_and_carmen.py": ["bag_round_trip.png", "mit_csail.png"],
    "plot_intel_lab.py": ["intel_paths.png", "intel_prediction.png"],
    "plot_optiodom_calibration.py": ["optiodom_paths.png", "optiodom_errors.png"],
}


def test_every_example_is_listed():
    assert sorted(FIGURES) == [path.name for path in EXAMPLES]


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda path: path.stem)
def test_example_runs(script, tmp_path):
    env = {
        **os.environ,
        "SEQ2SEQ_POSE_SMALL": "1",
        "SEQ2SEQ_POSE_OUT": str(tmp_path),
        "MPLBACKEND": "Agg",
        # idle OpenMP threads sleep: spin-waiting on shared cores slows torch 10x
        "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "PASSIVE"),
        # the package from this checkout, wherever pytest runs from
        "PYTHONPATH": os.pathsep.join(
            p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p
        ),
    }
    result = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    for name in FIGURES[script.name]:
        figure = tmp_path / name
        assert figure.is_file(), f"{script.name} did not write {name}"
        assert figure.stat().st_size > 1000
