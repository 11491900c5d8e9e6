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
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from ._atomic import atomic_write, write_text
from ._version import __version__
from .exceptions import ConfigError, ReaderError, Seq2SeqPoseError

MODEL_FORMAT = "seq2seq_pose.PoseModel"
PRESETS = ("best", "thesis")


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
        "--fast",
        action="store_true",
        help="short runs, few epochs: checks that the pipeline runs, not the "
        "thesis figures",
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

    info = sub.add_parser(
        "info", help="list what a recording holds (topics, counts, rates, lasers)"
    )
    info.add_argument("path", help="bag, ROS 2 bag folder, CARMEN log, CSV folder")
    info.add_argument("--json", help="also write the description as JSON here")

    fit = sub.add_parser("fit", help="fit the pose model on a recording")
    fit.add_argument("--bag", required=True, help="recording (bag, CSV, CARMEN)")
    fit.add_argument(
        "--ground-truth",
        help="the training targets: a corrected CARMEN log of the same run "
        "(matched to the scans by ranges), a TUM file, a CSV of poses "
        "(stamp, x, y, yaw), another bag (BAG or BAG:TOPIC) or a topic of the "
        "recording (PoseStamped, Odometry); "
        "default: the recording's ground_truth or encoders topic",
    )
    _window_options(fit, "train")
    fit.add_argument(
        "--preset",
        choices=PRESETS,
        default="best",
        help="model configured from the recording when no --config is given: "
        "'best' (fast, scan matching based) or 'thesis' (the thesis networks, "
        "slow); default best",
    )
    fit.add_argument("--config", help="TOML configuration (see docs)")
    fit.add_argument(
        "--model",
        required=True,
        help="output model file (a zip of the safe format, see "
        "seq2seq_pose.save_model)",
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
    predict.add_argument("--model", required=True, help="a file save_model wrote")
    predict.add_argument("--bag", required=True, help="recording (bag, CSV, CARMEN)")
    _window_options(predict, "start")
    predict.add_argument("--out", required=True, help="poses file")
    predict.add_argument(
        "--format",
        choices=("csv", "tum", "kitti"),
        default="csv",
        help="csv: stamp, x, y, yaw (m, rad); tum: timestamp tx ty tz qx qy qz "
        "qw; kitti: 12 numbers of the 3x4 pose matrix a line, no stamps",
    )
    predict.add_argument(
        "--ground-truth",
        help="poses (as for fit: TUM, CSV, corrected CARMEN log, bag or topic) "
        "whose pose at the first predicted scan starts a model that integrates "
        "motion (preset best); only that pose is read",
    )
    predict.add_argument(
        "--start-pose",
        nargs=3,
        type=float,
        metavar=("X", "Y", "YAW"),
        help="pose (m, m, rad) of the first scan, in the frame of the training "
        "targets, for a model that integrates motion (preset best); default: the "
        "recording's ground_truth topic if it has one, else the odometry",
    )
    predict.add_argument("--quiet", action="store_true", help="no progress bar")
    predict.add_argument(
        "--force", action="store_true", help="replace an existing output"
    )

    evaluate = sub.add_parser("evaluate", help="score poses against ground truth")
    evaluate.add_argument("--poses", required=True, help="poses (csv or tum)")
    evaluate.add_argument(
        "--ground-truth",
        help="reference poses: TUM, CSV, or a corrected CARMEN log (with --bag)",
    )
    evaluate.add_argument("--relations", help="Freiburg benchmark .relations file")
    evaluate.add_argument(
        "--tolerance",
        type=float,
        default=1e-3,
        help="largest gap (s) between a relation stamp and the pose used for it "
        "(default 0.001)",
    )
    evaluate.add_argument(
        "--missing",
        choices=("skip", "error"),
        default="skip",
        help="a relation whose stamps have no pose: left out and counted "
        "(default), or an error",
    )
    evaluate.add_argument(
        "--baseline",
        choices=("odometry",),
        help="also score the recording's raw wheel odometry (needs --bag)",
    )
    evaluate.add_argument("--bag", help="the recording, for --baseline odometry")
    evaluate.add_argument("--align", action="store_true", help="SE(2)-align before ATE")
    evaluate.add_argument("--plot", help="write an aligned trajectory plot (.png)")
    evaluate.add_argument("--json", help="write the result as JSON")
    # Parsed by seq2seq_pose.ros (see main), with ROS's _param:= and remappings.
    sub.add_parser("ros", help="run the ROS 1 node of a model", add_help=False)
    return parser


def _window_options(parser, kind: str) -> None:
    """``--train-fraction`` (fit) or ``--start-fraction`` (predict), and
    ``--start`` / ``--end`` (seconds from the start of the recording)."""
    if kind == "train":
        parser.add_argument(
            "--train-fraction",
            type=float,
            help="fit on the first F (0 < F < 1) of the recording's time span",
        )
    else:
        parser.add_argument(
            "--start-fraction",
            type=float,
            help="predict from F (0 < F < 1) of the recording's time span to its end",
        )
    parser.add_argument(
        "--start", type=float, help="window start, s from the recording's first scan"
    )
    parser.add_argument(
        "--end", type=float, help="window end, s from the recording's first scan"
    )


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
    from .experiment import run_experiment
    from .report import constant_warnings, format_table, smoke_test_note, write_report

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
    for line in [smoke_test_note(result), *constant_warnings(result)]:
        if line:
            print(line)
    print(format_table(result.table))
    print(
        "timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.timings.items())
    )
    report = write_report(result, out, overwrite=args.force)
    print(f"report: {report} (figures for scripts: {report.parent / 'results.json'})")
    return 0


def _read(path, topics: dict | None = None) -> dict:
    """Read any recording; ``topics`` maps model topic names to file topics."""
    from .io import read_recording
    from .io._frames import topic_key

    recording = read_recording(path)
    if not topics:
        return recording
    renamed = {}
    for name, source in topics.items():
        key = topic_key(source)
        if key not in recording:
            raise ConfigError(
                f"config: [topics] {name} = {source!r}: {path} has no such topic "
                f"(topics present: {sorted(recording)})"
            )
        renamed[name] = recording[key]
    return renamed


# ------------------------------------------------------------------ time windows
def _lasers(recording: dict) -> list[str]:
    from ._validation import is_laser_frame

    return [k for k, f in recording.items() if is_laser_frame(f)]


def _scan_span(recording: dict, path) -> tuple[float, float]:
    lasers = _lasers(recording) or [k for k in recording if k != "ground_truth"]
    if not lasers:
        raise CommandError(f"{path}: the recording has no laser topic")
    stamps = [recording[k]["stamp"] for k in lasers]
    return min(float(t.iloc[0]) for t in stamps), max(float(t.iloc[-1]) for t in stamps)


def _check_window_args(args) -> None:
    """Bad window options, before any file is read."""
    fraction_name = (
        "--train-fraction" if hasattr(args, "train_fraction") else ("--start-fraction")
    )
    fraction = getattr(args, "train_fraction", getattr(args, "start_fraction", None))
    if fraction is not None:
        if args.start is not None or args.end is not None:
            raise CommandError(f"give {fraction_name} or --start/--end, not both")
        if not 0.0 < fraction < 1.0:
            raise CommandError(
                f"{fraction_name} {fraction:g}: must be strictly between 0 and 1"
            )
    for name in ("start", "end"):
        value = getattr(args, name)
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise CommandError(f"--{name} {value:g}: must be a number of seconds >= 0")
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise CommandError(
            f"--end {args.end:g} must be after --start {args.start:g} (seconds)"
        )


def _window(recording: dict, args, path) -> tuple[dict, tuple[float, float] | None]:
    """The recording cut to the window of the options (lasers exactly, the
    other topics with a 1 s margin for synchronization), and the window."""
    fraction = getattr(args, "train_fraction", getattr(args, "start_fraction", None))
    if fraction is None and args.start is None and args.end is None:
        return recording, None
    t0, t1 = _scan_span(recording, path)
    if fraction is not None:
        cut = t0 + fraction * (t1 - t0)
        lo, hi = (t0, cut) if hasattr(args, "train_fraction") else (cut, t1)
    else:
        lo = t0 + (args.start or 0.0)
        hi = t1 if args.end is None else t0 + args.end
    lasers = set(_lasers(recording))
    out = {}
    for key, frame in recording.items():
        margin = 0.0 if key in lasers else 1.0
        stamps = frame["stamp"].to_numpy()
        keep = (stamps >= lo - margin) & (stamps <= hi + margin)
        part = frame.loc[keep].reset_index(drop=True)
        part.attrs = dict(frame.attrs)
        out[key] = part
    empty = [k for k in lasers if len(out[k]) == 0]
    if empty:
        raise CommandError(
            f"{path}: the window {lo - t0:.1f} s to {hi - t0:.1f} s (from the first "
            f"scan; the recording spans {t1 - t0:.1f} s) holds no scan of {empty}"
        )
    return out, (lo, hi)


# ------------------------------------------------------------------ ground truth
def _pose_file_kind(path: Path) -> str:
    name = path.name.lower()
    if name.endswith((".csv", ".csv.gz")):
        return "csv"
    if name.endswith((".tum", ".txt")):
        return "tum"
    if name.endswith((".log", ".clf", ".log.gz", ".clf.gz", ".gz")):
        return "carmen"
    if name.endswith((".bag", ".mcap", ".db3")) or path.is_dir():
        return "bag"
    return "tum"


def _read_pose_csv(path: Path) -> pd.DataFrame:
    from .io import pose_frame_of

    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeError) as exc:
        raise ReaderError(f"{path}: not a CSV of poses ({exc})") from None
    frame = frame.rename(columns=lambda c: str(c).strip().lstrip("#").strip())
    if "stamp" not in frame.columns:
        for alias in ("timestamp", "time", "t", "%time"):
            if alias in frame.columns:
                frame = frame.rename(columns={alias: "stamp"})
                break
    try:
        return pose_frame_of(frame, str(path))
    except Seq2SeqPoseError as exc:
        raise ReaderError(
            f"{exc} (a pose CSV has columns stamp, x, y and yaw (rad) or qx, qy, qz, "
            "qw)"
        ) from None


