"""Latency of StreamingPoseEstimator.push, per reference message (online use).

Two causal models (``SyncTopics(method="previous")``, filters at
``causal=True``), fitted with one epoch on a short ``make_monarch_run``
(training quality does not change the cost of a prediction):

- ``tiny``: the test-suite networks (seq2seq hidden 8, embedding 4);
- ``thesis``: the thesis defaults (LSTM 11-5-1, seq2seq of
  :class:`~seq2seq_pose.Seq2SeqPositionTranslator`'s defaults).

A second simulated run is replayed message by message (all input topics
merged by stamp). The figures are the wall time of the ``push`` calls that
return a pose (one per ``scan2`` message, 10 Hz: the budget is 100 ms), p50
and p99 in milliseconds, after a warm-up of the first 20 rows; the other
pushes (storing a message) are reported too. Each model runs with torch's
default thread count and with ``torch.set_num_threads(1)``: one row at a
time gives threads nothing to share, and on a busy machine they contend.
The offline ``PoseModel.predict`` of the same run, per row, is the reference.

Run::

    python benchmarks/bench_streaming.py
    python benchmarks/bench_streaming.py --fit-duration 20 --duration 60
"""

from __future__ import annotations

import argparse
import time
import warnings

import _preamble  # noqa: F401  (first: before numpy and torch)
import numpy as np
import torch

from seq2seq_pose import (
    DataWarning,
    PoseModel,
    StreamingPoseEstimator,
    SyncTopics,
)
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.pipelines import (
    make_orientation_pipeline,
    make_position_pipeline,
)

# The laser geometry a laser frame keeps in ``attrs`` (docs/data.md), sent
# with every scan message as a ROS LaserScan carries it.
LASER_GEOMETRY = ("angle_min", "angle_increment", "range_min", "range_max")
WARMUP = 20  # rows left out of the figures (first calls allocate)

MODELS = {
    "tiny": {
        "orientation": {},
        "position": {
            "model__estimator__hidden_size": 8,
            "model__estimator__embedding_dim": 4,
        },
    },
    "thesis": {"orientation": {}, "position": {}},
}


def causal_model(name: str) -> PoseModel:
    params = MODELS[name]
    common = {"model__estimator__max_epochs": 1, "model__causal": True}
    return PoseModel(
        sync=SyncTopics(method="previous"),
        orientation=make_orientation_pipeline(**common, **params["orientation"]),
        position=make_position_pipeline(**common, **params["position"]),
        ground_truth="ground_truth",
    )


def messages(model: PoseModel, recording) -> list:
    """``(topic, stamp, fields)`` of the input topics merged by stamp."""
    out = []
    reference = model.sync_.reference
    for topic in model.inputs_:
        frame = recording[topic]
        geometry = {k: frame.attrs[k] for k in LASER_GEOMETRY if k in frame.attrs}
        fields = [c for c in frame.columns if c != "stamp"]
        values = frame[fields].to_numpy()
        for stamp, row in zip(frame["stamp"].to_numpy(), values, strict=True):
            message = {**dict(zip(fields, row.tolist())), **geometry}
            out.append((stamp, topic == reference, topic, message))
    out.sort(key=lambda m: (m[0], m[1]))
    return [(topic, stamp, fields) for stamp, _, topic, fields in out]


def replay(estimator, msgs) -> tuple[np.ndarray, np.ndarray]:
    """Milliseconds of the pushes returning a pose, and of the others."""
    estimator.reset()
    pose_ms, store_ms = [], []
    for topic, stamp, fields in msgs:
        start = time.perf_counter()
        pose = estimator.push(topic, stamp, fields)
        elapsed = (time.perf_counter() - start) * 1e3
        (store_ms if pose is None else pose_ms).append(elapsed)
    return np.asarray(pose_ms[WARMUP:]), np.asarray(store_ms)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fit-duration", type=float, default=20.0)
    parser.add_argument("--duration", type=float, default=30.0)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore", DataWarning)  # tokenizer clipping per row
    fit_run = make_monarch_run(args.fit_duration, "train", random_state=0)
    test_run = make_monarch_run(args.duration, "test", random_state=1)
    default_threads = torch.get_num_threads()
    print(
        f"fit on {args.fit_duration:g} s, stream {args.duration:g} s "
        f"(torch {torch.__version__}, default threads {default_threads})"
    )
    header = (
        f"{'model':<7} {'threads':>7} {'rows':>5} {'p50 ms':>8} {'p99 ms':>8} "
        f"{'max ms':>8} {'store us':>9} {'offline ms/row':>15} {'history':>8}"
    )
    print(header)
    for name in MODELS:
        model = causal_model(name).fit(fit_run)
        msgs = messages(model, test_run)
        for threads in (default_threads, 1):
            torch.set_num_threads(threads)
            start = time.perf_counter()
            offline = model.predict(test_run)
            per_row = (time.perf_counter() - start) * 1e3 / len(offline)
            estimator = StreamingPoseEstimator(model)
            pose_ms, store_ms = replay(estimator, msgs)
            print(
                f"{name:<7} {threads:>7} {len(pose_ms):>5} "
                f"{np.percentile(pose_ms, 50):>8.2f} "
                f"{np.percentile(pose_ms, 99):>8.2f} {pose_ms.max():>8.2f} "
                f"{np.median(store_ms) * 1e3:>9.1f} {per_row:>15.3f} "
                f"{estimator.history_min_:>8}"
            )
    torch.set_num_threads(default_threads)


if __name__ == "__main__":
    main()
