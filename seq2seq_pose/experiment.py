"""The thesis experiment end to end: data, both pipelines, filters, metrics.

:func:`run_experiment` is what ``seq2seq-pose demo`` runs: it fits
:class:`~seq2seq_pose.PoseModel` on a training run, predicts a test run, and
scores every filter stage against the targets (and, on simulated data,
against the true pose too). :func:`write_report` turns the result into a
Markdown report with the figures of thesis chapter 4.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from . import metrics
from ._model import PoseModel
from ._relative import OdometryRelative
from ._sync import SyncTopics
from ._validation import STAMP
from .exceptions import ConfigError

# Thesis section 4.2 and 4.3.1: RMSE after median and slope filtering, and the
# training times on the thesis machine.
THESIS_RMSE = {"x": 0.31688, "y": 0.28260}
THESIS_TRAINING_HOURS = {"orientation": 1.0, "position": 2.5}
DATASETS = ("sim", "intel", "optiodom")
STAGES = ("raw", "median", "filtered")


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` measured.

    Attributes
    ----------
    dataset : str
    table : pandas.DataFrame
        One row per metric and reference: ``raw``, ``median``, ``filtered``
        and the thesis's figure where it has one.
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
    """

    dataset: str
    table: pd.DataFrame
    stamps: np.ndarray = field(repr=False)
    truth: dict = field(repr=False)
    yaw_stages: dict = field(repr=False)
    xy_stages: dict = field(repr=False)
    timings: dict
    room: object = field(default=None, repr=False)


def pipeline_stages(pipeline, X) -> dict[str, np.ndarray]:
    """Predictions of a pipeline ending in a MedianSlopeFilter, per stage.

    Estimators with their own ``predict_stages`` (a MedianSlopeFilter, an
    :class:`~seq2seq_pose.OdometryRelative`) are asked directly.
    """
    if hasattr(pipeline, "predict_stages"):
        return pipeline.predict_stages(X)
    final = pipeline[-1]
    return final.predict_stages(pipeline[:-1].transform(X))


def network_prefixes(model: PoseModel) -> list[str]:
    """``set_params`` prefixes of the networks of ``model``'s pipelines, e.g.
    ``"position__model__estimator__"`` (one level deeper inside an
    :class:`~seq2seq_pose.OdometryRelative`)."""
    names = ("pose",) if model.pose is not None else ("orientation", "position")
    prefixes = []
    for name in names:
        wrapped = isinstance(getattr(model, name), OdometryRelative)
        prefixes.append(f"{name}__{'estimator__' if wrapped else ''}model__estimator__")
    return prefixes


def _sim_data(fast: bool, seed: int, durations=None):
    from .datasets import make_monarch_run, thesis_room

    duration = durations or ((150.0, 60.0) if fast else (600.0, 600.0))
    train = make_monarch_run(duration[0], "train", random_state=seed)
    test = make_monarch_run(duration[1], "test", random_state=seed + 1)
    return train, test, thesis_room().in_start_frame()


def _intel_data():
    from .datasets import load_intel_lab, split_recording

    data = load_intel_lab()
    train, test = split_recording(data.recording, 0.6, reference="scan")
    return train, test, None


def _epochs(fast: bool) -> tuple[dict, dict]:
    if not fast:
        return {}, {}
    return (
        {"model__estimator__max_epochs": 10},
        {"model__estimator__max_epochs": 4},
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
        select__features=params["select__features"],
        model__estimator__front_end_stride=8,
    )


def _thesis_model(dataset: str, fast: bool) -> PoseModel:
    from .pipelines import make_orientation_pipeline, make_position_pipeline

    orientation_params, position_params = _epochs(fast)
    if dataset == "sim":
        return PoseModel(
            orientation=make_orientation_pipeline(**orientation_params),
            position=make_position_pipeline(**position_params),
            ground_truth="encoders",
        )
    if dataset == "intel":
        # One 180-beam laser at 5 Hz, positions within +-20 m: all beams are
        # kept (every 2nd), and the target words cover 30 m at 1 cm.
        features = ["scan.range_*", "odom.x", "odom.y", "odom.yaw", "stamp"]
        common = {"decimate__steps": {"scan": 2}, "select__features": features}
        return PoseModel(
            sync=SyncTopics(reference="scan", method="nearest"),
            orientation=make_orientation_pipeline(**common, **orientation_params),
            position=make_position_pipeline(
                **common,
                **position_params,
                model__estimator__target_clip=3000,
            ),
            ground_truth="ground_truth",
            inputs=["scan", "odom"],
        )
    raise ConfigError(f"dataset must be one of {', '.join(DATASETS)}, got {dataset!r}")


