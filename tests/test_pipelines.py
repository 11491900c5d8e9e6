"""The thesis pipelines on simulated MOnarCH runs, and their target helpers."""

import numpy as np
import pandas as pd
import pytest
import sklearn
from sklearn.metrics import make_scorer
from sklearn.model_selection import (
    GridSearchCV,
    GroupKFold,
    TimeSeriesSplit,
    cross_validate,
)

from seq2seq_pose import RecordingError, SyncTopics
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.filters import median_slope_filter, rolling_median
from seq2seq_pose.metrics import rmse
from seq2seq_pose.pipelines import (
    make_orientation_pipeline,
    make_pose_pipeline,
    make_position_pipeline,
    orientation_target,
    pose_target,
    position_target,
)

# Tiny networks and one or two epochs: these tests check the plumbing.
ORIENTATION = {
    "model__estimator__hidden_sizes": (4, 2, 1),
    "model__estimator__max_epochs": 2,
    "model__estimator__random_state": 0,
}
# CmTokenizer clips the stamp words beyond 9.99 s (and far ranges), as the
# thesis did, and maps words unseen in short training runs to UNK: its own
# tests check those warnings.
pytestmark = pytest.mark.filterwarnings(
    "ignore:CmTokenizer:seq2seq_pose.exceptions.DataWarning"
)

POSITION = {
    "model__estimator__embedding_dim": 8,
    "model__estimator__hidden_size": 8,
    "model__estimator__max_epochs": 1,
    "model__estimator__random_state": 0,
}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _frame(trajectory, seed, duration=20.0):
    return SyncTopics().fit_transform(
        make_monarch_run(duration, trajectory=trajectory, random_state=seed)
    )


@pytest.fixture(scope="module")
def train():
    return _frame("train", 0)


@pytest.fixture(scope="module")
def test():
    return _frame("test", 1)


@pytest.fixture(scope="module")
def orientation(train):
    pipe = make_orientation_pipeline(**ORIENTATION)
    return pipe.fit(train, orientation_target(train))


@pytest.fixture(scope="module")
def position(train):
    return make_position_pipeline(**POSITION).fit(train, position_target(train))


def test_orientation_pipeline_predicts_median_filtered_degrees(orientation, test):
    pred = orientation.predict(test)
    assert pred.shape == (len(test),) and np.isfinite(pred).all()
    stages = orientation[-1].predict_stages(orientation[:-1].transform(test))
    np.testing.assert_allclose(pred, stages["filtered"])
    # The thesis filters the yaw with a median of 15 and no slope stage.
    np.testing.assert_allclose(stages["filtered"], rolling_median(stages["raw"], 15))


def test_position_pipeline_predicts_metres(position, test):
    pred = position.predict(test)
    assert pred.shape == (len(test), 2) and np.isfinite(pred).all()
    model = position.named_steps["model"]
    assert (model.median_window, model.slope_window, model.max_slope) == (25, 65, 0.1)
    words = model.estimator_.target_tokenizer_.words_
    assert model.estimator_.n_target_words_ == len(words)


def test_pose_pipeline_decodes_x_y_and_yaw_in_one_network(train, test):
    target = pose_target(train)
    pipe = make_pose_pipeline(**POSITION, model__estimator__front_end_stride=8)
    pipe.fit(train, target)
    net = pipe.named_steps["model"].estimator_
    assert net.n_outputs_ == 3 and net.net_.module_.encoder_steps(196) == 25
    stages = pipe[-1].predict_stages(pipe[:-1].transform(test))
    raw, filtered = stages["raw"], stages["filtered"]
    assert raw.shape == (len(test), 3) and np.isfinite(filtered).all()
    # yaw words are whole degrees; x and y centimetres
    np.testing.assert_array_equal(raw[:, 2], np.rint(raw[:, 2]))
    np.testing.assert_allclose(raw[:, :2] * 100, np.rint(raw[:, :2] * 100), atol=1e-9)
    # yaw is median-filtered on the circle, never the slope filter
    circular = median_slope_filter(
        raw[:, 2], median_window=25, max_slope=None, angular="degrees"
    )
    np.testing.assert_allclose(filtered[:, 2], circular)


def test_pose_target_is_metres_and_degrees(train):
    pose = pose_target(train)
    np.testing.assert_allclose(pose[:, :2], position_target(train))
    np.testing.assert_allclose(pose[:, 2], orientation_target(train))


@pytest.mark.parametrize("fitted", ["orientation", "position"])
def test_networks_never_see_the_targets(fitted, request):
    pipe = request.getfixturevalue(fitted)
    names = list(pipe.named_steps["model"].feature_names_in_)
    assert not [n for n in names if n.startswith(("ground_truth.", "encoders."))]
    assert "odom.yaw" in names and "odom.qz" not in names


def test_grid_search_with_a_custom_rmse_scorer(train):
    def mean_rmse(y_true, y_pred):
        return float(np.mean(rmse(y_true, y_pred)))

    search = GridSearchCV(
        make_position_pipeline(**POSITION),
        {"model__estimator__hidden_size": [4, 8], "model__median_window": [1, 25]},
        scoring=make_scorer(mean_rmse, greater_is_better=False),
        cv=TimeSeriesSplit(n_splits=2),
        refit=False,
    )
    search.fit(train, position_target(train))
    scores = search.cv_results_["mean_test_score"]
    assert len(scores) == 4 and np.all(scores <= 0) and np.isfinite(scores).all()
    assert set(search.best_params_) == {
        "model__estimator__hidden_size",
        "model__median_window",
    }


