"""CmTokenizer: words, vocabulary, UNK, clipping, per-column scales, targets."""

import pickle
import warnings

import joblib
import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError

from seq2seq_pose import CmTokenizer, DataWarning, RecordingError
from seq2seq_pose.preprocessing._tokenizer import (
    END,
    END_ID,
    PAD,
    PAD_ID,
    START,
    START_ID,
    UNK,
    UNK_ID,
    add_start_end,
    strip_start_end,
)


@pytest.fixture
def frame():
    return pd.DataFrame(
        {
            "odom.x": [0.12, -1.5, 0.3, 2.0],
            "odom.yaw": [45.0, -90.0, 3.0, 0.5],
            "stamp": [0.0, 5.0, 12.3, 600.0],
        }
    )


def test_reserved_ids_and_words():
    assert (PAD_ID, UNK_ID, START_ID, END_ID) == (0, 1, 2, 3)
    tok = CmTokenizer().fit([[0.5]])
    assert tok.words_[:4].tolist() == [PAD, UNK, START, END]
    assert tok.words_[:4].tolist() == ["<PAD>", "<UNK>", "START_", "_END"]
    assert [tok.vocabulary_[w] for w in (PAD, UNK, START, END)] == [0, 1, 2, 3]


def test_one_vocabulary_sorted_by_value_with_python_int_words():
    X = np.array([[0.3, -0.02], [0.3, 1.0], [-0.02, 0.07]])
    tok = CmTokenizer().fit(X)
    numeric = tok.words_[4:].tolist()
    assert numeric == [-2, 7, 30, 100]  # one vocabulary across both columns
    assert all(type(w) is int for w in numeric)
    assert len(tok.words_) == len(tok.vocabulary_) == 8
    assert {tok.words_[i]: i for i in range(8)} == tok.vocabulary_
    ids = tok.transform(X)
    assert ids.dtype == np.int64 and ids.shape == (3, 2)
    assert ids[0, 0] == ids[1, 0] == tok.vocabulary_[30]
    assert ids[0, 1] == ids[2, 0] == tok.vocabulary_[-2]


def test_round_trip_within_half_a_quantum():
    rng = np.random.default_rng(0)
    X = rng.uniform(-9.99, 9.99, size=(500, 3))
    for scale in (100, 10.0, 3.0):
        tok = CmTokenizer(scale=scale, clip=None)
        back = tok.inverse_transform(tok.fit_transform(X))
        assert np.all(np.abs(back - X) <= 0.5 / scale + 1e-12)


def test_unseen_words_map_to_unk_with_a_counted_warning():
    tok = CmTokenizer().fit([[0.1, 0.2], [0.3, 0.4]])
    with pytest.warns(DataWarning, match=r"3 value\(s\) not in the vocabulary") as rec:
        ids = tok.transform([[0.1, 5.0], [7.0, 8.0]])
    assert "'x0': 1" in str(rec[0].message) and "'x1': 2" in str(rec[0].message)
    assert ids.tolist() == [[tok.vocabulary_[10], UNK_ID], [UNK_ID, UNK_ID]]
    back = tok.inverse_transform(ids)
    assert back[0, 0] == pytest.approx(0.1) and np.isnan(back[0, 1])


