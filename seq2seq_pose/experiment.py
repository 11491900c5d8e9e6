"""The thesis experiment end to end: data, both pipelines, filters, metrics.

:func:`run_experiment` is what ``seq2seq-pose demo`` runs: it fits
:class:`~seq2seq_pose.PoseModel` on a training run, predicts a test run, and
scores every filter stage against the targets (and, on simulated data,
against the true pose too); :func:`~seq2seq_pose.report.write_report` turns
the result into a Markdown report with the figures of thesis chapter 4.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import metrics
from ._model import PoseModel
from ._relative import OdometryRelative
from .base import set_random_state
from .datasets import intel_model_settings
from .exceptions import ParameterError
from .geometry import increments, integrate
from .metrics import poses_at
from .pipelines import network_prefixes, predict_stages
from .preprocessing import SyncTopics
from .recording import QUAT_FIELDS, STAMP, column, yaw_of

# The report and the pipeline helpers moved to the rooms of what they serve;
# their names stay importable from here for code written against the earlier
# layout, but are documented (and should be imported) where they live now.
from .report import format_table, write_report  # noqa: E402, F401

pipeline_stages = predict_stages
__all__ = [
    "DATASETS",
    "ExperimentResult",
    "THESIS_RMSE",
    "make_demo_model",
    "make_joint_pipeline",
    "odometry_baseline",
    "pearson_r",
    "run_experiment",
    "run_optiodom",
]

# Thesis section 4.2 and 4.3.1: RMSE after median and slope filtering.
THESIS_RMSE = {"x": 0.31688, "y": 0.28260}
DATASETS = ("sim", "intel", "optiodom")
STAGES = ("raw", "median", "filtered")
# What --fast changes (see run_experiment): run lengths (s) and epochs. They
# were chosen on validation runs (make_monarch_run(60, "test", random_state=
# seed + 2 and seed + 3): neither the training nor the test run), by the
# Pearson r of x and y; the measurements are in the method page's
# Reproduction section.
FAST_DURATIONS = (300.0, 60.0)
FAST_EPOCHS = {"orientation": 10, "position": 2}


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` measured.

    Attributes
    ----------
    dataset : str
    table : pandas.DataFrame
        One row per metric and reference: the networks' ``raw``, ``median``,
        ``filtered``; ``odometry``, the raw wheel odometry of the test run
        (its increments composed from the reference's first pose: the
        baseline the networks should beat); and the thesis's figure where it
        has one.
    stamps : ndarray of shape (n,)
        Test stamps.
    truth : dict of str to pandas.DataFrame
        Reference poses ``x, y, yaw`` (radians) on the test rows by name
        (``"target"``: what the model was trained on; ``"true pose"`` on
        simulated data).
    yaw_stages, xy_stages : dict of str to ndarray
        Predictions per filter stage (yaw in degrees, xy in metres).
    timings : dict of str to float
        Seconds for data, each fit and prediction.
    room : Room or None
        The map to draw the trajectory on.
    method : str
        What was fitted: ``"thesis"``, ``"relative"``, ``"joint"`` (the demo's
        networks) or ``"model"`` (one passed to :func:`run_experiment`).
    fast : bool
        Whether it ran with ``fast``.
    smoke_test : str
        With ``fast``, the line that says the run is a smoke test (few epochs,
        short runs: not the thesis's figures), which the report and the
        command line print; empty otherwise.
    """

    dataset: str
    table: pd.DataFrame
    stamps: np.ndarray = field(repr=False)
    truth: dict = field(repr=False)
    yaw_stages: dict = field(repr=False)
    xy_stages: dict = field(repr=False)
    timings: dict
    room: object = field(default=None, repr=False)
    method: str = "thesis"
    fast: bool = False
    smoke_test: str = ""


def _smoke_test(dataset: str, method: str, durations) -> str:
    """The line that says a ``fast`` run is a smoke test."""
    epochs = ""
    if method in ("thesis", "relative"):
        epochs = (
            f", {FAST_EPOCHS['orientation']} orientation and "
            f"{FAST_EPOCHS['position']} position epochs"
        )
    if dataset == "sim":
        train, test = durations or FAST_DURATIONS
        runs = f"simulated runs of {train:g} s and {test:g} s"
    else:
        runs = "the whole Intel recording"
    return (
        f"Smoke test (--fast): {runs}{epochs}. It checks that the pipeline "
        "runs end to end with few epochs; these are not the thesis's figures "
        "(run the demo without --fast for the thesis-size experiment)."
    )


