"""The held-out localization section: recordings in, poses out, through the
public entry point ``seq2seq_pose.make_model``.

Each data set is cut in time (the first 60 % of its scans to fit, the rest to
test, as the Freiburg protocol of the issue); every method is fitted on the
first part, then predicts the second part from a copy whose ``ground_truth``
holds only its first pose (the known start), and is scored there once:

- Intel lab and MIT CSAIL: the Freiburg relation error over the benchmark
  relations inside the test span, beside the dense target itself (the
  metric's floor), the raw odometry and the published full-run figures;
- the simulated thesis room, trained on the **true** pose (what a user with
  motion capture or SLAM-corrected poses has): x, y RMSE and yaw RMSE against
  the true pose of a test run on another path.

Methods: ``make_model(preset="best")`` (the recommended configuration, with
what it selected or fused by time-series CV on the training span) and each
of its candidates forced alone (``pose__candidates=[name]``; the matcher
settings are still chosen on the training span), including scan matching
alone and its GICP variant; two peers with no training: the toolkit's own
pose graph fitted without ground truth (``graph (untrained)``: odometry,
scan matching and loop closures with default noise, no map) and KISS-ICP
(pip ``kiss-icp``; scans as z = 0 clouds, voxel 0.1 m, max range 30 m, no
deskew, the odometry increment written into ``last_delta`` before each
frame as its prediction); on MIT CSAIL also ``make_model(preset="thesis")``,
the faithful networks. Beside the relation error (also per time gap between
the two poses of a relation, ``by_gap``), the ATE against the dense target
(no alignment, from the same start) keeps what the relation error averages
away: one failed registration turns the rest of the run.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from seq2seq_pose import geometry, make_model, metrics
from seq2seq_pose.datasets import (
    load_intel_lab,
    load_mit_csail,
    load_optiodom_square,
    make_monarch_run,
    split_recording,
)
from seq2seq_pose.localization import CANDIDATES

PUBLISHED = {  # Kümmerle et al. 2009, Table 1 (full run, all relations; not rerun)
    "intel": {"scan matching": 0.220, "GMapping": 0.070, "graph mapping": 0.031},
    "mit_csail": {"scan matching": 0.106, "GMapping": 0.049, "graph mapping": 0.004},
}
# Each candidate alone, but the odometry ("raw odometry" is scored directly),
# and the matcher with small_gicp's GICP in place of its point-to-point ICP.
UNTRAINED = "graph (untrained)"
KISS = "KISS-ICP (odometry prediction)"
METHODS = (
    "make_model preset=best",
    *(c for c in CANDIDATES if c != "odometry"),
    "scan matching (GICP)",
    UNTRAINED,
    KISS,
)
# --quick: the recommended model and the peers only.
QUICK_METHODS = ("make_model preset=best", UNTRAINED, KISS)
GAPS = (("<1s", 0.0, 1.0), ("1-10s", 1.0, 10.0), ("10-100s", 10.0, 100.0))
GAPS = (*GAPS, (">=100s", 100.0, np.inf))
# Finer bins for the plot of the error against the gap; every edge of GAPS is
# one of them, so each coarse bin is a union of fine ones.
FINE_GAPS = (0.0, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0)
FINE_GAPS = (*FINE_GAPS, np.inf)


def _blind(recording: dict) -> dict:
    """The test recording with only the first ground-truth pose (the start)."""
    out = {
        k: (v.iloc[:1].copy() if k == "ground_truth" else v.copy())
        for k, v in recording.items()
    }
    for k in out:
        out[k].attrs = dict(recording[k].attrs)
    return out


THESIS = "make_model preset=thesis"


def _model(train: dict, method: str):
    if method == THESIS:  # the faithful networks, absolute poses
        return make_model(train, preset="thesis", random_state=0)
    if method == UNTRAINED:  # no ground truth: default noise, no map
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return make_model(
                {k: v for k, v in train.items() if k != "ground_truth"},
                preset="best",
            )
    model = make_model(train, preset="best")
    if method == "make_model preset=best":
        return model
    if method == "scan matching (GICP)":
        matchers = [
            (n, m.set_params(registration="GICP")) for n, m in model.pose.matchers
        ]
        return model.set_params(
            pose__candidates=["scan matching"], pose__matchers=matchers
        )
    return model.set_params(pose__candidates=[method])


def _kiss_icp(test: dict):
    """KISS-ICP on the test span, the odometry increment as its prediction."""
    import pandas as pd
    from kiss_icp.config import KISSConfig
    from kiss_icp.kiss_icp import KissICP

    from seq2seq_pose import SyncTopics
    from seq2seq_pose.localization import odometry_poses

    frame = SyncTopics(reference="scan", method="linear").fit_transform(
        {t: test[t] for t in ("scan", "odom")}
    )
    attrs = frame.attrs["laser"]["scan"]
    ranges = frame.filter(like="scan.range_").to_numpy(float)
    angles = attrs["angle_min"] + attrs["angle_increment"] * np.arange(ranges.shape[1])
    config = KISSConfig()
    config.data.max_range, config.data.deskew = 30.0, False
    config.mapping.voxel_size = 0.1
    icp = KissICP(config)
    odom = geometry.increments(odometry_poses(frame))
    poses = np.empty((len(frame), 3))
    for k in range(len(frame)):
        ok = np.isfinite(ranges[k]) & (ranges[k] > attrs["range_min"])
        ok &= ranges[k] < min(30.0, attrs["range_max"])
        r = ranges[k][ok]
        cloud = np.column_stack([r * np.cos(angles[ok]), r * np.sin(angles[ok]), 0 * r])
        delta = np.eye(4)
        m = geometry.to_matrix(odom[k])
        delta[:2, :2], delta[:2, 3] = m[:2, :2], m[:2, 2]
        icp.last_delta = delta  # the odometry's prediction of this frame
        icp.register_frame(cloud, np.zeros(len(cloud)))
        pose = icp.last_pose
        poses[k] = [pose[0, 3], pose[1, 3], np.arctan2(pose[1, 0], pose[0, 0])]
    start = test["ground_truth"][["x", "y", "yaw"]].to_numpy()[0]
    poses = geometry.integrate(start, geometry.increments(poses))
    return pd.DataFrame(
        {
            "stamp": frame["stamp"].to_numpy(),
            "x": poses[:, 0],
            "y": poses[:, 1],
            "yaw": poses[:, 2],
        }
    )


def _fit_predict(train: dict, test: dict, method: str) -> tuple:
    if method == KISS:
        start = time.perf_counter()
        poses = _kiss_icp(test)
        predict_s = time.perf_counter() - start
        info = {"fit_s": 0.0, "predict_s": round(predict_s, 2)}
        info["ms_per_scan"] = round(1e3 * predict_s / max(len(poses), 1), 3)
        return poses, {**info, "selected": "n/a (no training)"}
    model = _model(train, method)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = time.perf_counter()
        model.fit(train)
        fit_s = time.perf_counter() - start
        start = time.perf_counter()
        first = test["ground_truth"][["x", "y", "yaw"]].to_numpy()[0]
        if method == UNTRAINED:  # from the known start, like the others
            poses = model.predict(_blind(test), start=first)
        else:
            poses = model.predict(_blind(test))
        predict_s = time.perf_counter() - start
    info = {
        "fit_s": round(fit_s, 2),
        "predict_s": round(predict_s, 2),
        "ms_per_scan": round(1e3 * predict_s / max(len(poses), 1), 3),
        "selected": getattr(model, "selected_", "n/a (no selection)"),
    }
    if method == "make_model preset=best":
        info.update(_online_latency(model, test))
    return poses, info


def stream_latencies(model, test: dict) -> np.ndarray:
    """Seconds of each ``stream.update`` of a fitted ``preset="best"`` model
    over the scans of ``test``, one at a time, from the first true pose (the
    known start, as ``predict`` has it). The caller sets the torch threads.

    The one home of the stream's latency: the harness's online columns and
    ``bench_tracker_stream.py`` both measure here.
    """
    from seq2seq_pose.localization import odometry_poses

    frame = model.sync_.transform({t: test[t] for t in model.inputs_})
    laser = model.inputs_[0]
    ranges = frame.filter(like=f"{laser}.range_").to_numpy()
    odometry = odometry_poses(frame, model.pose_.odometry)
    start = test["ground_truth"][["x", "y", "yaw"]].to_numpy(float)[0]
    stream = model.pose_.stream(start=start)
    seconds = np.empty(len(frame))
    for k in range(len(frame)):
        begin = time.perf_counter()
        stream.update(ranges[k], odometry[k])
        seconds[k] = time.perf_counter() - begin
    return seconds


def _online_latency(model, test: dict) -> dict:
    """p50 / p99 of one ``PoseTracker.stream`` update per test scan (1 thread)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        ms = 1e3 * stream_latencies(model, test)
    finally:
        torch.set_num_threads(threads)
    p50, p99 = np.percentile(ms, [50, 99])
    return {
        "online_p50_ms": round(float(p50), 3),
        "online_p99_ms": round(float(p99), 3),
    }


