"""SyncTopics: matching rules, dropped rows, laser geometry, the estimator contract.

SyncTopics takes a recording (a dict of topic frames), not a 2D array, so
scikit-learn's common checks (which feed arrays) cannot run on it; its
contract (clone, get_params, pickling, not-fitted error, set_output,
get_feature_names_out, Pipeline) is tested directly here instead.
"""

import warnings

import joblib
import numpy as np
import pandas as pd
import pytest
from conftest import make_toy_recording
from numpy.testing import assert_allclose
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError

from seq2seq_pose import (
    DataWarning,
    LidarDecimator,
    QuatToYaw,
    RecordingError,
    SyncTopics,
)
from seq2seq_pose._angles import quat_to_yaw, yaw_to_quat
from seq2seq_pose.preprocessing._sync import match_stamps


def frame(stamps, **fields):
    return pd.DataFrame({"stamp": np.asarray(stamps, dtype=float), **fields})


@pytest.fixture
def recording():
    """Reference at 1, 2, 3, 4 s; odometry at irregular stamps, x = its index."""
    scan2 = frame([1.0, 2.0, 3.0, 4.0], range_0000=[1.0, 2.0, 3.0, 4.0])
    scan2.attrs.update(
        angle_min=-1.0, angle_increment=0.5, range_min=0.1, range_max=5.0
    )
    odom = frame([0.5, 1.0, 1.6, 2.9, 3.2], x=[0.0, 1.0, 2.0, 3.0, 4.0])
    return {"scan2": scan2, "odom": odom}


# --- matching rules -------------------------------------------------------


@pytest.mark.parametrize(
    "method, stamps, x",
    [
        # first message at or after; nothing after 4.0 -> row dropped
        ("next", [1.0, 2.0, 3.0], [1.0, 3.0, 4.0]),
        # last message at or before
        ("previous", [1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0]),
        # closest: 2.0 -> 1.6 (0.4 s, not 0.9), 3.0 -> 2.9, 4.0 -> 3.2
        ("nearest", [1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0]),
        # exact hit at 1.0; 2.0 between 1.6 and 2.9; 3.0 between 2.9 and 3.2
        ("linear", [1.0, 2.0, 3.0], [1.0, 2.0 + 0.4 / 1.3, 3.0 + 0.1 / 0.3]),
    ],
)
def test_matching_rule(recording, method, stamps, x):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)  # edge drops do not warn
        out = SyncTopics(method=method).fit_transform(recording)
    assert list(out.columns) == ["stamp", "scan2.range_0000", "odom.x"]
    assert_allclose(out["stamp"], stamps)
    assert_allclose(out["scan2.range_0000"], stamps)  # the reference's own rows
    assert_allclose(out["odom.x"], x)
    assert out.index.equals(pd.RangeIndex(len(stamps)))
    sync = out.attrs["sync"]
    assert sync["method"] == method and sync["reference"] == "scan2"
    assert sync["n_reference"] == 4 and sync["n_kept"] == len(stamps)
    assert sync["dropped"] == {"odom": 4 - len(stamps)}
    assert sync["dropped_inside"] == {"odom": 0}


def test_next_matches_a_message_at_the_same_stamp():
    # "at or after": a message stamped exactly at the reference stamp is taken
    rec = {"scan2": frame([1.0]), "odom": frame([0.9, 1.0, 1.1], x=[0.0, 1.0, 2.0])}
    assert SyncTopics().fit_transform(rec)["odom.x"].tolist() == [1.0]


def test_nearest_tie_takes_the_earlier_message():
    rec = {"scan2": frame([2.0]), "odom": frame([1.5, 2.5], x=[1.0, 2.0])}
    assert SyncTopics(method="nearest").fit_transform(rec)["odom.x"].tolist() == [1.0]


def test_reference_before_a_topic_starts():
    rec = {"scan2": frame([0.0, 1.0]), "odom": frame([0.5, 1.5], x=[1.0, 2.0])}
    assert SyncTopics(method="next").fit_transform(rec)["odom.x"].tolist() == [1, 2]
    for method in ("previous", "linear"):
        out = SyncTopics(method=method).fit_transform(rec)
        assert out["stamp"].tolist() == [1.0]
        assert out.attrs["sync"]["dropped_inside"] == {"odom": 0}


