"""PoseFusion: Kalman filter / RTS smoother of network poses and odometry.

Synthetic data: a wandering trajectory at 10 Hz that turns through +-pi a dozen
times; odometry integrated from noisy, biased increments (it drifts by metres);
measurements = truth + Gaussian noise + spikes of 1-2 m (and 1-3 rad on yaw).
"""

import pickle

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils._param_validation import InvalidParameterError

from seq2seq_pose import DataWarning, PoseFusion, RecordingError, SyncTopics
from seq2seq_pose._angles import angle_difference, quat_to_yaw, wrap_angle
from seq2seq_pose.datasets import make_monarch_run
from seq2seq_pose.geometry import increments, integrate
from seq2seq_pose.metrics import ate, rpe, yaw_error, yaw_rmse

MEAS_STD = np.array([0.1, 0.1, 0.05])
# rows x, y, yaw; columns per metre, per radian, floor per row
ODOM_STD = np.array([[0.03, 0.0, 5e-4], [0.01, 0.0, 5e-4], [0.002, 0.03, 5e-4]])
ODOM_BIAS = np.array([0.01, 0.0, 0.01])  # relative scale errors: drift


def make_truth(n=3000, rate=10.0):
    t = np.arange(n) / rate
    speed = 0.4 + 0.1 * np.sin(0.05 * t)
    turn = 0.25 + 0.3 * np.sin(0.03 * t)  # mostly left: yaw crosses +-pi often
    u = np.column_stack([speed, 0.02 * np.sin(0.2 * t), turn]) / rate
    return integrate([0.5, -0.3, 3.0], u)


def make_odometry(truth, std=ODOM_STD, bias=ODOM_BIAS, seed=1):
    """Odometry in its own frame from noisy, biased true increments."""
    rng = np.random.default_rng(seed)
    u = increments(truth)
    d = np.hypot(u[:, 0], u[:, 1])[:, None]
    sigma = np.sqrt((std[:, 0] * d) ** 2 + (std[:, 1] * np.abs(u[:, 2:])) ** 2)
    sigma = np.sqrt(sigma**2 + std[:, 2] ** 2)
    noisy = u * (1 + bias) + rng.normal(size=u.shape) * sigma
    return integrate([0.0, 0.0, 0.0], noisy)


def make_measurements(truth, std=MEAS_STD, spike_rate=0.02, seed=2):
    """Truth + noise + spikes; returns the measurements and the spike masks."""
    rng = np.random.default_rng(seed)
    meas = truth + rng.normal(size=truth.shape) * std
    n = len(truth)
    spikes = rng.random(n) < spike_rate
    angle = rng.uniform(0, 2 * np.pi, spikes.sum())
    size = rng.uniform(1.0, 2.0, spikes.sum())
    meas[spikes, 0] += size * np.cos(angle)
    meas[spikes, 1] += size * np.sin(angle)
    yaw_spikes = rng.random(n) < spike_rate
    jump = rng.choice([-1, 1], yaw_spikes.sum()) * rng.uniform(1, 3, yaw_spikes.sum())
    meas[yaw_spikes, 2] += jump
    meas[:, 2] = wrap_angle(meas[:, 2])
    return meas, spikes, yaw_spikes


@pytest.fixture(scope="module")
def data():
    truth = make_truth()
    odom = make_odometry(truth)
    meas, spikes, yaw_spikes = make_measurements(truth)
    return {
        "truth": truth,
        "odom": odom,
        "meas": meas,
        "spikes": spikes,
        "yaw_spikes": yaw_spikes,
        # the odometry put in the world frame at the start, for comparisons
        "odom_world": integrate(truth[0], increments(odom)),
    }


@pytest.fixture(scope="module")
def fitted(data):
    """Fitted on a separate training run (other noise draws)."""
    truth = make_truth(2000)
    odom = make_odometry(truth, seed=11)
    meas, _, _ = make_measurements(truth, seed=12)
    return PoseFusion().fit_poses(odom, meas, truth)


@pytest.fixture(scope="module")
def results(data, fitted):
    return {
        mode: configured(fitted, mode=mode).fuse(data["odom"], data["meas"])
        for mode in ("filter", "smooth")
    }


def position_rmse(truth, poses):
    return ate(truth, poses).rmse


def configured(fitted, **params):
    """A copy of ``fitted`` with other parameters and the same noise levels."""
    est = clone(fitted).set_params(**params)
    est.measurement_std_ = fitted.measurement_std_
    est.odometry_std_ = fitted.odometry_std_
    return est