def _sim_data(fast: bool, seed: int, durations=None):
    from .datasets import make_monarch_run, thesis_room

    duration = durations or (FAST_DURATIONS if fast else (600.0, 600.0))
    train = make_monarch_run(duration[0], "train", random_state=seed)
    test = make_monarch_run(duration[1], "test", random_state=seed + 1)
    return train, test, thesis_room().in_start_frame()


def _intel_data():
    from .datasets import load_intel_lab, split_recording

    data = load_intel_lab()
    train, test = split_recording(data.recording, 0.6, reference="scan")
    return train, test, None


def _epochs(fast: bool) -> tuple[dict, dict]:
    """The pipelines' parameters for ``fast``: fewer epochs."""
    if not fast:
        return {}, {}
    return (
        {"model__estimator__max_epochs": FAST_EPOCHS["orientation"]},
        {"model__estimator__max_epochs": FAST_EPOCHS["position"]},
    )


def make_demo_model(
    dataset: str = "sim",
    fast: bool = False,
    relative: bool = False,
    joint: bool = False,
) -> PoseModel:
    """The :class:`PoseModel` of the demo on ``dataset``.

    Thesis defaults; with ``relative`` both networks learn the correction to
    the wheel odometry (:class:`~seq2seq_pose.OdometryRelative`) instead of the
    absolute pose, which removes the ±9.99 m limit. With ``joint`` one network
    (:func:`~seq2seq_pose.pipelines.make_pose_pipeline`, a learned front end
    of 8 tokens per encoder step) decodes the correction of x, y and yaw to
    the odometry pose, with unclipped target words: the fastest to train.
    """
    model = _thesis_model(dataset, fast)
    if joint:
        pose = make_joint_pipeline(model)
        return model.set_params(orientation=None, position=None, pose=pose)
    if relative:
        model.set_params(
            orientation=OdometryRelative(
                model.orientation, base=("odom.yaw",), angular="degrees"
            ),
            position=OdometryRelative(model.position),
        )
    return model


def make_joint_pipeline(thesis: PoseModel) -> OdometryRelative:
    """The joint pose network of the demo, relative to the odometry pose, on
    the beams and features of ``thesis``'s position pipeline (a data set's
    thesis model, :func:`make_demo_model`), with a front end of 8 tokens per
    encoder step and the translator's 20 epochs (cheap with the front end)."""
    from .pipelines import make_pose_pipeline

    params = thesis.position.get_params()
    return make_pose_pipeline(
        relative=True,
        decimate__steps=params["decimate__steps"],
        # eq. 3.6's order, as the orientation pipeline reads it
        select__features=thesis.orientation.get_params()["select__features"],
        model__estimator__front_end_stride=8,
    )


def _thesis_model(dataset: str, fast: bool) -> PoseModel:
    from .pipelines import (
        make_orientation_pipeline,
        make_position_pipeline,
        odometry_position_last,
    )

    orientation_params, position_params = _epochs(fast)
    if dataset == "sim":
        return PoseModel(
            orientation=make_orientation_pipeline(**orientation_params),
            position=make_position_pipeline(**position_params),
            ground_truth="encoders",
        )
    if dataset == "intel":
        settings = intel_model_settings()
        common = settings["pipelines"]
        return PoseModel(
            sync=SyncTopics(**settings["sync"]),
            orientation=make_orientation_pipeline(**common, **orientation_params),
            position=make_position_pipeline(
                **common,
                **position_params,
                **settings["position"],
            ).set_params(
                # the translator reads the odometry position last, as by default
                select__features=odometry_position_last(common["select__features"])
            ),
            ground_truth=settings["ground_truth"],
            inputs=settings["inputs"],
        )
    raise ParameterError(
        f"dataset must be one of {', '.join(DATASETS)}, got {dataset!r}"
    )


def odometry_baseline(X: pd.DataFrame, start) -> np.ndarray | None:
    """The raw wheel odometry of the synchronized rows ``X`` as ``(n, 3)``
    poses ``x, y, yaw`` (radians): its increments composed from ``start``
    (the reference's pose at the first row, so that both share a frame);
    None where ``X`` has no ``odom`` pose."""
    if not {"odom.x", "odom.y"} <= set(X.columns) or not len(X):
        return None
    # The quaternion first: an ``odom.yaw`` column may be the networks' degrees.
    quaternion = [column("odom", q) for q in QUAT_FIELDS]
    yaw = yaw_of(X[quaternion] if set(quaternion) <= set(X.columns) else X, "odom")
    if yaw is None:
        return None
    poses = np.column_stack(
        [X["odom.x"].to_numpy(np.float64), X["odom.y"].to_numpy(np.float64), yaw]
    )
    return integrate(np.asarray(start, np.float64), increments(poses))


