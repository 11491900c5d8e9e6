"""The bad-input suite on the configuration files and tables.

What every case must do is in ``bad_input.py``; the regressions the
suite found here are at the end, named by the behaviour they guard.
"""

from __future__ import annotations

import numpy as np
import pytest
from bad_input import (
    METHODS,
    attempt,
    cases,
    fresh,
)
from hypothesis import given
from hypothesis import strategies as st
from sklearn.utils._param_validation import InvalidParameterError
from strategies import (
    any_value,
    garbage_bytes,
    hostile_toml_value,
    junk_name,
    mostly,
    rarely,
)

from seq2seq_pose import (
    ConfigError,
    LidarDecimator,
    MecanumOdometry,
    SyncTopics,
)
from seq2seq_pose.config import DEFAULTS, load_config, parse_config

pytestmark = pytest.mark.usefixtures("bad_input_counts")


# --------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------
# Plausible values of each key (a TOML file would give these types); any other
# value of any type one time in four.
GOOD_CONFIG = {
    "sync": {
        "reference": st.sampled_from(["scan2", "scan", "odom"]),
        "method": st.sampled_from(METHODS),
        "tolerance": st.one_of(st.floats(1e-3, 10.0), st.integers(1, 5)),
    },
    "ground_truth": {"source": st.sampled_from(["encoders", "ground_truth"])},
    "decimate": {
        "steps": st.dictionaries(
            st.sampled_from(["scan", "scan2"]), st.integers(1, 12), max_size=2
        ),
    },
    "topics": {"odom": st.just("/odom"), "scan": st.just("/scan_front")},
    "kinematics": {
        "wheel_radius": st.floats(0.01, 1.0),
        "lx": st.floats(0.0, 1.0),
        "counter_bits": st.sampled_from([16, 32]),
        "wheel_matrix": st.just(np.ones((3, 4)).tolist()),
    },
    "orientation": {"model__estimator__max_epochs": st.integers(1, 50)},
    "position": {"model__estimator__max_epochs": st.integers(1, 50)},
}


@st.composite
def raw_configs(draw):
    known = st.sampled_from(sorted(GOOD_CONFIG))
    sections = draw(st.lists(mostly(known, junk_name), unique=True, max_size=4))
    raw = {}
    for section in sections:
        good = GOOD_CONFIG.get(section, {})
        if draw(rarely(12)):
            raw[section] = draw(any_value)  # a section that is not a table
            continue
        names = st.sampled_from(sorted(good)) if good else junk_name
        keys = draw(st.lists(mostly(names, junk_name), unique=True, max_size=3))
        raw[section] = {
            k: draw(mostly(good[k], any_value, 4) if k in good else any_value)
            for k in keys
        }
    return raw


@given(raw=mostly(raw_configs(), any_value))
@cases(250)
def test_parse_config_on_malformed_tables(raw):
    names = ["expected a table"]
    if isinstance(raw, dict):
        keys = [*raw, *(k for v in raw.values() if isinstance(v, dict) for k in v)]
        names += [str(k) for k in keys] + [repr(k) for k in keys]
    cfg, _ = attempt("config", lambda: parse_config(raw), [ConfigError], names)
    if cfg is None:
        return
    assert set(cfg) == set(DEFAULTS)
    sync = cfg["sync"]
    assert sync["method"] in METHODS and isinstance(sync["reference"], str)
    tol = sync["tolerance"]
    assert tol is None or (
        isinstance(tol, int | float) and not isinstance(tol, bool) and tol > 0
    )
    assert isinstance(cfg["ground_truth"]["source"], str)
    assert all(isinstance(v, str) for v in cfg["topics"].values())
    steps = cfg["decimate"]["steps"]
    assert all(type(s) is int and s >= 1 for s in steps.values())
    # what the config accepted, the estimators accept; kinematics values are
    # checked by MecanumOdometry itself, naming the parameter
    SyncTopics(**sync)._validate_params()
    LidarDecimator(steps=steps)._check_steps()
    kinematics = cfg["kinematics"]
    attempt(
        "config.kinematics",
        lambda: MecanumOdometry(**kinematics).fit(),
        [InvalidParameterError],
        list(kinematics) + ["lx + ly"],
    )


@given(
    content=st.one_of(
        garbage_bytes,
        st.sampled_from(
            [
                b"[sync]\nmethod = 'next'\n",
                b"[sync\n",
                b"x = = 1\n",
                b"[sink]\n",
                b"[sync]\ntolerance = -1\n",
                b"\xff\xfe[sync]",
            ]
        ),
    )
)
@cases(60)
def test_load_config_on_garbage_files(content, workdir):
    path = fresh(workdir, ".toml")
    path.write_bytes(content)
    attempt("config", lambda: load_config(path), [ConfigError], [path.name, "config:"])


# --------------------------------------------------------------------------
# regressions: minimal reproductions of the bugs the bad-input suite found
# --------------------------------------------------------------------------
def test_config_nan_tolerance():
    with pytest.raises(ConfigError, match="tolerance"):
        parse_config({"sync": {"tolerance": float("nan")}})


def test_load_config_not_utf8(tmp_path):
    path = tmp_path / "config.toml"
    path.write_bytes(b"\xff\xfe[sync]\n")
    with pytest.raises(ConfigError, match="config.toml"):
        load_config(path)


@given(section=st.sampled_from(["sync", "orientation"]), value=hostile_toml_value)
@cases(20)
def test_load_config_on_hostile_values(section, value, workdir):
    path = fresh(workdir, ".toml")
    path.write_text(f"[{section}]\ntolerance = {value}\n")
    attempt(
        "config (hostile TOML)",
        lambda: load_config(path),
        [ConfigError],
        [path.name],
        must="error",
    )