def test_no_warning_when_every_word_is_known():
    tok = CmTokenizer().fit([[0.1], [0.2]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tok.transform([[0.2], [0.1]])


def test_clipping_is_counted_and_warned_per_column(frame):
    with pytest.warns(DataWarning, match="clipped 4 value") as rec:
        tok = CmTokenizer().fit(frame)  # the thesis setting
    message = str(rec[0].message)
    assert "'odom.yaw': 2 (beyond ±9.99)" in message
    assert "'stamp': 2" in message and "odom.x" not in message
    assert tok.n_clipped_.tolist() == [0, 2, 2]
    # transform clips too and says so
    with pytest.warns(DataWarning, match="transform: clipped 1 .*'odom.yaw': 1"):
        ids = tok.transform(frame.iloc[:1])
    with pytest.warns(DataWarning, match="transform: clipped 1 .*'stamp': 1"):
        tok.transform(frame.iloc[[2]])
    assert tok.words_[ids[0, 1]] == 999


def test_thesis_scale_saturates_yaw_and_stamps_reproducibly(frame):
    with pytest.warns(DataWarning):
        words = CmTokenizer(scale="thesis").fit(frame).words_
    with pytest.warns(DataWarning):
        same = CmTokenizer().fit(frame).words_
    assert words.tolist() == same.tolist()
    assert 999 in words.tolist() and -999 in words.tolist()


def test_cm_deg_preset_keeps_degrees_and_seconds(frame):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing clipped
        tok = CmTokenizer(scale="cm-deg").fit(frame)
    assert tok.scales_.tolist() == [100.0, 1.0, 1.0]
    back = tok.inverse_transform(tok.transform(frame))
    assert np.allclose(back[:, 1], [45, -90, 3, 0])  # 0.5 rounds half to even
    assert np.allclose(back[:, 2], [0, 5, 12, 600])


def test_scale_dict_exact_name_wins_then_last_matching_pattern():
    X = pd.DataFrame({"a.x": [1.0], "a.yaw": [1.0], "yaw": [1.0]})
    tok = CmTokenizer(scale={"yaw": 7.0, "*": 100.0, "*yaw": 2.0}).fit(X)
    assert tok.scales_.tolist() == [100.0, 2.0, 7.0]
    tok = CmTokenizer(scale={"*yaw": 2.0, "*": 100.0}).fit(X)
    assert tok.scales_.tolist() == [100.0, 100.0, 100.0]


def test_scale_dict_must_cover_every_column():
    X = pd.DataFrame({"odom.x": [1.0], "stamp": [0.0]})
    with pytest.raises(InvalidParameterError, match=r"'scale'.*\['stamp'\].*'\*'"):
        CmTokenizer(scale={"odom.*": 100}).fit(X)


def test_array_columns_are_matched_as_x0_x1():
    tok = CmTokenizer(scale={"*": 100, "x1": 1}).fit(np.ones((2, 2)))
    assert tok.scales_.tolist() == [100.0, 1.0]


def test_per_column_clip_and_no_clip():
    X = pd.DataFrame({"a": [50.0], "b": [50.0]})
    with pytest.warns(DataWarning, match="'a': 1"):
        tok = CmTokenizer(clip={"*": None, "a": 10}).fit(X)
    assert tok.clips_.tolist() == [10.0, np.inf]
    assert tok.words_[4:].tolist() == [10, 5000]
    with pytest.raises(RecordingError, match=r"2\*\*53"):
        CmTokenizer(clip=None).fit([[1e300]])


@pytest.mark.parametrize(
    "params, match",
    [
        ({"scale": 0}, "scale"),
        ({"scale": "metric"}, "scale"),
        ({"scale": {"*": -1.0}}, "scale"),
        ({"scale": {"*": "a"}}, "scale"),
        ({"clip": -1}, "clip"),
        ({"clip": 2.5}, "clip"),
        ({"clip": {"*": 2.5}}, "clip"),
    ],
)
def test_bad_parameters_are_named(params, match):
    with pytest.raises(InvalidParameterError, match=match):
        CmTokenizer(**params).fit([[1.0]])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_names_the_column(frame, bad):
    broken = frame.assign(stamp=[0.0, bad, 1.0, 2.0])
    with pytest.raises(RecordingError, match=r"\{'stamp': 1\}"):
        CmTokenizer(scale="cm-deg").fit(broken)
    tok = CmTokenizer(scale="cm-deg").fit(frame)
    with pytest.raises(RecordingError, match="NaN or inf"):
        tok.transform(broken)


def test_transform_checks_the_columns(frame):
    with pytest.raises(ValueError, match="3 features"):
        CmTokenizer().fit(np.ones((2, 3))).transform(np.ones((2, 2)))
    tok = CmTokenizer(scale="cm-deg").fit(frame)
    with pytest.raises(ValueError, match="feature names"):
        tok.transform(frame[["stamp", "odom.x", "odom.yaw"]])


def test_inverse_transform_specials_are_nan_and_bad_ids_raise():
    tok = CmTokenizer().fit([[0.25, 0.5]])
    back = tok.inverse_transform([[PAD_ID, START_ID], [END_ID, 5]])
    assert np.isnan(back[0]).all() and np.isnan(back[1, 0]) and back[1, 1] == 0.5
    assert tok.inverse_transform(np.array([[4.0, 5.0]])).tolist() == [[0.25, 0.5]]
    with pytest.raises(ValueError, match=r"ids must lie in \[0, 6\)"):
        tok.inverse_transform([[4, 6]])
    with pytest.raises(ValueError, match="expected 2 column"):
        tok.inverse_transform([[2, 4, 5, 3]])
    with pytest.raises(ValueError, match="integers"):
        tok.inverse_transform([[4.5, 5.0]])


def test_start_end_framing_round_trip():
    tok = CmTokenizer().fit([[0.1, 0.2], [0.3, 0.4]])
    ids = tok.transform([[0.1, 0.2], [0.3, 0.4]])
    framed = add_start_end(ids)
    assert framed.shape == (2, 4) and framed.dtype == np.int64
    assert (framed[:, 0] == START_ID).all() and (framed[:, -1] == END_ID).all()
    assert np.array_equal(strip_start_end(framed), ids)
    with pytest.raises(ValueError, match="1 of 2 row"):
        strip_start_end(np.array([[2, 5, 3], [2, 5, 5]]))
    with pytest.raises(ValueError, match="2D"):
        add_start_end([1, 2])


def test_set_output_pandas_and_feature_names(frame):
    tok = CmTokenizer(scale="cm-deg").set_output(transform="pandas")
    out = tok.fit_transform(frame)
    assert isinstance(out, pd.DataFrame)
    assert list(out.columns) == list(frame.columns)
    assert (out.dtypes == np.int64).all()
    assert tok.get_feature_names_out().tolist() == list(frame.columns)
    pipe = make_pipeline(CmTokenizer()).set_output(transform="pandas")
    assert list(pipe.fit_transform(np.ones((2, 2))).columns) == ["x0", "x1"]


def test_clone_pickle_and_joblib(frame, tmp_path):
    tok = CmTokenizer(scale={"*": 100, "*yaw": 1, "stamp": 1}).fit(frame)
    fresh = clone(tok)
    assert fresh.get_params() == tok.get_params()
    assert not hasattr(fresh, "vocabulary_")
    expected = tok.transform(frame)
    assert np.array_equal(pickle.loads(pickle.dumps(tok)).transform(frame), expected)
    joblib.dump(tok, tmp_path / "tok.joblib")
    loaded = joblib.load(tmp_path / "tok.joblib")
    assert loaded.vocabulary_ == tok.vocabulary_
    assert np.array_equal(loaded.transform(frame), expected)
