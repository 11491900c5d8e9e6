"""LidarDecimator: kept beams, invalid readings, range limits, bad input, contract."""

import joblib
import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils._param_validation import InvalidParameterError

from seq2seq_pose import LidarDecimator, RecordingError, SyncTopics
from seq2seq_pose.preprocessing._lidar import THESIS_STEPS, invalid_ranges


def test_steps_none_means_the_thesis_steps(synced):
    assert LidarDecimator().steps is None
    assert dict(THESIS_STEPS) == {"scan": 5, "scan2": 10}
    default = LidarDecimator().fit_transform(synced)
    thesis = LidarDecimator(steps={"scan": 5, "scan2": 10}).fit_transform(synced)
    pd.testing.assert_frame_equal(default, thesis)
    assert default.attrs["lidar"]["steps"] == {"scan": 5, "scan2": 10}


@pytest.fixture
def synced(toy_recording):
    return SyncTopics().fit_transform(toy_recording)


def small_frame(n_beams=6, **attrs):
    """Two rows: stamp, odom.x, scan beams 0..n-1 (row 0 valid, row 1 invalid)."""
    beams = {
        f"scan.range_{i:04d}": [1.0 + i, [0.0, np.nan, np.inf, -1.0, 9.0, 0.01][i % 6]]
        for i in range(n_beams)
    }
    X = pd.DataFrame({"stamp": [0.0, 0.1], **beams, "odom.x": [1.0, 2.0]})
    X.attrs["laser"] = {"scan": {"angle_min": -1.0, "angle_increment": 0.1, **attrs}}
    return X


# --- decimation -----------------------------------------------------------


def test_thesis_steps_on_toy_recording(synced):
    dec = LidarDecimator()
    out = dec.fit_transform(synced)
    front = [c for c in out.columns if c.startswith("scan.range_")]
    rear = [c for c in out.columns if c.startswith("scan2.range_")]
    assert len(front) == 138 and len(rear) == 52  # 689 / 5, 513 / 10, rounded up
    assert front[:3] == ["scan.range_0000", "scan.range_0005", "scan.range_0010"]
    assert rear[-1] == "scan2.range_0510"
    assert dec.n_beams_ == {"scan": 689, "scan2": 513}
    assert list(dec.beams_["scan"]) == front
    others = [c for c in synced.columns if ".range_" not in c]
    assert [c for c in out.columns if ".range_" not in c] == others  # in order
    assert list(out.columns) == list(dec.get_feature_names_out())
    assert out.shape == (len(synced), len(others) + 138 + 52)
    assert out.index.equals(synced.index)
    pd.testing.assert_frame_equal(out[others], synced[others])


def test_one_row_at_a_time_equals_the_whole_frame(synced):
    # the streaming case: frames with the columns of fit, one row each
    dec = LidarDecimator().fit(synced)
    whole = dec.transform(synced)
    rows = [dec.transform(synced.iloc[[i]]) for i in (0, 3, len(synced) - 1)]
    for i, row in zip((0, 3, len(synced) - 1), rows):
        pd.testing.assert_frame_equal(row, whole.iloc[[i]])
    # a text column in the layout of fit is still named
    bad = synced.iloc[:2].astype({"scan.range_0005": object})
    bad.loc[bad.index[0], "scan.range_0005"] = "far"
    with pytest.raises(RecordingError, match="'scan.range_0005' holds"):
        dec.transform(bad)


def test_step_one_keeps_every_beam(synced):
    out = LidarDecimator(steps={"scan": 1}).fit_transform(synced)
    assert list(out.columns) == list(synced.columns)


def test_non_contiguous_beams_keep_column_order():
    X = small_frame()
    X = X[["stamp", "scan.range_0000", "odom.x", *X.columns[2:7]]]
    dec = LidarDecimator(steps={"scan": 2}, range_limits={"scan": (0.02, 10.0)})
    out = dec.fit_transform(X)
    assert (
        list(out.columns)
        == list(dec.columns_)
        == [
            "stamp",
            "scan.range_0000",
            "odom.x",
            "scan.range_0002",
            "scan.range_0004",
        ]
    )


# --- invalid readings -----------------------------------------------------