# --------------------------------------------------------------------------
# accuracy
# --------------------------------------------------------------------------
def test_smoother_far_below_measurements_and_odometry(data, results):
    truth = data["truth"]
    meas_rmse = position_rmse(truth, data["meas"])
    odom_rmse = position_rmse(truth, data["odom_world"])
    smooth = position_rmse(truth, results["smooth"].poses)
    assert odom_rmse > 1.0  # the odometry really drifts
    assert smooth < 0.15 * meas_rmse
    assert smooth < 0.01 * odom_rmse


def test_filter_below_measurements(data, results):
    truth = data["truth"]
    filtered = position_rmse(truth, results["filter"].poses)
    assert filtered < 0.25 * position_rmse(truth, data["meas"])
    assert yaw_rmse(truth[:, 2], results["filter"].poses[:, 2]) < 0.1 * yaw_rmse(
        truth[:, 2], data["meas"][:, 2]
    )
    assert position_rmse(truth, results["smooth"].poses) < filtered


@pytest.mark.parametrize("delta", [1, 2, 5])
def test_keeps_the_local_accuracy_of_odometry(data, results, delta):
    truth = data["truth"]

    def local(poses):
        return rpe(truth, poses, delta)["trans"].rmse

    odom, meas = local(data["odom_world"]), local(data["meas"])
    assert local(results["smooth"].poses) < 1.3 * odom
    assert local(results["filter"].poses) < 3.0 * odom
    assert local(results["filter"].poses) < 0.05 * meas


def test_spikes_are_gated(data, results):
    res = results["filter"]
    spikes, yaw_spikes = data["spikes"], data["yaw_spikes"]
    assert res.outliers[spikes, 0].mean() > 0.95
    assert res.outliers[yaw_spikes, 1].mean() > 0.95
    assert res.outliers[~spikes, 0].mean() < 0.01  # few correct ones lost
    assert res.outliers[~yaw_spikes, 1].mean() < 0.01
    # the spikes leave no trace in the estimate
    err = np.hypot(*(res.poses[spikes, :2] - data["truth"][spikes, :2]).T)
    assert err.max() < 0.2


def test_consistent_nis_without_spikes(data, results):
    # Mean normalized innovation squared ~ degrees of freedom when the fitted
    # noise matches (the odometry bias makes it a little larger).
    nis = results["filter"].nis
    assert 1.5 < np.nanmean(nis[~data["spikes"], 0]) < 3.0
    assert 0.7 < np.nanmean(nis[~data["yaw_spikes"], 1]) < 1.5


def test_spikes_never_trigger_a_reset(results):
    for res in results.values():
        assert not res.resets.any()


@pytest.mark.parametrize("mode", ["filter", "smooth"])
def test_recovers_when_the_robot_is_moved(data, fitted, mode):
    # At row 1000 the robot is put 1 m aside: the odometry does not see it,
    # every later measurement is beyond the gate, but they agree.
    truth, meas = data["truth"].copy(), data["meas"].copy()
    truth[1000:, 0] += 1.0
    meas[1000:, 0] += 1.0
    res = configured(fitted, mode=mode).fuse(data["odom"], meas)
    err = np.hypot(*(res.poses[:, :2] - truth[:, :2]).T)
    assert np.flatnonzero(res.resets[:, 0]).tolist() == [1009]  # reset_after=10
    assert err[1010:].max() < 0.15
    # the smoother takes the jump as a jump, not as drift spread backwards
    assert err[:1000].max() < 0.15
    stuck = configured(fitted, mode=mode, reset_after=None).filter(data["odom"], meas)
    assert np.hypot(*(stuck[1010:, :2] - truth[1010:, :2]).T).min() > 0.5


def test_recovers_from_a_spike_at_the_start(data, fitted):
    meas = data["meas"][:300].copy()
    meas[0, :2] += 1.5
    res = configured(fitted, mode="filter").fuse(data["odom"][:300], meas)
    assert res.resets[:, 0].sum() == 1
    err = np.hypot(*(res.poses[20:, :2] - data["truth"][20:300, :2]).T)
    assert err.max() < 0.15


