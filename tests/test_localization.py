"""Scan matching, PoseTracker and make_model: motion-based localization."""

import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone

from seq2seq_pose import (
    ConfigError,
    DataWarning,
    PoseTracker,
    RecordingError,
    ScanMatcher,
    SyncTopics,
    geometry,
    make_model,
)
from seq2seq_pose.datasets import make_monarch_run, split_recording
from seq2seq_pose.localization import CANDIDATES, odometry_between, relation_score
from seq2seq_pose.localization._candidates import _fit_correction
from seq2seq_pose.scan_matching import odometry_poses

TRUTH = ["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]


@pytest.fixture(scope="module")
def run():
    return make_monarch_run(duration=40.0, trajectory="train", random_state=3)


@pytest.fixture(scope="module")
def frame(run):
    topics = {t: run[t] for t in ("scan", "odom", "ground_truth")}
    return SyncTopics(reference="scan", method="linear").fit_transform(topics)


@pytest.fixture(scope="module")
def matched(run, frame):
    mount = run["scan"].attrs["mount"]
    return ScanMatcher(scan="scan", mount=mount).fit(frame).transform(frame)


# --- geometry --------------------------------------------------------------


def test_integrate_inverts_increments():
    rng = np.random.default_rng(0)
    poses = np.column_stack(
        [rng.normal(size=(50, 2)).cumsum(0), geometry.wrap_angle(rng.normal(size=50))]
    )
    back = geometry.integrate(poses[0], geometry.increments(poses))
    np.testing.assert_allclose(back[:, :2], poses[:, :2], atol=1e-9)
    np.testing.assert_allclose(
        geometry.angle_difference(back[:, 2], poses[:, 2]), 0, atol=1e-9
    )


def test_single_poses_compose_exactly_as_arrays_of_them():
    # compose/relative take a float path for two single poses (the matcher's
    # and the filters' loops): it must give the vectorized results bit for bit.
    rng = np.random.default_rng(7)
    a, b = rng.normal(0, 5, (500, 3)), rng.normal(0, 5, (500, 3))
    a[:, 2], b[:, 2] = rng.uniform(-10, 10, 500), rng.uniform(-10, 10, 500)
    a[0, 2], b[0, 2] = np.pi, -np.pi  # the wrap's edge
    for f in (geometry.compose, geometry.relative):
        one = np.array([f(p, q) for p, q in zip(a, b)])
        np.testing.assert_array_equal(one, f(a, b))
    assert (
        geometry.relative(np.array([0, 0, 1e308]), np.array([0, 0, -1e308]))[2]
        == (
            geometry.relative(np.array([[0, 0, 1e308]]), np.array([[0, 0, -1e308]]))[
                0, 2
            ]
        )
    )


def test_compose_inverse_is_identity():
    p = np.array([[1.0, -2.0, 2.5], [0.3, 0.1, -3.0]])
    np.testing.assert_allclose(
        geometry.compose(p, geometry.inverse(p)), np.zeros((2, 3)), atol=1e-12
    )
    np.testing.assert_allclose(
        geometry.from_matrix(geometry.to_matrix(p)), p, atol=1e-12
    )


# --- ScanMatcher -----------------------------------------------------------


def test_scan_matcher_follows_the_true_motion(frame, matched):
    truth = geometry.increments(frame[TRUTH].to_numpy())
    got = matched[["match.dx", "match.dy", "match.dyaw"]].to_numpy()
    assert matched["match.ok"].mean() > 0.95
    # millimetres per row at 20 Hz
    assert np.median(np.abs(got - truth)[1:, :2]) < 0.01
    assert np.median(np.abs(got - truth)[1:, 2]) < np.radians(0.5)
    assert list(matched.columns) == list(
        ScanMatcher(scan="scan").fit(frame).get_feature_names_out()
    )


def test_scan_matcher_mount_turns_laser_motion_into_base_motion(run, frame, matched):
    truth = geometry.increments(frame[TRUTH].to_numpy())
    unmounted = ScanMatcher(scan="scan").fit(frame).transform(frame)
    # The front laser sits 0.3 m ahead: a turn moves it sideways.
    turning = np.abs(truth[:, 2]) > np.radians(1.0)
    assert turning.sum() > 50
    err_mounted = np.abs(matched["match.dy"] - truth[:, 1])[turning].mean()
    err_unmounted = np.abs(unmounted["match.dy"] - truth[:, 1])[turning].mean()
    assert err_mounted < 0.5 * err_unmounted


def test_scan_matcher_falls_back_to_odometry_where_the_laser_sees_nothing(frame):
    blind = frame.copy()
    beams = [c for c in frame.columns if c.startswith("scan.range_")]
    dark = slice(300, 340)
    blind.loc[blind.index[dark], beams] = 60.0  # range_max: no return
    out = ScanMatcher(scan="scan").fit(blind).transform(blind)
    ok = out["match.ok"].to_numpy()
    assert ok[dark].sum() == 0 and ok[:300].mean() > 0.95 and ok[360:].mean() > 0.95
    np.testing.assert_allclose(
        out[["match.dx", "match.dy", "match.dyaw"]].to_numpy()[dark],
        out[["odom.dx", "odom.dy", "odom.dyaw"]].to_numpy()[dark],
        atol=1e-9,
    )


@pytest.mark.parametrize(
    "params, message",
    [
        ({"scan": "nope"}, "not a laser topic"),
        ({"mount": (0.0, 1.0)}, "mount must be 3 finite numbers"),
        ({"max_correction": (1.0,)}, "max_correction"),
        ({"odometry": "wheels"}, "missing column"),
    ],
)
def test_scan_matcher_bad_parameters_are_named(frame, params, message):
    with pytest.raises((RecordingError, ConfigError), match=message):
        ScanMatcher(**{"scan": "scan", **params}).fit(frame)


def test_scan_matcher_needs_one_laser_or_a_name(run):
    topics = {t: run[t] for t in ("scan", "scan2", "odom")}
    two = SyncTopics(reference="scan2").fit_transform(topics)
    with pytest.raises(RecordingError, match="exactly one laser"):
        ScanMatcher().fit(two)
    with pytest.raises(RecordingError, match="synchronized pandas.DataFrame"):
        ScanMatcher().fit(two.to_numpy())


# --- PoseTracker -----------------------------------------------------------


def test_relation_score_is_zero_for_the_truth_and_grows_with_drift():
    t = np.arange(200.0)
    truth = np.column_stack([t, np.zeros_like(t), np.zeros_like(t)])
    drift = truth.copy()
    drift[:, 2] = 0.001 * t
    assert relation_score(t, truth, truth)["score"] == 0.0
    assert relation_score(t, truth, drift)["score"] > 0.01


def test_fit_correction_recovers_a_known_odometry_error():
    rng = np.random.default_rng(1)
    n = 2000
    truth_u = np.column_stack(
        [rng.uniform(0.0, 0.05, n), np.zeros(n), rng.normal(0.0, 0.02, n)]
    )
    truth_u[0] = 0
    odom = truth_u.copy()
    odom[:, 0] /= 1.1  # 10 % short
    odom[:, 2] /= 0.9  # turns overestimated
    truth = geometry.integrate(np.zeros(3), truth_u)
    A = _fit_correction(odom, odom, truth, window=20, alpha=0.0)
    np.testing.assert_allclose(np.diag(A), [0.1, 0.0, -0.1], atol=0.01)


def test_odometry_between_interpolates_the_odometry():
    odom = pd.DataFrame(
        {
            "stamp": [0.0, 1.0, 2.0],
            "x": [0.0, 1.0, 1.0],
            "y": 0.0,
            "yaw": [0.0, 0.0, np.pi / 2],
        }
    )
    np.testing.assert_allclose(odometry_between(odom, 0.5, 1.0), [0.5, 0.0, 0.0])
    np.testing.assert_allclose(
        odometry_between(odom, 1.0, 2.0), [0.0, 0.0, np.pi / 2], atol=1e-12
    )


def _biased(frame, rate):
    """Odometry whose heading drifts by ``rate`` rad per row."""
    out = frame.copy()
    odom = geometry.integrate(
        np.zeros(3),
        geometry.increments(
            out[["odom.x", "odom.y"]]
            .assign(
                yaw=np.arctan2(
                    2 * out["odom.qw"] * out["odom.qz"], 1 - 2 * out["odom.qz"] ** 2
                )
            )
            .to_numpy()
        )
        + [0.0, 0.0, rate],
    )
    out["odom.x"], out["odom.y"] = odom[:, 0], odom[:, 1]
    out["odom.qz"], out["odom.qw"] = np.sin(odom[:, 2] / 2), np.cos(odom[:, 2] / 2)
    out["odom.qx"] = out["odom.qy"] = 0.0
    return out


def test_pose_tracker_prefers_matching_over_drifting_odometry(run, frame):
    X = _biased(frame, np.radians(0.2))  # 4 deg/s of heading drift
    y = X[TRUTH].to_numpy()
    mount = run["scan"].attrs["mount"]
    tracker = PoseTracker(
        matcher=ScanMatcher(scan="scan", mount=mount),
        candidates=["odometry", "scan matching"],
        # where the drift shows (at 1 s the simulated odometry's translation
        # is still better than the matcher's, and do-no-harm would keep it)
        horizons=(5.0, 10.0),
    ).fit(X, y)
    assert tracker.selected_ == "scan matching"
    assert set(tracker.cv_results_) == {"odometry", "scan matching"}
    poses = tracker.predict(X, start=y[0])
    np.testing.assert_allclose(poses[0], y[0])
    drift = geometry.integrate(y[0], geometry.increments(X[TRUTH].to_numpy()))
    assert np.abs(poses - drift)[:, :2].max() < 0.5


@pytest.mark.parametrize("candidate", ["scan matching", "map"])
def test_pose_tracker_keeps_odometry_when_scans_are_useless(frame, candidate):
    # Random clutter registers "well" (dense points always have neighbours),
    # and makes a map of noise: only the time-series validation can tell
    # that either is worse.
    X = frame.copy()
    beams = [c for c in X.columns if c.startswith("scan.range_")]
    X[beams] = np.random.default_rng(2).uniform(0.1, 5.0, size=(len(X), len(beams)))
    y = X[TRUTH].to_numpy()
    tracker = PoseTracker(
        matcher=ScanMatcher(scan="scan"),
        candidates=["odometry", candidate],
        horizons=(1.0, 5.0),
    ).fit(X, y)
    assert tracker.selected_ == "odometry"
    assert tracker.matcher_ is None and tracker.map_points_ is None


def test_pose_tracker_clones_and_checks_its_inputs(frame):
    tracker = PoseTracker(candidates=["odometry"], n_splits=2)
    assert clone(tracker).get_params()["n_splits"] == 2
    with pytest.raises(ConfigError, match="candidates"):
        PoseTracker(candidates=["magic"]).fit(frame, frame[TRUTH].to_numpy())
    with pytest.raises(RecordingError, match="finite rows"):
        PoseTracker(candidates=["odometry"]).fit(frame, np.zeros((3, 3)))
    with pytest.raises(RecordingError, match="too few"):
        PoseTracker(candidates=["scan matching"], window=500).fit(
            frame, frame[TRUTH].to_numpy()
        )
    with pytest.warns(DataWarning, match="keeping the odometry"):
        tiny = PoseTracker(window=500).fit(frame, frame[TRUTH].to_numpy())
    assert tiny.selected_ == "odometry" and tiny.cv_results_ == {}
    with pytest.warns(DataWarning, match="allow 1 time-series fold"):
        short = PoseTracker(candidates=["odometry"], window=150).fit(
            frame, frame[TRUTH].to_numpy()
        )
    assert len(short.cv_results_["odometry"]["fold_scores"]) == 1
    assert set(CANDIDATES) >= {"odometry", "scan matching", "fused"}


# --- make_model ------------------------------------------------------------


def _blind(recording):
    """A copy whose ground truth holds only its first pose (a known start)."""
    out = {
        k: (v.iloc[:1].copy() if k == "ground_truth" else v)
        for k, v in recording.items()
    }
    for k in out:
        out[k].attrs = dict(recording[k].attrs)
    return out


def test_make_model_best_starts_from_the_first_ground_truth_pose(run):
    train, test = split_recording(run, 0.6, reference="scan")
    model = make_model(train, preset="best")
    model.pose.set_params(horizons=(1.0, 5.0))
    model.fit(train)
    assert model.selected_ == model.pose_.selected_
    poses = model.predict(_blind(test))
    assert list(poses.columns) == ["stamp", "x", "y", "yaw"]
    first = test["ground_truth"].iloc[0]
    assert abs(poses["stamp"].iloc[0] - first["stamp"]) < 0.1
    np.testing.assert_allclose(poses[["x", "y"]].iloc[0], first[["x", "y"]], atol=0.05)
    truth = test["ground_truth"]
    x = np.interp(poses["stamp"], truth["stamp"], truth["x"])
    assert np.sqrt(np.mean((poses["x"] - x) ** 2)) < 0.2


def test_make_model_best_without_ground_truth_warns_and_uses_odometry(run):
    train, test = split_recording(run, 0.6, reference="scan")
    model = make_model(train, preset="best")
    model.set_params(pose__candidates=["odometry"], pose__horizons=(1.0,))
    model.fit(train)
    no_truth = {k: v for k, v in test.items() if k != "ground_truth"}
    with pytest.warns(DataWarning, match="are in its frame"):
        poses = model.predict(no_truth)
    assert np.isfinite(poses[["x", "y", "yaw"]].to_numpy()).all()


def test_make_model_thesis_configures_itself_from_the_recording(run):
    thesis = make_model(run, preset="thesis")  # the thesis robot's defaults
    assert thesis.ground_truth == "encoders"
    assert thesis.sync.reference == "scan2"
    assert thesis.orientation.get_params()["select__features"] == "thesis"
    single = {
        "scan": run["scan"],
        "odom": run["odom"],
        "ground_truth": run["ground_truth"],
    }
    model = make_model(single, preset="thesis", random_state=0)
    params = model.position.get_params()
    assert params["decimate__steps"] == {"scan": 7}
    assert params["select__features"][0] == "scan.range_*"
    assert "stamp" in params["select__features"]  # thesis eq. 3.6
    assert params["model__estimator__target_clip"] >= 999
    assert model.inputs == ["scan", "odom"]


def test_make_model_defaults_to_the_recommended_preset(run):
    from seq2seq_pose import PRESETS

    model = make_model(run)
    assert PRESETS[0] == "best"
    assert model.orientation is None and type(model.pose).__name__ == "PoseTracker"
    assert repr(model) == repr(make_model(run, preset="best"))


@pytest.mark.parametrize(
    "recording, kwargs, message",
    [
        ("no_laser", {"preset": "thesis"}, "no laser topic"),
        ("ok", {"preset": "magic"}, "preset must be one of"),
        ("ok", {"ground_truth": "mocap"}, "not a topic"),
        ("no_truth", {"preset": "thesis"}, "no 'encoders' or 'ground_truth' topic"),
    ],
)
def test_make_model_bad_input_is_named(run, recording, kwargs, message):
    rec = {
        "ok": run,
        "no_laser": {"odom": run["odom"], "ground_truth": run["ground_truth"]},
        "no_truth": {"scan": run["scan"], "odom": run["odom"]},
    }[recording]
    with pytest.raises((RecordingError, ConfigError), match=message):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            make_model(rec, **kwargs)


@pytest.mark.parametrize("candidate", ["scan matching", "fused", "learned", "map"])
def test_streaming_gives_the_offline_poses(run, frame, candidate):
    X = _biased(frame, np.radians(0.1))
    y = X[TRUTH].to_numpy()
    tracker = PoseTracker(
        matcher=ScanMatcher(scan="scan", mount=run["scan"].attrs["mount"]),
        candidates=[candidate],
        horizons=(1.0,),
    ).fit(X, y)
    offline = tracker.predict(X, start=y[0])
    stream = tracker.stream(start=y[0])
    ranges = X.filter(like="scan.range_").to_numpy()
    odom = odometry_poses(X)
    online = np.array([stream.update(r, o) for r, o in zip(ranges, odom)])
    np.testing.assert_allclose(online[:, :2], offline[:, :2], atol=1e-6)
    np.testing.assert_allclose(
        geometry.angle_difference(online[:, 2], offline[:, 2]), 0, atol=1e-6
    )


def test_a_best_model_file_predicts_what_the_model_did(run, tmp_path):
    from seq2seq_pose import load_model, save_model

    train, test = split_recording(run, 0.6, reference="scan")
    model = make_model(train, preset="best")
    model.set_params(pose__candidates=["odometry", "scan matching"])
    model.set_params(pose__horizons=(1.0,))
    model.fit(train)
    save_model(model, tmp_path / "best.zip")
    loaded = load_model(tmp_path / "best.zip")
    assert loaded.selected_ == model.selected_
    pd.testing.assert_frame_equal(
        loaded.predict(_blind(test)), model.predict(_blind(test))
    )


def test_make_model_best_without_a_laser_keeps_or_calibrates_the_odometry(run):
    no_laser = {k: run[k] for k in ("odom", "ground_truth")}
    train, test = split_recording(no_laser, 0.6, reference="odom")
    model = make_model(train, preset="best")
    assert model.pose.candidates == ["odometry", "calibrated odometry"]
    model.set_params(pose__horizons=(1.0,)).fit(train)
    assert model.selected_ in ("odometry", "calibrated odometry")
    poses = model.predict(_blind(test))
    np.testing.assert_allclose(
        poses[["x", "y"]].iloc[0], test["ground_truth"][["x", "y"]].iloc[0], atol=0.05
    )
    with pytest.raises(RecordingError, match="no laser topic"):
        make_model(no_laser, preset="thesis")


# --- the map of the training span ---------------------------------------------


@pytest.fixture(scope="module")
def revisit(run):
    """A second run in the same room, on another path: it revisits the map."""
    other = make_monarch_run(duration=40.0, trajectory="test", random_state=4)
    topics = {t: other[t] for t in ("scan", "odom", "ground_truth")}
    X = SyncTopics(reference="scan", method="linear").fit_transform(topics)
    return _biased(X, np.radians(0.1))


def _rmse(poses, truth):
    return float(np.sqrt(np.mean(np.sum((poses[:, :2] - truth[:, :2]) ** 2, axis=1))))


def test_map_candidate_removes_the_drift_in_a_place_seen_in_training(
    run, frame, revisit
):
    X = _biased(frame, np.radians(0.1))
    y = X[TRUTH].to_numpy()
    matcher = ScanMatcher(scan="scan", mount=run["scan"].attrs["mount"])
    mapped = PoseTracker(matcher=matcher, candidates=["map"], horizons=(1.0,))
    mapped.fit(X, y)
    chained = clone(mapped).set_params(candidates=["scan matching"]).fit(X, y)
    truth = revisit[TRUTH].to_numpy()
    on_map = mapped.predict(revisit, start=truth[0])
    on_chain = chained.predict(revisit, start=truth[0])
    # The room's walls in the map's frame: every registration puts the scan
    # back where the training run saw it, so the error does not grow.
    assert _rmse(on_map, truth) < 0.05
    assert _rmse(on_map, truth) < 0.5 * _rmse(on_chain, truth)
    points = mapped.map_points_
    assert points.shape[1] == 2 and len(points) > 100
    assert mapped.correction_ == {"map_points": len(points)}
    # The map is of the training targets' frame: its points bound the room.
    assert np.all(np.abs(points) < 10.0)


def test_map_candidate_without_a_map_is_the_scan_matching(run, frame):
    # Scans that return nothing in training leave an empty map: no row is
    # ever registered to it, and the chain is the matcher's alone.
    X = _biased(frame, np.radians(0.1))
    beams = [c for c in X.columns if c.startswith("scan.range_")]
    blind = X.copy()
    blind[beams] = np.inf
    y = X[TRUTH].to_numpy()
    matcher = ScanMatcher(scan="scan", mount=run["scan"].attrs["mount"])
    mapped = PoseTracker(matcher=matcher, candidates=["map"], horizons=(1.0,))
    mapped.fit(blind, y)
    assert len(mapped.map_points_) == 0
    chained = clone(mapped).set_params(candidates=["scan matching"]).fit(X, y)
    mapped.matcher_ = chained.matcher_
    np.testing.assert_allclose(
        mapped.predict(X, start=y[0]), chained.predict(X, start=y[0])
    )


def test_a_map_model_file_predicts_what_the_model_did(run, revisit, tmp_path):
    from seq2seq_pose import load_model, save_model

    X = _biased(
        SyncTopics(reference="scan", method="linear").fit_transform(
            {t: run[t] for t in ("scan", "odom", "ground_truth")}
        ),
        np.radians(0.1),
    )
    y = X[TRUTH].to_numpy()
    matcher = ScanMatcher(scan="scan", mount=run["scan"].attrs["mount"])
    tracker = PoseTracker(matcher=matcher, candidates=["map"], horizons=(1.0,))
    tracker.fit(X, y)
    save_model(tracker, tmp_path / "map.zip")
    loaded = load_model(tmp_path / "map.zip")
    start = revisit[TRUTH].to_numpy()[0]
    np.testing.assert_array_equal(loaded.map_points_, tracker.map_points_)
    np.testing.assert_array_equal(
        loaded.predict(revisit, start=start), tracker.predict(revisit, start=start)
    )


def test_pose_tracker_map_distance_is_validated(frame):
    with pytest.raises(ValueError, match="map_distance"):
        PoseTracker(map_distance=0.0).fit(frame, frame[TRUTH].to_numpy())


def test_scan_matcher_recovers_when_the_odometry_lags(run, frame):
    # Stale odometry for 3 s, then one catch-up jump: the guess of the jump
    # row lies beyond the trusted correction. Without a retry the row falls
    # back to the jump, and the motion the matcher already tracked while the
    # odometry stood still is counted twice.
    mount = run["scan"].attrs["mount"]
    poses = odometry_poses(frame)
    k = len(frame) // 2
    lagging = frame.copy()
    poses[k - 60 : k] = poses[k - 61]
    lagging["odom.x"], lagging["odom.y"] = poses[:, 0], poses[:, 1]
    lagging["odom.qz"] = np.sin(poses[:, 2] / 2)
    lagging["odom.qw"] = np.cos(poses[:, 2] / 2)

    def chain(X, retry):
        out = ScanMatcher(scan="scan", mount=mount, retry=retry).fit_transform(X)
        increments = out[["match.dx", "match.dy", "match.dyaw"]].to_numpy()
        return geometry.integrate(np.zeros(3), increments)[k + 1, :2]

    reference = chain(frame, True)
    jump = np.hypot(*geometry.relative(poses[k - 1], poses[k])[:2])
    assert jump > 1.0  # beyond max_correction: the odometry guess is not trusted
    assert np.hypot(*(chain(lagging, True) - reference)) < 0.1
    assert np.hypot(*(chain(lagging, False) - reference)) > 0.5


def test_files_written_before_a_parameter_load_with_its_default(frame):
    tracker = PoseTracker(candidates=["odometry"], horizons=(1.0,)).fit(
        frame, frame[TRUTH].to_numpy()
    )
    state = tracker.__getstate__()
    del state["map_distance"]  # as in a file from before map_distance
    old = PoseTracker.__new__(PoseTracker)
    old.__setstate__(state)
    assert old.get_params()["map_distance"] == 0.2
    assert clone(old).map_distance == 0.2
    np.testing.assert_array_equal(old.predict(frame), tracker.predict(frame))
    matcher = ScanMatcher(scan="scan").fit(frame)
    state = matcher.__getstate__()
    del state["retry"]
    old = ScanMatcher.__new__(ScanMatcher)
    old.__setstate__(state)
    assert old.retry is True
