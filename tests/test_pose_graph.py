"""The fused localization: noise models, the pose graph, loop closures, the
"graph" candidate of PoseTracker, the untrained route and other lasers."""

import copy
import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone

from seq2seq_pose import (
    DataWarning,
    PoseTracker,
    RecordingError,
    ScanMatcher,
    SyncTopics,
    geometry,
    load_model,
    make_model,
    save_model,
)
from seq2seq_pose.datasets import make_monarch_run, split_recording
from seq2seq_pose.localization import (
    LoopCloser,
    PoseGraph,
    ScanToMap,
    fit_anchor_noise,
    fit_motion_noise,
    fit_noise_models,
    odometry_poses,
    step_sigmas,
)
from seq2seq_pose.metrics import anchor_rows, anchor_spacing, relation_score

TRUTH = ["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]


@pytest.fixture(scope="module")
def run():
    return make_monarch_run(duration=60.0, trajectory="train", random_state=3)


@pytest.fixture(scope="module")
def frame(run):
    topics = {t: run[t] for t in ("scan", "odom", "ground_truth")}
    return SyncTopics(reference="scan", method="linear").fit_transform(topics)


@pytest.fixture(scope="module")
def graph_tracker(run, frame):
    mount = run["scan"].attrs["mount"]
    tracker = PoseTracker(
        matchers=[("wide", ScanMatcher(scan="scan", mount=mount))],
        candidates=["odometry", "graph"],
        horizons=(1.0, 5.0),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return tracker.fit(frame, frame[TRUTH].to_numpy())


# --- noise models ------------------------------------------------------------


def test_motion_noise_recovers_a_random_walk_and_leaves_the_targets_noise_out():
    rng = np.random.default_rng(1)
    steps = np.tile([0.05, 0.0, 0.01], (4000, 1))
    truth = geometry.integrate(np.zeros(3), steps)
    noisy_truth = truth + rng.normal(0, 0.02, truth.shape) * [1, 1, 0.1]
    odometry = steps + rng.normal(0, 0.004, steps.shape) * [1, 1, 0.2]
    coef, const = fit_motion_noise(odometry, noisy_truth, constant=True)
    sigma = step_sigmas(coef, steps[:1])[0]
    assert 0.002 < sigma[0] < 0.008  # the odometry's 4 mm per step
    assert np.sqrt(const[0]) > 0.01  # the targets' 2 cm went to the constant


def test_anchor_noise_is_a_jitter_that_does_not_grow_with_the_rows():
    rng = np.random.default_rng(2)
    truth = np.column_stack([np.arange(3000) * 0.05, np.zeros(3000), np.zeros(3000)])
    anchors = np.arange(3000) // 8 * 8 - 1
    motions = geometry.relative(truth[np.maximum(anchors, 0)], truth)
    motions += rng.normal(0, 0.003, motions.shape) * [1, 1, 0.1]
    coef = fit_anchor_noise(anchors, motions, truth)
    assert 0.002 < step_sigmas(coef, [[0.0, 0.0, 0.0]])[0, 0] < 0.004
    models = fit_noise_models(
        np.diff(truth, axis=0, prepend=0), truth, anchors, motions
    )
    assert set(models) == {"odometry", "matcher", "targets"}


def test_anchor_spacing_sees_an_anchored_target_and_not_a_measured_one(run, frame):
    from seq2seq_pose.io import anchor_odometry

    odom = geometry.increments(odometry_poses(frame))
    t = frame["stamp"].to_numpy()
    truth = frame[TRUTH].to_numpy()
    # the simulator's true pose: no anchors (or none further apart than a row)
    assert anchor_spacing(t, odom, truth) < 0.2
    every = run["ground_truth"].iloc[::20]  # a corrected pose every 2 s
    dense = anchor_odometry(every, run["odom"], stamps=t)
    spacing = anchor_spacing(t, odom, dense[["x", "y", "yaw"]].to_numpy())
    assert 1.0 < spacing < 3.0


def test_anchor_rows_are_the_corrected_poses_and_scores_relate_only_them(run, frame):
    from seq2seq_pose.io import anchor_odometry

    odom = geometry.increments(odometry_poses(frame))
    t = frame["stamp"].to_numpy()
    assert len(anchor_rows(t, odom, frame[TRUTH].to_numpy())) == 0  # measured
    every = run["ground_truth"].iloc[::20]  # a corrected pose every 2 s
    dense = anchor_odometry(every, run["odom"], stamps=t)[["x", "y", "yaw"]]
    rows = anchor_rows(t, odom, dense.to_numpy())
    inside = every["stamp"][(every["stamp"] > t[0]) & (every["stamp"] < t[-1])]
    assert len(rows) >= 0.8 * len(inside)
    # each found where a corrected pose is, to a row
    gap = np.abs(t[rows][:, None] - inside.to_numpy()[None]).min(axis=1)
    assert gap.max() <= np.diff(t).max() + 1e-9
    # off the anchors a trajectory may be wrong: relations between them only
    poses = dense.to_numpy().copy()
    off = np.setdiff1d(np.arange(len(t)), rows)
    poses[off, :2] += np.random.default_rng(0).normal(0, 0.05, (len(off), 2))
    truth = dense.to_numpy()
    between = relation_score(t, truth, poses, (1.0, 10.0), rows=rows)
    assert between["score"] < 1e-9
    assert relation_score(t, truth, poses, (1.0, 10.0))["score"] > 0.01


# --- the pose graph ----------------------------------------------------------


def test_pose_graph_weighs_two_measurements_by_their_noise():
    graph = PoseGraph([0.0, 0.0, 0.0])
    graph.add_node([1.0, 0.0, 0.0])
    graph.between(0, 1, [1.0, 0.0, 0.0], [0.01, 0.01, 0.01], robust=False)
    graph.between(0, 1, [1.1, 0.0, 0.0], [0.03, 0.03, 0.03], robust=False)
    pose = graph.update(iterations=3)
    assert pose[0] == pytest.approx(1.0 + 0.1 / 10, abs=1e-4)  # 9:1 weights
    cov = graph.covariance()
    assert cov.shape == (3, 3) and np.all(np.linalg.eigvalsh(cov) > 0)


def test_a_robust_prior_barely_moves_a_well_measured_chain():
    graph = PoseGraph([0.0, 0.0, 0.0])
    for k in range(1, 6):
        graph.add_node([k, 0.0, 0.0])
        graph.between(k - 1, k, [1.0, 0.0, 0.0], [0.01, 0.01, 0.01])
    graph.prior(5, [5.0, 3.0, 0.0], [0.05, 0.05, 0.05])  # a wrong registration
    assert abs(graph.update(iterations=5)[1]) < 0.2


def test_loop_closer_finds_the_place_seen_again(run, frame):
    matcher = ScanMatcher(scan="scan", mount=run["scan"].attrs["mount"]).fit(frame)
    ranges = frame.filter(like="scan.range_").to_numpy()
    truth = frame[TRUTH].to_numpy()
    loops = LoopCloser(matcher._params(), matcher.geometry_, ranges.shape[1])
    points_of = ScanToMap(
        matcher._params(), matcher.geometry_, ranges.shape[1], np.zeros((0, 2))
    ).points

    def uncertainty(node):  # the estimate is the truth: only a loop's own noise
        return np.diag([0.05**2, 0.05**2, 0.02**2])

    found = []
    for k in range(len(frame)):
        nodes_seen = loops.step(
            k, points_of(ranges[k]), truth[k], lambda n: truth[n], uncertainty
        )
        found += nodes_seen
    assert found, "the simulated run goes round the room: loops must be found"
    errors = []
    for i, k, z in found:
        want = geometry.relative(truth[i], truth[k])
        errors.append(np.hypot(*(z - want)[:2]))
        assert abs(geometry.angle_difference(z[2], want[2])) < 0.05
    # a look-alike can pass the registration: the gate and the robust loss
    # bound it; most loops are right to the registration's accuracy
    assert np.median(errors) < 0.03 and max(errors) < 0.2


# --- the graph candidate -----------------------------------------------------


def test_the_graph_candidate_is_scored_per_horizon_beside_the_odometry(graph_tracker):
    results = graph_tracker.cv_results_
    assert {"odometry", "graph (wide)"} <= set(results)
    for r in results.values():
        assert set(r["trans_m"]) == {1.0, 5.0} and isinstance(r["harmless"], bool)
    assert results["odometry"]["harmless"]
    summary = graph_tracker.fit_summary_
    assert summary["selected"] == graph_tracker.selected_
    assert set(summary["by_horizon"]) == {1.0, 5.0}


def test_the_untrained_graph_candidate_keeps_the_default_noise(run, frame):
    from seq2seq_pose.localization import DEFAULT_NOISE

    mount = run["scan"].attrs["mount"]
    tracker = PoseTracker(
        matchers=[("wide", ScanMatcher(scan="scan", mount=mount))],
        candidates=["untrained graph"],
        horizons=(1.0, 5.0),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        tracker.fit(frame, frame[TRUTH].to_numpy())
    assert tracker.selected_ == "untrained graph (wide)"
    noise = tracker.method_.noise
    for key, value in DEFAULT_NOISE.items():
        np.testing.assert_allclose(noise[key], value)
    assert tracker.map_points_ is None
    assert tracker.fit_summary_["fused"] == [
        "odometry",
        "scan matching",
        "loop closures",
    ]


def test_the_stream_gives_the_poses_the_graph_had_online(graph_tracker, frame):
    tracker = clone(graph_tracker).set_params(candidates=["graph"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        tracker.fit(frame, frame[TRUTH].to_numpy())
    y = frame[TRUTH].to_numpy()
    rows = slice(0, 120)
    X = frame.iloc[rows]
    online = tracker.predict(X, start=y[0], smooth=False)
    stream = tracker.stream(start=y[0])
    ranges = X.filter(like="scan.range_").to_numpy()
    poses = [stream.update(r, o) for r, o in zip(ranges, odometry_poses(X))]
    np.testing.assert_allclose(poses, online, atol=1e-9)
    cov = stream.covariance
    assert cov.shape == (3, 3) and np.all(np.linalg.eigvalsh(cov) > 0)
    smoothed = tracker.predict(X, start=y[0])
    np.testing.assert_allclose(smoothed[-1], online[-1], atol=1e-6)
    assert np.abs(smoothed - y[rows])[:, :2].max() < 0.3


def test_the_stream_refuses_bad_rows_in_one_line(graph_tracker, frame):
    tracker = clone(graph_tracker).set_params(candidates=["scan matching"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        tracker.fit(frame, frame[TRUTH].to_numpy())
    stream = tracker.stream(start=[0.0, 0.0, 0.0])
    ranges = frame.filter(like="scan.range_").to_numpy()
    with pytest.raises(RecordingError, match="gave 3 beams"):
        stream.update(ranges[0][:3], [0.0, 0.0, 0.0])
    with pytest.raises(RecordingError, match="odometry pose must be 3 finite"):
        stream.update(ranges[0], [np.nan, 0.0, 0.0])
    with pytest.raises(RecordingError, match="start pose must be 3 finite"):
        tracker.stream(start=[np.nan, 0.0, 0.0])


def test_every_matcher_parameter_is_a_parameter_of_the_model(run):
    model = make_model(run, preset="best")
    params = model.get_params(deep=True)
    names = [n for n, _ in model.pose.matchers]
    assert names == ["wide", "close"]
    for name in names:
        for key in ScanMatcher().get_params():
            assert f"pose__{name}__{key}" in params
    model.set_params(pose__close__max_range=7.5, pose__wide__keyframes=4)
    assert dict(model.pose.matchers)["close"].max_range == 7.5
    assert clone(model).get_params(deep=True)["pose__wide__keyframes"] == 4


def test_a_matcher_parameter_set_after_fit_takes_effect(run, frame):
    matcher = ScanMatcher(scan="scan").fit(frame)
    matcher.set_params(mount=run["scan"].attrs["mount"])
    assert matcher.transform(frame.iloc[:5]).shape[0] == 5  # no AttributeError


# --- no ground truth, other lasers, degenerate runs --------------------------


def test_no_ground_truth_gives_the_untrained_graph_in_the_odometry_frame(run):
    no_truth = {t: run[t] for t in ("scan", "odom")}
    with pytest.warns(DataWarning, match="untrained"):
        model = make_model(no_truth, preset="best")
    model.fit(no_truth)
    assert model.pose_.fit_summary_["trained"] is False
    assert model.selected_.startswith("graph without map")
    poses = model.predict(no_truth)
    odom = odometry_poses(SyncTopics(reference="scan").fit_transform(no_truth))
    np.testing.assert_allclose(poses[["x", "y"]].iloc[0], odom[0, :2], atol=1e-6)
    truth = run["ground_truth"]
    # In the odometry's frame, which starts where the truth starts here.
    x = np.interp(poses["stamp"], truth["stamp"], truth["x"])
    assert np.sqrt(np.mean((poses["x"] - x) ** 2)) < 0.3


def test_a_ground_truth_that_is_also_an_input_is_warned(run):
    rec = {t: run[t] for t in ("scan", "odom")}
    model = make_model({**rec, "ground_truth": run["odom"]}, preset="best")
    model.set_params(inputs=["scan", "odom"], ground_truth="odom")
    model.set_params(pose__candidates=["odometry"])
    with pytest.warns(DataWarning, match="also an input"):
        model.fit(rec)


def _other_laser(recording, step=2, reverse=False):
    """The recording with its laser resampled to every ``step``-th beam (and
    scanning the other way round)."""
    scan = recording["scan"]
    beams = [c for c in scan.columns if c.startswith("range_")][::step]
    attrs = dict(scan.attrs)
    attrs["angle_increment"] = attrs["angle_increment"] * step
    values = scan[beams].to_numpy()
    if reverse:
        values = values[:, ::-1]
        last = attrs["angle_min"] + attrs["angle_increment"] * (len(beams) - 1)
        attrs["angle_min"], attrs["angle_increment"] = last, -attrs["angle_increment"]
    names = [f"range_{i:04d}" for i in range(len(beams))]
    out = pd.DataFrame(values, columns=names, index=scan.index)
    out.insert(0, "stamp", scan["stamp"].to_numpy())
    out.attrs = attrs
    return {**recording, "scan": out}


@pytest.mark.parametrize("reverse", [False, True])
def test_a_best_model_runs_on_another_laser(run, reverse):
    rec = {t: run[t] for t in ("scan", "odom", "ground_truth")}
    train, test = split_recording(rec, 0.6, reference="scan")
    model = make_model(train, preset="best")
    model.set_params(
        pose__candidates=["scan matching"], pose__matchers=model.pose.matchers[:1]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        model.fit(train)
    other = _other_laser(test, reverse=reverse)
    with pytest.warns(DataWarning, match="differs from the training laser"):
        poses = model.predict(other)
    truth = test["ground_truth"]
    x = np.interp(poses["stamp"], truth["stamp"], truth["x"])
    assert np.sqrt(np.mean((poses["x"] - x) ** 2)) < 0.2


def test_a_thesis_model_refuses_another_laser_naming_the_fields():
    short = make_monarch_run(duration=15.0, random_state=0)
    model = make_model(short, preset="thesis", random_state=0)
    model.set_params(
        orientation__model__estimator__max_epochs=1,
        position__model__estimator__max_epochs=1,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.fit(short)
    with pytest.raises(RecordingError, match=r"laser 'scan' .*beams 689 -> 345"):
        model.predict(_other_laser(short))


def test_a_robot_that_never_moves_stays_where_it_started(frame):
    still = frame.iloc[:80].copy()
    for c in ("odom.x", "odom.y", "odom.qx", "odom.qy", "odom.qz", "odom.qw"):
        still[c] = still[c].iloc[0]
    beams = [c for c in still.columns if c.startswith("scan.range_")]
    still[beams] = still[beams].iloc[0].to_numpy()
    tracker = PoseTracker(
        matcher=ScanMatcher(scan="scan"), candidates=["graph"], horizons=(1.0,)
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        tracker.fit(still, None)
    poses = tracker.predict(still, start=[1.0, 2.0, 0.5])
    assert np.isfinite(poses).all()
    np.testing.assert_allclose(poses, np.tile([1.0, 2.0, 0.5], (80, 1)), atol=1e-3)


def test_a_graph_model_file_predicts_what_the_model_did(graph_tracker, frame, tmp_path):
    tracker = clone(graph_tracker).set_params(candidates=["graph"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        tracker.fit(frame, frame[TRUTH].to_numpy())
    path = tmp_path / "graph.zip"
    save_model(tracker, path)
    loaded = load_model(path)
    y0 = frame[TRUTH].to_numpy()[0]
    np.testing.assert_array_equal(
        loaded.predict(frame.iloc[:100], start=y0),
        tracker.predict(frame.iloc[:100], start=y0),
    )


# --- long runs: bounded graphs, chunks, GTSAM failures ------------------------


@pytest.fixture(scope="module")
def graph_only(graph_tracker, frame):
    tracker = clone(graph_tracker).set_params(candidates=["graph"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return tracker.fit(frame, frame[TRUTH].to_numpy())


def _ate(poses, truth):
    return float(np.sqrt(np.mean(np.sum((poses[:, :2] - truth[:, :2]) ** 2, 1))))


def test_a_run_longer_than_a_graph_freezes_its_rows_and_still_closes_loops(
    graph_only, frame
):
    y = frame[TRUTH].to_numpy()
    whole = graph_only.predict(frame, start=y[0])
    short = clone(graph_only).set_params(graph_rows=40)
    short.__dict__.update(  # the same fitted model, with short graphs
        {k: v for k, v in graph_only.__dict__.items() if k.endswith("_")}
    )
    short.method_ = copy.copy(graph_only.method_)
    short.method_.segment = 40
    poses = short.predict(frame, start=y[0])
    assert poses.shape == (len(frame), 3) and np.isfinite(poses).all()
    stream = short.stream(start=y[0])
    ranges = frame.filter(like="scan.range_").to_numpy()
    online = [stream.update(r, o) for r, o in zip(ranges, odometry_poses(frame))]
    run = stream._run
    assert len(run.past) > len(frame) - 40 and run.graph.n <= 40
    # Loops at least 20 keyframes back: on rows frozen by then.
    assert len(run.loop_hits) > 5
    np.testing.assert_allclose(online[-1], poses[-1], atol=1e-6)
    np.testing.assert_allclose(run.trajectory(), poses, atol=1e-9)
    assert _ate(poses, y) < _ate(whole, y) + 0.01


def test_a_gtsam_failure_goes_on_from_the_row_with_a_warning(
    graph_only, frame, monkeypatch
):
    from seq2seq_pose.localization import _graph

    update = _graph.PoseGraph.update
    calls = {"n": 0}

    def failing(self, iterations=1):
        calls["n"] += 1
        if calls["n"] == 60:
            raise RuntimeError("\nIndeterminate linear system detected")
        return update(self, iterations)

    monkeypatch.setattr(_graph.PoseGraph, "update", failing)
    y = frame[TRUTH].to_numpy()
    with pytest.warns(DataWarning, match="GTSAM could not solve .* row 5"):
        poses = graph_only.predict(frame, start=y[0])
    assert poses.shape == (len(frame), 3) and np.isfinite(poses).all()
    assert _ate(poses, y) < 0.2


def test_the_best_model_predicts_in_chunks_what_it_predicts_at_once(run):
    train, test = split_recording(run, 0.5, reference="scan")
    model = make_model(train, preset="best")
    model.set_params(pose__candidates=["graph"], pose__horizons=(1.0,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        model.fit(train)
    blind = {k: (v.iloc[:1] if k == "ground_truth" else v) for k, v in test.items()}
    for smooth in (True, False):
        at_once = model.predict(blind, chunk_size=None, smooth=smooth)
        chunked = model.predict(blind, chunk_size=97, smooth=smooth)
        assert len(chunked) > 500
        pd.testing.assert_frame_equal(chunked, at_once, atol=1e-9)