def _relations(poses, relations) -> dict:
    """Relation error over the relations inside the span of ``poses``, and per
    time gap between their two poses: ``by_gap`` (the bins of :data:`GAPS`)
    and ``by_gap_fine`` (those of :data:`FINE_GAPS`, for the plot).

    Each relation is scored once, in its fine bin; the coarse bins and the
    overall figures pool those errors, so ``by_gap``'s means weighted by ``n``
    are the overall mean by construction. Poses and errors in radians:
    ``degrees=True`` would read the predicted yaw as degrees and turn every
    relative translation.
    """
    t0, t1 = poses["stamp"].iloc[0], poses["stamp"].iloc[-1]
    inside = relations[
        (relations["t1"] >= t0)
        & (relations["t2"] >= t0)
        & (relations["t1"] <= t1)
        & (relations["t2"] <= t1)
    ]
    gap = (inside["t2"] - inside["t1"]).abs()
    fine = []  # (lo, hi, gaps, trans, rot) of each non-empty fine bin
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for lo, hi in zip(FINE_GAPS[:-1], FINE_GAPS[1:]):
            keep = (gap >= lo) & (gap < hi)
            if keep.any():
                e = metrics.relation_error(
                    poses, inside[keep], missing="skip", degrees=False
                )
                fine.append((lo, hi, gap[keep].to_numpy(), e.trans, e.rot))
    if not fine:
        raise ValueError(
            f"no benchmark relation lies inside the poses' span [{t0!r}, {t1!r}]"
        )

    def pooled(bins) -> dict:
        trans = np.concatenate([b[3] for b in bins])
        rot = np.concatenate([b[4] for b in bins])
        return {
            "n": int(trans.size),
            "trans_m": round(float(trans.mean()), 4),
            "rot_deg": round(float(np.degrees(rot.mean())), 3),
        }

    by_gap = {}
    for label, lo, hi in GAPS:
        bins = [b for b in fine if lo <= b[0] and b[1] <= hi]
        if bins:
            by_gap[label] = pooled(bins)
    trans = np.concatenate([b[3] for b in fine])
    rot = np.concatenate([b[4] for b in fine])
    return {
        "rel_trans_m": float(trans.mean()),
        "rel_trans_std_m": float(trans.std()),
        "rel_rot_deg": float(np.degrees(rot.mean())),
        "n_rel": int(trans.size),
        "by_gap": by_gap,
        "by_gap_fine": [
            {
                "lo_s": lo,
                "hi_s": hi,
                "median_gap_s": float(np.median(gaps)),
                **pooled([(lo, hi, gaps, t, r)]),
            }
            for lo, hi, gaps, t, r in fine
        ],
    }