def _read_poses(path, what: str = "poses") -> pd.DataFrame:
    """``stamp, x, y, yaw`` of a CSV or TUM file."""
    from .io import read_tum

    path = Path(path)
    if not path.is_file():
        raise CommandError(f"{path}: no such {what} file")
    kind = _pose_file_kind(path)
    if kind == "csv":
        return _read_pose_csv(path)
    if kind == "tum":
        frame = read_tum(path)
        return frame
    raise CommandError(
        f"{path}: {what} must be a CSV (stamp, x, y, yaw) or a TUM file; KITTI files "
        "have no stamps"
    )


def _load_ground_truth(spec: str, recording: dict | None, bag) -> tuple:
    """``(poses, note, topic)``: the ground truth that ``spec`` names, a note on
    how it was built, and the recording topic it came from (or None)."""
    from .io import pose_frame_of

    path = Path(spec)
    if path.exists():
        kind = _pose_file_kind(path)
        if kind == "carmen":
            if recording is None:
                raise CommandError(
                    f"{path}: a corrected CARMEN log needs the recording to match "
                    "its scans: give --bag"
                )
            from .datasets._freiburg import anchors_from_corrected
            from .io import anchor_odometry

            lasers = _lasers(recording)
            scan = "scan" if "scan" in lasers else (lasers[0] if lasers else None)
            odom = "odom" if "odom" in recording else None
            if scan is None or odom is None:
                raise CommandError(
                    f"{path}: a corrected log anchors the recording's odometry on "
                    f"its scans, but {bag} has topics {sorted(recording)} (needs a "
                    "laser and 'odom')"
                )
            anchors, match = anchors_from_corrected(recording[scan], path)
            truth = anchor_odometry(
                anchors, recording[odom], stamps=recording[scan]["stamp"]
            )
            note = (
                f"{match.n_matched} of {match.n_corrected} corrected poses of "
                f"{path.name} matched a scan (by ranges); ground truth anchored on "
                f"them at {len(truth)} scan stamps"
            )
            return truth, note, None
        if kind == "bag":
            return _ground_truth_of_bag(path, None)
        truth = _read_poses(path, "ground-truth")
        return truth, f"{len(truth)} ground-truth poses from {path.name}", None
    head, sep, topic = spec.rpartition(":")
    if sep and head and Path(head).exists() and _pose_file_kind(Path(head)) == "bag":
        return _ground_truth_of_bag(Path(head), topic)
    if recording is not None:
        from .io._frames import topic_key

        key = topic_key(spec)
        if key in recording:
            truth = pose_frame_of(recording[key], f"topic {spec!r}")
            return truth, f"{len(truth)} ground-truth poses from topic {spec}", key
        where = f"and {bag} has no topic {key!r} (topics: {sorted(recording)})"
    else:
        where = "(a topic name needs --bag)"
    raise CommandError(f"--ground-truth {spec}: no such file, {where}")


