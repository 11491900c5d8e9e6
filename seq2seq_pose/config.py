"""Configuration of a user's workflow: topics, synchronization, ground truth,
decimation and hyper-parameters, read from a TOML file.

A configuration is a nested dict; every section and key is checked, and an
unknown one is a :class:`~seq2seq_pose.ConfigError` that lists the valid ones.

Example ``config.toml``::

    [topics]                 # recording topic = topic in the bag
    odom = "/odom"
    scan = "/scan_front"
    scan2 = "/scan_rear"
    encoders = "/idmind_motors/encoders"

    [sync]
    reference = "scan2"
    method = "next"          # next | previous | nearest | linear
    tolerance = 0.2          # seconds, optional

    [ground_truth]
    source = "encoders"      # "encoders" (thesis) or a pose topic, e.g. "ground_truth"

    [decimate]
    steps = { scan = 5, scan2 = 10 }

    [orientation]            # set_params of make_orientation_pipeline
    "model__estimator__max_epochs" = 50

    [position]               # set_params of make_position_pipeline
    "model__estimator__max_epochs" = 20

Beyond the thesis, a ``[pose]`` section (even an empty one) replaces the two
networks by one for the whole pose (``make_pose_pipeline``; its keys are its
``set_params`` names, plus ``relative``, default true: learn the correction
to the ``odom`` pose); ``[orientation]`` and ``[position]`` must then be
absent::

    [pose]
    relative = true
    "model__estimator__front_end_stride" = 8

Examples
--------
>>> cfg = parse_config({"sync": {"reference": "scan"}})
>>> cfg["sync"]["reference"], cfg["sync"]["method"]
('scan', 'next')
>>> parse_config({"sink": {}})
Traceback (most recent call last):
...
seq2seq_pose.exceptions.ConfigError: config: unknown section 'sink' (valid: ...)
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

from ._model import PoseModel
from .exceptions import ConfigError
from .odometry import MecanumOdometry
from .preprocessing import SyncTopics
from .preprocessing._lidar import THESIS_STEPS
from .preprocessing._sync import METHODS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

# The defaults are the estimators' own, read from default instances, so a
# configuration without a section builds what the estimators build by default.
_METHODS = METHODS
_SYNC_DEFAULTS = SyncTopics().get_params()

DEFAULTS: dict = {
    "topics": {},
    "sync": {k: _SYNC_DEFAULTS[k] for k in ("reference", "method", "tolerance")},
    "ground_truth": {"source": PoseModel().get_params()["ground_truth"]},
    "kinematics": {},
    "decimate": {"steps": dict(THESIS_STEPS)},
    "orientation": {},
    "position": {},
    "pose": None,  # absent: the thesis's two networks
}
# sections whose keys are free (topic names, estimator parameters)
_FREE = {"topics", "kinematics", "orientation", "position", "pose"}
# The robot's parameters of MecanumOdometry; the encoder columns and the start
# pose belong to the recording, not to the configuration of a robot.
_KINEMATICS = set(MecanumOdometry().get_params()) - {"columns", "initial_pose"}


def _check_str(section: str, key: str, value, what: str) -> None:
    if not isinstance(value, str):
        raise ConfigError(f"config: [{section}] {key} must be {what}, got {value!r}")


def parse_config(raw: dict) -> dict:
    """Check a configuration dict and fill in the defaults.

    Parameters
    ----------
    raw : dict
        Sections as in the module docstring; missing ones take defaults.

    Returns
    -------
    config : dict
        A new dict with every section present.

    Raises
    ------
    ConfigError
        An unknown section or key, or a value of the wrong type or range.
    """
    if not isinstance(raw, dict):
        raise ConfigError(f"config: expected a table of sections, got {raw!r}")
    config = copy.deepcopy(DEFAULTS)
    for section, values in raw.items():
        if section not in DEFAULTS:
            valid = ", ".join(sorted(DEFAULTS))
            raise ConfigError(f"config: unknown section {section!r} (valid: {valid})")
        if not isinstance(values, dict):
            raise ConfigError(f"config: [{section}] must be a table, got {values!r}")
        if section not in _FREE:
            for key in values:
                if key not in DEFAULTS[section]:
                    valid = ", ".join(sorted(DEFAULTS[section]))
                    raise ConfigError(
                        f"config: unknown key {key!r} in [{section}] (valid: {valid})"
                    )
        if config[section] is None:
            config[section] = {}
        config[section].update(copy.deepcopy(values))

    for topic, name in config["topics"].items():
        _check_str("topics", topic, name, "a topic name (string)")
    sync = config["sync"]
    _check_str("sync", "reference", sync["reference"], "a topic name")
    if sync["method"] not in _METHODS:
        raise ConfigError(
            f"config: [sync] method must be one of {', '.join(_METHODS)}, "
            f"got {sync['method']!r}"
        )
    tol = sync["tolerance"]
    if tol is not None and (
        not isinstance(tol, int | float) or isinstance(tol, bool) or not tol > 0
    ):  # "not > 0" refuses nan, which TOML allows
        raise ConfigError(f"config: [sync] tolerance must be > 0 seconds, got {tol!r}")
    source = config["ground_truth"]["source"]
    _check_str("ground_truth", "source", source, "'encoders' or a pose topic name")
    unknown = set(config["kinematics"]) - _KINEMATICS
    if unknown:
        raise ConfigError(
            f"config: unknown key(s) {sorted(unknown)} in [kinematics] "
            f"(valid: {', '.join(sorted(_KINEMATICS))})"
        )
    pose = config["pose"]
    if pose is not None:
        if config["orientation"] or config["position"]:
            raise ConfigError(
                "config: [pose] (one network for the whole pose) replaces "
                "[orientation] and [position]; give either, not both"
            )
        pose.setdefault("relative", True)
        if not isinstance(pose["relative"], bool):
            raise ConfigError(
                f"config: [pose] relative must be true or false, got "
                f"{pose['relative']!r}"
            )
    steps = config["decimate"]["steps"]
    if not isinstance(steps, dict):
        raise ConfigError(f"config: [decimate] steps must be a table, got {steps!r}")
    for topic, step in steps.items():
        if not isinstance(step, int) or isinstance(step, bool) or step < 1:
            raise ConfigError(
                f"config: [decimate] steps.{topic} must be an integer >= 1, "
                f"got {step!r}"
            )
    return config


def load_config(path) -> dict:
    """Read and check a TOML configuration file (see :func:`parse_config`).

    Raises
    ------
    ConfigError
        The file is missing, unreadable, not UTF-8 text, not valid TOML, or
        not a valid config; the message names the file.
    """
    from .io._files import file_problem

    path = Path(path)
    problem = file_problem(path)
    if problem == "no such file":
        raise ConfigError(f"config: no such file: {path}") from None
    if problem is not None:  # a FIFO, a device, a symlink loop
        raise ConfigError(f"config: cannot read {path}: {problem}")
    try:
        with path.open("rb") as fh:
            raw = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"config: no such file: {path}") from None
    except UnicodeDecodeError as exc:  # TOML files are UTF-8
        raise ConfigError(
            f"config: {path} is not UTF-8 text, as TOML requires ({exc.reason} at "
            f"byte {exc.start})"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config: {path} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(
            f"config: {path}: arrays or tables nested too deeply for a config"
        ) from None
    except ValueError as exc:  # an integer beyond Python's 4300-digit limit
        raise ConfigError(
            f"config: {path} is not a valid config: {str(exc).split(';')[0]}"
        ) from None
    except OSError as exc:
        raise ConfigError(f"config: cannot read {path}: {exc.strerror}") from None
    try:
        return parse_config(raw)
    except ConfigError as exc:  # "config: ..." -> "config: <path>: ..."
        message = str(exc).removeprefix("config: ")
        raise ConfigError(f"config: {path}: {message}") from None


def model_from_config(config: dict) -> PoseModel:
    """The unfitted :class:`~seq2seq_pose.PoseModel` a checked configuration
    describes (see :func:`parse_config`).

    Raises
    ------
    ConfigError
        A parameter of a section that its estimator refuses, named with the
        section.

    Examples
    --------
    >>> model = model_from_config(parse_config({"sync": {"reference": "scan"}}))
    >>> model.sync.reference, model.ground_truth
    ('scan', 'encoders')
    """
    from .pipelines import (
        make_orientation_pipeline,
        make_pose_pipeline,
        make_position_pipeline,
    )

    steps = {"decimate__steps": config["decimate"]["steps"]}
    pipelines = {}
    factories = {
        "orientation": make_orientation_pipeline,
        "position": make_position_pipeline,
    }
    if config["pose"] is not None:
        factories = {"pose": make_pose_pipeline}  # its keys include relative
    for name, factory in factories.items():
        try:
            pipelines[name] = factory(**steps, **config[name])
        except ValueError as exc:  # sklearn: "Invalid parameter ..."
            raise ConfigError(f"config: [{name}] {exc}") from None
    try:
        kinematics = MecanumOdometry(**config["kinematics"])
    except TypeError as exc:
        raise ConfigError(f"config: [kinematics] {exc}") from None
    inputs = list(config["topics"]) or None
    if inputs:
        inputs = [
            t for t in inputs if t not in ("encoders", config["ground_truth"]["source"])
        ]
    return PoseModel(
        sync=SyncTopics(**config["sync"]),
        orientation=pipelines.get("orientation"),
        position=pipelines.get("position"),
        pose=pipelines.get("pose"),
        ground_truth=config["ground_truth"]["source"],
        kinematics=kinematics,
        inputs=inputs,
    )
