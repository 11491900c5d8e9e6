"""The architectures of thesis §5.2, measured on a validation run.

Trains the joint pose network (:func:`~seq2seq_pose.pipelines.make_pose_pipeline`:
one seq2seq decodes x, y and yaw words, learning the correction to the
odometry through :class:`~seq2seq_pose.OdometryRelative`) in each variant --
the thesis encoder (one step per token) and the learned front end
(``front_end_stride``), LSTM or GRU cells, a bidirectional encoder, Luong or
Bahdanau attention -- on the thesis room's training run, and scores each on a
*validation* run: the ``"random"`` trajectory with its own seed, neither the
benchmark's training nor its test run. This is where the harness's joint
configuration (``peers.JOINT``) was chosen; the test run is never used here.

It prints, per variant: the encoder steps per sentence, the training time,
the time per epoch, and x, y (m) and yaw (deg) RMSE after the filters against
the training target (wheel odometry from the encoders, as in the thesis) and
against the true pose.

Run::

    python benchmarks/bench_architectures.py --quick     # 150 s / 60 s runs
    python benchmarks/bench_architectures.py             # 600 s / 300 s runs
"""

from __future__ import annotations

import argparse
import time
import warnings

import _preamble  # noqa: F401  (first: before numpy and torch)
import numpy as np

from seq2seq_pose import DataWarning, OdometryRelative, PoseModel, metrics
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.metrics import poses_at
from seq2seq_pose.pipelines import make_pose_pipeline

VARIANTS = {
    "thesis encoder (196 steps)": {},
    "front end, stride 4": {"front_end_stride": 4},
    "front end, stride 8": {"front_end_stride": 8},
    "front end 8, GRU": {"front_end_stride": 8, "cell": "gru"},
    "front end 8, bidirectional": {"front_end_stride": 8, "bidirectional": True},
    "front end 8, Luong attention": {"front_end_stride": 8, "attention": "luong"},
    "front end 8, Bahdanau attention": {
        "front_end_stride": 8,
        "attention": "bahdanau",
    },
}


def joint_model(variant: dict, epochs: int, seed: int) -> OdometryRelative:
    params = {f"model__estimator__{k}": v for k, v in variant.items()}
    return make_pose_pipeline(
        relative=True,
        model__estimator__max_epochs=epochs,
        model__estimator__random_state=seed,
        **params,
    )


def degrees_pose(frame) -> np.ndarray:
    return np.column_stack([frame["x"], frame["y"], np.degrees(frame["yaw"])])


def errors(truth: np.ndarray, pose: np.ndarray) -> str:
    x = metrics.rmse(truth[:, 0], pose[:, 0])
    y = metrics.rmse(truth[:, 1], pose[:, 1])
    yaw = metrics.yaw_rmse(truth[:, 2], pose[:, 2], degrees=True)
    return f"{x:6.3f} {y:6.3f} {yaw:6.2f}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="150 s / 60 s runs")
    parser.add_argument(
        "--durations",
        nargs=2,
        type=float,
        metavar=("TRAIN", "VALIDATION"),
        help="seconds of the two runs (overrides --quick)",
    )
    parser.add_argument("--epochs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS)
    )
    args = parser.parse_args(argv)
    train_s, val_s = args.durations or ((150.0, 60.0) if args.quick else (600.0, 300.0))
    warnings.simplefilter("ignore", DataWarning)
    train = make_monarch_run(train_s, "train", random_state=args.seed)
    val = make_monarch_run(val_s, "random", random_state=args.seed + 7)
    sync = PoseModel()
    X_train, y_train = sync.synchronize(train)
    X_val, y_val = sync.synchronize(val)
    references = {
        "target": degrees_pose(y_val),
        "true pose": degrees_pose(
            poses_at(X_val["stamp"].to_numpy(), val["ground_truth"])
        ),
    }
    print(
        f"train {train_s:g} s ({len(X_train)} rows), validation {val_s:g} s "
        f"({len(X_val)} rows), {args.epochs} epochs; RMSE after the filters: "
        "x (m), y (m), yaw (deg)"
    )
    print(
        f"{'variant':34s} {'steps':>5s} {'fit s':>6s} {'s/ep':>5s}  "
        f"{'vs target':^20s}  {'vs true pose':^20s}"
    )
    for name in args.variants:
        model = joint_model(VARIANTS[name], args.epochs, args.seed)
        start = time.perf_counter()
        model.fit(X_train, degrees_pose(y_train))
        fit_s = time.perf_counter() - start
        translator = model.estimator_.named_steps["model"].estimator_
        steps = translator.net_.module_.encoder_steps(translator.n_features_in_)
        pose = model.predict(X_val)
        scores = "  ".join(errors(ref, pose) for ref in references.values())
        print(
            f"{name:34s} {steps:5d} {fit_s:6.1f} {fit_s / args.epochs:5.2f}  {scores}",
            flush=True,
        )


if __name__ == "__main__":
    main()
