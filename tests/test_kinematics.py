"""MecanumOdometry and the pure kinematics helpers.

sklearn's common checks feed random arrays; MecanumOdometry needs a frame with
a stamp column, strictly increasing stamps and four tick columns, so the
checks would only exercise its input errors. Its estimator contract (clone,
pickle, get/set_params, set_output, feature names, errors) is tested directly.
"""

import pickle
import warnings

import numpy as np
import pandas as pd
import pytest
from conftest import make_toy_recording
from numpy.testing import assert_allclose
from sklearn.base import clone
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError

from seq2seq_pose import MecanumOdometry, RecordingError
from seq2seq_pose._angles import angle_difference
from seq2seq_pose._robot import TICKS_PER_REV, WHEEL_RADIUS, monarch_wheel_matrix
from seq2seq_pose.odometry._kinematics import (
    integrate_body_increments,
    ticks_to_wheel_angles,
    unwrap_counter,
    wheel_velocities_to_twist,
)

TICKS_PER_METRE = TICKS_PER_REV / (2 * np.pi * WHEEL_RADIUS)


def encoder_frame(wheel_signs, metres=1.0, n=21, rate=20.0):
    """Cumulative ticks for wheels turning at constant speed in ``wheel_signs``."""
    travel = np.linspace(0.0, metres, n)[:, None] * np.asarray(wheel_signs, float)
    frame = pd.DataFrame(
        travel * TICKS_PER_METRE, columns=[f"ticks_{i}" for i in "1234"]
    )
    frame.insert(0, "stamp", np.arange(n) / rate)
    return frame


# -- pure helpers -------------------------------------------------------------


@pytest.mark.parametrize(
    "omega, twist",
    [
        ([-1, -1, 1, 1], [1, 0, 0]),  # forward
        ([-1, 1, 1, -1], [0, 1, 0]),  # left
        ([1, 1, 1, 1], [0, 0, 1 / (0.14429 + 0.175)]),  # counter-clockwise
    ],
)
def test_monarch_twist_directions(omega, twist):
    got = wheel_velocities_to_twist(omega, 1.0, monarch_wheel_matrix())
    assert np.allclose(got, twist)


def test_twist_is_row_wise_for_many_samples():
    omega = np.random.default_rng(0).normal(size=(5, 4))
    got = wheel_velocities_to_twist(omega, 0.05, monarch_wheel_matrix())
    assert got.shape == (5, 3)
    assert np.allclose(got[2], 0.05 * monarch_wheel_matrix() @ omega[2])


def naive_integration(dx, dy, dth, method, start):
    x, y, th = start
    poses = [(x, y, th)]
    for a, b, c in zip(dx, dy, dth):
        if method == "exact" and abs(c) > 1e-12:
            fwd, left = np.sin(c) / c, (1 - np.cos(c)) / c
            a, b = fwd * a - left * b, left * a + fwd * b
            h = th
        else:
            h = th + c / 2 if method == "midpoint" else th
        x, y = x + np.cos(h) * a - np.sin(h) * b, y + np.sin(h) * a + np.cos(h) * b
        th += c
        poses.append((x, y, th))
    return np.array(poses)


@pytest.mark.parametrize("method", ["midpoint", "exact", "euler"])
def test_vectorized_integration_matches_the_step_by_step_loop(method):
    rng = np.random.default_rng(1)
    dx, dy, dth = (
        rng.normal(0.01, 0.01, 200),
        rng.normal(0, 0.01, 200),
        rng.normal(0, 0.05, 200),
    )
    start = (1.0, -2.0, 3.0)
    got = integrate_body_increments(dx, dy, dth, method, start)
    assert got.shape == (201, 3)
    assert np.allclose(got, naive_integration(dx, dy, dth, method, start))


@pytest.mark.parametrize("n", [1, 4, 1000])
def test_exact_integration_follows_an_arc_whatever_the_step_count(n):
    step = np.full(n, np.pi / (2 * n))  # a quarter of the unit circle
    end = integrate_body_increments(step, 0 * step, step, "exact")[-1]
    assert np.allclose(end, [1.0, 1.0, np.pi / 2])
    midpoint = integrate_body_increments(step, 0 * step, step, "midpoint")[-1]
    assert np.allclose(midpoint, end, atol=0.2 / n**2)  # second order