def _ground_truth_of_bag(path: Path, topic: str | None) -> tuple:
    """The poses of one topic of another bag (``BAG:TOPIC``, or its only pose
    topic: ``ground_truth`` first, then a single ``PoseStamped`` / ``Odometry``)."""
    from ._validation import is_laser_frame
    from .io import pose_frame_of, read_recording
    from .io._frames import topic_key

    other = read_recording(path)
    if topic:
        key = topic_key(topic)
        if key not in other:
            raise CommandError(f"{path}: no topic {topic!r} (topics: {sorted(other)})")
    else:
        poses = [
            k
            for k, f in other.items()
            if not is_laser_frame(f) and {"x", "y"} <= set(f.columns)
        ]
        if "ground_truth" in poses:
            poses = ["ground_truth"]
        if len(poses) != 1:
            raise CommandError(
                f"{path}: name the ground-truth topic, e.g. --ground-truth "
                f"{path}:/TOPIC (pose topics: {sorted(poses) or 'none'})"
            )
        key = poses[0]
    truth = pose_frame_of(other[key], f"{path}:{key}")
    return truth, f"{len(truth)} ground-truth poses from {path.name}:{key}", None


def _attach_ground_truth(recording: dict, spec: str, bag) -> str:
    """Load ``spec`` as the recording's ``ground_truth`` topic (checked to
    overlap its scans); the topic it came from is no input any more. Returns
    the note on how it was built."""
    truth, note, topic = _load_ground_truth(spec, recording, bag)
    if topic is not None and topic != "odom":
        recording.pop(topic)
    _check_overlap(truth, recording, spec, bag)
    recording["ground_truth"] = truth
    return note