def _odometry(test: dict):
    """The raw odometry at the test scans, moved onto the first true pose."""
    import pandas as pd

    from seq2seq_pose.io import pose_frame_of

    scan = test["scan"]["stamp"].to_numpy()
    odom = pose_frame_of(test["odom"], "odom")
    raw = odom[["x", "y", "yaw"]].to_numpy(copy=True)
    raw[:, 2] = np.unwrap(raw[:, 2])
    at = np.column_stack([np.interp(scan, odom["stamp"], v) for v in raw.T])
    start = test["ground_truth"][["x", "y", "yaw"]].to_numpy()[0]
    poses = geometry.integrate(start, geometry.increments(at))
    return pd.DataFrame(
        {"stamp": scan, "x": poses[:, 0], "y": poses[:, 1], "yaw": poses[:, 2]}
    )


def _ate(poses, truth) -> dict:
    """ATE (m, no alignment) against the dense target on the test span: where
    the relation error averages a failed registration away among hundreds of
    short relations, the absolute error keeps it for the rest of the run."""
    ref = np.column_stack(
        [np.interp(poses["stamp"], truth["stamp"], truth[c]) for c in ("x", "y")]
    )
    return {"ate_m": metrics.ate(ref, poses[["x", "y"]].to_numpy(float)).rmse}


PLOTTED = ("raw odometry", "scan matching", "make_model preset=best")


def freiburg(name: str, methods=METHODS, trajectories=None) -> dict:
    """One Freiburg recording, 60 / 40, every method, relation error.

    ``trajectories`` (a dict), when given, receives the test-span poses of
    the target and of the methods in :data:`PLOTTED` under ``name``.
    """
    data = {"intel": load_intel_lab, "mit_csail": load_mit_csail}[name]()
    train, test = split_recording(data.recording, 0.6, reference="scan")
    truth = test["ground_truth"]
    odometry = _odometry(test)
    rows = [
        {
            "method": "dense target (metric floor)",
            **_relations(truth, data.relations),
            "ate_m": 0.0,
        },
        {
            "method": "raw odometry",
            **_relations(odometry, data.relations),
            **_ate(odometry, truth),
        },
    ]
    kept = {"dense target": truth, "raw odometry": odometry}
    for method in methods:
        poses, info = _fit_predict(train, test, method)
        rows.append(
            {
                "method": method,
                **_relations(poses, data.relations),
                **_ate(poses, truth),
                **info,
            }
        )
        if method in PLOTTED:
            kept[method] = poses
        shown = {k: v for k, v in rows[-1].items() if k != "by_gap_fine"}
        print(f"    {name}: {shown}", flush=True)
    if trajectories is not None:
        trajectories[name] = {
            label: frame[["x", "y"]].to_numpy(float) for label, frame in kept.items()
        }
    return {
        "split": "first 60 % / last 40 % of the scans",
        "train_scans": len(train["scan"]),
        "test_scans": len(test["scan"]),
        "rows": rows,
        "published_full_run": PUBLISHED[name],
    }


