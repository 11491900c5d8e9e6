"""Trajectory metrics, scorers and TUM files, against hand-computed values,
the Freiburg benchmark figures and evo."""

import gzip
from importlib.resources import files
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from sklearn.linear_model import LinearRegression
from sklearn.model_selection import GridSearchCV, TimeSeriesSplit

from seq2seq_pose import DataWarning, MedianSlopeFilter, ReaderError, RecordingError
from seq2seq_pose.io import read_tum, write_tum
from seq2seq_pose.metrics import (
    ErrorStats,
    align_se2,
    ate,
    ate_scorer,
    euclidean_error,
    get_scorer,
    relation_error,
    rmse,
    rmse_scorer,
    rpe,
    yaw_error,
    yaw_rmse,
    yaw_rmse_degrees_scorer,
    yaw_rmse_scorer,
)

# the Freiburg benchmark files shipped in the package
FREIBURG = Path(str(files("seq2seq_pose.datasets") / "data" / "intel"))


def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _trajectory(n=200, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 4 * np.pi, n)
    xy = np.column_stack([3 * np.cos(t) + 0.2 * t, 2 * np.sin(t)])
    yaw = np.arctan2(np.gradient(xy[:, 1]), np.gradient(xy[:, 0]))
    return np.column_stack([xy, yaw]), rng


# --------------------------------------------------------------------------
# per-axis errors
# --------------------------------------------------------------------------
def test_rmse_per_axis():
    y_true = np.zeros((4, 2))
    y_pred = np.array([[1.0, 0.0], [-1.0, 2.0], [1.0, 0.0], [-1.0, 2.0]])
    np.testing.assert_allclose(rmse(y_true, y_pred), [1.0, np.sqrt(2.0)])
    assert rmse([1.0, 2.0], [1.0, 4.0]) == pytest.approx(np.sqrt(2.0))


def test_rmse_near_the_float64_range_does_not_overflow():
    assert rmse([1e200], [-1e200]) == pytest.approx(2e200)
    assert rmse([1e308, 0.0], [-1e308, 0.0]) == pytest.approx(np.sqrt(2) * 1e308)
    np.testing.assert_allclose(rmse([[1e-200, 0.0]], [[0.0, 0.0]]), [1e-200, 0.0])
    assert ErrorStats.from_errors([3e200, 4e200]).rmse == pytest.approx(
        np.sqrt(12.5) * 1e200
    )