def test_cross_validate_over_two_recordings_routes_groups():
    first, second = _frame("train", 2, 10.0), _frame("test", 3, 10.0)
    frame = pd.concat([first, second], ignore_index=True)
    groups = np.repeat(["run_a", "run_b"], [len(first), len(second)])
    with sklearn.config_context(enable_metadata_routing=True):
        pipe = make_orientation_pipeline(**ORIENTATION)
        pipe.named_steps["model"].estimator.set_fit_request(groups=True)
        result = cross_validate(
            pipe,
            frame,
            orientation_target(frame),
            cv=GroupKFold(n_splits=2),
            params={"groups": groups},
            scoring="neg_root_mean_squared_error",
        )
    assert np.isfinite(result["test_score"]).all()


def test_params_reach_the_steps():
    pipe = make_orientation_pipeline(
        model__estimator__window=3, select__features=["odom.*", "stamp"]
    )
    assert pipe.named_steps["model"].estimator.window == 3
    assert pipe.named_steps["select"].features == ["odom.*", "stamp"]
    with pytest.raises(ValueError, match="no_such_step"):
        make_position_pipeline(no_such_step__x=1)


# -- target helpers ---
def test_targets_from_the_synchronized_frame(train):
    yaw = orientation_target(train)
    np.testing.assert_allclose(yaw, np.degrees(train["ground_truth.yaw"]))
    np.testing.assert_allclose(
        orientation_target(train, degrees=False), train["ground_truth.yaw"]
    )
    xy = position_target(train)
    assert xy.shape == (len(train), 2)
    np.testing.assert_array_equal(xy[:, 1], train["ground_truth.y"])


def test_target_helpers_name_what_is_wrong(train):
    with pytest.raises(RecordingError, match="'encoders.yaw'"):
        orientation_target(train, topic="encoders")
    bad = train.copy()
    bad.loc[3, "ground_truth.x"] = np.nan
    with pytest.raises(RecordingError, match="'ground_truth.x' has 1 non-finite"):
        position_target(bad)
    with pytest.raises(RecordingError, match="DataFrame"):
        position_target(train.to_numpy())


def test_relative_pose_pipeline_learns_the_correction_to_the_odometry():
    pipe = make_pose_pipeline(relative=True, model__estimator__front_end_stride=8)
    assert pipe.base == ("odom.x", "odom.y", "odom.yaw")
    assert pipe.angular == [None, None, "degrees"]
    translator = pipe.estimator.named_steps["model"].estimator
    assert (translator.front_end_stride, translator.target_clip) == (8, None)
    # a clip given by the caller wins over the relative default
    pipe = make_pose_pipeline(relative=True, model__estimator__target_clip=500)
    assert pipe.estimator.named_steps["model"].estimator.target_clip == 500


# -- WeightColumns (the orientation pipeline's beam weights) ---
def test_weight_columns_weighs_the_matching_columns_first_pattern_first():
    from seq2seq_pose import WeightColumns

    X = pd.DataFrame(
        {
            "scan.range_0": [2.0, -4.0],
            "scan2.range_3": [1.0, 1.0],
            "odom.yaw": [3.0, 5.0],
        }
    )
    weigh = WeightColumns(weights={"scan2.*": 10.0, "*.range_*": 0.5}).fit(X)
    np.testing.assert_array_equal(weigh.weights_, [0.5, 10.0, 1.0])
    out = weigh.set_output(transform="pandas").transform(X)
    assert list(out.columns) == list(X.columns)
    np.testing.assert_array_equal(out.to_numpy(), [[1.0, 10.0, 3.0], [-2.0, 10.0, 5.0]])
    assert list(weigh.get_feature_names_out()) == list(X.columns)
    # A pattern that matches nothing weighs nothing; float32 stays float32.
    lone = WeightColumns(weights={"*.range_*": 0.5}).fit(X[["odom.yaw"]])
    np.testing.assert_array_equal(lone.weights_, [1.0])
    assert (
        WeightColumns({"x0": 2.0}).fit_transform(np.ones((2, 1), np.float32)).dtype
        == np.float32
    )


@pytest.mark.parametrize(
    "weights, match",
    [
        ({"a": "heavy"}, "weight of 'a' must be a finite number"),
        ({"a": np.inf}, "finite number"),
        ({"a": True}, "map column names or patterns"),
        ({3: 1.0}, "map column names or patterns"),
    ],
)
def test_weight_columns_names_a_bad_weight(weights, match):
    from sklearn.utils._param_validation import InvalidParameterError

    from seq2seq_pose import WeightColumns

    with pytest.raises(InvalidParameterError, match=match):
        WeightColumns(weights=weights).fit(np.ones((2, 2)))


def test_orientation_pipeline_weighs_the_beams_after_scaling(orientation, test):
    from seq2seq_pose.pipelines import ORIENTATION_SCAN_WEIGHT

    weigh = orientation.named_steps["weigh"]
    names = orientation.named_steps["scale"].get_feature_names_out()
    beams = np.array([".range_" in n for n in names])
    assert beams.sum() > 100 and (~beams).sum() == 6
    np.testing.assert_array_equal(weigh.weights_[beams], ORIENTATION_SCAN_WEIGHT)
    np.testing.assert_array_equal(weigh.weights_[~beams], 1.0)
    scaled = orientation[:-2].transform(test)
    np.testing.assert_allclose(
        orientation[:-1].transform(test).to_numpy(), scaled.to_numpy() * weigh.weights_
    )
    # Without the step (and at the Keras lr) it is the pipeline as in the thesis.
    plain = make_orientation_pipeline(weigh="passthrough", model__estimator__lr=1e-3)
    assert [n for n, s in plain.steps if s != "passthrough"] == [
        "decimate",
        "yaw",
        "select",
        "scale",
        "model",
    ]
