"""Registration trust: the features, the classifier, and the tracker's choice."""

import warnings

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.utils.estimator_checks import parametrize_with_checks

from seq2seq_pose import ScanMatcher, SyncTopics, geometry, load_model, save_model
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.localization import (
    TRUST_FEATURES,
    PoseTracker,
    RegistrationTrust,
    ScanToMap,
    map_points,
    odometry_poses,
    trust_labels,
)
from seq2seq_pose.localization._trust import (
    apply_front_trust,
    features_frame,
    fit_trust,
    front_labels,
)

TRUTH = ["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]
N_BEAMS = 360
GEOMETRY = {
    "angle_min": -np.pi,
    "angle_increment": 2 * np.pi / N_BEAMS,
    "range_min": 0.05,
    "range_max": 30.0,
}


def _params():
    return {**ScanMatcher()._params(), "downsampling": 0.02}


def _cast(segments, pose):
    """Ranges of a 360° laser at ``pose`` among wall ``segments``."""
    angles = GEOMETRY["angle_min"] + GEOMETRY["angle_increment"] * np.arange(N_BEAMS)
    d = np.column_stack([np.cos(angles + pose[2]), np.sin(angles + pose[2])])
    ranges = np.full(N_BEAMS, np.inf)
    for a, b in np.asarray(segments, np.float64):
        e = b - a
        w = a - pose[:2]
        den = d[:, 0] * (-e[1]) - d[:, 1] * (-e[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[0] * (-e[1]) - w[1] * (-e[0])) / den
            s = (d[:, 0] * w[1] - d[:, 1] * w[0]) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        ranges[hit] = np.minimum(ranges[hit], t[hit])
    ranges[ranges > 25.0] = np.inf
    return ranges


CORRIDOR = [[(-20.0, -1.0), (20.0, -1.0)], [(-20.0, 1.0), (20.0, 1.0)]]
ROOM = [
    [(-3.0, -2.0), (3.0, -2.0)],
    [(3.0, -2.0), (3.0, 2.5)],
    [(3.0, 2.5), (-3.0, 2.5)],
    [(-3.0, 2.5), (-3.0, -2.0)],
    [(0.5, -2.0), (0.5, -0.5)],  # a column: no symmetry
]


def _localizer(segments, record=True, trust=None):
    poses = np.array([[x, y, 0.0] for x in np.arange(-2.0, 2.01, 0.5) for y in (0.0,)])
    ranges = np.array([_cast(segments, p) for p in poses])
    points = map_points(ranges, poses, _params(), GEOMETRY)
    return ScanToMap(
        _params(), GEOMETRY, N_BEAMS, points, record=record, trust=trust
    ), ranges


def _registrations(segments, offsets, seed):
    """Features and labels of scans registered from guesses ``offsets`` off."""
    localizer, _ = _localizer(segments)
    rng = np.random.default_rng(seed)
    features, labels = [], []
    for offset in offsets:
        truth = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-0.3, 0.3), 0.0])
        truth[2] = rng.uniform(-0.2, 0.2)
        ranges = _cast(segments, truth)
        step = rng.normal(size=3) * offset
        guess = geometry.compose(truth, step)
        pose, _, _ = localizer.register(localizer.points(ranges), guess)
        matched, row, _ = localizer.last
        features.append(row)
        labels.append(trust_labels(matched, truth)[0])
    return np.array(features), np.array(labels)


def test_features_show_a_corridor_s_degenerate_direction():
    corridor, _ = _localizer(CORRIDOR)
    room, _ = _localizer(ROOM)
    pose = np.array([0.3, 0.1, 0.05])
    corridor.register(corridor.points(_cast(CORRIDOR, pose)), pose)
    room.register(room.points(_cast(ROOM, pose)), pose)
    f_corridor = dict(zip(TRUST_FEATURES, corridor.last[1]))
    f_room = dict(zip(TRUST_FEATURES, room.last[1]))
    # No line constrains the corridor's length; the room's walls run both ways.
    assert f_corridor["hessian_min"] < 0.02
    assert f_room["hessian_min"] > 0.1
    assert f_corridor["hessian_cond"] > f_room["hessian_cond"] + 1.0
    for f in (f_corridor, f_room):  # registered from the true pose
        assert f["converged"] == 1.0 and f["inliers"] > 0.9 and f["overlap"] > 0.9
        assert f["fitness"] < 1e-3 and f["correction_m"] < 0.05