def _score(
    table_rows, name: str, truth: pd.DataFrame, yaw_stages, xy_stages, odometry=None
):
    xy_true = truth[["x", "y"]].to_numpy()
    yaw_true = np.degrees(truth["yaw"].to_numpy())
    stages = {s: (yaw_stages[s], xy_stages[s]) for s in STAGES}
    if odometry is not None:
        stages["odometry"] = (np.degrees(odometry[:, 2]), odometry[:, :2])

    def row(metric, score, thesis=np.nan):
        values = {s: score(*v) for s, v in stages.items()}
        values.setdefault("odometry", np.nan)
        table_rows.append(
            {"metric": metric, "reference": name, **values, "thesis": thesis}
        )

    row(
        "yaw RMSE (deg, wrapped)",
        lambda yaw, xy: metrics.yaw_rmse(yaw_true, yaw, degrees=True),
    )
    row("yaw RMSE (deg, plain)", lambda yaw, xy: metrics.rmse(yaw_true, yaw))
    for i, axis in enumerate("xy"):
        row(
            f"{axis} RMSE (m)",
            lambda yaw, xy, i=i: metrics.rmse(xy_true[:, i], xy[:, i]),
            THESIS_RMSE[axis],
        )
    row("ATE (m)", lambda yaw, xy: metrics.ate(xy_true, xy).rmse)
    for i, axis in enumerate("xy"):
        row(
            f"{axis} Pearson r",
            lambda yaw, xy, i=i: pearson_r(xy_true[:, i], xy[:, i]),
        )
    # A collapsed network (a constant, or a few memorized positions) has a
    # spread far from the target's: issue 15 asks for it within 30 %.
    for i, axis in enumerate("xy"):
        row(
            f"{axis} std / target's",
            lambda yaw, xy, i=i: _spread(xy_true[:, i], xy[:, i]),
        )


def _spread(target, prediction) -> float:
    """The standard deviation of ``prediction`` over that of ``target`` (NaN
    for a constant target)."""
    scale = float(np.std(target))
    return float(np.std(prediction)) / scale if scale > 0 else float("nan")


def pearson_r(target, prediction) -> float:
    """Pearson's correlation of ``prediction`` with ``target``: whether the
    prediction follows the target's ups and downs (1), whatever its offset
    and scale; NaN where either is constant (a constant tracks nothing).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5.0)
    >>> round(pearson_r(t, 2 * t + 1), 6)
    1.0
    >>> bool(np.isnan(pearson_r(t, np.ones(5))))
    True
    """
    target = np.asarray(target, np.float64)
    prediction = np.asarray(prediction, np.float64)
    a, b = target - target.mean(), prediction - prediction.mean()
    # Relative to the values' size: rounding noise on a constant (a mean of
    # equal floats need not equal them) is still a constant.
    for values, centred in ((target, a), (prediction, b)):
        size = max(float(np.abs(values).max(initial=0.0)), 1.0)
        if not np.isfinite(centred).all() or centred.std() <= 1e-9 * size:
            return float("nan")
    return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum()))