def room(duration: float, seed: int, methods=METHODS) -> dict:
    """The simulated room, trained and scored on the true pose."""
    train = make_monarch_run(duration=duration, trajectory="train", random_state=seed)
    test = make_monarch_run(duration=duration, trajectory="test", random_state=seed + 1)
    truth = test["ground_truth"]
    rows = []

    def score(poses):
        x = np.interp(poses["stamp"], truth["stamp"], truth["x"])
        y = np.interp(poses["stamp"], truth["stamp"], truth["y"])
        yaw = np.interp(poses["stamp"], truth["stamp"], np.unwrap(truth["yaw"]))
        return {
            "x_rmse_m": float(np.sqrt(np.mean((poses["x"] - x) ** 2))),
            "y_rmse_m": float(np.sqrt(np.mean((poses["y"] - y) ** 2))),
            "yaw_rmse_deg": float(np.degrees(metrics.yaw_rmse(yaw, poses["yaw"]))),
        }

    rows.append({"method": "raw odometry", **score(_odometry(test))})
    for method in methods:
        poses, info = _fit_predict(train, test, method)
        rows.append({"method": method, **score(poses), **info})
        print(f"    room: {rows[-1]}", flush=True)
    return {
        "runs": f"train: trajectory 'train', seed {seed}; test: trajectory 'test', "
        f"seed {seed + 1}; {duration:g} s each; targets: the true pose",
        "rows": rows,
    }


def optiodom() -> dict:
    """OptiOdom (encoders and motion capture, no laser): per run, 60 / 40."""
    from seq2seq_pose import MecanumOdometry

    data = load_optiodom_square()
    rows = []
    for run_id, recording in zip(data.run_ids, data.recordings):
        recording = dict(recording)
        recording["odom"] = MecanumOdometry(**data.odometry_params).fit_transform(
            recording["encoders"]
        )
        train, test = split_recording(recording, 0.6, reference="odom")
        truth = test["ground_truth"]
        odom = test["odom"]
        raw = geometry.integrate(
            truth[["x", "y", "yaw"]].to_numpy()[0],
            geometry.increments(odom[["x", "y", "yaw"]].to_numpy()),
        )
        poses, info = _fit_predict(train, test, "make_model preset=best")
        for method, stamps, est in (
            ("raw odometry", odom["stamp"], raw),
            ("make_model preset=best", poses["stamp"], poses[["x", "y", "yaw"]]),
        ):
            est = np.asarray(est, float)
            ref = np.column_stack(
                [np.interp(stamps, truth["stamp"], truth[c]) for c in ("x", "y")]
            )
            rows.append(
                {
                    "run": str(run_id),
                    "method": method,
                    "ate_m": metrics.ate(ref, est[:, :2]).rmse,
                    **(info if method != "raw odometry" else {}),
                }
            )
    return {"split": "each run: first 60 % to fit, last 40 % to score", "rows": rows}


def section(settings, trajectories=None) -> dict:
    """All data sets of the mode: tiny (tests) runs the room only, briefly;
    quick leaves Intel out (the pose graph's fit, predict and stream on its
    8170 + 5461 scans alone took over 10 minutes on 2 shared cores) and runs
    the recommended model and the peers only, on a shorter room."""
    if settings.mode == "tiny":
        return {"room": room(30.0, settings.seed, ("make_model preset=best",))}
    full = settings.mode == "full"
    methods = METHODS if full else QUICK_METHODS
    out = {}
    if full:
        out["intel"] = freiburg("intel", methods, trajectories=trajectories)
    # The thesis networks on MIT CSAIL only: on Intel's 8169 training scans
    # their fit alone takes over 10 minutes here.
    out["mit_csail"] = freiburg(
        "mit_csail",
        (*methods, THESIS) if full else methods,
        trajectories=trajectories,
    )
    out["optiodom"] = optiodom()
    duration = 600.0 if full else 120.0
    out["room"] = room(duration, settings.seed, [m for m in methods if m != KISS])
    return out