@pytest.fixture(scope="module")
def simulated():
    """Room and corridor registrations from good and from far-off guesses."""
    parts = []
    for seed, segments in enumerate((ROOM, CORRIDOR)):
        offsets = np.repeat([[0.02, 0.02, 0.01], [0.6, 0.6, 0.3]], 40, axis=0)
        parts.append(_registrations(segments, offsets, seed))
    X = np.vstack([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts])
    return features_frame(X), y


def test_far_off_guesses_in_a_corridor_give_bad_registrations(simulated):
    X, y = simulated
    # Both classes are there: the labels are the truth's, not the offsets'.
    assert 10 < y.sum() < len(y) - 10


def test_classifier_separates_good_and_bad_registrations(simulated):
    X, y = simulated
    rng = np.random.default_rng(0)
    test = rng.random(len(y)) < 0.3
    trust = RegistrationTrust(random_state=0).fit(X[~test], y[~test])
    accuracy = (trust.predict(X[test]) == y[test]).mean()
    majority = max(y[test].mean(), 1 - y[test].mean())
    assert accuracy >= 0.9
    assert accuracy > majority
    # The probability ranks the agreeing registrations above the others.
    proba = trust.predict_proba(X[test])[:, list(trust.classes_).index(True)]
    assert proba[y[test]].mean() > proba[~y[test]].mean() + 0.3


def test_fast_paths_agree_with_predict_proba(simulated):
    X, y = simulated
    trust = RegistrationTrust(threshold=0.7).fit(X, y)
    expected = trust.predict_proba(X)[:, 1] >= 0.7
    assert (trust.trusted(X.to_numpy()) == expected).all()
    assert [trust.trusted_one(row) for row in X.to_numpy()] == expected.tolist()
    assert (trust.predict(X) == expected).all()
    nan = X.to_numpy()[:2].copy()
    nan[0, 0] = np.nan
    assert trust.trusted(nan).tolist() == [False, expected[1]]
    assert trust.trusted_one(nan[0]) is False


def test_sklearn_conventions(simulated):
    X, y = simulated
    trust = RegistrationTrust(C=0.5, random_state=3)
    assert clone(trust).get_params() == trust.get_params()
    assert trust.get_params()["C"] == 0.5
    a = clone(trust).fit(X, y).predict_proba(X)
    b = clone(trust).fit(X, y).predict_proba(X)
    np.testing.assert_array_equal(a, b)
    fitted = clone(trust).fit(X, y)
    assert list(fitted.get_feature_names_out()) == list(TRUST_FEATURES)
    assert fitted.n_features_in_ == len(TRUST_FEATURES)
    with pytest.raises(ValueError, match="columns|feature names"):
        fitted.predict(X[list(TRUST_FEATURES)[::-1]])
    with pytest.raises(ValueError, match="'C' parameter"):
        RegistrationTrust(C=0.0).fit(X, y)


@parametrize_with_checks([RegistrationTrust()])
def test_common_checks(estimator, check):
    check(estimator)


def test_fit_trust_needs_both_classes():
    X = np.random.default_rng(0).random((50, len(TRUST_FEATURES)))
    assert fit_trust(X, np.ones(50, bool)) is None
    labels = np.arange(50) % 2 == 0
    assert isinstance(fit_trust(X, labels), RegistrationTrust)


# --- the tracker ----------------------------------------------------------


@pytest.fixture(scope="module")
def run():
    return make_monarch_run(duration=45.0, random_state=0)


@pytest.fixture(scope="module")
def frame(run):
    topics = {t: run[t] for t in ("scan2", "odom", "ground_truth")}
    return SyncTopics(reference="scan2", method="linear").fit_transform(topics)