def test_integration_yaw_is_continuous_and_starts_at_the_initial_pose():
    dth = np.full(100, 0.1)
    poses = integrate_body_increments(
        np.zeros(100), np.zeros(100), dth, initial_pose=(2.0, 3.0, 0.5)
    )
    assert poses[0].tolist() == [2.0, 3.0, 0.5]
    assert poses[-1, 2] == pytest.approx(10.5)  # not wrapped
    assert np.allclose(poses[:, :2], [2.0, 3.0])


def test_integration_rejects_unknown_methods():
    with pytest.raises(ValueError, match="method"):
        integrate_body_increments([1.0], [0.0], [0.0], "rk4")


def test_counter_unwrap_signed_and_unsigned():
    unsigned = np.array([65530, 65535, 4, 10]) % 65536
    assert unwrap_counter(unsigned, 16).tolist() == [5, 5, 6]
    signed = np.array([32760, 32767, -32764, -32758])
    assert unwrap_counter(signed, 16).tolist() == [7, 5, 6]
    backwards = np.array([3, 65533])
    assert unwrap_counter(backwards, 16).tolist() == [-6]


def test_ticks_to_wheel_angles_cumulative_and_increments_agree():
    steps = np.random.default_rng(2).integers(-50, 50, size=(10, 4))
    cumulative = np.cumsum(steps, axis=0)
    a = ticks_to_wheel_angles(cumulative, 100)
    b = ticks_to_wheel_angles(steps, 100, increments=True)
    assert a.shape == b.shape == (9, 4)
    assert np.allclose(a, b)
    assert np.allclose(a, steps[1:] * 2 * np.pi / 100)