def _check_overlap(truth: pd.DataFrame, recording: dict, spec, bag) -> None:
    t0, t1 = _scan_span(recording, bag)
    stamps = truth["stamp"].to_numpy()
    inside = int(np.sum((stamps >= t0) & (stamps <= t1)))
    if inside == 0 and not (stamps[0] <= t0 and stamps[-1] >= t1):
        raise CommandError(
            f"{spec}: its {len(stamps)} poses span {stamps[0]:.3f} s to "
            f"{stamps[-1]:.3f} s and overlap no scan of {bag} ({t0:.3f} s to "
            f"{t1:.3f} s): another clock or another run?"
        )


# ------------------------------------------------------------------ fit
def _model_from_config(config: dict):
    from ._model import PoseModel
    from .odometry._kinematics import MecanumOdometry
    from .pipelines import (
        make_orientation_pipeline,
        make_pose_pipeline,
        make_position_pipeline,
    )
    from .preprocessing._sync import SyncTopics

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


def _tune_networks(model, quiet: bool, seed: int | None) -> None:
    """Progress bars of the networks and the seed, whatever the model's layout."""
    params = model.get_params(deep=True)
    update = {}
    if not quiet:
        update.update({k: 1 for k in params if k.endswith("model__estimator__verbose")})
    if seed is not None:  # what the config leaves unseeded
        update.update(
            {
                k: seed
                for k, v in params.items()
                if k.endswith("random_state") and v is None
            }
        )
    if update:
        model.set_params(**update)


def _make_model(recording, preset: str, ground_truth: str, seed):
    import seq2seq_pose

    make_model = getattr(seq2seq_pose, "make_model", None)
    if make_model is None:  # pragma: no cover - until make_model lands
        raise CommandError(
            "this version has no seq2seq_pose.make_model: give a --config"
        )
    return make_model(
        recording, preset=preset, ground_truth=ground_truth, random_state=seed
    )


def _training_check(model, recording, truth) -> str | None:
    """Fit figures on the training data (and the constant-prediction warning)."""
    from . import metrics
    from ._warnings import warn_if_constant
    from .experiment import poses_at

    if truth is None:
        return None
    poses = model.predict(recording)
    ref = poses_at(poses["stamp"].to_numpy(), truth)
    warn_if_constant(poses, ref, what="the training data")
    xy = metrics.rmse(ref[["x", "y"]].to_numpy(), poses[["x", "y"]].to_numpy())
    yaw = np.degrees(metrics.yaw_rmse(ref["yaw"].to_numpy(), poses["yaw"].to_numpy()))
    return (
        f"training fit: x RMSE {float(np.atleast_1d(xy)[0]):.3f} m, y RMSE "
        f"{float(np.atleast_1d(xy)[-1]):.3f} m, yaw RMSE {float(yaw):.2f} deg on "
        f"{len(poses)} poses"
    )


