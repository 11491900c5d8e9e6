"""LSTMOrientationRegressor, its StackedLSTM module and the shared _net helpers."""

import io
import warnings

import joblib
import numpy as np
import pandas as pd
import pytest
import sklearn
import torch
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GroupKFold, TimeSeriesSplit, cross_validate
from sklearn.utils._param_validation import InvalidParameterError
from skorch.callbacks import EarlyStopping
from skorch.exceptions import DeviceWarning

from seq2seq_pose import ConfigError, LSTMOrientationRegressor, RecordingError
from seq2seq_pose.nn._modules import StackedLSTM
from seq2seq_pose.nn._net import window_index

TINY = {"window": 3, "hidden_sizes": (4, 2), "max_epochs": 2, "random_state": 0}

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make_data(n=120, n_features=5, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, n_features))
    y = 40.0 * np.tanh(X[:, 0] + 0.5 * np.roll(X[:, 1], 1))
    return X, y


@pytest.fixture(scope="module")
def data():
    return make_data()


@pytest.fixture(scope="module")
def fitted(data):
    X, y = data
    return LSTMOrientationRegressor(**TINY).fit(X, y)


# -- windows ---
def test_window_index_edge_pads_each_group():
    groups = np.array(["a", "b", "a", "b", "a"])
    index = window_index(5, 3, groups)
    # Rows of "a" are 0, 2, 4: row 4's window is 0, 2, 4; row 0 repeats itself.
    np.testing.assert_array_equal(index[4], [0, 2, 4])
    np.testing.assert_array_equal(index[0], [0, 0, 0])
    np.testing.assert_array_equal(index[3], [1, 1, 3])


def test_first_rows_are_edge_padded(fitted, data):
    X, _ = data
    # Row 0's window is three copies of row 0: the same as predicting it alone.
    np.testing.assert_allclose(
        fitted.predict(X)[0], fitted.predict(X[:1])[0], rtol=1e-6
    )
    padded = np.vstack([X[:1], X[:1], X[:2]])
    np.testing.assert_allclose(
        fitted.predict(X)[1], fitted.predict(padded)[-1], rtol=1e-6
    )


def test_windows_never_cross_groups(fitted, data):
    X, _ = data
    groups = np.repeat([0, 1], [50, 70])
    together = fitted.predict(X, groups=groups)
    apart = np.r_[fitted.predict(X[:50]), fitted.predict(X[50:])]
    np.testing.assert_allclose(together, apart, rtol=1e-6)
    # Without groups, row 50's window reaches back into the first recording.
    assert not np.allclose(fitted.predict(X)[50:52], together[50:52])


def test_groups_change_the_training_windows(data):
    X, y = data
    groups = np.repeat([0, 1], [60, 60])
    plain = LSTMOrientationRegressor(**TINY).fit(X, y).predict(X)
    grouped = LSTMOrientationRegressor(**TINY).fit(X, y, groups=groups).predict(X)
    assert not np.array_equal(plain, grouped)


def test_predict_is_chunked_consistently(fitted, data, monkeypatch):
    X, _ = data
    expected = fitted.predict(X)
    monkeypatch.setattr(fitted, "_predict_chunk", 7)
    np.testing.assert_allclose(fitted.predict(X), expected, rtol=1e-6)


# -- reproducibility, persistence ---
def test_same_seed_same_predictions_other_seed_differs(fitted, data):
    X, y = data
    again = LSTMOrientationRegressor(**TINY).fit(X, y)
    np.testing.assert_array_equal(again.predict(X), fitted.predict(X))
    other = LSTMOrientationRegressor(**{**TINY, "random_state": 1}).fit(X, y)
    assert not np.allclose(other.predict(X), fitted.predict(X))


def test_fit_leaves_the_global_torch_rng_alone(data):
    X, y = data
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    LSTMOrientationRegressor(**TINY).fit(X, y)
    np.testing.assert_array_equal(torch.rand(3), expected)


def test_clone_is_unfitted_with_equal_params(fitted):
    copy = clone(fitted)
    assert copy.get_params() == fitted.get_params()
    assert not hasattr(copy, "net_")


