"""The registry of configurations the harness compares, on the same splits.

Add a configuration in one place::

    @register("my method", role="peer", summary="what it is", headline="raw")
    def my_method(split, cache):
        ...fit on split.train / split.train_target, predict split.test...
        return Estimate({"raw": poses})       # (n_test, 3): x, y, yaw (rad)

``split`` is a :class:`_data.Split`; ``cache`` is a dict shared by the
configurations of one split (the fitted thesis model lives there). A
configuration sees the training span and its targets, and the test span's
inputs; never the test references.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from _data import Split
from _harness import failure
from _icp import CANDIDATES, backend, icp_odometry
from sklearn.base import clone
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.multioutput import MultiOutputRegressor
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import Pipeline

from seq2seq_pose import OdometryRelative, PoseFusion, metrics
from seq2seq_pose.exceptions import DataWarning
from seq2seq_pose.experiment import make_joint_pipeline
from seq2seq_pose.filters import median_slope_filter
from seq2seq_pose.geometry import increments, integrate
from seq2seq_pose.pipelines import predict_stages
from seq2seq_pose.scan_matching import odometry_poses


@dataclass
class Estimate:
    """Test-span poses per stage (``(n, 3)``, yaw in radians) and extra figures."""

    stages: dict[str, np.ndarray]
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Configuration:
    name: str
    role: str  # "peer", "thesis" or "improved"
    summary: str
    run: Callable[[Split, dict], Estimate]
    headline: str  # the stage plotted and compared across configurations


REGISTRY: dict[str, Configuration] = {}


def register(name: str, *, role: str, summary: str, headline: str = "raw"):
    """Decorator adding ``func(split, cache) -> Estimate`` to :data:`REGISTRY`."""

    def decorate(func):
        if name in REGISTRY:
            raise ValueError(f"configuration {name!r} is registered twice")
        REGISTRY[name] = Configuration(name, role, summary, func, headline)
        return func

    return decorate


def evaluate(split: Split, score, names=None, cache=None) -> tuple[list, dict]:
    """Run the configurations on ``split``.

    Returns
    -------
    rows : list of dict
        One per configuration, stage and reference (``score``'s figures); a
        configuration that fails gives one row with its ``error`` instead.
    info : dict
        Each configuration's extra figures (timings, chosen variants).
    """
    cache = {} if cache is None else cache
    rows, infos = [], {}
    for config in REGISTRY.values():
        if names is not None and config.name not in names:
            continue
        head = {"config": config.name, "role": config.role}
        try:
            estimate = config.run(split, cache)
            scored = score(split, estimate.stages)
        except Exception as exc:  # a failing peer must not end the run
            rows.append({**head, "error": failure(exc)})
            continue
        infos[config.name] = estimate.info
        rows += [
            {**head, **row, "headline": row["stage"] == config.headline}
            for row in scored
        ]
    return rows, infos


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------
def _quiet(func, *args, **kwargs):
    """Call without the DataWarnings of clipping tokens (the thesis clips too)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return func(*args, **kwargs)


def _start_pose(split: Split) -> np.ndarray:
    """Where dead reckoning starts: the training target's frame at the first
    test row (known at deployment: the robot is placed at a known pose)."""
    return split.references["target"][0]


def thesis_filters(poses: np.ndarray) -> dict[str, np.ndarray]:
    """The thesis post-processing on ``(n, 3)`` poses: yaw median 15
    (circular), x and y median 25 then slope filter 65 / 0.1 m."""
    xy = median_slope_filter(poses[:, :2], return_stages=True)
    yaw = median_slope_filter(
        poses[:, 2], median_window=15, max_slope=None, angular="radians"
    )
    return {
        "raw": poses,
        "median": np.column_stack([xy["median"], yaw]),
        "filtered": np.column_stack([xy["filtered"], yaw]),
    }


def _timed(func, *args):
    start = time.perf_counter()
    out = func(*args)
    return out, time.perf_counter() - start


# --------------------------------------------------------------------------
# peers
# --------------------------------------------------------------------------
@register(
    "wheel odometry",
    role="peer",
    summary="the odom topic's increments composed from the start pose",
)
def wheel_odometry(split, cache):
    u = increments(odometry_poses(split.test))
    return Estimate({"raw": integrate(_start_pose(split), u)})


def _icp(split, frame, start, variant) -> tuple[np.ndarray, dict]:
    laser = split.laser
    cols = [c for c in frame.columns if c.startswith(f"{laser.topic}.range_")]
    return icp_odometry(
        frame[cols].to_numpy(np.float64),
        odometry_poses(frame),
        start,
        laser.geometry,
        laser.mount,
        **variant,
    )


@register(
    "ICP odometry (small_gicp)",
    role="peer",
    summary="scan-to-scan registration, odometry increment as the initial "
    "guess; variant chosen on the training span",
)
def icp(split, cache):
    if backend()[0] is None:
        raise RuntimeError(backend()[1])
    n = min(split.settings.icp_selection_rows, len(split.train))
    selection = {}
    for name, variant in CANDIDATES.items():
        poses, info = _icp(split, split.train.iloc[:n], split.train_target[0], variant)
        selection[name] = {
            "train_ate_m": metrics.ate(split.train_target[:n], poses).rmse,
            **info,
        }
    chosen = min(selection, key=lambda k: selection[k]["train_ate_m"])
    poses, info = _icp(split, split.test, _start_pose(split), CANDIDATES[chosen])
    info.update({"chosen": chosen, "selection_rows": n, "selection": selection})
    return Estimate({"raw": poses}, info)


def _feature_pipeline(split, regressor) -> Pipeline:
    """The thesis features (decimate -> yaw -> select -> scale) + ``regressor``."""
    steps = split.make_model().orientation.steps
    names = [name for name, _ in steps]
    features = [clone(step) for _, step in steps[: names.index("scale") + 1]]
    pipe = Pipeline([*zip(names, features), ("model", regressor)])
    return pipe.set_output(transform="pandas")


def _sklearn_peer(split, regressor) -> Estimate:
    # Yaw as (cos, sin): an average of neighbours' angles must not cross +-pi.
    t = split.train_target
    y = np.column_stack([t[:, 0], t[:, 1], np.cos(t[:, 2]), np.sin(t[:, 2])])
    pipe = _feature_pipeline(split, regressor)
    _, fit_s = _timed(_quiet, pipe.fit, split.train, y)
    out, predict_s = _timed(_quiet, pipe.predict, split.test)
    poses = np.column_stack([out[:, 0], out[:, 1], np.arctan2(out[:, 3], out[:, 2])])
    info = {"fit_s": fit_s, "predict_s": predict_s}
    return Estimate(thesis_filters(poses), info)


@register(
    "kNN regressor",
    role="peer",
    summary="KNeighborsRegressor() on the thesis features; x, y, cos, sin yaw",
    headline="filtered",
)
def knn(split, cache):
    return _sklearn_peer(split, KNeighborsRegressor())


@register(
    "HistGradientBoosting",
    role="peer",
    summary="HistGradientBoostingRegressor() per output on the thesis features",
    headline="filtered",
)
def hgb(split, cache):
    model = HistGradientBoostingRegressor(random_state=split.settings.seed)
    return _sklearn_peer(split, MultiOutputRegressor(model))


# --------------------------------------------------------------------------
# ours
# --------------------------------------------------------------------------
def fitted_thesis(split, cache, relative: bool = False) -> dict:
    """The thesis PoseModel fitted on the training span (once per split);
    ``relative``: its networks wrapped in OdometryRelative."""
    key = "relative" if relative else "thesis"
    if key not in cache:
        model = split.make_model()
        if relative:
            model.set_params(
                orientation=OdometryRelative(
                    model.orientation, base=("odom.yaw",), angular="degrees"
                ),
                position=OdometryRelative(model.position),
            )
        _quiet(model.fit, split.train_recording)
        stages = {}
        for name, frame in (("train", split.train), ("test", split.test)):
            yaw = _quiet(predict_stages, model.orientation_, frame)
            xy = _quiet(predict_stages, model.position_, frame)
            stages[name] = {s: np.column_stack([xy[s], np.radians(yaw[s])]) for s in xy}
        cache[key] = {"model": model, "stages": stages}
    return cache[key]


@register(
    "thesis (LSTM + seq2seq)",
    role="thesis",
    summary="PoseModel with the thesis pipelines and their median/slope filters",
    headline="filtered",
)
def thesis(split, cache):
    fitted = fitted_thesis(split, cache)
    model = fitted["model"]
    info = {"fit_s": dict(model.fit_seconds_)}
    return Estimate(fitted["stages"]["test"], info)


@register(
    "thesis + PoseFusion",
    role="improved",
    summary="raw network poses fused with the odometry increments (EKF / RTS), "
    "noise fitted on the training span",
    headline="smooth (RTS)",
)
def thesis_fusion(split, cache):
    fitted = fitted_thesis(split, cache)
    train_meas = fitted["stages"]["train"]["raw"]
    fusion = PoseFusion(mode="smooth").fit_poses(
        odometry_poses(split.train), train_meas, split.train_target
    )
    odom = odometry_poses(split.test)
    measured = fitted["stages"]["test"]["raw"]
    smooth, smooth_s = _timed(fusion.filter, odom, measured)
    causal = clone(fusion).set_params(
        mode="filter",
        measurement_std=fusion.measurement_std_,
        odometry_std=fusion.odometry_std_,
    )
    filtered, filter_s = _timed(causal.filter, odom, measured)
    info = {
        "measurement_std": fusion.measurement_std_,
        "odometry_std": fusion.odometry_std_,
        "smooth_s": smooth_s,
        "filter_s": filter_s,
    }
    return Estimate({"smooth (RTS)": smooth, "filter (EKF, causal)": filtered}, info)


@register(
    "odometry-relative (LSTM + seq2seq)",
    role="improved",
    summary="the thesis networks and filters learning the correction to the "
    "wheel odometry (OdometryRelative) instead of the absolute pose",
    headline="filtered",
)
def relative(split, cache):
    fitted = fitted_thesis(split, cache, relative=True)
    info = {"fit_s": dict(fitted["model"].fit_seconds_)}
    return Estimate(fitted["stages"]["test"], info)


# --------------------------------------------------------------------------
# beyond the thesis: calibrated odometry, the joint pose network, fusion
# --------------------------------------------------------------------------
# The joint network's settings, chosen on a validation run (the "random"
# trajectory, seed 7: neither the training nor the test run).
JOINT = {"front_end_stride": 8, "max_epochs": 20}
HELD_OUT = 0.3  # last share of the training span the fusion noise is fitted on


@register(
    "calibrated odometry",
    role="improved",
    summary="wheel odometry whose increments are corrected by a 3x3 matrix "
    "fitted on the training span (PoseFusion(odometry_correction='linear'))",
)
def calibrated_odometry(split, cache):
    train_odom, target = odometry_poses(split.train), split.train_target
    fusion = PoseFusion(odometry_correction="linear").fit_poses(
        train_odom, target, target
    )
    poses = fusion.correct_odometry(
        odometry_poses(split.test), initial_pose=_start_pose(split)
    )
    return Estimate({"raw": poses}, {"matrix": fusion.odometry_matrix_})


def _joint_network(split, epochs: int):
    """The demo's joint pose network (x, y, yaw words behind a front end,
    relative to the odometry) on the data set's beams and features."""
    prefix = "estimator__model__estimator__"
    return make_joint_pipeline(split.make_model()).set_params(
        **{
            f"{prefix}random_state": split.settings.seed,
            f"{prefix}front_end_stride": JOINT["front_end_stride"],
            f"{prefix}max_epochs": epochs,
        }
    )


def _joint_fit(split, rows: slice):
    target = split.train_target[rows]
    degrees = np.column_stack([target[:, :2], np.degrees(target[:, 2])])
    # quick and tiny modes shorten the thesis network's 20 epochs to 5 and 1
    short = split.settings.epochs[1]
    epochs = JOINT["max_epochs"] if short is None else 4 * short
    model = _joint_network(split, epochs)
    return _timed(_quiet, model.fit, split.train.iloc[rows], degrees)


def _radians(stages: dict) -> dict:
    return {
        k: np.column_stack([v[:, :2], np.radians(v[:, 2])]) for k, v in stages.items()
    }


def fitted_joint(split, cache) -> dict:
    """The joint network on the whole training span and, for the fusion, on
    its first 70 % with predictions on the held-out rest (once per split)."""
    if "joint" not in cache:
        cut = int(round(len(split.train) * (1 - HELD_OUT)))
        model, fit_s = _joint_fit(split, slice(None))
        early, early_s = _joint_fit(split, slice(0, cut))
        held = _quiet(early.predict_stages, split.train.iloc[cut:])["raw"]
        cache["joint"] = {
            "test": _radians(_quiet(model.predict_stages, split.test)),
            "held_out": _radians({"raw": held})["raw"],
            "cut": cut,
            "fit_s": {"full span": fit_s, "first 70 %": early_s},
        }
    return cache["joint"]


@register(
    "joint seq2seq (front end, relative)",
    role="improved",
    summary="one seq2seq network decodes x, y and yaw words, 8 beams per encoder "
    "step (learned front end), as the correction to the odometry pose",
    headline="filtered",
)
def joint(split, cache):
    fitted = fitted_joint(split, cache)
    return Estimate(fitted["test"], {"fit_s": fitted["fit_s"]["full span"]})


@register(
    "joint seq2seq + PoseFusion (held-out, calibrated)",
    role="improved",
    summary="the joint network's raw poses fused with the calibrated odometry; "
    "noise fitted on predictions for the held-out last 30 % of the training span",
    headline="smooth (RTS)",
)
def joint_fusion(split, cache):
    fitted = fitted_joint(split, cache)
    cut = fitted["cut"]
    train_odom = odometry_poses(split.train)
    odom, measured = odometry_poses(split.test), fitted["test"]["raw"]
    out, info = {}, {"fit_s": fitted["fit_s"]}
    for mode, stage in (("smooth", "smooth (RTS)"), ("filter", "filter (EKF, causal)")):
        fusion = PoseFusion(mode=mode, odometry_correction="linear").fit_poses(
            train_odom[cut:], fitted["held_out"], split.train_target[cut:]
        )
        out[stage] = fusion.filter(odom, measured, initial_pose=_start_pose(split))
    info.update(
        measurement_std=fusion.measurement_std_, odometry_matrix=fusion.odometry_matrix_
    )
    return Estimate(out, info)