@pytest.fixture(scope="module")
def tracker(run, frame):
    y = frame[TRUTH].to_numpy()
    mount = run["scan2"].attrs["mount"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return PoseTracker(
            matcher=ScanMatcher(scan="scan2", mount=mount),
            candidates=["graph"],  # the odometry is scored as the reference
            horizons=(1.0, 5.0),
        ).fit(frame, y)


def test_the_summary_says_which_trust_was_kept(tracker):
    trust = tracker.fit_summary_["trust"]
    assert set(trust) >= {"front end", "map", "kept", "scores"}
    assert trust["front end"] in ("fixed", "learned")
    assert trust["map"] in ("fixed", "learned")
    scores = trust["scores"]
    assert scores["fixed"] == tracker.cv_results_[tracker.selected_]["score"]
    # A learned trust is kept only where it validates better, by more than
    # harm_tolerance, and does no harm.
    bar = (1 - tracker.harm_tolerance) * scores["fixed"]
    label = tracker.selected_
    passing = [
        v
        for v, score in scores.items()
        if v != "fixed"
        and score < bar
        and tracker.cv_results_[f"{label} + learned trust ({v})"]["harmless"]
    ]
    assert trust["kept"] == min(passing, key=scores.get, default="fixed")
    # Each kind was validated (scored, or stopped on the last fold: then it
    # has no entry of its own) or had too few registrations of a class.
    stopped = trust["not_better_on_the_last_fold"]
    for kind in ("front end", "map"):
        where = [kind in scores, kind in stopped, kind in trust["no_classifier"]]
        assert sum(where) == 1
    for v in stopped:
        assert f"{label} + learned trust ({v})" not in tracker.cv_results_
    assert tracker.correction_["trust"] == {
        "front end": trust["front end"],
        "map": trust["map"],
    }


def test_a_trust_that_cannot_validate_better_leaves_the_fixed_tests(tracker, frame):
    model = clone(tracker).set_params(harm_tolerance=0.99)  # a bar of 1 %
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.fit(frame, frame[TRUTH].to_numpy())
    trust = model.fit_summary_["trust"]
    assert trust["kept"] == "fixed"
    assert (trust["front end"], trust["map"]) == ("fixed", "fixed")
    assert model.method_.front_trust is None and model.method_.map_trust is None


def test_front_end_labels_follow_the_targets(tracker, frame):
    y = frame[TRUTH].to_numpy()
    data = tracker._data(frame, tracker.matcher_)
    features, labels = front_labels(data, y, np.arange(len(y)))
    assert len(features) > 0.9 * len(y)
    assert np.isfinite(features).all()
    # A registration moved off its own result disagrees with the targets.
    shifted = dict(data, candidate_motion=data["candidate_motion"] + [0.3, 0, 0])
    assert labels.mean() > 0.5
    assert front_labels(shifted, y, np.arange(len(y)))[1].mean() < 0.05


def test_learned_trust_streams_and_saves_as_it_predicts(tracker, frame, tmp_path):
    """With learned trust of both kinds the stream and a model file give the
    offline poses."""
    y = frame[TRUTH].to_numpy()
    data = tracker._data(frame, tracker.matcher_)
    features, labels = front_labels(data, y, np.arange(len(y)))
    # Labels at a tolerance that splits this clean run, to get both classes.
    error = np.median(features[:, TRUST_FEATURES.index("fitness")])
    labels = features[:, TRUST_FEATURES.index("fitness")] <= error
    learned = fit_trust(features, labels, 0)
    model = clone(tracker)
    model.set_params(candidates=["graph"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.fit(frame, y)
    model.method_.front_trust = learned
    model.method_.map_trust = learned
    trusted = apply_front_trust(learned, data)["ok"]
    assert 0 < trusted.mean() < 1  # it does decide
    offline = model.predict(frame, start=y[0], smooth=False)
    stream = model.stream(start=y[0])
    odom = odometry_poses(frame)
    ranges = frame.filter(like="scan2.range_").to_numpy()
    online = np.array([stream.update(r, o) for r, o in zip(ranges, odom)])
    np.testing.assert_allclose(online, offline, atol=1e-9)
    assert np.isfinite(offline).all()
    save_model(model, tmp_path / "trust.zip")
    loaded = load_model(tmp_path / "trust.zip")
    assert isinstance(loaded.method_.front_trust, RegistrationTrust)
    np.testing.assert_array_equal(
        loaded.predict(frame, start=y[0], smooth=False), offline
    )


def test_untrained_tracker_has_no_trust_entry(frame):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = PoseTracker(matcher=ScanMatcher(scan="scan2")).fit(frame)
    assert "trust" not in model.fit_summary_


def test_a_front_end_that_goes_wrong_gets_its_classifier_validated(frame):
    """Without the laser's mount the matcher's motion is the laser's, off the
    base's in every turn: both classes of registrations, so the front end's
    classifier is trained and scored on the folds."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = PoseTracker(
            matcher=ScanMatcher(scan="scan2"), candidates=["graph"], horizons=(1.0,)
        ).fit(frame, frame[TRUTH].to_numpy())
    trust = model.fit_summary_["trust"]
    assert "front end" not in trust["no_classifier"]
    stopped = "front end" in trust["not_better_on_the_last_fold"]
    key = f"{model.selected_} + learned trust (front end)"
    assert stopped != (key in model.cv_results_)
    if not stopped:
        assert len(model.cv_results_[key]["fold_scores"]) == model.n_splits
