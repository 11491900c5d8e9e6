"""The faithful networks' open settings on a real recording, inside its training span.

``make_model(preset="thesis")`` on MIT CSAIL's first 60 % (the training span
of the held-out protocol, ``benchmarks/run.py --only localization``), cut
again 60 / 40: fitted on the first part, scored on the second (the Freiburg
relation error over the benchmark relations inside it, and the ATE against
the dense target, from the known first pose). No scan of the test span (the
last 40 % of the recording) is read.

Each row changes one open setting back to its value before this release
(see the method page's Reproduction section); ``all earlier`` changes all of
them; the raw odometry is the reference.

Run::

    python benchmarks/bench_thesis_preset.py             # ~3 min on 2 cores
    python benchmarks/bench_thesis_preset.py --variants defaults --epochs 1
"""

from __future__ import annotations

import argparse
import time
import warnings

import _preamble  # noqa: F401  (first: before numpy and torch)
from _localization import _ate, _blind, _odometry, _relations

from seq2seq_pose import make_model
from seq2seq_pose.datasets import load_mit_csail, split_recording

EARLIER_ORIENTATION = {
    "orientation__weigh__weights": {},
    "orientation__model__estimator__lr": 1e-3,
}
EARLIER_POSITION = {
    "position__model__estimator__lr": 1e-3,
    "position__model__estimator__embedding_init": "random",
}


def eq36_order(features):
    """The translator's features in eq. 3.6's order: lasers, x, y, the rest."""
    xy = [f for f in features if f.endswith((".x", ".y"))]
    return [*(f for f in features if "range_" in f), *xy] + [
        f for f in features if "range_" not in f and f not in xy
    ]


def variants(model):
    order = {
        "position__select__features": eq36_order(
            model.position.named_steps["select"].features
        )
    }
    return {
        "defaults": {},
        "orientation: earlier (unweighted beams, lr 1e-3)": EARLIER_ORIENTATION,
        "position: lr 1e-3": {"position__model__estimator__lr": 1e-3},
        "position: random embeddings": {
            "position__model__estimator__embedding_init": "random"
        },
        "position: eq. 3.6 order": order,
        "all earlier": EARLIER_ORIENTATION | EARLIER_POSITION | order,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--variants", nargs="+", default=None, help="rows to run (default: all)"
    )
    parser.add_argument(
        "--epochs", type=int, default=None, help="both networks (default: theirs)"
    )
    args = parser.parse_args(argv)
    data = load_mit_csail()
    span, _ = split_recording(data.recording, 0.6, reference="scan")
    fit, val = split_recording(span, 0.6, reference="scan")
    truth = val["ground_truth"]
    print(
        f"MIT CSAIL training span: fit on {len(fit['scan'])} scans, validation on "
        f"{len(val['scan'])}"
    )
    print(
        f"{'settings':<50}{'rel. (m)':>9}{'rot. (deg)':>11}{'ATE (m)':>9}{'fit s':>7}"
    )
    odometry = _odometry(val)
    rel = _relations(odometry, data.relations)
    print(
        f"{'raw odometry':<50}{rel['rel_trans_m']:9.3f}{rel['rel_rot_deg']:11.1f}"
        f"{_ate(odometry, truth)['ate_m']:9.1f}{'':>7}"
    )
    table = variants(make_model(fit, preset="thesis"))
    for name in args.variants or table:
        model = make_model(fit, preset="thesis", random_state=0).set_params(
            **table[name]
        )
        if args.epochs:
            model.set_params(
                orientation__model__estimator__max_epochs=args.epochs,
                position__model__estimator__max_epochs=args.epochs,
            )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            start = time.perf_counter()
            model.fit(fit)
            seconds = time.perf_counter() - start
            poses = model.predict(_blind(val))
        rel = _relations(poses, data.relations)
        print(
            f"{name:<50}{rel['rel_trans_m']:9.3f}{rel['rel_rot_deg']:11.1f}"
            f"{_ate(poses, truth)['ate_m']:9.1f}{seconds:7.0f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
