"""How the orientation pipeline's open settings were chosen (the beam weight, lr).

This script fits the thesis orientation pipeline
(:func:`~seq2seq_pose.pipelines.make_orientation_pipeline`: LSTM 11-5-1 and a
linear dense over 7-step windows, 50 epochs) on a simulated training run with
the settings given, and prints the wrapped yaw RMSE (degrees) of the raw and
the median-filtered predictions on the training run and on validation runs
that are neither the demo's training nor its test run
(``make_monarch_run(600, "test", random_state=S)`` for each ``--val-seeds``
S; the demo tests on ``seed + 1``), against the target (wheel odometry of the
encoders, as in the thesis). It also prints the share of each validation run's
rows that have a training pose within 0.25 m and 15 degrees, and the error on
those rows and on the others. ``--test`` also scores the demo's test run: use
it only for the setting already chosen.

Run::

    python benchmarks/bench_orientation.py                       # the default
    python benchmarks/bench_orientation.py --beam-weight 1 --lr 1e-3   # before
    python benchmarks/bench_orientation.py --features yaw        # yaw alone
"""

from __future__ import annotations

import argparse
import time
import warnings

import _preamble  # noqa: F401  (first: before numpy and torch)
import numpy as np
import torch
from _data import add_validation_arguments, simulated_run
from scipy.spatial import cKDTree

from seq2seq_pose import DataWarning
from seq2seq_pose.metrics import yaw_error
from seq2seq_pose.pipelines import (
    ORIENTATION_LR,
    ORIENTATION_SCAN_WEIGHT,
    make_orientation_pipeline,
    predict_stages,
)

FEATURES = {
    "thesis": "thesis",
    "yaw": ["odom.yaw"],
    "odometry": ["odom.x", "odom.y", "odom.yaw", "odom.vx", "odom.vy", "stamp"],
}


frame = simulated_run


def covered(train: np.ndarray, run: np.ndarray, radius=0.25, degrees=15.0):
    """Rows of ``run`` with a ``train`` pose within ``radius`` and ``degrees``."""
    tree = cKDTree(train[:, :2])
    out = np.zeros(len(run), dtype=bool)
    for i, near in enumerate(tree.query_ball_point(run[:, :2], radius)):
        if near:
            turn = yaw_error(train[near, 2], np.full(len(near), run[i, 2]))
            out[i] = bool((np.abs(turn) < np.deg2rad(degrees)).any())
    return out


def rms(errors: np.ndarray) -> float:
    return float(np.sqrt(np.mean(errors**2))) if errors.size else float("nan")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-s", type=float, default=600.0)
    parser.add_argument("--val-s", type=float, default=600.0)
    parser.add_argument("--epochs", type=int, default=50)
    parser.add_argument("--lr", type=float, default=ORIENTATION_LR)
    parser.add_argument(
        "--beam-weight",
        type=float,
        default=ORIENTATION_SCAN_WEIGHT,
        help="weight of every laser beam after the scaler (1: none)",
    )
    parser.add_argument("--features", choices=sorted(FEATURES), default="thesis")
    add_validation_arguments(parser)
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    warnings.simplefilter("ignore", DataWarning)
    X, y = frame(args.train_s, "train", args.seed)
    runs = {"training": (X, y)}
    runs |= {f"validation {s}": frame(args.val_s, "test", s) for s in args.val_seeds}
    if args.test:
        runs["test (demo)"] = frame(args.val_s, "test", args.seed + 1)
    pipe = make_orientation_pipeline(
        select__features=FEATURES[args.features],
        model__estimator__max_epochs=args.epochs,
        model__estimator__lr=args.lr,
        model__estimator__random_state=args.seed,
    )
    if args.beam_weight == 1:
        pipe.set_params(weigh="passthrough")
    else:
        pipe.set_params(weigh__weights={"*.range_*": args.beam_weight})
    start = time.perf_counter()
    pipe.fit(X, np.rad2deg(y[:, 2]))
    seconds = time.perf_counter() - start
    print(
        f"train {args.train_s:g} s ({len(X)} rows), {args.epochs} epochs, lr "
        f"{args.lr:g}, beams x {args.beam_weight:g}, features {args.features}: "
        f"fit {seconds:.1f} s ({torch.get_num_threads()} thread(s))"
    )
    print(
        f"{'run':<16}{'raw':>7}{'median':>8}{'covered':>9}"
        f"{'raw, covered':>14}{'raw, not':>10}   (wrapped RMSE, degrees)"
    )
    for name, (X_run, y_run) in runs.items():
        stages = predict_stages(pipe, X_run)
        target = np.rad2deg(y_run[:, 2])
        error = {
            stage: yaw_error(target, stages[stage], degrees=True)
            for stage in ("raw", "median")
        }
        near = covered(y, y_run)
        print(
            f"{name:<16}{rms(error['raw']):7.2f}{rms(error['median']):8.2f}"
            f"{100 * near.mean():8.1f}%{rms(error['raw'][near]):14.2f}"
            f"{rms(error['raw'][~near]):10.2f}"
        )
    print("(the thesis-level target: <= 10 degrees after the median filter)")


if __name__ == "__main__":
    main()
