"""Settings, machine description and the bookkeeping every section shares.

A figure that could not be measured is recorded as ``None`` next to a
``reason`` (:func:`attempt`), never as a crash of the whole run.
"""

from __future__ import annotations

import datetime
import importlib.metadata
import json
import math
import os
import platform
import subprocess
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Settings:
    """Sizes of one harness mode; every section reads its own fields."""

    mode: str
    room_durations: tuple[float, float]  # s of the train and test runs
    epochs: tuple[int | None, int | None]  # orientation, position; None: default
    intel_crop: float | None  # s of the Intel run kept (None: all of it)
    icp_selection_rows: int  # training rows to choose the ICP settings on
    latency_steps: int
    memory_durations: tuple[float, float]  # train, predict (s) of the memory probe
    scaling_train_base: float  # s
    scaling_predict_base: float  # s
    scaling_factors: tuple[int, ...]
    seed: int = 0
    notes: tuple[str, ...] = field(default=())


MODES = {
    "tiny": Settings(
        mode="tiny",
        room_durations=(8.0, 6.0),
        epochs=(1, 1),
        intel_crop=60.0,
        icp_selection_rows=30,
        latency_steps=10,
        memory_durations=(6.0, 6.0),
        scaling_train_base=6.0,
        scaling_predict_base=6.0,
        scaling_factors=(1, 2),
        notes=("tiny: a smoke run for the tests; its figures mean nothing",),
    ),
    "quick": Settings(
        mode="quick",
        # Sized to finish in under 10 minutes on 2 shared cores (the sections
        # timed one by one: the networks' fits on Intel's full training span
        # and the pose graph's on Intel dominated a run of over 30 minutes).
        room_durations=(60.0, 30.0),
        epochs=(10, 3),
        intel_crop=300.0,
        icp_selection_rows=600,
        latency_steps=200,
        memory_durations=(60.0, 30.0),
        scaling_train_base=10.0,
        scaling_predict_base=30.0,
        scaling_factors=(1, 4, 16),
        notes=(
            "quick: shorter simulated runs, the first 300 s of Intel and fewer "
            "epochs than the thesis; the localization section on MIT CSAIL, "
            "OptiOdom and a short simulated room only, with the recommended "
            "model and the peers; accuracy is not comparable with the thesis "
            "figures",
        ),
    ),
    "full": Settings(
        mode="full",
        room_durations=(600.0, 600.0),
        epochs=(None, None),
        intel_crop=None,
        icp_selection_rows=3000,
        latency_steps=1000,
        memory_durations=(600.0, 600.0),
        scaling_train_base=60.0,
        scaling_predict_base=600.0,
        scaling_factors=(1, 4, 16),
        notes=(
            "full: thesis-size runs (600 s each) with the default epochs; "
            "scaling trains on 60 s x factor (one epoch: 16 x 600 s would take "
            "hours) and predicts 600 s x factor",
        ),
    ),
}


def loadavg() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:  # pragma: no cover - not on every platform
        return None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def machine_info() -> dict:
    """Cores, threads, CPU, library versions and the checkout measured."""
    import torch

    import seq2seq_pose

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS
        usable = os.cpu_count()
    versions = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "pandas", "torch", "scikit-learn", "skorch"):
        versions[name] = _version(name)
    versions["small_gicp"] = _version("small_gicp")
    versions["seq2seq_pose"] = getattr(seq2seq_pose, "__version__", None)
    status = _git("status", "--porcelain")
    return {
        "cpu_model": _cpu_model(),
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "torch_threads": torch.get_num_threads(),
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
        "platform": platform.platform(),
        "versions": versions,
        "git_commit": _git("rev-parse", "HEAD"),
        "git_dirty": None if status is None else bool(status),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(
            timespec="seconds"
        ),
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
    }


def failure(exc: BaseException) -> str:
    """One line naming the exception and where it was raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = (
        f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    )
    return f"{type(exc).__name__}: {exc}{where}".replace("\n", " ")[:500]


def attempt(func, *args, **kwargs) -> tuple[object, str | None]:
    """``(func(...), None)``, or ``(None, reason)`` when it raises."""
    try:
        return func(*args, **kwargs), None
    except Exception as exc:  # a figure that fails must not end the run
        return None, failure(exc)


class Stopwatch:
    """``with Stopwatch() as sw: ...`` then ``sw.seconds``."""

    def __enter__(self):
        self._start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self._start
        return False


def clean(value):
    """JSON-ready: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return clean(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "__dataclass_fields__"):
        return clean(asdict(value))
    return value


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(clean(data), indent=2) + "\n", encoding="utf-8")


def growth_exponent(sizes, values) -> float | None:
    """Slope of log(value) on log(size): 1 is linear growth."""
    x, y = np.asarray(sizes, float), np.asarray(values, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2:
        return None
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def percentiles_ms(seconds) -> dict:
    ms = 1e3 * np.asarray(seconds, float)
    return {
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "mean_ms": float(ms.mean()),
        "steps": int(ms.size),
    }