def test_match_stamps_linear_weights():
    m = match_stamps(np.array([0.0, 1.0, 3.0]), np.array([0.0, 0.25, 2.0]), "linear")
    assert m.lo.tolist() == [0, 0, 1] and m.hi.tolist() == [0, 1, 2]
    assert_allclose(m.weight, [0.0, 0.25, 0.5])
    assert m.valid.all()


# --- tolerance ------------------------------------------------------------


@pytest.mark.parametrize(
    "method, tolerance",
    # 2.0 s is 0.9 s before the next message, 0.4 s after the previous one
    [("next", 0.5), ("previous", 0.35), ("nearest", 0.3), ("linear", 0.5)],
)
def test_tolerance_drops_far_matches_with_a_warning(recording, method, tolerance):
    sync = SyncTopics(method=method, tolerance=tolerance)
    with pytest.warns(DataWarning, match="inside the time span.*'odom': 1"):
        out = sync.fit_transform(recording)
    assert 2.0 not in out["stamp"].tolist()
    assert out["stamp"].tolist() == [1.0, 3.0]  # 4.0: beyond the last message
    assert out.attrs["sync"]["dropped"] == {"odom": 2}
    assert out.attrs["sync"]["dropped_inside"] == {"odom": 1}
    assert out.attrs["sync"]["tolerance"] == tolerance


def test_tolerance_at_an_edge_does_not_warn():
    rec = {"scan2": frame([0.0, 1.0, 2.0]), "odom": frame([1.0, 2.0], x=[1.0, 2.0])}
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        out = SyncTopics(method="nearest", tolerance=0.1).fit_transform(rec)
    assert out["stamp"].tolist() == [1.0, 2.0]
    assert out.attrs["sync"]["dropped"] == {"odom": 1}
    assert out.attrs["sync"]["dropped_inside"] == {"odom": 0}


def test_no_row_matched_is_an_error():
    rec = {"scan2": frame([5.0, 6.0]), "odom": frame([1.0, 2.0], x=[1.0, 2.0])}
    with pytest.raises(RecordingError, match="no stamp of the reference topic"):
        SyncTopics(method="next").fit_transform(rec)


# --- linear interpolation -------------------------------------------------


def test_linear_yaw_crosses_pi_the_short_way():
    rec = {
        "scan2": frame([0.25, 0.5, 0.75]),
        "ground_truth": frame([0.0, 1.0], x=[0.0, 1.0], yaw=[3.0, -3.0]),
    }
    out = SyncTopics(method="linear").fit_transform(rec)
    step = 2 * np.pi - 6.0  # +0.283 rad from 3.0 to -3.0 through pi
    expected = np.angle(np.exp(1j * (3.0 + step * np.array([0.25, 0.5, 0.75]))))
    assert_allclose(np.exp(1j * out["ground_truth.yaw"]), np.exp(1j * expected))
    assert (np.abs(out["ground_truth.yaw"]) > 3.0).all()  # never through 0
    assert (np.abs(out["ground_truth.yaw"]) <= np.pi).all()
    assert_allclose(out["ground_truth.x"], [0.25, 0.5, 0.75])


@pytest.mark.parametrize("flip", [False, True])
def test_linear_quaternion_is_a_normalized_lerp_in_one_hemisphere(flip):
    yaw = np.radians([170.0, -170.0])
    qx, qy, qz, qw = yaw_to_quat(yaw)
    sign = np.array([1.0, -1.0 if flip else 1.0])  # -q is the same rotation
    odom = frame([0.0, 1.0], qx=qx * sign, qy=qy * sign, qz=qz * sign, qw=qw * sign)
    rec = {"scan2": frame([0.5]), "odom": odom}
    out = SyncTopics(method="linear").fit_transform(rec)
    q = out[["odom.qx", "odom.qy", "odom.qz", "odom.qw"]].to_numpy()
    assert_allclose(np.linalg.norm(q, axis=1), 1.0)
    assert_allclose(abs(np.degrees(quat_to_yaw(*q.T))), 180.0)


def test_linear_all_zero_quaternion_is_an_error():
    zero = frame([0.0, 1.0, 2.0], qx=0.0, qy=0.0, qz=[0.0, 0.0, 1.0], qw=0.0)
    rec = {"scan2": frame([0.5, 1.5]), "odom": zero}
    with pytest.raises(RecordingError, match=r"'odom' has 2 all-zero.*\[0\.0, 1\.0\]"):
        SyncTopics(method="linear").fit_transform(rec)
    rec["scan2"] = frame([2.0])  # an exact hit on the valid message: fine
    out = SyncTopics(method="linear").fit_transform(rec)
    assert out["odom.qz"].tolist() == [1.0]