def test_gating_none_lets_spikes_in(data, fitted):
    truth = data["truth"]
    robust = configured(fitted, mode="filter")
    naive = configured(fitted, mode="filter", gating=None)
    res = naive.fuse(data["odom"], data["meas"])
    assert not res.outliers.any()
    assert position_rmse(truth, res.poses) > 1.3 * position_rmse(
        truth, robust.filter(data["odom"], data["meas"])
    )


def test_huber_also_robust(data, fitted):
    est = configured(fitted, mode="filter", gating="huber")
    res = est.fuse(data["odom"], data["meas"])
    assert res.outliers[data["spikes"], 0].mean() > 0.95
    truth = data["truth"]
    assert position_rmse(truth, res.poses) < 0.25 * position_rmse(truth, data["meas"])


# --------------------------------------------------------------------------
# angles, causality, groups, missing measurements
# --------------------------------------------------------------------------
def test_yaw_across_pi_has_no_jumps(data, results):
    truth = data["truth"]
    crossings = np.sum(np.abs(np.diff(truth[:, 2])) > np.pi)
    assert crossings >= 5
    for res in results.values():
        yaw = res.poses[:, 2]
        assert np.all((yaw > -np.pi) & (yaw <= np.pi))
        assert np.abs(yaw_error(truth[:, 2], yaw)).max() < 0.1
        # consecutive outputs never differ by a wrap error
        assert np.abs(angle_difference(yaw[1:], yaw[:-1])).max() < 0.2


def test_filter_is_causal(data, fitted):
    est = configured(fitted, mode="filter")
    k = 1500
    changed = data["meas"].copy()
    changed[k:] += 5.0
    changed[k:, 2] = wrap_angle(changed[k:, 2])
    before = est.filter(data["odom"], data["meas"])
    after = est.filter(data["odom"], changed)
    np.testing.assert_array_equal(before[:k], after[:k])
    assert not np.allclose(before[k:], after[k:])
    # the smoother, by contrast, looks ahead
    smooth = est.set_params(mode="smooth")
    assert not np.allclose(
        smooth.filter(data["odom"], data["meas"])[k - 10 : k],
        smooth.filter(data["odom"], changed)[k - 10 : k],
    )


@pytest.mark.parametrize("mode", ["filter", "smooth"])
def test_groups_restart_the_filter(data, fitted, mode):
    est = configured(fitted, mode=mode)
    a = slice(0, 1200)
    b = slice(1200, 2500)
    odom_b = integrate([10.0, -4.0, 1.0], increments(data["odom"][b]))  # own frame
    odom = np.vstack([data["odom"][a], odom_b])
    meas = np.vstack([data["meas"][a], data["meas"][b]])
    labels = np.r_[np.full(1200, "run2"), np.full(1300, "run1")]
    together = est.filter(odom, meas, groups=labels)
    np.testing.assert_allclose(together[:1200], est.filter(odom[:1200], meas[:1200]))
    np.testing.assert_allclose(together[1200:], est.filter(odom[1200:], meas[1200:]))
    # without groups the jump of the odometry frame is read as motion
    assert not np.allclose(est.filter(odom, meas)[1200:1210], together[1200:1210])
    # interleaved rows of two groups are the same two sequences
    order = np.argsort(np.r_[np.arange(1200) * 2, np.arange(1300) * 2 + 1])
    mixed = est.filter(odom[order], meas[order], groups=labels[order])
    np.testing.assert_allclose(mixed, together[order])


@pytest.mark.parametrize("mode", ["filter", "smooth"])
def test_missing_measurements_are_bridged(data, fitted, mode):
    est = configured(fitted, mode=mode)
    truth, meas = data["truth"], data["meas"].copy()
    meas[1::3] = np.nan  # a network at a third of the odometry's rate...
    meas[2::3] = np.nan
    meas[500:600, :2] = np.nan  # ...a stretch without positions
    meas[700:720, 2] = np.nan  # ...and one without yaw
    res = est.fuse(data["odom"], meas)
    assert np.isfinite(res.poses).all()
    assert np.isnan(res.nis[1::3]).all()
    assert position_rmse(truth, res.poses) < 0.3 * position_rmse(
        truth[::3], data["meas"][::3]
    )