def test_joblib_round_trip_predicts_identically(fitted, data):
    X, _ = data
    buffer = io.BytesIO()
    joblib.dump(fitted, buffer)
    buffer.seek(0)
    np.testing.assert_array_equal(joblib.load(buffer).predict(X), fitted.predict(X))


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a CPU-only machine")
def test_model_pickled_on_cuda_predicts_on_cpu(data):
    X, y = data
    model = LSTMOrientationRegressor(**TINY).fit(X, y)
    expected = model.predict(X)
    # Fake a GPU-trained model: skorch maps it back when CUDA is missing.
    model.device = "cuda"
    model.net_.device = "cuda"
    buffer = io.BytesIO()
    joblib.dump(model, buffer)
    buffer.seek(0)
    with pytest.warns(DeviceWarning):
        loaded = joblib.load(buffer)
    assert str(loaded.net_.device) == "cpu"
    np.testing.assert_array_equal(loaded.predict(X), expected)
    # Refitting honours the parameter, which asks for a device that is missing.
    with pytest.raises(ConfigError, match="device='cuda'"):
        loaded.fit(X, y)


# -- model selection ---
def test_cross_validate_with_time_series_split(data):
    X, y = data
    scores = cross_validate(
        LSTMOrientationRegressor(**TINY), X, y, cv=TimeSeriesSplit(n_splits=2)
    )
    assert np.isfinite(scores["test_score"]).all()


class _GroupsSpy(LSTMOrientationRegressor):
    """Records the groups that reach fit (metadata routing check)."""

    def fit(self, X, y, groups=None):
        self.seen_groups_ = groups
        return super().fit(X, y, groups=groups)


def test_cross_validate_routes_groups_over_two_recordings():
    X1, y1 = make_data(60, seed=1)
    X2, y2 = make_data(60, seed=2)
    X, y = np.vstack([X1, X2]), np.r_[y1, y2]
    groups = np.repeat(["run1", "run2"], 60)
    with sklearn.config_context(enable_metadata_routing=True):
        model = _GroupsSpy(**TINY).set_fit_request(groups=True)
        result = cross_validate(
            model,
            X,
            y,
            cv=GroupKFold(n_splits=2),
            params={"groups": groups},
            return_estimator=True,
        )
    for estimator in result["estimator"]:
        # Each fold trains on one recording: its own label only.
        assert len(np.unique(estimator.seen_groups_)) == 1


# -- targets ---
def test_sincos_target_handles_the_wrap():
    rng = np.random.default_rng(0)
    yaw = rng.uniform(-180, 180, 300)
    X = np.column_stack([np.sin(np.radians(yaw)), np.cos(np.radians(yaw))])
    params = {"window": 1, "max_epochs": 40, "batch_size": 16, "random_state": 0}
    sincos = LSTMOrientationRegressor(hidden_sizes=(8, 4), target="sincos", **params)
    pred = sincos.fit(X, yaw).predict(X)
    assert np.all((pred > -180) & (pred <= 180))
    wrapped = np.abs((pred - yaw + 180) % 360 - 180)
    assert np.sqrt(np.mean(wrapped**2)) < 20


def test_sincos_with_one_unit_last_layer_warns(data):
    X, y = data
    with pytest.warns(UserWarning, match="hidden_sizes"):
        LSTMOrientationRegressor(
            **{**TINY, "hidden_sizes": (4, 1)}, target="sincos"
        ).fit(X, y)


def test_target_is_standardized_internally(fitted, data):
    _, y = data
    assert fitted.y_mean_ == pytest.approx(y.mean())
    assert fitted.y_scale_ == pytest.approx(y.std())


# -- training options ---
def test_net_params_reach_skorch_and_the_module(data):
    X, y = data
    model = LSTMOrientationRegressor(
        **TINY, net_params={"module__dropout": 0.25, "iterator_train__shuffle": False}
    ).fit(X, y)
    assert isinstance(model.net_.module_, StackedLSTM)
    assert model.net_.module_.dropout.p == 0.25
    assert model.net_.iterator_train__shuffle is False