def test_shape_mismatch_names_the_arguments():
    with pytest.raises(ValueError, match=r"y_true and y_pred .* \(3,\) and \(2,\)"):
        rmse([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="xy_true and xy_pred"):
        euclidean_error(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(
        ValueError, match=r"poses_true must have shape \(n_samples, 3\)"
    ):
        rpe(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="y_pred has 1 non-finite"):
        rmse([1.0, 2.0], [1.0, np.nan])


def test_euclidean_error():
    err = euclidean_error([[0, 0, 0.5], [1, 1, 0.0]], [[3, 4, 2.0], [1, 2, 0.0]])
    np.testing.assert_allclose(err, [5.0, 1.0])


def test_yaw_error_wraps():
    np.testing.assert_allclose(
        yaw_error([np.pi - 0.1, 0.0], [-np.pi + 0.1, -0.3]), [0.2, -0.3], atol=1e-12
    )
    np.testing.assert_allclose(yaw_error([-170.0], [170.0], degrees=True), [-20.0])
    assert yaw_rmse([179.0, -179.0], [-179.0, 179.0], degrees=True) == pytest.approx(2)
    assert yaw_rmse([[0.0], [0.0]], [[0.3], [-0.4]]) == pytest.approx(np.sqrt(0.125))


# --------------------------------------------------------------------------
# alignment, ATE, RPE
# --------------------------------------------------------------------------
def test_align_se2_recovers_a_known_rigid_motion():
    ref, _ = _trajectory()
    theta, shift = np.radians(30.0), np.array([4.0, -2.0])
    # est = ref moved by (R(-theta), -shift): aligning must undo it
    est = ref.copy()
    est[:, :2] = (ref[:, :2] - shift) @ _rot(theta)  # R(-theta) applied to rows
    est[:, 2] = ref[:, 2] - theta
    R, t, aligned, angle = align_se2(est, ref)
    assert angle == pytest.approx(theta)
    np.testing.assert_allclose(R, _rot(theta), atol=1e-12)
    np.testing.assert_allclose(t, shift, atol=1e-12)
    np.testing.assert_allclose(aligned[:, :2], ref[:, :2], atol=1e-12)
    np.testing.assert_allclose(
        np.angle(np.exp(1j * (aligned[:, 2] - ref[:, 2]))), 0.0, atol=1e-12
    )


def test_align_se2_never_reflects():
    ref, _ = _trajectory()
    mirrored = ref[:, :2] * [1.0, -1.0]
    R = align_se2(mirrored, ref[:, :2]).rotation
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_align_se2_single_point_is_a_translation():
    R, t, aligned, angle = align_se2([[1.0, 2.0]], [[0.0, 0.0]])
    assert angle == 0.0
    np.testing.assert_array_equal(aligned, [[0.0, 0.0]])


def test_ate_hand_computed():
    true = np.zeros((4, 2))
    pred = np.array([[3.0, 4.0], [0.0, 1.0], [0.0, 0.0], [0.0, 2.0]])
    expected = ErrorStats(  # errors 5, 1, 0, 2
        rmse=np.sqrt((25 + 1 + 0 + 4) / 4),
        mean=2.0,
        median=1.5,
        std=np.sqrt((3**2 + 1 + 2**2 + 0) / 4),
        min=0.0,
        max=5.0,
        n=4,
    )
    assert ate(true, pred).as_dict() == pytest.approx(expected.as_dict())


def test_ate_alignment_removes_a_rigid_offset():
    ref, rng = _trajectory()
    est = ref.copy()
    est[:, :2] = ref[:, :2] @ _rot(0.2).T + [1.0, 1.0]
    assert ate(ref, est).rmse > 1.0
    assert ate(ref, est, align=True).rmse == pytest.approx(0.0, abs=1e-12)


def test_rpe_hand_computed():
    true = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, np.pi / 2]])
    # The estimate turns 0.1 rad too much on the first step, then moves the
    # same 1 m forward in its own (rotated) frame: only step 1 is wrong.
    pred = np.array(
        [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.1],
            [1.0 - np.sin(0.1), np.cos(0.1), np.pi / 2 + 0.1],
        ]
    )
    out = rpe(true, pred)
    np.testing.assert_allclose(
        [out["trans"].max, out["trans"].min], [0.0, 0.0], atol=1e-12
    )
    assert out["rot"].mean == pytest.approx(0.05)
    assert out["rot"].n == 2
    two = rpe(true, pred, delta=2)
    # over two steps the endpoint is off by R(0.1) (0, 1) - (0, 1)
    assert two["trans"].mean == pytest.approx(np.hypot(np.sin(0.1), 1 - np.cos(0.1)))
    with pytest.raises(ValueError, match="delta must be in"):
        rpe(true, pred, delta=3)


def test_rpe_is_invariant_to_a_rigid_motion_of_the_estimate():
    ref, rng = _trajectory()
    est = ref + rng.normal(0, [0.05, 0.05, 0.02], ref.shape)
    moved = est.copy()
    moved[:, :2] = est[:, :2] @ _rot(1.0).T + [5.0, -3.0]
    moved[:, 2] = est[:, 2] + 1.0
    a, b = rpe(ref, est, delta=5), rpe(ref, moved, delta=5)
    assert a["trans"].rmse == pytest.approx(b["trans"].rmse)
    assert a["rot"].rmse == pytest.approx(b["rot"].rmse)


def test_rpe_degrees_matches_radians():
    ref, rng = _trajectory()
    est = ref + rng.normal(0, 0.03, ref.shape)
    to_deg = np.array([1.0, 1.0, 180 / np.pi])
    rad, deg = rpe(ref, est), rpe(ref * to_deg, est * to_deg, degrees=True)
    assert deg["rot"].mean == pytest.approx(np.degrees(rad["rot"].mean))
    assert deg["trans"].mean == pytest.approx(rad["trans"].mean)


# --------------------------------------------------------------------------
# Freiburg relation error
# --------------------------------------------------------------------------
def _relations(rows):
    return pd.DataFrame(rows, columns=["t1", "t2", "x", "y", "yaw"])


