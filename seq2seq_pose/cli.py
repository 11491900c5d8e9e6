"""The ``seq2seq-pose`` command: a thin layer over the library.

``demo`` reproduces the thesis experiment; ``fit``, ``predict`` and
``evaluate`` run the method on a user's own recordings (any file that
:func:`seq2seq_pose.io.read_recording` reads). Each subcommand is a parser
function and a command function; the work is done by the library
(:mod:`seq2seq_pose.io`, :mod:`seq2seq_pose.config`,
:mod:`seq2seq_pose.metrics`, :mod:`seq2seq_pose.plotting`). Errors are one
line on stderr and a non-zero exit status; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from . import PRESETS, __version__
from .exceptions import Seq2SeqPoseError

MODEL_FORMAT = "seq2seq_pose.PoseModel"
GROUND_TRUTH_HELP = (
    "the training targets: a corrected CARMEN log of the same run (matched to "
    "the scans by ranges), a TUM file, a CSV of poses (stamp, x, y, yaw), another "
    "bag (BAG or BAG:TOPIC) or a topic of the recording (PoseStamped, Odometry); "
    "default: the recording's ground_truth or encoders topic"
)


class CommandError(Seq2SeqPoseError):
    """A command-line usage problem (bad path, unreadable model)."""


# ------------------------------------------------------------------ parser
def _demo_parser(sub) -> None:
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
    _quiet_force(demo, "no progress bars")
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
    demo.set_defaults(command_function=_demo)


def _info_parser(sub) -> None:
    info = sub.add_parser(
        "info", help="list what a recording holds (topics, counts, rates, lasers)"
    )
    info.add_argument("path", help="bag, ROS 2 bag folder, CARMEN log, CSV folder")
    info.add_argument("--json", help="also write the description as JSON here")
    info.add_argument("--force", action="store_true", help="replace an existing --json")
    info.set_defaults(command_function=_info)


def _fit_parser(sub) -> None:
    fit = sub.add_parser("fit", help="fit the pose model on a recording")
    fit.add_argument("--bag", required=True, help="recording (bag, CSV, CARMEN)")
    fit.add_argument("--ground-truth", help=GROUND_TRUTH_HELP)
    _window_options(fit, "train")
    fit.add_argument(
        "--preset",
        choices=PRESETS,
        default=PRESETS[0],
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
    fit.add_argument(
        "--seed",
        type=int,
        default=0,
        help="random_state of every network the config leaves unseeded "
        "(default 0: the same command gives the same model)",
    )
    _quiet_force(fit, "no progress bars")
    fit.set_defaults(command_function=_fit)


def _predict_parser(sub) -> None:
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
    _quiet_force(predict, "no progress bar")
    predict.set_defaults(command_function=_predict)


def _evaluate_parser(sub) -> None:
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
    evaluate.add_argument(
        "--force", action="store_true", help="replace an existing --json file"
    )
    evaluate.set_defaults(command_function=_evaluate)


# One parser function per subcommand, in the order of ``--help``.
SUBCOMMANDS = [
    _demo_parser,
    _info_parser,
    _fit_parser,
    _predict_parser,
    _evaluate_parser,
]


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
    for add in SUBCOMMANDS:
        add(sub)
    # Parsed by seq2seq_pose.ros (see main), with ROS's _param:= and remappings.
    sub.add_parser("ros", help="run the ROS 1 node of a model", add_help=False)
    return parser


def _quiet_force(parser, quiet: str) -> None:
    parser.add_argument("--quiet", action="store_true", help=quiet)
    parser.add_argument(
        "--force", action="store_true", help="replace an existing output"
    )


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


# ------------------------------------------------------------------ checks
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
    from .io import check_output

    try:
        path = check_output(path, overwrite=force)
    except FileExistsError:
        raise CommandError(f"{path} exists already; --force replaces it") from None
    except IsADirectoryError:
        raise CommandError(f"{path} is a directory, not a file") from None
    _writable_folder(path.parent)
    return path


def _check_window_args(args) -> None:
    """Bad window options, before any file is read."""
    name = "--train-fraction" if hasattr(args, "train_fraction") else "--start-fraction"
    fraction = _fraction(args)
    if fraction is not None:
        if args.start is not None or args.end is not None:
            raise CommandError(f"give {name} or --start/--end, not both")
        if not 0.0 < fraction < 1.0:
            raise CommandError(f"{name} {fraction:g}: must be strictly between 0 and 1")
    for option in ("start", "end"):
        value = getattr(args, option)
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise CommandError(
                f"--{option} {value:g}: must be a number of seconds >= 0"
            )
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise CommandError(
            f"--end {args.end:g} must be after --start {args.start:g} (seconds)"
        )


def _fraction(args):
    return getattr(args, "train_fraction", getattr(args, "start_fraction", None))


def _window(recording: dict, args, path):
    from .io import time_window

    return time_window(
        recording,
        fraction=_fraction(args),
        head=hasattr(args, "train_fraction"),
        start=args.start,
        end=args.end,
        path=path,
    )


def _read(path, topics: dict | None = None) -> dict:
    """Any recording; ``topics`` maps model topic names to file topics."""
    from .io import read_recording, select_topics

    return select_topics(read_recording(path), topics, path)


# ------------------------------------------------------------------ demo, info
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


def _info(args) -> int:
    from .io import describe_recording, format_description, write_json

    if args.json:  # before the work: not an existing file without --force
        _output(args.json, args.force)
    info = describe_recording(args.path)
    print(format_description(info))
    if args.json:
        with _published(args.json):
            write_json(args.json, info, overwrite=args.force)
    return 0


@contextlib.contextmanager
def _published(path):
    """Around a write without ``--force``: a file that appeared at ``path``
    while the command ran is kept, and the command fails in one line."""
    try:
        yield
    except (FileExistsError, IsADirectoryError):
        raise CommandError(
            f"{path} appeared while this ran and was left as it is; nothing "
            "written (--force replaces it)"
        ) from None


# ------------------------------------------------------------------ fit
def _fit(args) -> int:
    from .config import load_config
    from .io import attach_ground_truth, check_overlap, scan_span
    from .persistence import save_model
    from .report import horizon_lines, training_fit_line

    _check_window_args(args)
    config = load_config(args.config) if args.config else None
    model_path = _output(args.model, args.force)
    recording = _read(args.bag, config["topics"] if config else None)
    notes = []
    if args.ground_truth:
        notes.append(attach_ground_truth(recording, args.ground_truth, args.bag))
    target = _training_target(recording, args, config)
    source = target == "ground_truth" and "ground_truth" in recording
    if source:
        recording["ground_truth"] = _as_poses(recording["ground_truth"])
    recording, window = _window(recording, args, args.bag)
    if source:
        if len(recording["ground_truth"]) == 0:
            raise CommandError(
                f"{args.ground_truth or args.bag}: no ground-truth pose inside the "
                "training window"
            )
        spec = args.ground_truth or args.bag
        check_overlap(recording["ground_truth"], recording, spec, args.bag)
    model = _configured_model(recording, args, config, target)
    for note in notes:
        print(note)
    scans = _scan_counts(recording)
    t0, t1 = scan_span(recording, args.bag)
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
    for line in horizon_lines(getattr(model, "pose_", None)):
        print(line)
    if source:
        print(training_fit_line(model, recording))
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


def _training_target(recording: dict, args, config) -> str:
    if args.ground_truth:
        return "ground_truth"
    if config is not None:
        return config["ground_truth"]["source"]
    for topic in ("ground_truth", "encoders"):
        if topic in recording:
            return topic
    if args.preset == "best":
        # No ground truth: the untrained localization (make_model says so).
        return None
    raise CommandError(
        f"{args.bag}: no ground truth for preset {args.preset!r} (no ground_truth "
        f"or encoders topic; topics: "
        f"{sorted(recording)}): give --ground-truth (a corrected CARMEN log, a "
        "TUM file, a pose CSV or a topic name)"
    )


def _as_poses(frame):
    from .recording import topic_poses

    if "yaw" in frame.columns and {"x", "y"} <= set(frame.columns):
        return frame
    return topic_poses(frame, "ground_truth")


def _configured_model(recording: dict, args, config, target: str):
    """The preset's model, or the configuration's with the seed of ``--seed``
    where it leaves one unset; progress bars unless ``--quiet``."""
    from .base import set_random_state

    if config is None:
        from . import make_model

        model = make_model(
            recording, preset=args.preset, ground_truth=target, random_state=args.seed
        )
    else:
        from .config import model_from_config

        model = model_from_config(config).set_params(ground_truth=target)
        set_random_state(model, args.seed)
    if not args.quiet:
        params = model.get_params(deep=True)
        verbose = {k: 1 for k in params if k.endswith("model__estimator__verbose")}
        if verbose:
            model.set_params(**verbose)
    return model


def _scan_counts(recording: dict) -> dict:
    from .recording import is_laser_frame

    return {k: len(f) for k, f in recording.items() if is_laser_frame(f)}


def _selected(model):
    """What a self-tuning model chose (``selected_`` of it or of its pipelines)."""
    for owner in (model, getattr(model, "pose_", None)):
        selected = getattr(owner, "selected_", None)
        if selected is not None:
            return selected
    return None


# ------------------------------------------------------------------ predict
def _predict(args) -> int:
    from .io import attach_ground_truth, write_poses
    from .persistence import load_model_bundle
    from .report import unmatched_note

    _check_window_args(args)
    out = _output(args.out, args.force)
    bundle = load_model_bundle(args.model)
    recording = _read(args.bag, bundle.get("topics"))
    if args.ground_truth and args.start_pose is not None:
        raise CommandError("give --ground-truth or --start-pose, not both")
    if args.ground_truth:
        print(attach_ground_truth(recording, args.ground_truth, args.bag))
    inputs = bundle.get("inputs")
    if inputs and all(k in recording for k in inputs):
        # The ground truth, when the recording has one, gives a model that
        # integrates motion its start pose (and the map its frame).
        keep = [*inputs, *(["ground_truth"] if "ground_truth" in recording else [])]
        recording = {k: recording[k] for k in keep}
    recording, _ = _window(recording, args, args.bag)
    poses = _predicted(bundle["model"], recording, args)
    # Without --force the file is published exclusively: one that appeared
    # while this ran (another program, a second predict) is kept, exit 1.
    with _published(out):
        write_poses(out, poses, args.format, overwrite=args.force)
    print(unmatched_note(recording, poses, bundle.get("inputs")), end="")
    span = (
        f", {poses['stamp'].iloc[-1] - poses['stamp'].iloc[0]:.1f} s"
        if len(poses)
        else ""
    )
    print(f"poses: {out} ({len(poses)} poses{span}, {args.format})")
    return 0


def _predicted(model, recording: dict, args):
    if args.start_pose is None:
        return model.predict(recording, progress=not args.quiet)
    from sklearn.utils._param_validation import InvalidParameterError

    try:
        return model.predict(recording, progress=not args.quiet, start=args.start_pose)
    except InvalidParameterError as exc:
        raise CommandError(f"--start-pose: {exc}") from exc


# ------------------------------------------------------------------ evaluate
def _evaluate(args) -> int:
    from .io import load_ground_truth, odometry_at, read_poses

    _check_evaluate_args(args)
    poses = read_poses(args.poses)
    recording = _read(args.bag) if args.bag else None
    odom = None
    if args.baseline:
        odom = odometry_at(recording, poses, args.bag, args.poses)
    result: dict = {"poses": str(args.poses), "n_poses": int(len(poses))}
    text = []
    if args.relations:
        text.append(_relations_part(poses, odom, args, result))
    truth = None
    if args.ground_truth:
        truth, note, _ = load_ground_truth(args.ground_truth, recording, args.bag)
        text += [note, _truth_part(poses, odom, truth, args, result)]
    print("\n".join(text))
    if args.plot:
        _plot(poses, odom, truth, args, result)
        print(f"plot: {args.plot}")
    if args.json:
        from .io import write_json

        with _published(args.json):
            write_json(args.json, result, overwrite=args.force)
        print(f"json: {args.json}")
    return 0


def _check_evaluate_args(args) -> None:
    if not args.ground_truth and not args.relations:
        raise CommandError("give --ground-truth FILE or --relations FILE (or both)")
    if args.baseline and not args.bag:
        raise CommandError("--baseline odometry needs --bag (the recording)")
    if not (np.isfinite(args.tolerance) and args.tolerance >= 0):
        raise CommandError(f"--tolerance {args.tolerance:g}: must be >= 0 seconds")
    for option in ("plot", "json"):
        target = getattr(args, option)
        if target and option == "json":  # not an existing file without --force
            _output(target, args.force)
        elif target:
            _writable_folder(Path(target).parent)


def _relations_part(poses, odom, args, result: dict) -> str:
    from .io import read_relations
    from .report import format_relation_figures

    relations = read_relations(args.relations)
    rows = [_relation_row(poses, relations, args, "estimate")]
    if odom is not None:
        rows.append(_relation_row(odom, relations, args, "odometry"))
    result["relations"] = {
        "file": str(args.relations),
        "n_relations": int(len(relations)),
        "tolerance_s": float(args.tolerance),
        **{r["label"]: r for r in rows},
    }
    return format_relation_figures(rows, len(relations), args.tolerance)


def _relation_row(poses, relations, args, label: str) -> dict:
    from .metrics import relation_figures

    missing = "raise" if args.missing == "error" else "skip"
    try:
        # the poses nearest to each stamp within --tolerance, as the
        # benchmark's tools take them: no interpolation between poses
        return relation_figures(
            poses,
            relations,
            tolerance=args.tolerance,
            missing=missing,
            interpolate=False,
            label=label,
        )
    except ValueError as exc:
        text = str(exc).removeprefix("relation_error: ")
        raise CommandError(
            f"{args.poses} on {args.relations}: {_first_part(text)}; "
            "raise --tolerance (s) if the poses are not on the scan stamps"
        ) from None


def _first_part(text: str) -> str:
    """A relation_error message without its advice to Python callers."""
    return text.split("; pass")[0].split("; none is left")[0]


def _truth_part(poses, odom, truth, args, result: dict) -> str:
    from .metrics import truth_figures
    from .report import format_truth_figures

    try:
        rows = [truth_figures(poses, truth, align=args.align, label="estimate")]
        if odom is not None:
            rows.append(truth_figures(odom, truth, align=args.align, label="odometry"))
    except ValueError as exc:  # no pose inside the ground truth's span
        raise CommandError(str(exc)) from None
    result["ground_truth"] = {
        "file": str(args.ground_truth),
        **{r["label"]: r for r in rows},
    }
    return format_truth_figures(rows)


def _plot(poses, odom, truth, args, result: dict) -> None:
    from .plotting import plot_trajectories, save_figure
    from .report import headline

    if truth is not None:  # the ground truth over the span of the poses
        lo, hi = poses["stamp"].iloc[0], poses["stamp"].iloc[-1]
        window = truth.loc[(truth["stamp"] >= lo) & (truth["stamp"] <= hi)]
        truth = window if len(window) > 1 else truth
    title = f"{Path(args.poses).name}: {headline(result)}"
    save_figure(plot_trajectories(poses, odom, truth, title=title), Path(args.plot))


# ------------------------------------------------------------------ main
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
        return args.command_function(args)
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