def test_rows_before_the_first_measurement(data, fitted):
    est = configured(fitted, mode="filter")
    truth, meas = data["truth"][:300], data["meas"][:300].copy()
    odom = data["odom"][:300]
    meas[:20] = np.nan
    with pytest.warns(DataWarning, match="20 row"):
        filtered = est.filter(odom, meas)
    assert np.isnan(filtered[:20]).all() and np.isfinite(filtered[20:]).all()
    # the smoother composes the odometry backwards from its start
    smoothed = est.set_params(mode="smooth").filter(odom, meas)
    assert np.isfinite(smoothed).all()
    assert np.hypot(*(smoothed[:20, :2] - truth[:20, :2]).T).max() < 0.15
    # a given initial pose starts the filter at row 0
    started = est.set_params(mode="filter").filter(odom, meas, initial_pose=truth[0])
    assert np.isfinite(started).all()


def test_return_cov(data, fitted):
    res = fitted.fuse(data["odom"][:500], data["meas"][:500], return_cov=True)
    assert res.cov.shape == (500, 3, 3)
    np.testing.assert_allclose(res.cov, res.cov.transpose(0, 2, 1), atol=1e-15)
    assert (np.linalg.eigvalsh(res.cov) > 0).all()
    # smoothing uses more data: never less certain than filtering
    filt = configured(fitted, mode="filter")
    f_cov = filt.fuse(data["odom"][:500], data["meas"][:500], return_cov=True).cov
    assert (
        np.trace(res.cov, axis1=1, axis2=2) <= np.trace(f_cov, axis1=1, axis2=2) + 1e-12
    ).all()


def test_consistent_covariance_on_white_noise():
    # Odometry with white noise of the model and no bias, measurements without
    # spikes: the normalized estimation error squared averages 3 (NEES test).
    truth = make_truth(3000)
    odom = make_odometry(truth, bias=np.zeros(3), seed=5)
    meas, _, _ = make_measurements(truth, spike_rate=0.0, seed=6)
    est = PoseFusion(
        mode="filter", measurement_std=MEAS_STD, odometry_std=ODOM_STD, gating=None
    )
    res = est.fuse(odom, meas, return_cov=True)
    err = res.poses - truth
    err[:, 2] = angle_difference(res.poses[:, 2], truth[:, 2])
    nees = np.einsum("ni,nij,nj->n", err, np.linalg.inv(res.cov), err)
    assert 2.0 < nees[100:].mean() < 4.5
    res = est.set_params(mode="smooth").fuse(odom, meas, return_cov=True)
    err = res.poses - truth
    err[:, 2] = angle_difference(res.poses[:, 2], truth[:, 2])
    nees = np.einsum("ni,nij,nj->n", err, np.linalg.inv(res.cov), err)
    assert 2.0 < nees[100:].mean() < 4.5


# --------------------------------------------------------------------------
# fitting
# --------------------------------------------------------------------------
def test_fit_recovers_noise_levels(fitted):
    ratio = fitted.measurement_std_ / MEAS_STD
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), fitted.measurement_std_
    # a scale bias is noise too: std per metre ~ sqrt(noise**2 + bias**2)
    expected = np.array(
        [np.hypot(ODOM_STD[0, 0], ODOM_BIAS[0]), np.hypot(ODOM_STD[1, 0], ODOM_BIAS[1])]
    )
    ratio = fitted.odometry_std_[:2, 0] / expected
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), fitted.odometry_std_
    turn = fitted.odometry_std_[2, 1] / np.hypot(ODOM_STD[2, 1], ODOM_BIAS[2])
    assert 1 / 1.5 < turn < 1.5, fitted.odometry_std_
    assert fitted.n_samples_fit_ == 2000
    assert np.all(np.abs(fitted.measurement_bias_) < 0.02)


def test_manual_noise_is_used_and_needs_no_fit(data):
    est = PoseFusion(measurement_std=MEAS_STD, odometry_std=ODOM_STD)
    assert est.__sklearn_tags__().requires_fit is False
    poses = est.filter(data["odom"][:200], data["meas"][:200])
    assert poses.shape == (200, 3)
    fitted = clone(est).fit_poses(data["odom"], data["meas"], data["truth"])
    np.testing.assert_array_equal(fitted.measurement_std_, MEAS_STD)
    np.testing.assert_array_equal(fitted.odometry_std_, ODOM_STD)
    # only the missing one is fitted
    half = PoseFusion(measurement_std=MEAS_STD).fit_poses(
        data["odom"], data["meas"], data["truth"]
    )
    np.testing.assert_array_equal(half.measurement_std_, MEAS_STD)
    assert half.odometry_std_.shape == (3, 3)