def test_relation_error_hand_computed():
    stamps = np.array([10.0, 11.0, 12.0])
    poses = np.array([[1.0, 1.0, np.pi / 2], [1.0, 3.0, np.pi], [0.0, 3.0, 0.005]])
    rel = _relations(
        [
            # est: pose 2 seen from pose 1 is (2, 0), turned +90 deg; stamps 4e-6
            # apart still match. 0.5 m off.
            [10.0 + 4e-6, 11.0, 2.5, 0.0, np.pi / 2],
            # est: (1, 0), turned 0.005 - pi; the relation says pi - 0.005:
            # wrapped, 0.01 rad off.
            [11.0, 12.0, 1.0, 0.0, np.pi - 0.005],
            # est: (2, 1), turned 0.005 - pi / 2: 1 m and 0.3 rad off.
            [10.0, 12.0, 2.0, 0.0, 0.005 - np.pi / 2 - 0.3],
        ]
    )
    err = relation_error(stamps, poses, rel)
    np.testing.assert_allclose(err.trans, [0.5, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(err.rot, [0.0, 0.01, 0.3], atol=1e-12)
    assert err.count == 3 and err.n_skipped == 0
    assert err.trans_mean == pytest.approx(0.5)
    assert err.trans_std == pytest.approx(np.sqrt(1 / 6))
    assert err.trans_sq_mean == pytest.approx((0.25 + 0 + 1) / 3)
    summary = err.summary()
    assert summary["rot_sq_mean"] == pytest.approx((0.01**2 + 0.3**2) / 3)
    assert set(summary) >= {"trans_mean", "trans_std", "rot_mean", "rot_std", "count"}


def test_relation_error_in_degrees():
    stamps = [0.0, 1.0]
    poses = [[0.0, 0.0, 0.0], [1.0, 0.0, 10.0]]
    err = relation_error(
        stamps, poses, _relations([[0.0, 1.0, 1.0, 0.0, 0.0]]), degrees=True
    )
    assert err.rot_mean == pytest.approx(10.0)


def test_relation_error_missing_stamps():
    stamps, poses = [0.0, 1.0], np.zeros((2, 3))
    rel = _relations([[0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 5.0, 0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="1 of 2 relation.*missing='skip'"):
        relation_error(stamps, poses, rel)
    with pytest.warns(DataWarning, match="1 of 2 relation"):
        err = relation_error(stamps, poses, rel, missing="skip")
    assert err.count == 1 and err.n_skipped == 1
    # a stamp 2 ms off is not the same instant at the default tolerance: it is
    # interpolated between the poses around it, or, without that, missing
    off = _relations([[0.002, 1.0, 0, 0, 0]])
    assert relation_error(stamps, poses, off).count == 1
    with pytest.raises(ValueError, match="tolerance=0.001"):
        relation_error(stamps, poses, off, interpolate=False)
    # nothing left with missing='skip': no advice to pass it
    with pytest.raises(ValueError, match="none is left to score"):
        relation_error(stamps, poses, _relations([[3.0, 5.0, 0, 0, 0]]), missing="skip")


def test_relation_error_on_a_frame_of_other_stamps_interpolates_it():
    # an odometry topic at 10 Hz, relations on the stamps of a laser at 7 Hz
    t = np.arange(0.0, 10.0, 0.1)
    odom = pd.DataFrame(
        {"stamp": t, "x": t, "y": 0.0, "qx": 0.0, "qy": 0.0, "qz": 0.0, "qw": 1.0}
    )
    scans = np.arange(0.05, 9.5, 1 / 7)
    rel = _relations(
        np.column_stack(
            [scans[:-1], scans[1:], np.diff(scans), 0 * scans[1:], 0 * scans[1:]]
        )
    )
    err = relation_error(odom, rel, missing="skip")
    assert err.count == len(rel) and err.n_skipped == 0
    assert err.trans_mean < 1e-12 and err.rot_mean == 0.0
    # relations outside the odometry's span stay missing, and are counted
    late = _relations([[9.95, 12.0, 2.05, 0.0, 0.0], [1.0, 2.0, 1.0, 0.0, 0.0]])
    with pytest.warns(DataWarning, match="1 of 2 relation"):
        assert relation_error(odom, late, missing="skip").n_skipped == 1


def test_relation_error_input_errors():
    with pytest.raises(RecordingError, match=r"missing column\(s\) \['yaw'\]"):
        relation_error(
            [0.0], [[0, 0, 0]], pd.DataFrame({"t1": [0], "t2": [0], "x": [0], "y": [0]})
        )
    with pytest.raises(ValueError, match="stamps and poses must have the same length"):
        relation_error([0.0, 1.0], [[0, 0, 0]], _relations([[0, 1, 0, 0, 0]]))
    for tolerance in ("0.1", None, True, -1.0, np.nan):
        with pytest.raises(ValueError, match=r"tolerance must be a number >= 0"):
            relation_error(
                [0.0, 1.0],
                [[0, 0, 0], [1, 0, 0]],
                _relations([[0, 1, 1, 0, 0]]),
                tolerance=tolerance,
            )


def test_relation_error_accepts_unsorted_stamps():
    stamps = [1.0, 0.0]
    poses = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    err = relation_error(stamps, poses, _relations([[0.0, 1.0, 1.0, 0.0, 0.0]]))
    assert err.trans_mean == pytest.approx(0.0)


@pytest.mark.skipif(not FREIBURG.exists(), reason="Freiburg data not available")
def test_relation_error_reproduces_the_freiburg_figure():
    """The 910 SLAM-corrected Intel poses, interpolated linearly, score
    0.126 +- 0.117 m against intel.relations (PROVENANCE.md)."""
    rows = []
    with gzip.open(FREIBURG / "intel-corrected.log.gz", "rt") as fh:
        for line in fh:
            if line.startswith("FLASER"):
                f = line.split()
                n = int(f[1])
                rows.append(
                    [float(f[8 + n]) + 976052857.337, *map(float, f[2 + n : 5 + n])]
                )
    corrected = np.array(rows)
    raw = pd.read_csv(FREIBURG / "intel.relations", sep=r"\s+", header=None)
    rel = raw[[0, 1, 2, 3, 7]].set_axis(["t1", "t2", "x", "y", "yaw"], axis=1)
    stamps = np.unique(np.r_[rel.t1, rel.t2])
    yaw = np.unwrap(corrected[:, 3])
    poses = np.column_stack(
        [np.interp(stamps, corrected[:, 0], col) for col in (*corrected[:, 1:3].T, yaw)]
    )
    err = relation_error(stamps, poses, rel)
    assert err.count == len(rel)
    # PROVENANCE gives 0.126 +- 0.117 (we get 0.1264 +- 0.1176)
    assert err.trans_mean == pytest.approx(0.126, abs=1e-3)
    assert err.trans_std == pytest.approx(0.117, abs=1e-3)


# --------------------------------------------------------------------------
# scorers
# --------------------------------------------------------------------------
def test_scorers_are_negated_metrics():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(50, 3))
    Y = X[:, :2] + rng.normal(0, 0.1, (50, 2))
    model = LinearRegression().fit(X, Y)
    pred = model.predict(X)
    assert rmse_scorer(model, X, Y) == pytest.approx(-np.mean(rmse(Y, pred)))
    assert ate_scorer(model, X, Y) == pytest.approx(-ate(Y, pred).rmse)
    yaw_model = LinearRegression().fit(X, Y[:, 0])
    yaw_pred = yaw_model.predict(X)
    assert yaw_rmse_scorer(yaw_model, X, Y[:, 0]) == pytest.approx(
        -yaw_rmse(Y[:, 0], yaw_pred)
    )
    deg_model = LinearRegression().fit(X, 100 * Y[:, 0])
    assert yaw_rmse_degrees_scorer(deg_model, X, 100 * Y[:, 0]) == pytest.approx(
        -yaw_rmse(100 * Y[:, 0], deg_model.predict(X), degrees=True)
    )


def test_get_scorer():
    assert get_scorer("neg_rmse") is rmse_scorer
    assert get_scorer("neg_yaw_rmse_degrees") is yaw_rmse_degrees_scorer
    assert get_scorer("r2") is not None
    with pytest.raises(ValueError, match="unknown scorer 'nope'.*neg_ate"):
        get_scorer("nope")
    with pytest.raises(ValueError, match=r"name must be a scorer name.*\['neg_rmse'\]"):
        get_scorer(["neg_rmse"])  # unhashable: no TypeError
    assert get_scorer(rmse_scorer) is rmse_scorer  # callables pass, as in sklearn


def test_grid_search_over_the_filter_with_our_scorer():
    t = np.arange(400) / 10.0
    X = np.column_stack([t, np.sin(t)])
    rng = np.random.default_rng(2)
    y = np.column_stack([np.sin(t), np.cos(t)]) + rng.normal(0, 0.05, (400, 2))
    y[rng.random(400) < 0.1] += 2.0  # spiky targets: the filter should help
    search = GridSearchCV(
        MedianSlopeFilter(LinearRegression()),
        {"median_window": [1, 9]},
        scoring={"rmse": rmse_scorer, "ate": get_scorer("neg_ate")},
        refit="rmse",
        cv=TimeSeriesSplit(3),
    ).fit(X, y)
    assert search.best_params_ == {"median_window": 9}
    assert np.all(search.cv_results_["mean_test_ate"] < 0)


# --------------------------------------------------------------------------
# TUM files
# --------------------------------------------------------------------------
def test_tum_round_trip(tmp_path):
    poses, _ = _trajectory(50)
    stamps = 976052857.337 + np.arange(50) * 0.1
    path = tmp_path / "est.tum"
    write_tum(path, stamps, poses)
    frame = read_tum(path)
    assert list(frame.columns) == ["stamp", "x", "y", "yaw"]
    np.testing.assert_allclose(frame["stamp"], stamps, rtol=0, atol=1e-9)
    np.testing.assert_allclose(frame[["x", "y"]], poses[:, :2], atol=1e-9)
    np.testing.assert_allclose(
        np.angle(np.exp(1j * (frame["yaw"] - poses[:, 2]))), 0, atol=1e-8
    )
    line = path.read_text().splitlines()[1].split()
    assert len(line) == 8 and float(line[3]) == 0.0  # tz = 0


def test_write_tum_from_frame_in_degrees(tmp_path):
    frame = pd.DataFrame({"x": [0.0], "y": [1.0], "yaw": [90.0]})
    write_tum(tmp_path / "a.tum", [0.0], frame, degrees=True)
    assert read_tum(tmp_path / "a.tum")["yaw"].iloc[0] == pytest.approx(np.pi / 2)
    with pytest.raises(ValueError, match=r"stamps must have shape \(1,\)"):
        write_tum(tmp_path / "b.tum", [0.0, 1.0], frame)


@pytest.mark.parametrize(
    "text, match",
    [
        ("", "has no pose"),
        ("# only a comment\n", "has no pose"),
        ("0 1 2 3 0 0 0 1\n0 1 2 3 0 0 1\n", "line 2: expected 8 numbers"),
        ("0 1 2 3 0 0 zero 1\n", "line 1: expected 8 numbers"),
        ("0 1 2 3 0 0 0 0\n", "zero quaternion"),
    ],
)
def test_read_tum_errors(tmp_path, text, match):
    path = tmp_path / "bad.tum"
    path.write_text(text)
    with pytest.raises(ReaderError, match=match):
        read_tum(path)


def test_read_tum_missing_file(tmp_path):
    with pytest.raises(ReaderError, match="cannot read"):
        read_tum(tmp_path / "none.tum")


def test_read_tum_sorts_stamps(tmp_path):
    path = tmp_path / "unsorted.tum"
    path.write_text("1 1 0 0 0 0 0 1\n0 0 0 0 0 0 0 1\n")
    with pytest.warns(DataWarning, match="sorted"):
        frame = read_tum(path)
    assert frame["stamp"].tolist() == [0.0, 1.0]


# --------------------------------------------------------------------------
# cross-check with evo
# --------------------------------------------------------------------------
def test_ate_and_rpe_agree_with_evo(tmp_path):
    evo_metrics = pytest.importorskip("evo.core.metrics")
    file_interface = pytest.importorskip("evo.tools.file_interface")
    ref, rng = _trajectory(300)
    est = ref + rng.normal(0, [0.05, 0.05, 0.02], ref.shape)
    est[:, :2] = est[:, :2] @ _rot(0.3).T + [1.0, -2.0]
    est[:, 2] += 0.3
    stamps = np.arange(300) * 0.1
    write_tum(tmp_path / "ref.tum", stamps, ref)
    write_tum(tmp_path / "est.tum", stamps, est)
    traj_ref = file_interface.read_tum_trajectory_file(str(tmp_path / "ref.tum"))
    traj_est = file_interface.read_tum_trajectory_file(str(tmp_path / "est.tum"))

    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((traj_ref, traj_est))
    ours = ate(ref, est)
    for name in ("rmse", "mean", "median", "std", "max"):
        assert getattr(ours, name) == pytest.approx(
            ape.get_statistic(getattr(evo_metrics.StatisticsType, name)), abs=1e-7
        )

    traj_est.align(traj_ref)
    ape.process_data((traj_ref, traj_est))
    assert ate(ref, est, align=True).rmse == pytest.approx(
        ape.get_statistic(evo_metrics.StatisticsType.rmse), abs=1e-7
    )

    ours = rpe(ref, est, delta=3)
    for relation, key in [
        (evo_metrics.PoseRelation.translation_part, "trans"),
        (evo_metrics.PoseRelation.rotation_angle_rad, "rot"),
    ]:
        metric = evo_metrics.RPE(relation, delta=3, all_pairs=True)
        metric.process_data((traj_ref, traj_est))
        assert ours[key].rmse == pytest.approx(
            metric.get_statistic(evo_metrics.StatisticsType.rmse), abs=1e-7
        )
        assert ours[key].n == len(metric.error)
