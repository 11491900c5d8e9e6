"""Accuracy and speed of the two thesis networks on simulated thesis-size runs.

On two ``make_monarch_run`` recordings (``--duration`` s each, default 600 s as
in the thesis: ~6000 rows synchronized on ``scan2``; ``"train"`` and
``"test"`` trajectories, different seeds), both pipelines are fitted with
the thesis defaults on the ground truth, and the script prints

- yaw RMSE in degrees, plain (as the thesis would compute it) and wrap-aware,
  raw and after the median filter (window 15);
- x and y RMSE in metres, raw, after the median filter (25) and after the
  slope filter (65, 0.1 m) -- the thesis reports x 0.317 m, y 0.283 m after
  both, on its real recordings;
- the training time of each network (thesis: 1 h and 2.5 h, on its machine);
- the skorch training loop against a bare torch loop (forward, backward,
  step) over the same batches of the same dataset -- target <= 1.3x;
- greedy decoding throughput in rows/s -- target >= 5000 rows/s on 2 cores;
  the encoder forward alone (fused ``nn.LSTM``) is printed as the bound.

``--curve`` also records the position test RMSE after every epoch (a skorch
callback decodes the test run), which is how the default ``max_epochs`` of
:class:`~seq2seq_pose.Seq2SeqPositionTranslator` was chosen.

Timings share the machine's cores with whatever else runs. The script sets
``OMP_WAIT_POLICY=PASSIVE`` (unless set): with the default policy, 2 torch
threads on 2 cores that other processes also use spin-wait for each other and
epochs take 10-100x longer. ``--threads 1`` gives the steadiest figures.

Run::

    python benchmarks/bench_estimators.py --quick
    python benchmarks/bench_estimators.py                # 600 s runs, minutes
    python benchmarks/bench_estimators.py --curve --position-epochs 20
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import _preamble  # noqa: F401  (first: before numpy and torch)
import numpy as np
import torch
from sklearn.base import clone
from skorch.callbacks import Callback

from seq2seq_pose import (
    DataWarning,
    LSTMOrientationRegressor,
    Seq2SeqPositionTranslator,
    SyncTopics,
)
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.metrics import rmse, yaw_rmse
from seq2seq_pose.nn import (
    RowDataset,
    SequenceCrossEntropy,
    collate_batch,
    window_index,
)
from seq2seq_pose.pipelines import (
    make_orientation_pipeline,
    make_position_pipeline,
    orientation_target,
    position_target,
)
from seq2seq_pose.preprocessing import END_ID, N_SPECIAL, START_ID


def frames(duration: float, seed: int):
    sync = SyncTopics()
    train = sync.fit_transform(make_monarch_run(duration, "train", random_state=seed))
    test = sync.fit_transform(make_monarch_run(duration, "test", random_state=seed + 1))
    return train, test


class DecodeEachEpoch(Callback):
    """Greedy-decode fixed token rows after every epoch into the history."""

    def __init__(self, tokens: np.ndarray, n_steps: int = 2, chunk: int = 256):
        self.tokens = tokens
        self.n_steps = n_steps
        self.chunk = chunk

    def on_epoch_end(self, net, **kwargs):
        module = net.module_
        module.train(False)
        tokens = torch.as_tensor(self.tokens)
        with torch.inference_mode():
            ids = [
                module.greedy_decode(
                    tokens[i : i + self.chunk].to(net.device),
                    self.n_steps,
                    START_ID,
                    banned=torch.arange(N_SPECIAL),
                ).cpu()
                for i in range(0, len(tokens), self.chunk)
            ]
        module.train(True)
        net.history.record("test_ids", torch.cat(ids).numpy())


def fit_timed(pipe, X, y):
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)  # tokenizer clips, as the thesis
        pipe.fit(X, y)
    return time.perf_counter() - start


def stages(pipe, X):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return pipe[-1].predict_stages(pipe[:-1].transform(X))


def orientation(train, test, epochs, seed):
    params = {"model__estimator__random_state": seed}
    if epochs:
        params["model__estimator__max_epochs"] = epochs
    pipe = make_orientation_pipeline(**params)
    seconds = fit_timed(pipe, train, orientation_target(train))
    net = pipe[-1].estimator_
    truth = orientation_target(test)
    out = stages(pipe, test)
    print(f"\n== orientation (LSTM {net.hidden_sizes}, {len(net.history_)} epochs)")
    print(
        f"training: {seconds:.1f} s wall, {sum(net.history_[:, 'dur']):.1f} s in "
        f"epochs (thesis: ~1 h)"
    )
    print(f"{'yaw RMSE (deg)':<22}{'plain':>9}{'wrapped':>9}")
    for name in ("raw", "median"):
        plain = float(np.sqrt(np.mean((out[name] - truth) ** 2)))
        wrapped = yaw_rmse(truth, out[name], degrees=True)
        print(f"{name:<22}{plain:9.2f}{wrapped:9.2f}")
    return pipe


def position(train, test, epochs, seed, curve, front_end_stride=None):
    params = {
        "model__estimator__random_state": seed,
        "model__estimator__front_end_stride": front_end_stride,
    }
    if epochs:
        params["model__estimator__max_epochs"] = epochs
    pipe = make_position_pipeline(**params)
    test_tokens = None
    if curve:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataWarning)
            test_tokens = pipe[:-1].fit(train).transform(test).to_numpy(copy=True)
        pipe.set_params(model__estimator__callbacks=[DecodeEachEpoch(test_tokens)])
    seconds = fit_timed(pipe, train, position_target(train))
    net = pipe[-1].estimator_
    truth = position_target(test)
    out = stages(pipe, test)
    print(
        f"\n== position (Seq2Seq emb {net.embedding_dim}, LSTM {net.hidden_size}, "
        f"{len(net.history_)} epochs, {net.n_target_words_ - N_SPECIAL} target words "
        "(thesis: 371))"
    )
    print(
        f"training: {seconds:.1f} s wall, {sum(net.history_[:, 'dur']):.1f} s in "
        f"epochs, {len(train) * len(net.history_) / seconds:.0f} rows/s "
        "(thesis: ~2.5 h)"
    )
    print(f"{'x, y RMSE (m)':<22}{'x':>9}{'y':>9}")
    for name, label in (
        ("raw", "raw"),
        ("median", "median 25"),
        ("filtered", "median + slope"),
    ):
        ex, ey = rmse(truth, out[name])
        print(f"{label:<22}{ex:9.3f}{ey:9.3f}")
    print(f"{'thesis (both filters)':<22}{0.317:9.3f}{0.283:9.3f}")
    if curve:
        print(
            f"\n{'epoch':>5}{'train_loss':>12}{'raw x':>8}{'raw y':>8}"
            f"{'filt x':>8}{'filt y':>8}"
        )
        for i, row in enumerate(net.history_, 1):
            xy = net.target_tokenizer_.inverse_transform(row["test_ids"])
            raw = rmse(truth, xy)
            filt = rmse(truth, pipe[-1].filter(xy))
            print(
                f"{i:5d}{row['train_loss']:12.4f}{raw[0]:8.3f}{raw[1]:8.3f}"
                f"{filt[0]:8.3f}{filt[1]:8.3f}"
            )
    return pipe


def bare_torch_loop(module, dataset, criterion, batch_size, epochs, lr, seed):
    """A bare torch training loop over ``dataset``, the same batches as skorch."""
    loader = torch.utils.data.DataLoader(
        dataset,
        batch_size=batch_size,
        shuffle=True,
        collate_fn=collate_batch,
        generator=torch.Generator().manual_seed(seed),
    )
    optimizer = torch.optim.Adam(module.parameters(), lr=lr)
    module.train()
    for _ in range(epochs):
        for Xb, yb in loader:
            optimizer.zero_grad()
            out = module(**Xb) if isinstance(Xb, dict) else module(Xb)
            criterion(out, yb).backward()
            optimizer.step()


def interleaved_best(repeat, **runs):
    """Best wall time of each callable, calls interleaved (load hits all alike)."""
    best = dict.fromkeys(runs, np.inf)
    for _ in range(repeat):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def overhead(orient, pos, train, seed, epochs, n_rows, repeat=3):
    print(
        f"\n== skorch loop vs bare torch loop (same dataset, batches, optimizer; "
        f"best of {repeat}, interleaved)"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        Xo = orient[:-1].transform(train).to_numpy(np.float32, copy=True)
        Xp = pos[:-1].transform(train).to_numpy(copy=True)[:n_rows]
    yo = orientation_target(train)
    yp = position_target(train)[:n_rows]
    rows = []

    # orientation: the estimator's whole fit against a loop on its dataset
    est = LSTMOrientationRegressor(max_epochs=epochs, random_state=seed).fit(Xo, yo)
    scaled = ((yo - est.y_mean_) / est.y_scale_)[:, None].astype(np.float32)
    data = RowDataset(
        torch.from_numpy(Xo),
        torch.from_numpy(scaled),
        torch.from_numpy(window_index(len(Xo), est.window)),
    )
    best = interleaved_best(
        repeat,
        skorch=lambda: clone(est).fit(Xo, yo),
        torch=lambda: bare_torch_loop(
            type(est.net_.module_)(Xo.shape[1], est.hidden_sizes),
            data,
            torch.nn.MSELoss(),
            est.batch_size,
            epochs,
            est.lr,
            seed,
        ),
    )
    rows.append(("orientation", len(Xo), epochs, best))

    # position
    est = Seq2SeqPositionTranslator(max_epochs=1, random_state=seed).fit(Xp, yp)
    ids = est.target_tokenizer_.transform(yp)
    n = len(ids)
    data = RowDataset(
        {
            "tokens": torch.from_numpy(Xp.astype(np.int64)),
            "decoder_input": torch.from_numpy(
                np.hstack([np.full((n, 1), START_ID), ids])
            ),
        },
        torch.from_numpy(np.hstack([ids, np.full((n, 1), END_ID)])),
    )
    best = interleaved_best(
        repeat,
        skorch=lambda: clone(est).fit(Xp, yp),
        torch=lambda: bare_torch_loop(
            type(est.net_.module_)(est.n_input_words_, est.n_target_words_),
            data,
            SequenceCrossEntropy(),
            est.batch_size,
            1,
            est.lr,
            seed,
        ),
    )
    rows.append(("position", n, 1, best))

    print(
        f"{'network':<13}{'rows':>6}{'epochs':>7}{'skorch s':>10}{'torch s':>9}"
        f"{'ratio':>7}"
    )
    for name, n_rows_, ep, best in rows:
        print(
            f"{name:<13}{n_rows_:6d}{ep:7d}{best['skorch']:10.2f}"
            f"{best['torch']:9.2f}{best['skorch'] / best['torch']:7.2f}"
        )
    print(
        "(skorch s: the estimator's whole fit -- checks, tensors, net building "
        "included; target <= 1.3)"
    )


def throughput(pos, test, repeat=3):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        tokens = pos[:-1].transform(test)
    est = pos[-1].estimator_
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        est.predict(tokens)
        best = min(best, time.perf_counter() - start)
    module = est.net_.module_.eval()
    t = torch.tensor(tokens.to_numpy()[:256], dtype=torch.long)
    enc = np.inf
    with torch.inference_mode():
        for _ in range(repeat):
            start = time.perf_counter()
            module.encoder(module.encoder_input(t))
            enc = min(enc, time.perf_counter() - start)
    print("\n== greedy decoding (best of 3)")
    print(
        f"predict: {len(tokens) / best:.0f} rows/s over {len(tokens)} rows of "
        f"{tokens.shape[1]} tokens (target >= 5000 rows/s on 2 cores)"
    )
    steps = module.encoder_steps(t.shape[1])
    print(
        f"encoder forward alone (fused nn.LSTM, {steps} steps, 256 rows): "
        f"{256 / enc:.0f} rows/s"
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="60 s runs and few epochs (a smoke run, ~1 min)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="seconds of each simulated run (default 600)",
    )
    parser.add_argument("--orientation-epochs", type=int, default=None)
    parser.add_argument("--position-epochs", type=int, default=None)
    parser.add_argument(
        "--curve", action="store_true", help="position test RMSE after every epoch"
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="torch threads (default: torch's choice)",
    )
    parser.add_argument(
        "--front-end-stride",
        type=int,
        default=None,
        help="the position network's learned front end (tokens per encoder step)",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    duration = args.duration or (60.0 if args.quick else 600.0)
    o_epochs = args.orientation_epochs or (5 if args.quick else None)
    p_epochs = args.position_epochs or (2 if args.quick else None)
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} thread(s), "
        f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}; "
        f"runs of {duration:g} s"
    )
    start = time.perf_counter()
    train, test = frames(duration, args.seed)
    print(
        f"data: {len(train)} train rows, {len(test)} test rows "
        f"({time.perf_counter() - start:.1f} s)"
    )
    orient = orientation(train, test, o_epochs, args.seed)
    pos = position(train, test, p_epochs, args.seed, args.curve, args.front_end_stride)
    throughput(pos, test)
    overhead(
        orient,
        pos,
        train,
        args.seed,
        epochs=1 if args.quick else 2,
        n_rows=min(len(train), 500),
    )


if __name__ == "__main__":
    main()