def _fit(args) -> int:
    import time

    from .config import load_config
    from .persistence import save_model

    _check_window_args(args)
    config = load_config(args.config) if args.config else None
    model_path = _output(args.model, args.force)
    recording = _read(args.bag, config["topics"] if config else None)
    notes = []
    source = None
    if args.ground_truth:
        notes.append(_attach_ground_truth(recording, args.ground_truth, args.bag))
        target = "ground_truth"
    elif config is not None:
        target = config["ground_truth"]["source"]
    elif "ground_truth" in recording:
        target = "ground_truth"
    elif "encoders" in recording:
        target = "encoders"
    else:
        raise CommandError(
            f"{args.bag}: no ground truth (no ground_truth or encoders topic; topics: "
            f"{sorted(recording)}): give --ground-truth (a corrected CARMEN log, a "
            "TUM file, a pose CSV or a topic name)"
        )
    if target == "ground_truth" and "ground_truth" in recording:
        source = recording["ground_truth"] = _pose_frame(recording["ground_truth"])
    recording, window = _window(recording, args, args.bag)
    if source is not None:
        if len(recording["ground_truth"]) == 0:
            raise CommandError(
                f"{args.ground_truth or args.bag}: no ground-truth pose inside the "
                "training window"
            )
        _check_overlap(
            recording["ground_truth"],
            recording,
            args.ground_truth or args.bag,
            args.bag,
        )
    if config is not None:
        model = _model_from_config(config)
        model.set_params(ground_truth=target)
    else:
        model = _make_model(recording, args.preset, target, args.seed)
    _tune_networks(model, args.quiet, args.seed if config is not None else None)
    for note in notes:
        print(note)
    scans = {k: len(recording[k]) for k in _lasers(recording)}
    t0, t1 = _scan_span(recording, args.bag)
    print(
        f"fitting on {', '.join(f'{n} {k} messages' for k, n in scans.items())} "
        f"({t1 - t0:.1f} s of the recording)"
    )
    began = time.perf_counter()
    model.fit(recording)
    print(f"fitted in {time.perf_counter() - began:.1f} s")
    selected = _selected(model)
    if selected is not None:
        print(f"preset {args.preset}: selected {selected}")
    if source is not None:
        line = _training_check(model, recording, recording["ground_truth"])
        if line:
            print(line)
    metadata = {
        "format": MODEL_FORMAT,
        "topics": config["topics"] if config else {},
        "inputs": sorted(k for k in recording if k != "ground_truth"),
        "ground_truth": args.ground_truth or target,
        "preset": None if config else args.preset,
        "window": list(window) if window else None,
        "seed": args.seed,
    }
    save_model(model, model_path, metadata=metadata, overwrite=args.force)
    print(f"model: {model_path}")
    return 0


def _selected(model):
    """What a self-tuning model chose (``selected_`` of it or of its pipelines)."""
    for owner in (model, getattr(model, "pose_", None)):
        selected = getattr(owner, "selected_", None)
        if selected is not None:
            return selected
    return None


def _pose_frame(frame):
    from .io import pose_frame_of

    if "yaw" in frame.columns and {"x", "y"} <= set(frame.columns):
        return frame
    return pose_frame_of(frame, "ground_truth")


# ------------------------------------------------------------------ predict
def _load_bundle(path) -> dict:
    """``{"model", "topics", "inputs"}`` of any model file ``save_model`` wrote."""
    from ._model import PoseModel
    from .persistence import load_model, read_metadata

    path = Path(path)
    if not path.is_file():
        raise CommandError(f"{path}: no such model file")
    model = load_model(path)  # refuses pickles and untrusted classes
    user = read_metadata(path).get("user") or {}
    topics = user.get("topics")
    if topics is not None and not (
        isinstance(topics, dict)
        and all(isinstance(v, str) for v in [*topics, *topics.values()])
    ):
        raise ReaderError(
            f"{path}: metadata.json: user.topics must map topic names to topic "
            f"names (text), got {str(topics)[:80]!r}"
        )
    if not isinstance(model, PoseModel):
        raise CommandError(
            f"{path}: holds a {type(model).__name__}, not a PoseModel; predict needs "
            "a pose model"
        )
    return {"model": model, "topics": topics, "inputs": user.get("inputs")}