def run_experiment(
    dataset: str = "sim",
    *,
    fast: bool = False,
    seed: int = 0,
    verbose: int = 0,
    model: PoseModel | None = None,
    durations: tuple[float, float] | None = None,
    relative: bool = False,
    joint: bool = False,
):
    """Fit on the training run, predict the test run, score every stage.

    Parameters
    ----------
    dataset : {"sim", "intel", "optiodom"}, default="sim"
        ``"sim"``: the simulated thesis room, trained on wheel odometry from
        the encoders as in the thesis and scored against it and against the
        true pose. ``"intel"``: the real Intel Research Lab run, first 60 % to
        fit, last 40 % to test, against the dense corrected poses.
        ``"optiodom"``: wheel-odometry calibration on OptiOdom (see
        :func:`run_optiodom`).
    fast : bool, default=False
        A smoke test: shorter runs (:data:`FAST_DURATIONS`) and fewer epochs
        (:data:`FAST_EPOCHS`), under a minute on 2 cores; its filtered x and
        y follow the target (the table's Pearson r). Not the thesis's
        figures.
    seed : int, default=0
        Seeds the simulated runs and every random part of the model (the
        networks), through :func:`~seq2seq_pose.base.set_random_state`.
    verbose : int, default=0
        >0 prints progress bars and epoch tables while training.
    model : PoseModel or None, default=None
        Overrides :func:`make_demo_model`.
    durations : tuple of 2 float or None, default=None
        Seconds of the simulated train and test runs; None: 600 and 600
        (the thesis's size), or 300 and 60 with ``fast``.
    relative : bool, default=False
        Beyond the thesis: the networks learn the correction to the wheel
        odometry (see :func:`make_demo_model`).
    joint : bool, default=False
        Beyond the thesis: one network for x, y and yaw behind a learned
        front end, learning the correction to the odometry (see
        :func:`make_demo_model`).

    Returns
    -------
    result : ExperimentResult
        Its table has the raw wheel odometry's figures beside the networks'
        (column ``odometry``).
    """
    if dataset == "optiodom":
        return run_optiodom()
    if dataset not in DATASETS:
        raise ParameterError(
            f"dataset must be one of {', '.join(DATASETS)}, got {dataset!r}"
        )
    timings = {}
    start = time.perf_counter()
    if dataset == "sim":
        train, test, room = _sim_data(fast, seed, durations)
    else:
        train, test, room = _intel_data()
    timings["data"] = time.perf_counter() - start
    if model is None:
        model = make_demo_model(dataset, fast, relative, joint)
        method = "joint" if joint else "relative" if relative else "thesis"
    else:
        method = "model"
    set_random_state(model, seed, overwrite=True)  # one seed names the run
    for prefix in network_prefixes(model):
        model.set_params(**{f"{prefix}verbose": verbose})
    X_test, truth = model.synchronize(test)
    model.fit(train)
    timings.update({f"fit {k}": v for k, v in model.fit_seconds_.items()})
    start = time.perf_counter()
    if model.pose is not None:
        stages = predict_stages(model.pose_, X_test)
        yaw_stages = {k: v[:, 2] for k, v in stages.items()}
        xy_stages = {k: v[:, :2] for k, v in stages.items()}
    else:
        yaw_stages = predict_stages(model.orientation_, X_test)
        xy_stages = predict_stages(model.position_, X_test)
    timings["predict"] = time.perf_counter() - start
    start = time.perf_counter()
    odometry = odometry_baseline(X_test, truth[["x", "y", "yaw"]].to_numpy()[0])
    timings["odometry"] = time.perf_counter() - start
    truths = {"target": truth}
    if dataset == "sim" and model.ground_truth != "ground_truth":
        truths["true pose"] = poses_at(X_test[STAMP].to_numpy(), test["ground_truth"])
    rows = []
    for name, reference in truths.items():
        _score(rows, name, reference, yaw_stages, xy_stages, odometry)
    return ExperimentResult(
        dataset=dataset,
        table=pd.DataFrame(rows),
        stamps=X_test[STAMP].to_numpy(),
        truth=truths,
        yaw_stages=yaw_stages,
        xy_stages=xy_stages,
        timings=timings,
        room=room,
        method=method,
        fast=fast,
        smoke_test=_smoke_test(dataset, method, durations) if fast else "",
    )


def run_optiodom():
    """Leave-one-run-out wheel-odometry calibration on the OptiOdom runs.

    Nominal kinematics against :func:`~seq2seq_pose.calibrate_odometry`
    fitted on the seven other runs; RMS position and yaw error against the
    motion-capture pose.

    Returns
    -------
    result : ExperimentResult
        ``table`` has one row per held-out run and the mean.
    """
    from .datasets import load_optiodom_square
    from .odometry import MecanumOdometry, calibrate_odometry

    start = time.perf_counter()
    data = load_optiodom_square()
    nominal = MecanumOdometry(**data.odometry_params)
    rows = []
    for i, run in enumerate(data.recordings):
        train = [r for j, r in enumerate(data.recordings) if j != i]
        calibrated = calibrate_odometry(nominal, train)
        row = {"run": data.run_ids[i]}
        for name, odometry in (("nominal", nominal), ("calibrated", calibrated)):
            est = odometry.transform(run["encoders"])
            gt = run["ground_truth"]
            row[f"{name} position RMS (m)"] = metrics.ate(
                gt[["x", "y"]].to_numpy(), est[["x", "y"]].to_numpy()
            ).rmse
            row[f"{name} yaw RMS (deg)"] = (
                metrics.yaw_rmse(
                    gt["yaw"].to_numpy(), est["yaw"].to_numpy(), degrees=False
                )
                * 180
                / np.pi
            )
        rows.append(row)
    table = pd.DataFrame(rows)
    table.loc[len(table)] = {"run": "mean", **table.drop(columns="run").mean()}
    return ExperimentResult(
        dataset="optiodom",
        table=table,
        stamps=np.array([]),
        truth={},
        yaw_stages={},
        xy_stages={},
        timings={"total": time.perf_counter() - start},
    )
