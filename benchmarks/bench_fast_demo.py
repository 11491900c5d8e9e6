"""How the thesis position pipeline's open settings were chosen (demo and --fast).

The fast demo has under a minute on 2 cores; the thesis-size demo trains
600 s runs for 20 epochs (``--train-s 600 --val-s 600 --epochs 20``). This
script fits the thesis
position pipeline (:func:`~seq2seq_pose.pipelines.make_position_pipeline`)
on a simulated training run with the settings given (those the thesis leaves
open: run length, epochs, learning rate, the embeddings' initialization, the
order in which the encoder reads the input vector) and prints, on validation
runs that are neither the demo's training nor its test run
(``make_monarch_run(60, "test", random_state=S)`` for each ``--val-seeds``
S; the demo tests on ``seed + 1``), the Pearson r of x and y against the
target (wheel odometry of the encoders, as the thesis) before and after the
thesis filters, and the fit time. ``--test`` also scores the demo's test run:
only for the setting already chosen.

Run::

    python benchmarks/bench_fast_demo.py                        # the demo's setting
    python benchmarks/bench_fast_demo.py --order thesis --embedding-init random \\
        --lr 1e-3 --train-s 150 --epochs 4                      # the thesis's
"""

from __future__ import annotations

import argparse
import time
import warnings

import _preamble  # noqa: F401  (first: before numpy and torch)
import torch
from _data import add_validation_arguments, simulated_run

from seq2seq_pose import DataWarning
from seq2seq_pose.experiment import FAST_DURATIONS, FAST_EPOCHS, pearson_r
from seq2seq_pose.metrics import rmse
from seq2seq_pose.pipelines import (
    POSITION_FEATURES,
    POSITION_SETTINGS,
    make_position_pipeline,
    predict_stages,
)


def frame(duration: float, kind: str, seed: int):
    """Synchronized inputs and the encoder-odometry target ``x, y``."""
    X, y = simulated_run(duration, kind, seed)
    return X, y[:, :2]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-s", type=float, default=FAST_DURATIONS[0])
    parser.add_argument("--val-s", type=float, default=FAST_DURATIONS[1])
    parser.add_argument("--epochs", type=int, default=FAST_EPOCHS["position"])
    parser.add_argument("--lr", type=float, default=POSITION_SETTINGS["lr"])
    parser.add_argument(
        "--embedding-init",
        choices=("random", "numeric"),
        default=POSITION_SETTINGS["embedding_init"],
    )
    parser.add_argument(
        "--order",
        choices=("thesis", "odometry-last"),
        default="odometry-last",
        help="the encoder's reading order of the input vector",
    )
    parser.add_argument("--batch-size", type=int, default=64)
    add_validation_arguments(parser)
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    warnings.simplefilter("ignore", DataWarning)  # the tokenizer clips, as the thesis
    X, y = frame(args.train_s, "train", args.seed)
    runs = {f"validation {s}": frame(args.val_s, "test", s) for s in args.val_seeds}
    if args.test:
        runs["test (demo)"] = frame(args.val_s, "test", args.seed + 1)
    pipe = make_position_pipeline(
        select__features=(
            "thesis" if args.order == "thesis" else list(POSITION_FEATURES)
        ),
        model__estimator__max_epochs=args.epochs,
        model__estimator__lr=args.lr,
        model__estimator__batch_size=args.batch_size,
        model__estimator__embedding_init=args.embedding_init,
        model__estimator__random_state=args.seed,
    )
    start = time.perf_counter()
    pipe.fit(X, y)
    seconds = time.perf_counter() - start
    losses = [
        round(float(row["train_loss"]), 3) for row in pipe[-1].estimator_.history_
    ]
    print(
        f"train {args.train_s:g} s ({len(X)} rows), {args.epochs} epochs, lr "
        f"{args.lr:g}, embedding_init={args.embedding_init}, order={args.order}: "
        f"fit {seconds:.1f} s ({torch.get_num_threads()} thread(s)); train loss "
        f"{losses}"
    )
    print(
        f"{'run':<16}{'raw r x':>9}{'raw r y':>9}{'filt r x':>10}{'filt r y':>10}"
        f"{'filt x m':>10}{'filt y m':>10}{'raw std x':>11}{'raw std y':>11}"
    )
    for name, (X_run, y_run) in runs.items():
        stages = predict_stages(pipe, X_run)
        r = {
            stage: [pearson_r(y_run[:, i], stages[stage][:, i]) for i in range(2)]
            for stage in ("raw", "filtered")
        }
        error = rmse(y_run, stages["filtered"])
        spread = stages["raw"].std(axis=0) / y_run.std(axis=0)
        print(
            f"{name:<16}{r['raw'][0]:9.3f}{r['raw'][1]:9.3f}"
            f"{r['filtered'][0]:10.3f}{r['filtered'][1]:10.3f}"
            f"{error[0]:10.3f}{error[1]:10.3f}{spread[0]:11.2f}{spread[1]:11.2f}"
        )
    print(
        "(r: Pearson r against the target, nan for a constant prediction; filt x/y "
        "m: RMSE after both filters; raw std: the raw output's standard deviation "
        "over the target's)"
    )


if __name__ == "__main__":
    main()