def _kitti_rows(poses: pd.DataFrame) -> np.ndarray:
    c, s = np.cos(poses["yaw"].to_numpy()), np.sin(poses["yaw"].to_numpy())
    zero, one = np.zeros(len(poses)), np.ones(len(poses))
    x, y = poses["x"].to_numpy(), poses["y"].to_numpy()
    return np.column_stack([c, -s, zero, x, s, c, zero, y, zero, zero, one, zero])


def _predict(args) -> int:
    from .io import write_tum

    _check_window_args(args)
    out = _output(args.out, args.force)
    bundle = _load_bundle(args.model)
    recording = _read(args.bag, bundle.get("topics"))
    if args.ground_truth and args.start_pose is not None:
        raise CommandError("give --ground-truth or --start-pose, not both")
    if args.ground_truth:
        print(_attach_ground_truth(recording, args.ground_truth, args.bag))
    inputs = bundle.get("inputs")
    if inputs and all(k in recording for k in inputs):
        # The ground truth, when the recording has one, gives a model that
        # integrates motion its start pose (and the map its frame).
        keep = [*inputs, *(["ground_truth"] if "ground_truth" in recording else [])]
        recording = {k: recording[k] for k in keep}
    recording, window = _window(recording, args, args.bag)
    model = bundle["model"]
    if args.start_pose is None:
        poses = model.predict(recording, progress=not args.quiet)
    else:
        from sklearn.utils._param_validation import InvalidParameterError

        try:
            poses = model.predict(
                recording, progress=not args.quiet, start=args.start_pose
            )
        except InvalidParameterError as exc:
            raise CommandError(f"--start-pose: {exc}") from exc
    # --force was checked before the work (_output): replace what is there.
    if args.format == "tum":
        write_tum(out, poses, overwrite=True)
    else:
        with atomic_write(out, "w", overwrite=True, newline="") as fh:
            if args.format == "kitti":
                np.savetxt(fh, _kitti_rows(poses), fmt="%.9f")
            else:
                poses.to_csv(fh, index=False)
    span = (
        f", {poses['stamp'].iloc[-1] - poses['stamp'].iloc[0]:.1f} s"
        if len(poses)
        else ""
    )
    print(f"poses: {out} ({len(poses)} poses{span}, {args.format})")
    return 0