def test_tick_differences_near_the_float64_range_do_not_overflow():
    ticks = np.array([[-1e308, 0, 0, 0], [1e308, 0, 0, 0], [1e308, 1, 0, 0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dphi = ticks_to_wheel_angles(ticks, 1000.0)
    assert_allclose(dphi[:, 0], [1e308 * (4 * np.pi / 1000), 0.0])  # 2e308 ticks
    assert_allclose(dphi[:, 1], [0.0, 2 * np.pi / 1000])  # the other wheels as usual


# -- MecanumOdometry ----------------------------------------------------------


def test_forward_lateral_and_turning_motion():
    odo = MecanumOdometry()
    forward = odo.transform(encoder_frame([-1, -1, 1, 1], metres=2.0))
    assert forward.iloc[-1][["x", "y", "yaw"]].tolist() == pytest.approx([2, 0, 0])
    left = odo.transform(encoder_frame([-1, 1, 1, -1], metres=0.5))
    assert left.iloc[-1][["x", "y", "yaw"]].tolist() == pytest.approx([0, 0.5, 0])
    arc = np.pi * (0.14429 + 0.175)  # wheel travel of a half turn on the spot
    spin = odo.transform(encoder_frame([1, 1, 1, 1], metres=arc))
    assert np.allclose(spin[["x", "y"]], 0, atol=1e-12)
    assert angle_difference(spin["yaw"].iloc[-1], np.pi) == pytest.approx(0)
    assert spin["yaw"].between(-np.pi, np.pi).all()


def test_output_frame_contract():
    frame = make_toy_recording(duration=3.0)["encoders"]
    frame.index = frame.index + 100
    out = MecanumOdometry().transform(frame)
    assert list(out.columns) == ["stamp", "x", "y", "yaw"]
    assert (out.dtypes == np.float64).all()
    assert out.index.equals(frame.index)
    assert np.array_equal(out["stamp"], frame["stamp"])
    assert out.iloc[0][["x", "y", "yaw"]].tolist() == [0.0, 0.0, 0.0]
    assert np.all(np.abs(out["yaw"]) <= np.pi)


def test_initial_pose_sets_the_start():
    frame = encoder_frame([-1, -1, 1, 1], metres=1.0)
    out = MecanumOdometry(initial_pose=(1.0, 2.0, np.pi / 2)).transform(frame)
    assert out.iloc[0][["x", "y", "yaw"]].tolist() == [1.0, 2.0, np.pi / 2]
    assert out.iloc[-1][["x", "y"]].tolist() == pytest.approx([1.0, 3.0])


def test_single_row_gives_the_start_pose():
    out = MecanumOdometry().transform(encoder_frame([1, 1, 1, 1], n=1))
    assert out.shape == (1, 4) and out.iloc[0, 1:].tolist() == [0.0, 0.0, 0.0]


def test_synchronized_frame_and_columns_override():
    enc = encoder_frame([-1, -1, 1, 1])
    expected = MecanumOdometry().transform(enc)
    synced = enc.rename(columns=lambda c: c if c == "stamp" else f"encoders.{c}")
    synced["ground_truth.x"] = 0.0
    pd.testing.assert_frame_equal(MecanumOdometry().transform(synced), expected)
    renamed = enc.set_axis(["stamp", "a", "b", "c", "d"], axis=1)
    odo = MecanumOdometry(columns=["a", "b", "c", "d"])
    pd.testing.assert_frame_equal(odo.transform(renamed), expected)


def test_wheel_matrix_sets_the_signs():
    frame = encoder_frame([1, 1, -1, -1])  # MOnarCH: backwards
    flipped = -monarch_wheel_matrix()
    out = MecanumOdometry(wheel_matrix=flipped).transform(frame)
    assert out["x"].iloc[-1] == pytest.approx(1.0)


def test_increments_equal_cumulative_ticks():
    cumulative = encoder_frame([-1, 0.5, 1, 0.2], metres=3.0)
    increments = cumulative.copy()
    ticks = [f"ticks_{i}" for i in "1234"]
    increments[ticks] = cumulative[ticks].diff().fillna(123.0)  # row 0 ignored
    a = MecanumOdometry().transform(cumulative)
    b = MecanumOdometry(increments=True).transform(increments)
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize("bits, offset", [(16, 65000), (16, -32000), (32, 2**32 - 40)])
def test_counter_wrap_around(bits, offset):
    frame = encoder_frame([-1, -1, 1, 1], metres=0.2)  # about 17600 ticks
    expected = MecanumOdometry().transform(frame)
    ticks = [f"ticks_{i}" for i in "1234"]
    raw = frame[ticks].round() + offset
    if offset >= 0:  # unsigned counter
        wrapped = raw % 2**bits
    else:  # signed counter
        wrapped = (raw + 2 ** (bits - 1)) % 2**bits - 2 ** (bits - 1)
    assert (wrapped.diff().abs() > 2 ** (bits - 1)).any().any()  # it does wrap
    frame[ticks] = wrapped
    out = MecanumOdometry(counter_bits=bits).transform(frame)
    assert np.allclose(out[["x", "y", "yaw"]], expected[["x", "y", "yaw"]], atol=1e-4)


def test_counts_outside_the_counter_range_are_an_error():
    frame = encoder_frame([0, 0, 1, 0.1], metres=1.0)  # up to 87821 > 65535
    with pytest.raises(RecordingError, match=r"'ticks_3'.*16-bit counter"):
        MecanumOdometry(counter_bits=16).transform(frame)


def test_counter_bits_with_increments_is_an_error():
    with pytest.raises(InvalidParameterError, match="counter_bits"):
        MecanumOdometry(counter_bits=16, increments=True).fit()


@pytest.mark.parametrize("column", ["stamp", "ticks_2"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_values_name_the_column(column, bad):
    frame = encoder_frame([1, 1, 1, 1])
    frame.loc[3, column] = bad
    with pytest.raises(RecordingError, match=rf"NaN or inf.*'{column}': 1"):
        MecanumOdometry().transform(frame)


@pytest.mark.parametrize("stamps", [[0.0, 0.1, 0.1, 0.2], [0.0, 0.2, 0.1, 0.3]])
def test_non_increasing_stamps_are_an_error(stamps):
    frame = encoder_frame([1, 1, 1, 1], n=4)
    frame["stamp"] = stamps
    with pytest.raises(RecordingError, match="strictly increasing.*row 1 to 2"):
        MecanumOdometry().transform(frame)


def test_missing_tick_columns_are_named():
    frame = encoder_frame([1, 1, 1, 1]).drop(columns=["ticks_3"])
    with pytest.raises(RecordingError, match=r"missing tick column\(s\) \['ticks_3'\]"):
        MecanumOdometry().transform(frame)
    synced = pd.DataFrame({"stamp": [0.0], "encoders.ticks_1": [0.0]})
    with pytest.raises(RecordingError, match=r"\['encoders.ticks_2', 'encoders"):
        MecanumOdometry().transform(synced)
    with pytest.raises(RecordingError, match=r"\['w4'\]"):
        MecanumOdometry(columns=["ticks_1", "ticks_2", "ticks_4", "w4"]).transform(
            frame
        )


def test_wrong_inputs():
    frame = encoder_frame([1, 1, 1, 1])
    with pytest.raises(RecordingError, match="'stamp'"):
        MecanumOdometry().transform(frame.drop(columns="stamp"))
    with pytest.raises(RecordingError, match="DataFrame"):
        MecanumOdometry().transform(frame.to_numpy())
    with pytest.raises(RecordingError, match="no rows"):
        MecanumOdometry().transform(frame.iloc[:0])
    with pytest.raises(RecordingError, match="'ticks_1' must be numeric"):
        MecanumOdometry().transform(frame.assign(ticks_1="a"))
    with pytest.raises(RecordingError, match="'ticks_2' must be real numbers.*complex"):
        MecanumOdometry().transform(frame.assign(ticks_2=frame["ticks_2"] + 1j))


@pytest.mark.parametrize(
    "stamps",
    [
        np.arange(21) % 2 == 1,
        pd.date_range("2020-01-01", periods=21, freq="50ms"),
        np.arange(21) / 20 + 1j,
    ],
    ids=["bool", "datetime64", "complex"],
)
def test_stamps_must_be_real_seconds(stamps):
    frame = encoder_frame([1, 1, 1, 1]).assign(stamp=stamps)
    with pytest.raises(RecordingError, match="stamps must be real numbers in seconds"):
        MecanumOdometry().transform(frame)


def test_huge_finite_ticks_give_finite_poses():
    frame = encoder_frame([1, 1, 1, 1], n=2)
    frame["ticks_1"] = [-1e308, 1e308]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = MecanumOdometry().transform(frame)
    assert np.isfinite(out.to_numpy()).all()


@pytest.mark.parametrize(
    "params, match",
    [
        ({"wheel_matrix": np.ones((4, 3))}, r"'wheel_matrix'.*\(3, 4\).*\(4, 3\)"),
        ({"wheel_matrix": np.full((3, 4), np.nan)}, "'wheel_matrix'.*non-finite"),
        ({"initial_pose": (0.0, 1.0)}, "'initial_pose'.*shape"),
        ({"columns": ["a", "b", "c"]}, "'columns'.*4 distinct"),
        ({"columns": ["a", "a", "b", "c"]}, "'columns'"),
        ({"wheel_radius": 0.0}, "'wheel_radius'"),
        ({"ticks_per_rev": -1}, "'ticks_per_rev'"),
        ({"counter_bits": 64}, "'counter_bits'"),
        ({"integration": "rk4"}, "'integration'"),
        ({"lx": 0.0, "ly": 0.0}, "lx \\+ ly"),
    ],
)
def test_bad_parameters_are_named(params, match):
    frame = encoder_frame([1, 1, 1, 1])
    with pytest.raises(InvalidParameterError, match=match):
        MecanumOdometry(**params).fit(frame)
    with pytest.raises(InvalidParameterError, match=match):
        MecanumOdometry(**params).transform(frame)  # stateless: checked here too


def test_estimator_contract():
    frame = encoder_frame([-1, 0.3, 1, 1])
    odo = MecanumOdometry(wheel_matrix=monarch_wheel_matrix(), integration="exact")
    assert odo.fit(frame) is odo
    expected = odo.transform(frame)
    twin = clone(odo)
    assert twin.get_params()["integration"] == "exact"
    pd.testing.assert_frame_equal(twin.transform(frame), expected)  # no fit needed
    pd.testing.assert_frame_equal(
        pickle.loads(pickle.dumps(odo)).transform(frame), expected
    )
    twin.set_params(integration="midpoint", initial_pose=[0.0, 0.0, 1.0])
    assert twin.transform(frame)["yaw"].iloc[0] == 1.0
    assert odo.get_feature_names_out().tolist() == ["stamp", "x", "y", "yaw"]
    assert not odo.__sklearn_tags__().requires_fit
    out = make_pipeline(MecanumOdometry()).set_output(transform="pandas")
    assert list(out.fit_transform(frame).columns) == ["stamp", "x", "y", "yaw"]
    assert odo.fit_transform(frame).equals(expected)
