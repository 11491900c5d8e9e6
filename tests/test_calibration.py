import numpy as np
import pytest

from seq2seq_pose import MecanumOdometry, RecordingError
from seq2seq_pose.datasets import load_optiodom_square
from seq2seq_pose.metrics import ate, yaw_rmse
from seq2seq_pose.odometry._calibration import calibrate_odometry


@pytest.fixture(scope="module")
def optiodom():
    return load_optiodom_square()


def _errors(odometry, recording):
    est = odometry.transform(recording["encoders"])
    gt = recording["ground_truth"]
    xy_true, xy_pred = gt[["x", "y"]].to_numpy(), est[["x", "y"]].to_numpy()
    pos = float(np.sqrt(np.mean(np.sum((xy_true - xy_pred) ** 2, axis=1))))
    return pos, yaw_rmse(gt["yaw"].to_numpy(), est["yaw"].to_numpy(), degrees=False)


def test_leave_one_run_out_calibration_beats_nominal_twice(optiodom):
    nominal = MecanumOdometry(**optiodom.odometry_params)
    runs = optiodom.recordings
    for held_out in (0, 5):
        train = [r for i, r in enumerate(runs) if i != held_out]
        calibrated = calibrate_odometry(nominal, train)
        pos_nominal, yaw_nominal = _errors(nominal, runs[held_out])
        pos_cal, yaw_cal = _errors(calibrated, runs[held_out])
        assert pos_cal < pos_nominal / 2
        assert yaw_cal < yaw_nominal / 2


def test_recovers_a_known_matrix_on_synthetic_motion(optiodom):
    nominal = MecanumOdometry(**optiodom.odometry_params)
    true = nominal.set_params(wheel_matrix=nominal.wheel_matrix * [[1.1], [0.9], [1.2]])
    run = dict(optiodom.recordings[0])
    poses = true.transform(run["encoders"])
    run["ground_truth"] = poses
    fitted = calibrate_odometry(MecanumOdometry(**optiodom.odometry_params), run)
    np.testing.assert_allclose(fitted.wheel_matrix, true.wheel_matrix, atol=2e-3)
    assert (
        ate(
            poses[["x", "y"]].to_numpy(),
            fitted.transform(run["encoders"])[["x", "y"]].to_numpy(),
        ).rmse
        < 1e-3
    )


def test_bad_input(optiodom):
    nominal = MecanumOdometry(**optiodom.odometry_params)
    with pytest.raises(RecordingError, match="ground_truth"):
        calibrate_odometry(nominal, {"encoders": optiodom.recordings[0]["encoders"]})
    with pytest.raises(ValueError, match="segment"):
        calibrate_odometry(nominal, optiodom.recordings[:1], segment=0)
    with pytest.raises(RecordingError, match="segment"):
        calibrate_odometry(nominal, optiodom.recordings[:1], segment=5000)