@pytest.mark.parametrize("scales", [(1e-200, 1e-200), (1e200, 1e200), (1.0, 1e3)])
def test_linear_quaternion_of_any_norm(scales):
    yaw = np.radians([10.0, 30.0])
    qx, qy, qz, qw = (np.asarray(c) * scales for c in yaw_to_quat(yaw))
    rec = {"scan2": frame([0.5]), "odom": frame([0.0, 1.0], qx=qx, qy=qy, qz=qz, qw=qw)}
    out = SyncTopics(method="linear").fit_transform(rec)
    q = out[["odom.qx", "odom.qy", "odom.qz", "odom.qw"]].to_numpy()
    # both ends normalized first: halfway in angle, whatever their norms
    assert_allclose(np.degrees(quat_to_yaw(*q.T)), [20.0])
    assert_allclose(np.linalg.norm(q, axis=1), 1.0)


def test_linear_near_the_float64_range_does_not_overflow():
    big = [1e308, -1e308, 1e308]
    rec = {"scan2": frame([0.5, 1.0]), "odom": frame([0.0, 1.0, 2.0], x=big, yaw=big)}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning either
        out = SyncTopics(method="linear").fit_transform(rec)
    assert_allclose(out["odom.x"], [0.0, -1e308])
    assert np.isfinite(out["odom.yaw"]).all()
    assert (np.abs(out["odom.yaw"]) <= np.pi).all()


def test_linear_ticks_become_floats_and_ranges_take_the_nearest_scan():
    scan = frame([0.0, 1.0], range_0000=[1.0, 3.0], range_0001=[2.0, 4.0])
    encoders = frame([0.0, 1.0], ticks_1=np.array([0, 10], dtype=np.int64))
    rec = {"scan2": frame([0.3, 0.7]), "scan": scan, "encoders": encoders}
    out = SyncTopics(method="linear").fit_transform(rec)
    assert out["encoders.ticks_1"].dtype == np.float64
    assert_allclose(out["encoders.ticks_1"], [3.0, 7.0])
    assert out["scan.range_0000"].tolist() == [1.0, 3.0]
    assert out["scan.range_0001"].tolist() == [2.0, 4.0]


@pytest.mark.parametrize("method", ["next", "previous", "nearest"])
def test_other_methods_keep_dtypes(method):
    rec = {
        "scan2": frame([0.5]),
        "encoders": frame([0.0, 1.0], ticks_1=np.array([0, 10], dtype=np.int64)),
        "flags": frame([0.0, 1.0], moving=[False, True]),
    }
    out = SyncTopics(method=method).fit_transform(rec)
    assert out["encoders.ticks_1"].dtype == np.int64
    assert out["flags.moving"].dtype == bool


# --- toy recording --------------------------------------------------------


@pytest.mark.parametrize("method", ["next", "previous", "nearest", "linear"])
def test_toy_recording(toy_recording, method):
    out = SyncTopics(method=method).fit_transform(toy_recording)
    assert 95 <= len(out) <= 100  # 10 s of the rear scan at 10 Hz
    names = list(out.columns)
    assert names[0] == "stamp"
    assert sum(n.startswith("scan.range_") for n in names) == 689
    assert sum(n.startswith("scan2.range_") for n in names) == 513
    topics = list(dict.fromkeys(n.split(".")[0] for n in names[1:]))
    assert topics == list(toy_recording)  # recording order
    assert_allclose(out["stamp"], toy_recording["scan2"]["stamp"].iloc[: len(out)])
    assert out["stamp"].is_monotonic_increasing
    assert not out.drop(columns=out.filter(like="range_").columns).isna().any().any()
    for topic in ("scan", "scan2"):
        assert out.attrs["laser"][topic] == toy_recording[topic].attrs


def test_next_on_toy_recording_takes_the_first_message_at_or_after(toy_recording):
    out = SyncTopics().fit_transform(toy_recording)
    odom = toy_recording["odom"]
    i = np.searchsorted(odom["stamp"], out["stamp"])
    assert_allclose(out["odom.x"], odom["x"].to_numpy()[i])
    assert (odom["stamp"].to_numpy()[i] >= out["stamp"]).all()


