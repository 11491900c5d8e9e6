"""OdometryRelative: the estimator learns the correction to wheel odometry."""

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.linear_model import LinearRegression

from seq2seq_pose import OdometryRelative, RecordingError, SyncTopics
from seq2seq_pose._angles import yaw_to_quat
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.pipelines import (
    make_position_pipeline,
    position_target,
    predict_stages,
)

# The common checks of scikit-learn feed plain arrays; this meta-estimator reads
# the odometry columns of a synchronized frame by name, so its contract is
# tested directly here.


def frame(n=50, seed=0):
    rng = np.random.default_rng(seed)
    yaw = np.linspace(-3.0, 3.0, n)
    qx, qy, qz, qw = yaw_to_quat(yaw)
    return pd.DataFrame(
        {
            "odom.x": rng.normal(size=n),
            "odom.y": rng.normal(size=n),
            "odom.qx": qx,
            "odom.qy": qy,
            "odom.qz": qz,
            "odom.qw": qw,
            "f": rng.normal(size=n),
        }
    ), yaw


def test_learns_the_residual_exactly():
    X, _ = frame()
    y = np.column_stack([X["odom.x"] + 0.3 * X["f"], X["odom.y"] - 0.1])
    model = OdometryRelative(LinearRegression()).fit(X, y)
    np.testing.assert_allclose(model.predict(X), y, atol=1e-9)
    np.testing.assert_allclose(model.estimator_.predict(X), y - X[["odom.x", "odom.y"]])


def test_add_odometry_finishes_the_estimators_own_output():
    X, _ = frame()
    y = np.column_stack([X["odom.x"] + 0.3 * X["f"], X["odom.y"] - 0.1])
    model = OdometryRelative(LinearRegression()).fit(X, y)
    residual = model.estimator_.predict(X.iloc[:7])
    np.testing.assert_array_equal(
        model.add_odometry(residual, X.iloc[:7]), model.predict(X.iloc[:7])
    )


def test_yaw_from_the_quaternion_wraps_in_degrees():
    X, yaw = frame()
    truth = np.degrees(yaw) + 5.0  # crosses +180 near the end
    truth = (truth + 180) % 360 - 180
    model = OdometryRelative(
        LinearRegression(), base=("odom.yaw",), angular="degrees"
    ).fit(X, truth)
    # the residual is 5 degrees everywhere once wrapped: nothing to learn
    np.testing.assert_allclose(model.estimator_.predict(X), 5.0, atol=1e-6)
    pred = model.predict(X)
    assert pred.shape == truth.shape and np.all(np.abs(pred) <= 180)
    np.testing.assert_allclose(pred, truth, atol=1e-6)


def test_joint_pose_wraps_only_the_angular_column():
    X, yaw = frame()
    truth = np.column_stack(
        [X["odom.x"] + 200.0, X["odom.y"], (np.degrees(yaw) + 185) % 360 - 180]
    )
    model = OdometryRelative(
        LinearRegression(),
        base=("odom.x", "odom.y", "odom.yaw"),
        angular=[None, None, "degrees"],
    ).fit(X, truth)
    # x keeps its 200 m residual (never wrapped); yaw's is 5 degrees once wrapped
    np.testing.assert_allclose(
        model.estimator_.predict(X), [[200.0, 0.0, 5.0]] * 50, atol=1e-6
    )
    np.testing.assert_allclose(model.predict(X), truth, atol=1e-6)
    with pytest.raises(ValueError, match="angular has 2 entries"):
        OdometryRelative(
            LinearRegression(),
            base=("odom.x", "odom.y", "odom.yaw"),
            angular=[None, "degrees"],
        ).fit(X, truth)


def test_bad_input():
    X, _ = frame()
    with pytest.raises(RecordingError, match="odom.z"):
        OdometryRelative(LinearRegression(), base=("odom.z",)).fit(X, X["odom.x"])
    with pytest.raises(ValueError, match="base names 2"):
        OdometryRelative(LinearRegression()).fit(X, X["odom.x"])
    with pytest.raises(RecordingError, match="DataFrame"):
        OdometryRelative(LinearRegression()).fit(X.to_numpy(), X["odom.x"])
    assert "estimator_" not in vars(clone(OdometryRelative(LinearRegression())))


def test_predict_stages_include_the_odometry():
    run = make_monarch_run(10.0, random_state=0)
    X = SyncTopics().fit_transform(run)
    y = position_target(X)
    pipe = make_position_pipeline(
        model__estimator__max_epochs=1,
        model__estimator__hidden_size=8,
        model__estimator__embedding_dim=4,
    )
    model = OdometryRelative(pipe).fit(X, y)
    stages = predict_stages(model, X)
    assert set(stages) == {"raw", "median", "filtered"}
    odom = X[["odom.x", "odom.y"]].to_numpy()
    inner = predict_stages(model.estimator_, X)
    np.testing.assert_allclose(stages["raw"], inner["raw"] + odom)
    np.testing.assert_allclose(model.predict(X), stages["filtered"])