def test_invalid_readings_are_replaced_and_counted(synced, toy_recording):
    out = LidarDecimator().fit_transform(synced)
    for topic in ("scan", "scan2"):
        lo, hi = (toy_recording[topic].attrs[k] for k in ("range_min", "range_max"))
        before = synced[[c for c in out.columns if c.startswith(f"{topic}.range_")]]
        after = out[before.columns].to_numpy()
        assert np.isfinite(after).all() and (after >= lo).all() and (after <= hi).all()
        bad = invalid_ranges(before.to_numpy(), lo, hi)
        assert bad.any()  # the toy recording has dropouts (inf and 0)
        assert_allclose(after[bad], hi)  # "range_max": no return
        assert_allclose(after[~bad], before.to_numpy()[~bad])
        assert out.attrs["lidar"]["n_replaced"][topic] == bad.sum()
        assert out.attrs["lidar"]["n_readings"][topic] == bad.size


@pytest.mark.parametrize(
    "fill, expected", [("range_max", 5.0), ("range_min", 0.02), (-1.0, -1.0)]
)
def test_fill(fill, expected):
    X = small_frame(range_min=0.02, range_max=5.0)
    out = LidarDecimator(steps={"scan": 1}, fill=fill).fit_transform(X)
    row = out.filter(like="scan.range_").to_numpy()
    # beams 0..5 of row 1: 0, nan, inf, -1, 9 (> max), 0.01 (< min): all invalid
    assert_allclose(row[1], expected)
    assert_allclose(row[0], [1.0, 2.0, 3.0, 4.0, 5.0, expected])  # 6.0 > 5.0


def test_fill_nan_keeps_invalid_readings_visible():
    X = small_frame(range_min=0.02, range_max=6.0)
    out = LidarDecimator(steps={"scan": 1}, fill="nan").fit_transform(X)
    assert np.isnan(out.filter(like="scan.range_").iloc[1]).all()
    assert not np.isnan(out.filter(like="scan.range_").iloc[0]).any()


def test_float32_ranges_stay_float32():
    X = small_frame(range_min=0.02, range_max=10.0)
    X = X.astype({c: np.float32 for c in X.columns if ".range_" in c})
    out = LidarDecimator(steps={"scan": 2}).fit_transform(X)
    assert (out.filter(like="scan.range_").dtypes == np.float32).all()


# --- range limits ---------------------------------------------------------


def test_range_limits_override_attrs():
    X = small_frame(range_min=0.02, range_max=10.0)
    dec = LidarDecimator(steps={"scan": 1}, range_limits={"scan": (0.5, 3.0)})
    out = dec.fit_transform(X)
    assert dec.range_limits_ == {"scan": (0.5, 3.0)}
    assert_allclose(out.filter(like="scan.range_").iloc[0], [1, 2, 3, 3, 3, 3])


def test_missing_range_limits_suggests_the_parameter():
    X = small_frame()  # no range_min / range_max in attrs
    with pytest.raises(RecordingError, match=r"no range limits.*'scan'.*range_limits="):
        LidarDecimator(steps={"scan": 2}).fit(X)
    del X.attrs["laser"]
    with pytest.raises(RecordingError, match="range_limits="):
        LidarDecimator(steps={"scan": 2}).fit(X)


@pytest.mark.parametrize("limits", [(3.0, 1.0), (-1.0, 1.0), ("a", 1.0), (1.0,)])
def test_bad_range_limits(limits):
    with pytest.raises(RecordingError, match=r"range_limits\['scan'\]"):
        LidarDecimator(steps={"scan": 2}, range_limits={"scan": limits}).fit(
            small_frame()
        )


@pytest.mark.parametrize("source", ["attrs", "range_limits"])
def test_infinite_range_max_cannot_be_the_fill(source):
    X = small_frame(range_min=0.02, range_max=np.inf if source == "attrs" else 5.0)
    limits = {"scan": (0.02, np.inf)} if source == "range_limits" else None
    with pytest.raises(RecordingError, match=r"range_max of laser topic 'scan' is inf"):
        LidarDecimator(steps={"scan": 1}, range_limits=limits).fit(X)
    # as a limit only ("no upper limit") it is fine with another fill
    out = LidarDecimator(
        steps={"scan": 1}, fill=-1.0, range_limits=limits
    ).fit_transform(X)
    # row 1 is 0, nan, inf, -1, 9, 0.01: only 9 is valid without an upper limit
    assert_allclose(out.filter(like="scan.range_").iloc[1], [-1, -1, -1, -1, 9, -1])


@pytest.mark.parametrize(
    "laser, match",
    [
        ("not a dict", r"X.attrs\['laser'\] .*malformed \(a str"),
        ({"scan": None}, r"X.attrs\['laser'\]\['scan'\] .*malformed \(a NoneType"),
    ],
)
def test_malformed_laser_attrs_suggest_range_limits(laser, match):
    X = small_frame(range_min=0.02, range_max=5.0)
    X.attrs["laser"] = laser
    with pytest.raises(RecordingError, match=match + r".*range_limits="):
        LidarDecimator(steps={"scan": 1}).fit(X)
    # with range_limits given, the attrs are not needed and pass through
    dec = LidarDecimator(steps={"scan": 1}, range_limits={"scan": (0.02, 5.0)})
    assert dec.fit_transform(X).attrs["laser"] == laser