def test_topics_selects_and_keeps_the_reference(toy_recording):
    toy_recording["broken"] = pd.DataFrame({"no_stamp": [1.0]})  # not selected
    sync = SyncTopics(topics=["odom"])
    out = sync.fit_transform(toy_recording)
    assert sync.topics_ == ("odom", "scan2")  # recording order
    assert list(dict.fromkeys(c.split(".")[0] for c in out.columns[1:])) == [
        "odom",
        "scan2",
    ]
    assert list(out.attrs["laser"]) == ["scan2"]


def test_input_recording_is_not_modified(toy_recording):
    before = {t: f.copy() for t, f in toy_recording.items()}
    SyncTopics(method="linear").fit_transform(toy_recording)
    for topic, f in toy_recording.items():
        pd.testing.assert_frame_equal(f, before[topic])


# --- bad input ------------------------------------------------------------


def test_missing_reference_lists_topics(recording):
    with pytest.raises(RecordingError, match=r"no topic 'scan'.*\['scan2', 'odom'\]"):
        SyncTopics(reference="scan").fit(recording)


def test_missing_selected_topic(recording):
    with pytest.raises(RecordingError, match="no topic 'encoders'"):
        SyncTopics(topics=["encoders"]).fit(recording)


def test_not_a_recording():
    with pytest.raises(RecordingError, match="expected a recording"):
        SyncTopics().fit(np.zeros((3, 2)))


def test_frame_without_stamp(recording):
    recording["odom"] = recording["odom"].rename(columns={"stamp": "time"})
    with pytest.raises(RecordingError, match="topic 'odom': no 'stamp' column"):
        SyncTopics().fit_transform(recording)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_stamps(recording, bad):
    recording["odom"].loc[2, "stamp"] = bad
    with pytest.raises(
        RecordingError, match="'odom': 1 non-finite stamp.*rows \\[2\\]"
    ):
        SyncTopics().fit_transform(recording)


def test_out_of_order_stamps_are_sorted_with_a_warning(recording):
    expected = SyncTopics().fit_transform(recording)
    recording["odom"] = recording["odom"].iloc[[2, 0, 4, 1, 3]]
    with pytest.warns(DataWarning, match="'odom': stamps go backwards.*sorted"):
        out = SyncTopics().fit_transform(recording)
    pd.testing.assert_frame_equal(out, expected)


def test_duplicated_stamps_keep_the_first_with_a_warning(recording):
    odom = recording["odom"]
    recording["odom"] = pd.concat(
        [odom.iloc[:2], odom.iloc[[1]].assign(x=99.0), odom.iloc[2:]], ignore_index=True
    )
    with pytest.warns(DataWarning, match="'odom': 1 duplicated stamp"):
        out = SyncTopics().fit_transform(recording)
    assert out["odom.x"].tolist() == [1.0, 3.0, 4.0]


def test_transform_with_other_fields_names_them(recording):
    sync = SyncTopics().fit(recording)
    recording["odom"] = recording["odom"].rename(columns={"x": "y"})
    with pytest.raises(
        RecordingError, match=r"'odom': missing \['x'\], unexpected \['y'\]"
    ):
        sync.transform(recording)


def test_transform_with_other_beam_count(recording):
    sync = SyncTopics().fit(recording)
    recording["scan2"] = recording["scan2"].assign(range_0001=1.0)
    with pytest.raises(RecordingError, match=r"'scan2'.*unexpected \['range_0001'\]"):
        sync.transform(recording)


def test_transform_with_an_extra_topic(recording):
    sync = SyncTopics().fit(recording)
    recording["imu"] = frame([1.0], wz=[0.0])
    with pytest.raises(RecordingError, match=r"\['imu'\] not seen in fit"):
        sync.transform(recording)
    SyncTopics(topics=["odom"]).fit(recording).transform(recording)  # selected away


def test_transform_without_a_topic_seen_in_fit(recording):
    sync = SyncTopics().fit(recording)  # topics=None: every topic of the fit
    with pytest.raises(
        RecordingError, match=r"no topic\(s\) \['odom'\] seen in fit.*\['scan2'\]"
    ):
        sync.transform({"scan2": recording["scan2"]})