def test_fit_with_groups(data):
    # two runs whose frames differ: no increment is taken across them
    shift = np.repeat([[0.0, 0.0, 0.0], [50.0, 0.0, 0.0]], 1000, axis=0)
    truth, meas = data["truth"][:2000] + shift, data["meas"][:2000] + shift
    odom = data["odom"][:2000] - 0.6 * shift
    groups = np.repeat(["a", "b"], 1000)
    with_groups = PoseFusion().fit_poses(odom, meas, truth, groups=groups)
    alone = PoseFusion().fit_poses(
        data["odom"][:2000], data["meas"][:2000], data["truth"][:2000]
    )
    np.testing.assert_allclose(with_groups.measurement_std_, alone.measurement_std_)
    ratio = with_groups.odometry_std_[:2, 0] / alone.odometry_std_[:2, 0]
    np.testing.assert_allclose(ratio, 1.0, rtol=0.05)
    # without groups the 80 m jump would be read as odometry error
    assert PoseFusion().fit_poses(odom, meas, truth).odometry_std_[0, 0] > 0.3


# --------------------------------------------------------------------------
# the real simulator's output
# --------------------------------------------------------------------------
def monarch_poses(trajectory, seed, noise_seed):
    rec = make_monarch_run(duration=120, trajectory=trajectory, random_state=seed)
    sync = SyncTopics(
        reference="ground_truth", topics=["ground_truth", "odom"], method="nearest"
    ).fit_transform(rec)
    yaw = quat_to_yaw(*(sync[f"odom.{q}"] for q in ("qx", "qy", "qz", "qw")))
    odom = np.column_stack([sync["odom.x"], sync["odom.y"], yaw])
    truth = sync[["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]].to_numpy()
    rng = np.random.default_rng(noise_seed)
    meas = truth + rng.normal(size=truth.shape) * MEAS_STD
    spikes = rng.random(len(truth)) < 0.02
    meas[spikes, :2] += rng.choice([-1.5, 1.5], (spikes.sum(), 2))
    meas[:, 2] = wrap_angle(meas[:, 2])
    return odom, meas, truth, spikes


def test_on_the_monarch_simulator():
    est = PoseFusion().fit_poses(*monarch_poses("train", 0, 10)[:3])
    odom, meas, truth, spikes = monarch_poses("test", 1, 11)
    smooth = est.fuse(odom, meas)
    filt = est.set_params(mode="filter").fuse(odom, meas)
    meas_rmse = position_rmse(truth, meas)
    assert position_rmse(truth, smooth.poses) < 0.1 * meas_rmse
    assert position_rmse(truth, filt.poses) < 0.1 * meas_rmse
    assert position_rmse(truth, smooth.poses) < position_rmse(truth, odom)
    assert yaw_rmse(truth[:, 2], smooth.poses[:, 2]) < yaw_rmse(truth[:, 2], meas[:, 2])
    assert filt.outliers[spikes, 0].all()
    # fitted on another run, the noise levels still fit: NIS ~ 2 and 1
    assert 1.5 < np.nanmean(filt.nis[~spikes, 0]) < 2.5
    assert 0.7 < np.nanmean(filt.nis[:, 1]) < 1.3


# --------------------------------------------------------------------------
# inputs, parameters, the estimator contract
# --------------------------------------------------------------------------
def test_dataframes_with_pose_columns(data, fitted):
    cols = ["x", "y", "yaw"]
    odom = pd.DataFrame(data["odom"][:300], columns=cols).assign(stamp=0.0)
    meas = pd.DataFrame(data["meas"][:300], columns=cols)
    np.testing.assert_array_equal(
        fitted.filter(odom, meas),
        fitted.filter(data["odom"][:300], data["meas"][:300]),
    )


def test_shape_mismatch_names_the_arguments(data, fitted):
    with pytest.raises(RecordingError, match="odometry 100, measurements 99"):
        fitted.filter(data["odom"][:100], data["meas"][:99])
    with pytest.raises(RecordingError, match="measurements must have shape"):
        fitted.filter(data["odom"][:100], data["meas"][:100, :2])
    with pytest.raises(RecordingError, match="truth 10"):
        PoseFusion().fit_poses(
            data["odom"][:100], data["meas"][:100], data["truth"][:10]
        )
    with pytest.raises(RecordingError, match="groups must have shape"):
        fitted.filter(data["odom"][:100], data["meas"][:100], groups=np.zeros(3))
    with pytest.raises(RecordingError, match="initial_pose"):
        fitted.filter(data["odom"][:100], data["meas"][:100], initial_pose=[0.0, 1.0])


def test_non_finite_inputs_raise(data, fitted):
    odom = data["odom"][:100].copy()
    odom[7, 2] = np.nan
    with pytest.raises(RecordingError, match=r"odometry has 1 non-finite.*\[7\]"):
        fitted.filter(odom, data["meas"][:100])
    meas = data["meas"][:100].copy()
    meas[3, 0] = np.inf
    with pytest.raises(RecordingError, match="measurements has 1 infinite"):
        fitted.filter(data["odom"][:100], meas)
    with pytest.raises(RecordingError, match="no complete measurement"):
        fitted.filter(data["odom"][:100], np.full((100, 3), np.nan))
    truth = data["truth"][:100].copy()
    truth[0, 0] = np.nan
    with pytest.raises(RecordingError, match="truth has 1 non-finite"):
        PoseFusion().fit_poses(data["odom"][:100], data["meas"][:100], truth)


@pytest.mark.parametrize(
    "params, match",
    [
        ({"mode": "online"}, "mode"),
        ({"gating": "drop"}, "gating"),
        ({"gate_probability": 1.0}, "gate_probability"),
        ({"measurement_std": [0.1, 0.1]}, "measurement_std.*shape"),
        ({"measurement_std": [0.1, 0.0, 0.1]}, "measurement_std.*> 0"),
        ({"odometry_std": np.ones(3)}, "odometry_std.*shape"),
        ({"reset_after": 0}, "reset_after"),
    ],
)
def test_bad_parameters(data, params, match):
    est = PoseFusion(
        **{"measurement_std": MEAS_STD, "odometry_std": ODOM_STD, **params}
    )
    with pytest.raises(InvalidParameterError, match=match):
        est.filter(data["odom"][:50], data["meas"][:50])
    with pytest.raises(InvalidParameterError, match=match):
        est.fit_poses(data["odom"][:50], data["meas"][:50], data["truth"][:50])


def test_not_fitted(data):
    with pytest.raises(NotFittedError, match="measurement_std and odometry_std"):
        PoseFusion(measurement_std=MEAS_STD).filter(data["odom"], data["meas"])


def test_clone_and_pickle(data, fitted):
    params = clone(fitted).get_params()
    assert params["mode"] == "smooth" and params["measurement_std"] is None
    restored = pickle.loads(pickle.dumps(fitted))
    np.testing.assert_array_equal(
        restored.filter(data["odom"][:200], data["meas"][:200]),
        fitted.filter(data["odom"][:200], data["meas"][:200]),
    )


def test_increments_and_compose_are_inverse(data):
    truth = data["truth"]
    back = integrate(truth[0], increments(truth))
    np.testing.assert_allclose(back[:, :2], truth[:, :2])
    np.testing.assert_allclose(angle_difference(back[:, 2], truth[:, 2]), 0, atol=1e-9)


# --------------------------------------------------------------------------
# odometry_correction: the motion model calibrated on training data
# --------------------------------------------------------------------------
def test_linear_correction_learns_the_odometry_scale_errors(data):
    truth = make_truth(2000)
    odom = make_odometry(truth, std=ODOM_STD * 0.1, seed=11)
    meas, _, _ = make_measurements(truth, seed=12)
    plain = PoseFusion().fit_poses(odom, meas, truth)
    corrected = PoseFusion(odometry_correction="linear").fit_poses(odom, meas, truth)
    np.testing.assert_array_equal(plain.odometry_matrix_, np.eye(3))
    # true increments = odometry increments / (1 + bias), per component (the
    # lateral one only roughly: it is fitted on 1 s arcs, where it mixes in
    # forward motion times turn)
    expected = 1 / (1 + ODOM_BIAS)
    diagonal = np.diag(corrected.odometry_matrix_)
    np.testing.assert_allclose(diagonal[[0, 2]], expected[[0, 2]], atol=2e-3)
    np.testing.assert_allclose(diagonal[1], expected[1], atol=1e-2)
    # less drift left to explain: smaller fitted odometry noise, better poses
    for term in ((0, 0), (2, 1)):  # forward per metre, yaw per radian
        assert corrected.odometry_std_[term] < 0.5 * plain.odometry_std_[term]
    test_odom = make_odometry(data["truth"], std=ODOM_STD * 0.1)
    errors = {
        name: position_rmse(data["truth"], est.filter(test_odom, data["meas"]))
        for name, est in (("plain", plain), ("corrected", corrected))
    }
    assert errors["corrected"] < 0.8 * errors["plain"]


def test_no_correction_without_fit():
    fusion = PoseFusion(
        measurement_std=MEAS_STD, odometry_std=ODOM_STD, odometry_correction="linear"
    )
    truth = make_truth(50)
    np.testing.assert_allclose(
        fusion.filter(truth, truth),
        PoseFusion(measurement_std=MEAS_STD, odometry_std=ODOM_STD).filter(
            truth, truth
        ),
    )
    with pytest.raises(InvalidParameterError, match="'odometry_correction'"):
        PoseFusion(odometry_correction="affine").fit_poses(truth, truth, truth)


def test_correct_odometry_is_calibrated_dead_reckoning(data):
    truth = make_truth(2000)
    odom = make_odometry(truth, std=ODOM_STD * 0.1, seed=11)
    fusion = PoseFusion(odometry_correction="linear").fit_poses(odom, truth, truth)
    test_odom = make_odometry(data["truth"], std=ODOM_STD * 0.1)
    start = data["truth"][0]
    corrected = fusion.correct_odometry(test_odom, initial_pose=start)
    plain = integrate(start, increments(test_odom))
    np.testing.assert_allclose(corrected[0], start)
    error = {
        k: position_rmse(data["truth"], v) for k, v in (("c", corrected), ("p", plain))
    }
    assert error["c"] < 0.5 * error["p"]
    # the default start is the odometry's own first pose
    np.testing.assert_allclose(fusion.correct_odometry(test_odom)[0], test_odom[0])
    with pytest.raises(NotFittedError):
        PoseFusion(measurement_std=MEAS_STD, odometry_std=ODOM_STD).correct_odometry(
            test_odom
        )


# --------------------------------------------------------------------------
# the frame face: fit(X, y), predict(X), score(X, y) in pipelines and searches
# --------------------------------------------------------------------------
POSE = ("x", "y", "yaw")


def as_frame(odom, meas, odometry="odom", measurements="network"):
    """A synchronized frame holding the odometry and the measurements as topics."""
    columns = [f"{odometry}.{f}" for f in POSE] + [f"{measurements}.{f}" for f in POSE]
    return pd.DataFrame(np.hstack([odom, meas]), columns=columns)


def test_the_frame_face_gives_the_poses_of_the_array_face(data):
    X = as_frame(data["odom"][:2000], data["meas"][:2000])
    truth = data["truth"][:2000]
    on_frame = PoseFusion(odometry_correction="linear").fit(X, truth)
    on_arrays = PoseFusion(odometry_correction="linear").fit_poses(
        data["odom"][:2000], data["meas"][:2000], truth
    )
    for name in ("measurement_std_", "odometry_std_", "odometry_matrix_"):
        np.testing.assert_array_equal(getattr(on_frame, name), getattr(on_arrays, name))
    np.testing.assert_array_equal(
        on_frame.predict(X), on_arrays.filter(data["odom"][:2000], data["meas"][:2000])
    )
    assert on_frame.n_features_in_ == 6
    assert list(on_frame.feature_names_in_) == list(X.columns)
    # an array fit forgets the frame of an earlier fit
    assert not hasattr(
        on_frame.fit_poses(data["odom"], data["meas"], data["truth"]),
        "feature_names_in_",
    )


def test_the_frame_face_reads_the_topics_named_by_its_parameters(data, fitted):
    odom, meas = data["odom"][:300], data["meas"][:300]
    X = as_frame(odom, meas, odometry="wheels", measurements="net")
    est = clone(fitted).set_params(odometry="wheels", measurements="net")
    est.fit(X, data["truth"][:300])
    np.testing.assert_array_equal(est.predict(X), est.filter(odom, meas))
    # an odometry topic straight out of SyncTopics has a quaternion, no yaw
    quat = X.drop(columns="wheels.yaw").assign(
        **{
            "wheels.qx": 0.0,
            "wheels.qy": 0.0,
            "wheels.qz": np.sin(odom[:, 2] / 2),
            "wheels.qw": np.cos(odom[:, 2] / 2),
        }
    )
    np.testing.assert_allclose(est.predict(quat), est.predict(X), atol=1e-9)


def test_the_frame_face_names_what_is_missing(data, fitted):
    X = as_frame(data["odom"][:100], data["meas"][:100])
    with pytest.raises(RecordingError, match=r"measurements \(topic 'net'\).*net\.x"):
        clone(fitted).set_params(measurements="net").fit(X, data["truth"][:100])
    with pytest.raises(RecordingError, match="odometry.*'odom.yaw'"):
        fitted.predict(X.drop(columns="odom.yaw"))
    with pytest.raises(RecordingError, match="pandas.DataFrame.*fit_poses"):
        fitted.predict(X.to_numpy())
    with pytest.raises(RecordingError, match="column 'network.x'"):
        fitted.predict(X.assign(**{"network.x": "a"}))
    with pytest.raises(RecordingError, match="y must have shape"):
        PoseFusion().fit(X, data["truth"][:100, :2])
    with pytest.raises(RecordingError, match="requires y"):
        PoseFusion().fit(X, None)


def test_score_is_the_negative_pose_error(data, fitted):
    X = as_frame(data["odom"][:1000], data["meas"][:1000])
    truth = data["truth"][:1000]
    poses = fitted.predict(X)
    err = poses - truth
    expected = np.sqrt(np.mean(err[:, 0] ** 2 + err[:, 1] ** 2)) + np.sqrt(
        np.mean(angle_difference(poses[:, 2], truth[:, 2]) ** 2)
    )
    assert fitted.score(X, truth) == pytest.approx(-expected)
    # the gate keeps the spikes out: a better score
    assert fitted.score(X, truth) > configured(fitted, gating=None).score(X, truth)
    # a yaw of pi against -pi is no error
    turned = truth.copy()
    turned[:, 2] = np.where(turned[:, 2] > 0, turned[:, 2] - 2 * np.pi, turned[:, 2])
    assert fitted.score(X, turned) == pytest.approx(fitted.score(X, truth))
    weights = np.r_[np.ones(500), np.zeros(500)]
    first = np.sqrt(np.mean(err[:500, 0] ** 2 + err[:500, 1] ** 2)) + np.sqrt(
        np.mean(angle_difference(poses[:500, 2], truth[:500, 2]) ** 2)
    )
    assert fitted.score(X, truth, sample_weight=weights) == pytest.approx(-first)


def test_fitted_in_a_grid_search_over_a_pipeline():
    from sklearn.model_selection import GridSearchCV, TimeSeriesSplit
    from sklearn.pipeline import Pipeline

    from seq2seq_pose import SelectColumns

    run = make_monarch_run(duration=60.0, random_state=3)
    X = SyncTopics(
        reference="scan2", topics=["scan2", "odom", "ground_truth"], method="linear"
    ).fit_transform(run)
    truth = X[["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]].to_numpy()
    # Stand-in for a network's predictions: the truth, noisy, with spikes.
    meas, _, _ = make_measurements(truth, seed=5)
    for field, values in zip(POSE, meas.T):
        X[f"network.{field}"] = values
    pipe = Pipeline(
        [
            # only what the fusion reads: no ground truth reaches it
            ("select", SelectColumns(features=["odom.*", "network.*"])),
            ("fusion", PoseFusion()),
        ]
    )
    search = GridSearchCV(
        pipe,
        {"fusion__mode": ["filter", "smooth"], "fusion__gating": ["reject", None]},
        cv=TimeSeriesSplit(n_splits=2),
    )
    search.fit(X, truth)
    assert np.isfinite(search.cv_results_["mean_test_score"]).all()
    assert search.best_params_["fusion__gating"] == "reject"  # the spikes
    poses = search.predict(X)
    assert poses.shape == (len(X), 3)
    refit = clone(pipe).set_params(**search.best_params_).fit(X, truth)
    np.testing.assert_array_equal(poses, refit.predict(X))
    assert position_rmse(truth, poses) < 0.5 * position_rmse(truth, meas)
    assert search.score(X, truth) == pytest.approx(
        search.best_estimator_.score(X, truth)
    )


def test_a_pose_fusion_saved_without_the_topic_parameters_loads(fitted, data):
    # what a model file written before the frame face holds
    state = dict(fitted.__getstate__())  # a copy: not fitted's own __dict__
    del state["odometry"], state["measurements"]
    old = PoseFusion.__new__(PoseFusion)
    old.__setstate__(state)
    assert old.get_params()["odometry"] == "odom"
    assert old.get_params()["measurements"] == "network"
    np.testing.assert_array_equal(
        old.filter(data["odom"][:200], data["meas"][:200]),
        fitted.filter(data["odom"][:200], data["meas"][:200]),
    )