# ------------------------------------------------------------------ evaluate
def _interp_poses(stamps: np.ndarray, frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` (stamp, x, y, yaw) interpolated linearly at ``stamps``."""
    from ._angles import wrap_angle

    t = frame["stamp"].to_numpy()
    yaw = np.unwrap(frame["yaw"].to_numpy())
    return pd.DataFrame(
        {
            "stamp": stamps,
            "x": np.interp(stamps, t, frame["x"].to_numpy()),
            "y": np.interp(stamps, t, frame["y"].to_numpy()),
            "yaw": wrap_angle(np.interp(stamps, t, yaw)),
        }
    )


def _relation_figures(poses, relations, args, label) -> dict:
    import warnings

    from . import metrics
    from .exceptions import DataWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)  # counted in n_skipped
        try:
            err = metrics.relation_error(
                poses,
                relations,
                tolerance=args.tolerance,
                missing="raise" if args.missing == "error" else "skip",
            )
        except ValueError as exc:
            text = str(exc).removeprefix("relation_error: ")
            raise CommandError(
                f"{args.poses} on {args.relations}: {text.split('; pass')[0]}; "
                "raise --tolerance (s) if the poses are not on the scan stamps"
                + ("" if args.missing == "error" else "")
            ) from None
    deg = np.degrees
    return {
        "label": label,
        "count": int(err.count),
        "n_skipped": int(err.n_skipped),
        "translation_mean_m": float(err.trans_mean),
        "translation_std_m": float(err.trans_std),
        "translation_sq_mean_m2": float(err.trans_sq_mean),
        "translation_sq_std_m2": float(err.trans_sq_std),
        "rotation_mean_deg": float(deg(err.rot_mean)),
        "rotation_std_deg": float(deg(err.rot_std)),
        "rotation_sq_mean_deg2": float(deg(deg(err.rot_sq_mean))),
        "rotation_sq_std_deg2": float(deg(deg(err.rot_sq_std))),
    }


def _truth_figures(poses, truth, align: bool, label: str) -> dict:
    """Errors against the ground truth at the poses' stamps (inside its span);
    with ``align``, of the poses SE(2)-aligned on it (x, y and yaw)."""
    from . import metrics

    inside = (poses["stamp"] >= truth["stamp"].iloc[0]) & (
        poses["stamp"] <= truth["stamp"].iloc[-1]
    )
    est = poses.loc[inside].reset_index(drop=True)
    if len(est) == 0:
        raise CommandError("no pose lies within the span of the ground truth")
    ref = _interp_poses(est["stamp"].to_numpy(), truth)
    values = est[["x", "y", "yaw"]].to_numpy()
    if align:
        values = metrics.align_se2(values, ref[["x", "y"]].to_numpy()).aligned
    xy, true_xy = values[:, :2], ref[["x", "y"]].to_numpy()
    ate = metrics.ate(true_xy, xy)
    return {
        "label": label,
        "count": int(len(est)),
        "ate_rmse_m": float(ate.rmse),
        "ate_mean_m": float(ate.mean),
        "x_rmse_m": float(metrics.rmse(true_xy[:, 0], xy[:, 0])),
        "y_rmse_m": float(metrics.rmse(true_xy[:, 1], xy[:, 1])),
        "yaw_rmse_deg": float(
            np.degrees(metrics.yaw_rmse(ref["yaw"].to_numpy(), values[:, 2]))
        ),
        "aligned": bool(align),
    }


def _format_relations(rows: list[dict], total: int, tolerance: float) -> str:
    first = rows[0]
    lines = [
        f"relations scored: {first['count']} of {total} "
        f"({first['n_skipped']} without a pose within {tolerance:g} s of a stamp, "
        "left out)"
    ]
    table = pd.DataFrame(
        {
            "metric": [
                "translational error (m)",
                "rotational error (deg)",
                "squared translational error (m^2)",
                "squared rotational error (deg^2)",
            ],
            **{
                r["label"]: [
                    f"{r['translation_mean_m']:.3f} ± {r['translation_std_m']:.3f}",
                    f"{r['rotation_mean_deg']:.2f} ± {r['rotation_std_deg']:.2f}",
                    f"{r['translation_sq_mean_m2']:.3f} ± "
                    f"{r['translation_sq_std_m2']:.3f}",
                    f"{r['rotation_sq_mean_deg2']:.2f} ± "
                    f"{r['rotation_sq_std_deg2']:.2f}",
                ]
                for r in rows
            },
        }
    )
    from .report import format_table

    lines.append(format_table(table))
    return "\n".join(lines)


def _format_truth(rows: list[dict]) -> str:
    from .report import format_table

    first = rows[0]
    names = [
        ("ATE RMSE (m)", "ate_rmse_m"),
        ("x RMSE (m)", "x_rmse_m"),
        ("y RMSE (m)", "y_rmse_m"),
        ("yaw RMSE (deg)", "yaw_rmse_deg"),
    ]
    table = pd.DataFrame(
        {
            "metric": [n for n, _ in names],
            **{r["label"]: [f"{r[k]:.3f}" for _, k in names] for r in rows},
        }
    )
    how = (
        ", each SE(2)-aligned on it (--align)"
        if first["aligned"]
        else (" (not aligned: poses in another frame need --align)")
    )
    return f"poses compared with the ground truth: {first['count']}{how}\n" + (
        format_table(table)
    )


def _plot(path: Path, est, odom, truth) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .metrics import align_se2

    ref = truth if truth is not None else est
    fig, ax = plt.subplots(figsize=(7, 6))
    title = "trajectories"
    if truth is not None:
        ax.plot(truth["x"], truth["y"], "k-", lw=1.2, label="ground truth")
        title += " (SE(2)-aligned on the ground truth)"
    for frame, label, style in ((est, "estimate", "C0-"), (odom, "odometry", "C1--")):
        if frame is None:
            continue
        xy = frame[["x", "y"]].to_numpy()
        if frame is not ref:
            target = _interp_poses(frame["stamp"].to_numpy(), ref)[["x", "y"]]
            xy = align_se2(xy, target.to_numpy()).aligned
        ax.plot(xy[:, 0], xy[:, 1], style, lw=1.0, label=label)
    if truth is None and odom is not None:
        title += " (odometry SE(2)-aligned on the estimate)"
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    try:
        with atomic_write(path, "wb", overwrite=True) as fh:
            fig.savefig(fh, format="png", dpi=120)
    finally:
        plt.close(fig)


def _evaluate(args) -> int:
    import json

    if not args.ground_truth and not args.relations:
        raise CommandError("give --ground-truth FILE or --relations FILE (or both)")
    if args.baseline and not args.bag:
        raise CommandError("--baseline odometry needs --bag (the recording)")
    if not (np.isfinite(args.tolerance) and args.tolerance >= 0):
        raise CommandError(f"--tolerance {args.tolerance:g}: must be >= 0 seconds")
    for option in ("plot", "json"):
        target = getattr(args, option)
        if target:
            _writable_folder(Path(target).parent)
    poses = _read_poses(args.poses)
    recording = _read(args.bag) if args.bag else None
    odom = None
    if args.baseline:
        from .io import pose_frame_of

        if "odom" not in recording:
            raise CommandError(f"{args.bag}: no odom topic for --baseline odometry")
        raw = pose_frame_of(recording["odom"], "odom")
        inside = (poses["stamp"] >= raw["stamp"].iloc[0]) & (
            poses["stamp"] <= raw["stamp"].iloc[-1]
        )
        if not inside.any():
            raise CommandError(
                f"{args.bag}: its odometry overlaps none of the poses of {args.poses}"
            )
        odom = _interp_poses(poses.loc[inside, "stamp"].to_numpy(), raw)
    result: dict = {"poses": str(args.poses), "n_poses": int(len(poses))}
    text = []
    if args.relations:
        from .io import read_relations

        relations = read_relations(args.relations)
        rows = [_relation_figures(poses, relations, args, "estimate")]
        if odom is not None:
            rows.append(_relation_figures(odom, relations, args, "odometry"))
        text.append(_format_relations(rows, len(relations), args.tolerance))
        result["relations"] = {
            "file": str(args.relations),
            "n_relations": int(len(relations)),
            "tolerance_s": float(args.tolerance),
            **{r["label"]: r for r in rows},
        }
    truth = None
    if args.ground_truth:
        truth, note, _ = _load_ground_truth(args.ground_truth, recording, args.bag)
        rows = [_truth_figures(poses, truth, args.align, "estimate")]
        if odom is not None:
            rows.append(_truth_figures(odom, truth, args.align, "odometry"))
        text.append(note)
        text.append(_format_truth(rows))
        result["ground_truth"] = {
            "file": str(args.ground_truth),
            **{r["label"]: r for r in rows},
        }
    print("\n".join(text))
    if args.plot:
        window = truth
        if truth is not None:
            lo, hi = poses["stamp"].iloc[0], poses["stamp"].iloc[-1]
            window = truth.loc[(truth["stamp"] >= lo) & (truth["stamp"] <= hi)]
            window = window if len(window) > 1 else truth
        _plot(Path(args.plot), poses, odom, window)
        print(f"plot: {args.plot}")
    if args.json:
        write_text(args.json, json.dumps(result, indent=2) + "\n", overwrite=True)
        print(f"json: {args.json}")
    return 0


# ------------------------------------------------------------------ info
def _info(args) -> int:
    import json

    from .io._describe import describe_recording, format_description

    info = describe_recording(args.path)
    print(format_description(info))
    if args.json:
        _writable_folder(Path(args.json).parent)
        write_text(args.json, json.dumps(info, indent=2) + "\n", overwrite=True)
    return 0


COMMANDS = {
    "demo": _demo,
    "info": _info,
    "fit": _fit,
    "predict": _predict,
    "evaluate": _evaluate,
}


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings as one line each, like the errors (no source line of ours)."""
    print(f"seq2seq-pose: warning: {message}", file=sys.stderr)


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    # Spinning OpenMP threads slow torch down many times on small shared CPUs
    # (a robot's computer); only effective before torch is first imported.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["ros"]:  # its own options and ROS's name:=value arguments
        from .ros import main as ros_main

        return ros_main(argv[1:])
    args = _build_parser().parse_args(argv)
    shown, warnings.showwarning = warnings.showwarning, _show_warning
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
    finally:
        warnings.showwarning = shown


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