@pytest.mark.parametrize("names", [["stamp", "x", "x"], ["stamp", 7, "7"]])
def test_duplicated_field_names(recording, names):
    recording["odom"] = recording["odom"].assign(y=0.0)
    recording["odom"].columns = names
    with pytest.raises(RecordingError, match=r"'odom': duplicated column.*\['(x|7)'\]"):
        SyncTopics().fit_transform(recording)


@pytest.mark.parametrize(
    "stamps, dtype",
    [
        ([False, True, True, True, True], "bool"),
        (pd.date_range("2020-01-01", periods=5, freq="s"), "datetime64"),
        (pd.to_timedelta(np.arange(5), unit="s"), "timedelta64"),
        (np.arange(5) + 1j, "complex128"),
        (np.array([True, False, True, False, True], dtype=object), "object"),
    ],
)
def test_stamps_must_be_real_seconds(recording, stamps, dtype):
    recording["odom"] = recording["odom"].assign(stamp=stamps)
    with pytest.raises(
        RecordingError,
        match=rf"'odom': stamps must be real numbers in seconds.*{dtype}",
    ):
        SyncTopics().fit_transform(recording)


def test_numeric_text_and_nullable_stamps_are_read(recording):
    expected = SyncTopics().fit_transform(recording)
    for stamps in (
        recording["odom"]["stamp"].astype(str).astype(object),
        recording["odom"]["stamp"].astype("Float64"),
    ):
        out = SyncTopics().fit_transform(
            {**recording, "odom": recording["odom"].assign(stamp=stamps)}
        )
        pd.testing.assert_frame_equal(out, expected)


@pytest.mark.parametrize(
    "params",
    [{"method": "cubic"}, {"tolerance": -1.0}, {"topics": "odom"}, {"topics": [1]}],
)
def test_invalid_parameters(recording, params):
    with pytest.raises(InvalidParameterError):
        SyncTopics(**params).fit(recording)


# --- estimator contract ---------------------------------------------------


def test_not_fitted(recording):
    with pytest.raises(NotFittedError):
        SyncTopics().transform(recording)


def test_clone_and_params():
    sync = SyncTopics(reference="scan", method="linear", topics=["odom"], tolerance=0.1)
    params = clone(sync).get_params()
    assert params == {
        "reference": "scan",
        "method": "linear",
        "topics": ["odom"],
        "tolerance": 0.1,
    }


def test_pickle_round_trip(toy_recording, tmp_path):
    sync = SyncTopics(method="linear").fit(toy_recording)
    joblib.dump(sync, tmp_path / "sync.joblib")
    loaded = joblib.load(tmp_path / "sync.joblib")
    pd.testing.assert_frame_equal(
        loaded.transform(toy_recording), sync.transform(toy_recording)
    )


def test_feature_names_and_set_output(recording):
    sync = SyncTopics().set_output(transform="pandas")
    out = sync.fit_transform(recording)
    assert isinstance(out, pd.DataFrame)
    assert list(sync.get_feature_names_out()) == list(out.columns)
    assert out.attrs["laser"]["scan2"]["range_max"] == 5.0
    assert isinstance(SyncTopics().fit(recording).transform(recording), pd.DataFrame)


def test_fit_then_transform_equals_fit_transform(toy_recording):
    sync = SyncTopics(method="nearest")
    a = sync.fit(toy_recording).transform(toy_recording)
    pd.testing.assert_frame_equal(a, sync.fit_transform(toy_recording))


def test_preprocessing_pipeline(toy_recording):
    pipe = make_pipeline(SyncTopics(), LidarDecimator(), QuatToYaw())
    out = pipe.fit_transform(toy_recording)
    assert list(pipe.get_feature_names_out()) == list(out.columns)
    assert sum(c.startswith("scan.range_") for c in out.columns) == 138
    assert sum(c.startswith("scan2.range_") for c in out.columns) == 52
    assert "odom.yaw" in out.columns and "odom.qz" not in out.columns
    assert out.attrs["sync"]["n_kept"] == len(out)


def test_rows_are_dropped_not_filled():
    rec = make_toy_recording(duration=2.0)
    rec["odom"] = rec["odom"].iloc[5:30]  # odometry starts late and stops early
    out = SyncTopics(method="previous").fit_transform(rec)
    t = rec["odom"]["stamp"]
    assert out["stamp"].min() >= t.min()
    assert len(out) == np.count_nonzero(rec["scan2"]["stamp"] >= t.min())
    assert not out.isna().any().any()