def _score(table_rows, name: str, truth: pd.DataFrame, yaw_stages, xy_stages):
    xy_true = truth[["x", "y"]].to_numpy()
    yaw_true = np.degrees(truth["yaw"].to_numpy())

    def row(metric, values, thesis=np.nan):
        table_rows.append(
            {"metric": metric, "reference": name, **values, "thesis": thesis}
        )

    row(
        "yaw RMSE (deg, wrapped)",
        {s: metrics.yaw_rmse(yaw_true, yaw_stages[s], degrees=True) for s in STAGES},
    )
    row(
        "yaw RMSE (deg, plain)",
        {s: metrics.rmse(yaw_true, yaw_stages[s]) for s in STAGES},
    )
    for i, axis in enumerate("xy"):
        row(
            f"{axis} RMSE (m)",
            {s: metrics.rmse(xy_true[:, i], xy_stages[s][:, i]) for s in STAGES},
            THESIS_RMSE[axis],
        )
    row("ATE (m)", {s: metrics.ate(xy_true, xy_stages[s]).rmse for s in STAGES})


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
        Shorter runs and fewer epochs (about 2 minutes on 2 cores).
    seed : int, default=0
        Seeds the simulated runs and the networks.
    verbose : int, default=0
        >0 prints progress bars and epoch tables while training.
    model : PoseModel or None, default=None
        Overrides :func:`make_demo_model`.
    durations : tuple of 2 float or None, default=None
        Seconds of the simulated train and test runs; None: 600 and 600
        (the thesis's size), or 150 and 60 with ``fast``.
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
    """
    if dataset == "optiodom":
        return run_optiodom()
    if dataset not in DATASETS:
        raise ConfigError(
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
    for prefix in network_prefixes(model):
        model.set_params(**{f"{prefix}random_state": seed, f"{prefix}verbose": verbose})
    X_test, truth = model.synchronize(test)
    model.fit(train)
    timings.update({f"fit {k}": v for k, v in model.fit_seconds_.items()})
    start = time.perf_counter()
    if model.pose is not None:
        stages = pipeline_stages(model.pose_, X_test)
        yaw_stages = {k: v[:, 2] for k, v in stages.items()}
        xy_stages = {k: v[:, :2] for k, v in stages.items()}
    else:
        yaw_stages = pipeline_stages(model.orientation_, X_test)
        xy_stages = pipeline_stages(model.position_, X_test)
    timings["predict"] = time.perf_counter() - start
    truths = {"target": truth}
    if dataset == "sim" and model.ground_truth != "ground_truth":
        truths["true pose"] = poses_at(X_test[STAMP].to_numpy(), test["ground_truth"])
    rows = []
    for name, reference in truths.items():
        _score(rows, name, reference, yaw_stages, xy_stages)
    return ExperimentResult(
        dataset=dataset,
        table=pd.DataFrame(rows),
        stamps=X_test[STAMP].to_numpy(),
        truth=truths,
        yaw_stages=yaw_stages,
        xy_stages=xy_stages,
        timings=timings,
        room=room,
    )


def poses_at(stamps: np.ndarray, poses: pd.DataFrame) -> pd.DataFrame:
    """``poses`` (``stamp, x, y, yaw``) at ``stamps``, nearest message first.

    Examples
    --------
    >>> poses = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0],
    ...                       "y": [0.0, 0.0], "yaw": [0.0, 0.5]})
    >>> poses_at(np.array([0.9]), poses).to_numpy().tolist()
    [[1.0, 0.0, 0.5]]
    """
    frame = SyncTopics(reference="ref", method="nearest").fit_transform(
        {"ref": pd.DataFrame({STAMP: stamps}), "pose": poses}
    )
    return frame[["pose.x", "pose.y", "pose.yaw"]].set_axis(["x", "y", "yaw"], axis=1)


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
    from ._calibration import calibrate_odometry
    from ._kinematics import MecanumOdometry
    from .datasets import load_optiodom_square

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


def format_table(table: pd.DataFrame, digits: int = 3) -> str:
    """A Markdown table of ``table`` (no extra dependency)."""

    def cell(v):
        if isinstance(v, float | np.floating):
            return "" if np.isnan(v) else f"{v:.{digits}f}"
        return str(v)

    header = "| " + " | ".join(map(str, table.columns)) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    body = [
        "| " + " | ".join(cell(v) for v in row) + " |"
        for row in table.itertuples(index=False)
    ]
    return "\n".join([header, rule, *body])


REPORT_FILES = (
    "report.md",
    "yaw.png",
    "x.png",
    "y.png",
    "error.png",
    "trajectory.png",
)


def check_report_folder(out, *, overwrite: bool = False) -> Path:
    """``out`` as a Path once :func:`write_report` may write there:
    ``FileExistsError`` if it holds a report and ``overwrite`` is False."""
    from ._atomic import check_target

    out = Path(out)
    for name in REPORT_FILES:
        check_target(out / name, overwrite=overwrite, owner="write_report")
    return out


def write_report(result: ExperimentResult, out, *, overwrite: bool = False) -> Path:
    """Write ``report.md`` and its figures into the folder ``out``.

    Each file is written atomically (a failure leaves the old file, or
    nothing), ``report.md`` last.

    Parameters
    ----------
    result : ExperimentResult
    out : str or path-like
        The folder (created if missing).
    overwrite : bool, default=False
        Replace the files of an earlier report; without it, a folder that
        holds one raises ``FileExistsError`` before anything is written.

    Returns
    -------
    path : pathlib.Path
        The report file.
    """
    from ._atomic import atomic_write, write_text
    from .plotting import plot_axis, plot_error, plot_trajectory

    out = check_report_folder(out, overwrite=overwrite)
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        f"# seq2seq_pose demo: {result.dataset}",
        "",
        format_table(result.table),
        "",
    ]
    lines += [
        "Timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.timings.items()),
        "",
    ]
    if result.xy_stages:
        truth = result.truth["target"]
        axes = {
            "yaw": (np.degrees(truth["yaw"]), result.yaw_stages, "deg"),
            "x": (truth["x"], {s: v[:, 0] for s, v in result.xy_stages.items()}, "m"),
            "y": (truth["y"], {s: v[:, 1] for s, v in result.xy_stages.items()}, "m"),
        }
        figures = {
            f"{name}.png": plot_axis(result.stamps, true, stages, name=name, unit=unit)
            for name, (true, stages, unit) in axes.items()
        }
        figures |= {
            "error.png": plot_error(
                result.stamps,
                {
                    s: metrics.euclidean_error(truth[["x", "y"]].to_numpy(), v)
                    for s, v in result.xy_stages.items()
                },
            ),
            "trajectory.png": plot_trajectory(
                # on simulated data, the collision-free true path under both
                result.truth.get("true pose", truth)[["x", "y"]].to_numpy(),
                {
                    **(
                        {"training target": truth[["x", "y"]].to_numpy()}
                        if "true pose" in result.truth
                        else {}
                    ),
                    "filtered": result.xy_stages["filtered"],
                },
                room=result.room,
            ),
        }
        import matplotlib.pyplot as plt

        try:
            for name, fig in figures.items():
                with atomic_write(
                    out / name, "wb", overwrite=overwrite, owner="write_report"
                ) as fh:
                    fig.savefig(fh, format="png", dpi=110)
                lines += [f"![{name[:-4]}]({name})", ""]
        finally:
            for fig in figures.values():
                plt.close(fig)
    path = out / "report.md"
    write_text(path, "\n".join(lines), overwrite=overwrite, owner="write_report")
    return path