def test_validation_tail_and_early_stopping(data):
    X, y = data
    stopper = EarlyStopping(patience=1, threshold=1e9, threshold_mode="abs")
    model = LSTMOrientationRegressor(
        **{**TINY, "max_epochs": 10}, validation_fraction=0.25, callbacks=[stopper]
    ).fit(X, y)
    assert len(model.history_) == 2  # no epoch improves by 1e9
    assert "valid_loss" in model.history_[-1]
    assert stopper.misses_ == 0  # the parameter was copied, not trained with


def test_verbose_prints_the_epoch_table(data, capsys):
    X, y = data
    LSTMOrientationRegressor(**TINY, verbose=1).fit(X, y)
    out = capsys.readouterr().out
    assert "epoch" in out and "train_loss" in out


def test_silent_by_default(fitted, data, capsys):
    X, y = data
    clone(fitted).fit(X, y)
    assert capsys.readouterr().out == ""


# -- bad input ---
def test_predict_before_fit():
    with pytest.raises(NotFittedError):
        LSTMOrientationRegressor().predict(np.zeros((3, 2)))


@pytest.mark.parametrize("value, kind", [(np.nan, "NaN"), (np.inf, "inf")])
def test_non_finite_X_names_the_column(data, value, kind):
    X, y = data
    frame = pd.DataFrame(X, columns=[f"scan.range_{i:04d}" for i in range(X.shape[1])])
    frame.iloc[7, 3] = value
    with pytest.raises(
        RecordingError, match=rf"{kind} in column 3 \('scan.range_0003'\)"
    ):
        LSTMOrientationRegressor(**TINY).fit(frame, y)


def test_non_finite_X_at_predict(fitted, data):
    X, _ = data
    bad = X.copy()
    bad[2, 4] = np.nan
    with pytest.raises(RecordingError, match="column 4"):
        fitted.predict(bad)


def test_fewer_rows_than_window(data):
    X, y = data
    with pytest.raises(ValueError, match="window=3"):
        LSTMOrientationRegressor(**TINY).fit(X[:2], y[:2])


def test_y_of_the_wrong_shape(data):
    X, y = data
    with pytest.raises(ValueError, match=r"y should be a 1d array.*shape \(120, 2\)"):
        LSTMOrientationRegressor(**TINY).fit(X, np.column_stack([y, y]))


def test_groups_of_the_wrong_length(fitted, data):
    X, _ = data
    with pytest.raises(RecordingError, match="groups"):
        fitted.predict(X, groups=np.zeros(5))


@pytest.mark.parametrize(
    "params, match",
    [
        ({"hidden_sizes": (4, 0)}, "'hidden_sizes'"),
        ({"hidden_sizes": ()}, "'hidden_sizes'"),
        ({"window": 0}, "'window'"),
        ({"target": "radians"}, "'target'"),
        ({"device": "gpu0"}, "'device'"),
        ({"net_params": {"lr": 0.1}}, r"'lr' \(use lr=\.\.\.\)"),
        ({"net_params": {"module__hidden_sizes": (3,)}}, "use hidden_sizes="),
        ({"net_params": {"train_split": None}}, "validation_fraction"),
        ({"net_params": {"module__no_such_thing": 1}}, "net_params"),
    ],
)
def test_invalid_parameters_fail_before_training(data, params, match, monkeypatch):
    X, y = data
    started = []
    monkeypatch.setattr(
        "skorch.NeuralNet.partial_fit", lambda net, *a, **k: started.append(1)
    )
    with pytest.raises(InvalidParameterError, match=match):
        LSTMOrientationRegressor(**{**TINY, **params}).fit(X, y)
    assert not started


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a CPU-only machine")
def test_unavailable_device_is_a_clear_error(data):
    X, y = data
    with pytest.raises(ConfigError, match="no cuda device"):
        LSTMOrientationRegressor(**TINY, device="cuda").fit(X, y)


def test_module_shapes():
    net = StackedLSTM(n_features=3, hidden_sizes=(5, 4, 2), n_outputs=2)
    assert [layer.hidden_size for layer in net.layers] == [5, 4, 2]
    assert net(torch.zeros(6, 7, 3)).shape == (6, 2)


def test_no_warning_on_clean_data(data):
    X, y = data
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        LSTMOrientationRegressor(**TINY).fit(X, y).predict(X)