@pytest.mark.parametrize(
    "values, match",
    [
        (
            ["1.0", "far"],
            r"'scan.range_0001' holds (object|str) values \(first: 'far'\)",
        ),
        ([True, False], r"'scan.range_0001' holds bool values"),
    ],
)
def test_readings_that_are_not_numbers_name_the_column(values, match):
    X = small_frame(range_min=0.02, range_max=5.0).assign(**{"scan.range_0001": values})
    with pytest.raises(RecordingError, match=match):
        LidarDecimator(steps={"scan": 1}).fit_transform(X)


def test_numbers_stored_as_objects_are_read():
    X = small_frame(range_min=0.02, range_max=5.0)
    expected = LidarDecimator(steps={"scan": 1}).fit_transform(X)
    X["scan.range_0001"] = X["scan.range_0001"].astype(object)
    X["scan.range_0002"] = X["scan.range_0002"].astype("Float64")
    out = LidarDecimator(steps={"scan": 1}).fit_transform(X)
    pd.testing.assert_frame_equal(out, expected, check_dtype=False)


def test_attrs_keep_geometry_of_kept_beams(synced):
    out = LidarDecimator().fit_transform(synced)
    for topic, step in (("scan", 5), ("scan2", 10)):
        geometry = out.attrs["laser"][topic]
        original = synced.attrs["laser"][topic]
        assert_allclose(geometry["angle_increment"], original["angle_increment"] * step)
        assert geometry["angle_min"] == original["angle_min"]
    assert synced.attrs["laser"]["scan"]["angle_increment"] < 0.01  # input untouched
    assert out.attrs["sync"] == synced.attrs["sync"]


# --- bad input ------------------------------------------------------------


def test_unknown_laser_topic_lists_those_present(synced):
    with pytest.raises(
        RecordingError, match=r"\['rear'\].*present: \['scan', 'scan2'\]"
    ):
        LidarDecimator(steps={"rear": 10}).fit(synced)
    with pytest.raises(RecordingError, match=r"\['odom'\]"):
        LidarDecimator(steps={"scan": 5}, range_limits={"odom": (0, 1)}).fit(synced)


@pytest.mark.parametrize("step", [0, -3, 2.5, True, "5"])
def test_bad_step(synced, step):
    with pytest.raises(InvalidParameterError, match="integers >= 1.*'scan'"):
        LidarDecimator(steps={"scan": step}).fit(synced)


def test_differing_beam_counts(synced):
    dec = LidarDecimator().fit(synced)
    fewer = synced.drop(columns=["scan.range_0688"])
    with pytest.raises(RecordingError, match="'scan' has 688 beams, but 689 in fit"):
        dec.transform(fewer)


def test_other_columns_than_in_fit(synced):
    dec = LidarDecimator().fit(synced)
    with pytest.raises(RecordingError, match="odom.vx"):
        dec.transform(synced.drop(columns=["odom.vx"]))


def test_array_input_needs_empty_steps(synced):
    with pytest.raises(RecordingError, match="needs a synchronized frame"):
        LidarDecimator().fit(synced.to_numpy())
    X = np.arange(6.0).reshape(3, 2)
    assert_allclose(LidarDecimator(steps={}).fit_transform(X), X)


def test_empty_steps_passes_a_frame_through(synced):
    out = LidarDecimator(steps={}).fit_transform(synced)
    pd.testing.assert_frame_equal(out, synced)


# --- estimator contract ---------------------------------------------------


def test_not_fitted(synced):
    with pytest.raises(NotFittedError):
        LidarDecimator().transform(synced)


def test_clone_pickle_set_output(synced, tmp_path):
    dec = LidarDecimator(fill="nan", range_limits={"scan": (0.1, 30.0)})
    assert clone(dec).get_params() == dec.get_params()
    dec.set_output(transform="pandas").fit(synced)
    joblib.dump(dec, tmp_path / "dec.joblib")
    loaded = joblib.load(tmp_path / "dec.joblib")
    out = loaded.transform(synced)
    assert isinstance(out, pd.DataFrame)
    pd.testing.assert_frame_equal(out, dec.transform(synced))
    assert list(out.columns) == list(loaded.get_feature_names_out())
    assert loaded.range_limits_["scan"] == (0.1, 30.0)
    assert loaded.range_limits_["scan2"] == (0.019, 5.59)  # from attrs
