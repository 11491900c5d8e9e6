"""Each ``benchmarks/bench_*.py`` script runs end to end on tiny settings.

No figure is checked (they are timings); the scripts must run, from a
checkout, with the shared preamble, and print their table.
"""

import os
import subprocess
import sys
from pathlib import Path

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
}  # fmt: skip


def test_every_script_has_tiny_settings():
    assert sorted(TINY) == sorted(
        p.name for p in (ROOT / "benchmarks").glob("bench_*.py")
    )


@pytest.mark.parametrize("script", sorted(TINY))
def test_script_runs_on_tiny_settings(script):
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *TINY[script]],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip()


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
