"""The ``seq2seq-pose`` command: a thin layer over the library.

``demo`` reproduces the thesis experiment; ``fit``, ``predict`` and
``evaluate`` run the method on a user's own recordings (any file that
:func:`seq2seq_pose.io.read_recording` reads). Errors are one line on stderr
and a non-zero exit status; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from ._version import __version__
from .exceptions import ConfigError, ReaderError, Seq2SeqPoseError

MODEL_FORMAT = "seq2seq_pose.PoseModel"


class CommandError(Seq2SeqPoseError):
    """A command-line usage problem (bad path, unreadable model)."""


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="seq2seq-pose",
        description="Robot pose from laser scans and wheel odometry "
        "with recurrent networks (thesis method, scikit-learn estimators).",
    )
    parser.add_argument("--version", action="version", version=__version__)
    parser.add_argument(
        "--debug", action="store_true", help="show tracebacks on errors"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = sub.add_parser("demo", help="reproduce the thesis experiment")
    demo.add_argument("--dataset", choices=("sim", "intel", "optiodom"), default="sim")
    demo.add_argument(
        "--fast", action="store_true", help="short runs, few epochs (~2 min)"
    )
    demo.add_argument("--out", default="seq2seq-pose-demo", help="report folder")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--quiet", action="store_true", help="no progress bars")
    demo.add_argument("--force", action="store_true", help="replace an existing output")
    variant = demo.add_mutually_exclusive_group()
    variant.add_argument(
        "--relative",
        action="store_true",
        help="beyond the thesis: learn the correction to the wheel odometry",
    )
    variant.add_argument(
        "--joint",
        action="store_true",
        help="beyond the thesis: one network for x, y and yaw (learned front end, "
        "relative to the odometry)",
    )

    fit = sub.add_parser("fit", help="fit the pose model on a recording")
    fit.add_argument("--bag", required=True, help="recording (bag, CSV, CARMEN)")
    fit.add_argument("--config", help="TOML configuration (see docs)")
    fit.add_argument(
        "--model",
        required=True,
        help="output model file (zip, see seq2seq_pose.save_model)",
    )
    fit.add_argument("--quiet", action="store_true", help="no progress bars")
    fit.add_argument(
        "--seed",
        type=int,
        default=0,
        help="random_state of every network the config leaves unseeded "
        "(default 0: the same command gives the same model)",
    )
    fit.add_argument("--force", action="store_true", help="replace an existing output")

    predict = sub.add_parser("predict", help="predict poses of a recording")
    predict.add_argument("--model", required=True)
    predict.add_argument("--bag", required=True)
    predict.add_argument("--out", required=True, help="poses file")
    predict.add_argument("--format", choices=("csv", "tum"), default="csv")
    predict.add_argument(
        "--force", action="store_true", help="replace an existing output"
    )

    evaluate = sub.add_parser("evaluate", help="score poses against ground truth")
    evaluate.add_argument("--poses", required=True, help="poses (csv or tum)")
    truth = evaluate.add_mutually_exclusive_group(required=True)
    truth.add_argument("--ground-truth", help="reference poses (csv or tum)")
    truth.add_argument("--relations", help="Freiburg benchmark .relations file")
    evaluate.add_argument("--align", action="store_true", help="SE(2)-align before ATE")
    return parser


def _writable_folder(path) -> Path:
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".seq2seq-pose-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise CommandError(f"cannot write to {folder}: {exc.strerror or exc}") from None
    return folder


def _output(path, force: bool) -> Path:
    """An output file checked before any work: not a folder, not an existing
    file unless ``--force``, in a writable folder."""
    from ._atomic import check_target

    path = Path(path)
    try:
        check_target(path, overwrite=force)
    except FileExistsError:
        raise CommandError(f"{path} exists already; --force replaces it") from None
    except IsADirectoryError:
        raise CommandError(f"{path} is a directory, not a file") from None
    _writable_folder(path.parent)
    return path


def _demo(args) -> int:
    from .experiment import format_table, run_experiment, write_report

    out = _writable_folder(args.out)
    _output(out / "report.md", args.force)
    result = run_experiment(
        args.dataset,
        fast=args.fast,
        seed=args.seed,
        verbose=0 if args.quiet else 1,
        relative=args.relative,
        joint=args.joint,
    )
    print(format_table(result.table))
    print(
        "timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.timings.items())
    )
    print(f"report: {write_report(result, out, overwrite=args.force)}")
    return 0


def _read(path, topics: dict | None = None) -> dict:
    """Read any recording; ``topics`` maps model topic names to file topics."""
    from .io import read_recording

    recording = read_recording(path)
    if not topics:
        return recording
    renamed = {}
    for name, source in topics.items():
        key = source.lstrip("/").replace("/", "_")
        if key not in recording:
            raise ConfigError(
                f"config: [topics] {name} = {source!r}: {path} has no such topic "
                f"(topics present: {sorted(recording)})"
            )
        renamed[name] = recording[key]
    return renamed


def _model_from_config(config: dict):
    from ._kinematics import MecanumOdometry
    from ._model import PoseModel
    from ._sync import SyncTopics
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


def _fit(args) -> int:
    from .config import load_config, parse_config
    from .experiment import network_prefixes
    from .persistence import save_model

    config = load_config(args.config) if args.config else parse_config({})
    model_path = _output(args.model, args.force)
    recording = _read(args.bag, config["topics"])
    model = _model_from_config(config)
    params = model.get_params()  # seed what the config leaves unseeded
    seeds = {k: args.seed for k, v in params.items() if k.endswith("random_state")}
    model.set_params(**{k: v for k, v in seeds.items() if params[k] is None})
    if not args.quiet:
        model.set_params(**{f"{p}verbose": 1 for p in network_prefixes(model)})
    model.fit(recording)
    save_model(
        model,
        model_path,
        metadata={
            "format": MODEL_FORMAT,
            "topics": config["topics"],
            "seed": args.seed,
        },
        overwrite=args.force,
    )
    print(f"model: {model_path}")
    return 0


def _load_bundle(path) -> dict:
    """``{"model", "topics"}`` of a model file that ``fit`` wrote (no pickle)."""
    from ._model import PoseModel
    from .persistence import load_model, read_metadata

    path = Path(path)
    if not path.is_file():
        raise CommandError(f"no such model file: {path}")
    model = load_model(path)  # refuses pickles and untrusted classes
    user = read_metadata(path)["user"]
    topics = user.get("topics")
    if topics is not None and not (
        isinstance(topics, dict)
        and all(isinstance(v, str) for v in [*topics, *topics.values()])
    ):
        raise ReaderError(
            f"{path}: metadata.json: user.topics must map topic names to topic "
            f"names (text), got {str(topics)[:80]!r}"
        )
    if user.get("format") != MODEL_FORMAT or not isinstance(model, PoseModel):
        raise CommandError(f"{path} is not a seq2seq-pose model file")
    return {"model": model, "topics": topics}


def _predict(args) -> int:
    from ._atomic import atomic_write
    from .io import write_tum

    out = _output(args.out, args.force)
    bundle = _load_bundle(args.model)
    poses = bundle["model"].predict(_read(args.bag, bundle.get("topics")))
    if args.format == "tum":
        write_tum(out, poses["stamp"], poses[["x", "y", "yaw"]], overwrite=args.force)
    else:
        with atomic_write(out, "w", overwrite=args.force, newline="") as fh:
            poses.to_csv(fh, index=False)
    print(f"poses: {out} ({len(poses)} rows)")
    return 0


def _read_poses(path) -> pd.DataFrame:
    from .io import read_tum

    path = Path(path)
    if not path.is_file():
        raise CommandError(f"no such poses file: {path}")
    if path.suffix == ".csv":
        frame = pd.read_csv(path)
        missing = {"stamp", "x", "y", "yaw"} - set(frame.columns)
        if missing:
            raise ReaderError(f"{path}: missing column(s) {sorted(missing)}")
        return frame
    return read_tum(path)


def _evaluate(args) -> int:
    from . import metrics
    from .experiment import format_table, poses_at

    poses = _read_poses(args.poses)
    stamps = poses["stamp"].to_numpy()
    xyyaw = poses[["x", "y", "yaw"]].to_numpy()
    if args.relations:
        from .io import read_relations

        result = metrics.relation_error(
            stamps, xyyaw, read_relations(args.relations), missing="skip"
        )
        rows = [{"metric": k, "value": v} for k, v in result.summary().items()]
    else:
        truth = poses_at(stamps, _read_poses(args.ground_truth))
        true_xy, xy = truth[["x", "y"]].to_numpy(), xyyaw[:, :2]
        rows = [
            {"metric": "x RMSE (m)", "value": metrics.rmse(true_xy[:, 0], xy[:, 0])},
            {"metric": "y RMSE (m)", "value": metrics.rmse(true_xy[:, 1], xy[:, 1])},
            {
                "metric": "ATE (m)",
                "value": metrics.ate(true_xy, xy, align=args.align).rmse,
            },
            {
                "metric": "yaw RMSE (deg)",
                "value": np.degrees(
                    metrics.yaw_rmse(truth["yaw"].to_numpy(), xyyaw[:, 2])
                ),
            },
        ]
    print(format_table(pd.DataFrame(rows), digits=4))
    return 0


COMMANDS = {"demo": _demo, "fit": _fit, "predict": _predict, "evaluate": _evaluate}


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    # Spinning OpenMP threads slow torch down many times on small shared CPUs
    # (a robot's computer); only effective before torch is first imported.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    args = _build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except (Seq2SeqPoseError, OSError, ValueError, TypeError) as exc:
        if args.debug:
            raise
        print(f"seq2seq-pose: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # Ctrl-C: no output was written (writers are atomic), exit 128 + SIGINT
        print("seq2seq-pose: interrupted; nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
