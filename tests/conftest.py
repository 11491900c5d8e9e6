"""Shared fixtures: a seed for every test and a small hand-made recording.

``toy_recording`` follows the data model exactly (thesis rates and beam counts)
without the simulator, so the preprocessing tests do not depend on it.
"""

import os

# On a shared 2-core machine, OpenMP threads that spin while waiting for each
# other make torch epochs 10-100x slower; must be set before torch loads.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, Phase, settings

from seq2seq_pose.recording import range_field

# No test may depend on the machine's speed: the "seq2seq_pose" profile has no
# deadline (a loaded 2-core CI machine once took 7.3 s for an example that
# hypothesis's default 200 ms, or a 5 s deadline, would fail), the same
# examples on every run (derandomize, no database) and no health check that
# times the data generation. Loaded for the whole suite, in CI too; another
# profile only through HYPOTHESIS_PROFILE (e.g. "dev": fewer examples).
PROFILE = {
    "deadline": None,
    "derandomize": True,
    "database": None,
    "max_examples": 100,
    "print_blob": True,
    "phases": [Phase.explicit, Phase.generate, Phase.shrink],  # no libcst "explain"
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.filter_too_much],
}
settings.register_profile("seq2seq_pose", **PROFILE)
settings.register_profile("dev", **{**PROFILE, "max_examples": 10})
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "seq2seq_pose"))


def pytest_configure(config):
    # Under pytest-xdist each worker gets one torch thread, so that two workers
    # on two cores do not oversubscribe them.
    if os.environ.get("PYTEST_XDIST_WORKER"):
        try:
            import torch
        except ImportError:  # pragma: no cover
            return
        torch.set_num_threads(1)


@pytest.fixture(scope="module")
def one_torch_thread():
    """One torch thread for a module of tiny networks: a second thread only
    adds spin-waiting when the tests share the 2 cores (pytest -n 2)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(autouse=True)
def _seed():
    np.random.seed(0)
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a core dependency
        return
    torch.manual_seed(0)


def make_toy_recording(duration=10.0, seed=0):
    """A recording with the thesis topics, rates and beam counts.

    The robot turns on a circle of radius 1 m; odometry equals the truth;
    ranges are smooth functions of the pose with a few invalid readings.
    """
    rng = np.random.default_rng(seed)

    def stamps(rate, offset):
        n = int(duration * rate)
        return offset + np.arange(n) / rate + rng.uniform(0, 2e-3, n)

    def pose(t):
        yaw = 0.3 * t
        return (
            np.cos(yaw),
            np.sin(yaw),
            np.arctan2(np.sin(yaw + np.pi / 2), np.cos(yaw + np.pi / 2)),
        )

    t_odom = stamps(20, 0.013)
    x, y, yaw = pose(t_odom)
    odom = pd.DataFrame(
        {
            "stamp": t_odom,
            "x": x,
            "y": y,
            "qx": 0.0,
            "qy": 0.0,
            "qz": np.sin(yaw / 2),
            "qw": np.cos(yaw / 2),
            "vx": 0.3,
            "vy": 0.0,
            "wz": 0.3,
        }
    )

    def laser(rate, offset, n_beams, rmin, rmax):
        t = stamps(rate, offset)
        px, py, _ = pose(t)
        beams = np.linspace(0, np.pi, n_beams)
        ranges = 2.0 + np.outer(px, np.cos(beams)) + np.outer(py, np.sin(beams))
        ranges[rng.random(ranges.shape) < 0.01] = np.inf
        ranges[rng.random(ranges.shape) < 0.01] = 0.0
        frame = pd.DataFrame(ranges, columns=[range_field(i) for i in range(n_beams)])
        frame.insert(0, "stamp", t)
        frame.attrs.update(
            angle_min=-np.pi / 2,
            angle_increment=np.pi / (n_beams - 1),
            range_min=rmin,
            range_max=rmax,
        )
        return frame

    t_enc = stamps(20, 0.007)
    ticks = np.outer(t_enc, [100.0, 120.0, 140.0, 160.0]).round().astype(np.int64)
    encoders = pd.DataFrame(ticks, columns=[f"ticks_{i}" for i in range(1, 5)])
    encoders.insert(0, "stamp", t_enc)
    t_gt = stamps(20, 0.0)
    gx, gy, gyaw = pose(t_gt)
    truth = pd.DataFrame({"stamp": t_gt, "x": gx, "y": gy, "yaw": gyaw})
    return {
        "odom": odom,
        "scan": laser(20, 0.021, 689, 0.023, 60.0),
        "scan2": laser(10, 0.051, 513, 0.019, 5.59),
        "encoders": encoders,
        "ground_truth": truth,
    }


@pytest.fixture
def toy_recording():
    """A fresh 10 s recording with the thesis topics (see ``make_toy_recording``)."""
    return make_toy_recording()


def tiny_joint(**params):
    """The joint pose network (x, y, yaw), tiny and relative to the odometry;
    ``params`` set its pipeline."""
    from seq2seq_pose.pipelines import make_pose_pipeline

    return make_pose_pipeline(
        relative=True,
        model__estimator__max_epochs=1,
        model__estimator__hidden_size=8,
        model__estimator__embedding_dim=4,
        model__estimator__front_end_stride=8,
        **params,
    )


# A config that fits both thesis networks in seconds (command-line tests).
TINY_CONFIG = """
[sync]
reference = "scan2"
[ground_truth]
source = "ground_truth"
[orientation]
"model__estimator__max_epochs" = 1
[position]
"model__estimator__max_epochs" = 1
"model__estimator__hidden_size" = 8
"model__estimator__embedding_dim" = 4
"""


@pytest.fixture(scope="session")
def tiny_config(tmp_path_factory):
    """Path of a TOML config with one-epoch, tiny thesis networks."""
    path = tmp_path_factory.mktemp("config") / "tiny.toml"
    path.write_text(TINY_CONFIG)
    return path


# -- the bad-input suite (tests/test_bad_input_*.py, helpers in bad_input.py) --
@pytest.fixture(scope="module")
def bad_input_counts(request):
    """Print a bad-input module's case counts when it finishes."""
    from bad_input import print_counts

    yield
    print_counts(request)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A folder for the files of every example (unique names, no clean-up race)."""
    return tmp_path_factory.mktemp("bad_input")
