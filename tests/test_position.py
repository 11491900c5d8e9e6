"""Seq2SeqPositionTranslator and its Seq2SeqNet module."""

import io
import warnings

import joblib
import numpy as np
import pandas as pd
import pytest
import torch
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils._param_validation import InvalidParameterError

from seq2seq_pose import DataWarning, RecordingError, Seq2SeqPositionTranslator
from seq2seq_pose.nn._modules import (
    FAST_ENCODE_ROWS,
    Seq2SeqNet,
    SequenceCrossEntropy,
)
from seq2seq_pose.preprocessing._tokenizer import N_SPECIAL, UNK_ID

TINY = {"embedding_dim": 6, "hidden_size": 8, "max_epochs": 2, "random_state": 0}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make_data(n=160, n_tokens=10, seed=0):
    """Sentences whose first two tokens spell x and y (in decimetres)."""
    rng = np.random.default_rng(seed)
    X = rng.integers(4, 16, size=(n, n_tokens))
    y = np.column_stack([(X[:, 0] - 10) / 10, (X[:, 1] - 4) / 10])
    return X, y


@pytest.fixture(scope="module")
def data():
    return make_data()


@pytest.fixture(scope="module")
def fitted(data):
    X, y = data
    return Seq2SeqPositionTranslator(**TINY).fit(X, y)


# Every common check passes: the categorical tag makes them feed rounded,
# non-negative integer ids, which is what the translator takes. Their targets
# (hundreds of "metres") are clipped at ±9.99 m, with a DataWarning.


# -- what it learns ---
def learner(**params):
    """A translator big enough to learn ``make_data``'s spelling."""
    return Seq2SeqPositionTranslator(
        embedding_dim=16, hidden_size=32, random_state=0, **params
    )


def test_learns_to_translate_tokens_into_positions():
    X, y = make_data(240, n_tokens=6)
    model = learner(
        max_epochs=25, batch_size=16, net_params={"optimizer__lr": 1e-2}
    ).fit(X, y)
    exact = np.isclose(model.predict(X), y).mean(axis=0)
    # x is read from the first token, y from the second (decoded after x).
    assert exact.min() > 0.8


def test_target_vocabulary_in_centimetres(fitted, data):
    _, y = data
    words = np.unique(np.round(y * 100).astype(int))
    assert fitted.n_target_words_ == N_SPECIAL + len(words)
    assert fitted.target_tokenizer_.words_[N_SPECIAL:].tolist() == words.tolist()
    assert fitted.n_outputs_ == 2


def test_predictions_are_words_of_the_vocabulary(fitted, data):
    X, _ = data
    pred = fitted.predict(X)
    assert pred.shape == (len(X), 2) and np.isfinite(pred).all()
    # Reserved tokens are never decoded, so no NaN and only training words.
    words = set(fitted.target_tokenizer_.words_[N_SPECIAL:].tolist())
    assert set(np.round(pred * 100).astype(int).ravel()) <= words


def test_one_dimensional_target():
    X, y = make_data(60)
    model = Seq2SeqPositionTranslator(**TINY).fit(X, y[:, 0])
    assert model.predict(X).shape == (60,)


def test_clipped_targets_are_counted(data):
    X, y = data
    far = y.copy()
    far[:3, 0] = 25.0
    with pytest.warns(
        DataWarning, match=r"3 of 320 target value\(s\).*target_clip=999"
    ):
        model = Seq2SeqPositionTranslator(**TINY).fit(X, far)
    assert model.target_tokenizer_.words_[-1] == 999
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        Seq2SeqPositionTranslator(**TINY, target_clip=3000).fit(X, far)


# -- input ids ---
def test_unknown_ids_are_read_as_unk(fitted, data):
    X, _ = data
    assert fitted.n_input_words_ == X.max() + 1
    unseen = X.copy()
    unseen[:, 3] = 10_000
    replaced = X.copy()
    replaced[:, 3] = UNK_ID
    np.testing.assert_array_equal(fitted.predict(unseen), fitted.predict(replaced))


def test_integral_floats_are_ids(fitted, data):
    X, _ = data
    np.testing.assert_array_equal(fitted.predict(X.astype(float)), fitted.predict(X))


@pytest.mark.parametrize(
    "value, match",
    [
        (2.5, r"Non-integer values.*2\.5 in column 4 \('tok4'\)"),
        (-3, r"Negative values.*column 4 \('tok4'\)"),
        (np.nan, r"NaN in column 4 \('tok4'\)"),
    ],
)
def test_bad_ids_name_the_column(data, value, match):
    X, y = data
    frame = pd.DataFrame(
        X.astype(float), columns=[f"tok{i}" for i in range(X.shape[1])]
    )
    frame.iloc[5, 4] = value
    with pytest.raises(RecordingError, match=match):
        Seq2SeqPositionTranslator(**TINY).fit(frame, y)


def test_words_are_refused(data):
    X, y = data
    text = X.astype(object)
    text[0, 0] = "START_"  # the words themselves, not their ids
    with pytest.raises(RecordingError, match="'START_' in column 0, row 0"):
        Seq2SeqPositionTranslator(**TINY).fit(text, y)


# -- decoding ---
def test_a_fitted_network_is_left_in_eval_mode(fitted, data):
    # predict then needs no train(False) / train(True) walk per call
    # (streaming predicts one row at a time).
    X, _ = data
    module = fitted.net_.module_
    assert not any(m.training for m in module.modules())
    fitted.predict(X[:3])
    assert not any(m.training for m in module.modules())


def test_decoding_is_batched_and_chunked_consistently(fitted, data, monkeypatch):
    X, _ = data
    expected = fitted.predict(X)
    monkeypatch.setattr(fitted, "_predict_chunk", 7)
    np.testing.assert_array_equal(fitted.predict(X), expected)
    np.testing.assert_array_equal(fitted.predict(X[5:6]), expected[5:6])


def test_greedy_decoding_feeds_back_its_prediction():
    torch.manual_seed(0)
    net = Seq2SeqNet(n_input_words=12, n_target_words=9, embedding_dim=4, hidden_size=5)
    net.eval()
    tokens = torch.randint(0, 12, (4, 6))
    ids = net.greedy_decode(tokens, n_steps=2, start_id=2, banned=torch.arange(4))
    assert (ids >= 4).all()
    # Step 2 of greedy decoding = teacher forcing with step 1's prediction.
    logits = net(tokens, torch.column_stack([torch.full((4,), 2), ids[:, 0]]))
    banned = logits.index_fill(2, torch.arange(4), float("-inf"))
    torch.testing.assert_close(banned.argmax(dim=2), ids)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_the_inference_encoder_gives_the_fused_lstms_final_state(dtype):
    # greedy_decode's table-and-sigmoid encoder against nn.LSTM itself.
    torch.manual_seed(0)
    net = Seq2SeqNet(30, 12, embedding_dim=6, hidden_size=9).to(dtype).eval()
    with torch.no_grad():
        for p in net.encoder.parameters():
            p.mul_(4.0)  # saturated gates and a large cell state too
    tokens = torch.randint(0, 30, (FAST_ENCODE_ROWS + 3, 40))
    fast = net._encode_final_state(tokens)
    _, fused = net.encoder(net.encoder_input(tokens))
    assert fused[1].abs().max() > 3.0
    for got, want in zip(fast, fused):
        torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5)
        if dtype == torch.float64:
            torch.testing.assert_close(got, want)


def assert_unrolled_matches_fused(net):
    """The step-by-step CPU encoder gives the gradients of the fused modules."""
    tokens = torch.randint(0, 30, (4, 25))
    decoder_input = torch.randint(0, 12, (4, 3))
    target = torch.randint(0, 12, (4, 3))
    grads = []
    for unroll in (True, False):
        net.unroll = unroll
        net.zero_grad()
        torch.manual_seed(1)  # same dropout masks
        SequenceCrossEntropy()(net(tokens, decoder_input), target).backward()
        grads.append([p.grad.clone() for p in net.parameters()])
    for unrolled, fused in zip(*grads):
        torch.testing.assert_close(unrolled, fused)


@pytest.mark.parametrize("dropout", [0.0, 0.3])
def test_unrolled_encoder_matches_the_fused_lstm(dropout):
    torch.manual_seed(0)
    net = Seq2SeqNet(30, 12, embedding_dim=5, hidden_size=7, dropout=dropout).double()
    assert_unrolled_matches_fused(net)


# -- reproducibility, persistence ---
def test_same_seed_same_predictions_other_seed_differs(fitted, data):
    X, y = data
    again = Seq2SeqPositionTranslator(**TINY).fit(X, y)
    np.testing.assert_array_equal(again.predict(X), fitted.predict(X))
    other = Seq2SeqPositionTranslator(**{**TINY, "random_state": 1}).fit(X, y)
    assert not np.array_equal(other.predict(X), fitted.predict(X))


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


def test_verbose_prints_the_epoch_table(data, capsys):
    X, y = data
    Seq2SeqPositionTranslator(**TINY, verbose=1).fit(X, y)
    out = capsys.readouterr().out
    assert "epoch" in out and "train_loss" in out


# -- bad input ---
def test_predict_before_fit():
    with pytest.raises(NotFittedError):
        Seq2SeqPositionTranslator().predict(np.zeros((3, 2), dtype=int))


def test_y_of_the_wrong_shape(data):
    X, y = data
    with pytest.raises(ValueError, match="inconsistent numbers of samples"):
        Seq2SeqPositionTranslator(**TINY).fit(X, y[:-1])
    with pytest.raises(ValueError, match=r"y must be positions.*\(160, 2, 1\)"):
        Seq2SeqPositionTranslator(**TINY).fit(X, y[:, :, None])


@pytest.mark.parametrize(
    "params, match",
    [
        ({"embedding_dim": 0}, "'embedding_dim'"),
        ({"hidden_size": 2.5}, "'hidden_size'"),
        ({"target_clip": 0}, "'target_clip'"),
        ({"optimizer": "lbfgs"}, "'optimizer'"),
        ({"net_params": {"module__hidden_size": 3}}, "use hidden_size="),
        # the variants of §5.2
        ({"cell": "rnn"}, "'cell'"),
        ({"bidirectional": "yes"}, "'bidirectional'"),
        ({"attention": "dot"}, "'attention'"),
        ({"net_params": {"module__attention": "luong"}}, "use attention="),
        ({"front_end_stride": 0}, "'front_end_stride'"),
        ({"front_end_stride": 2.5}, "'front_end_stride'"),
        ({"front_end_stride": "8"}, "'front_end_stride'"),
    ],
)
def test_invalid_parameters_fail_before_training(data, params, match, monkeypatch):
    X, y = data
    started = []
    monkeypatch.setattr(
        "skorch.NeuralNet.partial_fit", lambda net, *a, **k: started.append(1)
    )
    with pytest.raises(InvalidParameterError, match=match):
        Seq2SeqPositionTranslator(**{**TINY, **params}).fit(X, y)
    assert not started


# -- architecture variants of §5.2: GRU cells, bidirectional encoder, attention ---
VARIANTS = [
    {"cell": "gru"},
    {"bidirectional": True},
    {"attention": "luong"},
    {"attention": "bahdanau"},
    {"cell": "gru", "bidirectional": True, "attention": "luong"},
    {"cell": "lstm", "bidirectional": True, "attention": "bahdanau"},
    {"front_end_stride": 3},
    {"front_end_stride": 4, "cell": "gru", "bidirectional": True, "attention": "luong"},
]
SMALL = {"embedding_dim": 4, "hidden_size": 8, "max_epochs": 1, "random_state": 0}


@pytest.mark.parametrize("variant", VARIANTS, ids=str)
def test_variant_fits_predicts_and_is_reproducible(data, variant):
    X, y = data
    model = Seq2SeqPositionTranslator(**SMALL, **variant).fit(X, y)
    pred = model.predict(X[:50])
    assert pred.shape == (50, 2) and np.isfinite(pred).all()
    again = Seq2SeqPositionTranslator(**SMALL, **variant).fit(X, y)
    np.testing.assert_array_equal(again.predict(X[:50]), pred)


@pytest.mark.parametrize("cell", ["lstm", "gru"])
@pytest.mark.parametrize("bidirectional", [False, True])
@pytest.mark.parametrize("attention", [None, "luong", "bahdanau"])
def test_unrolled_encoder_matches_the_fused_variants(cell, bidirectional, attention):
    torch.manual_seed(0)
    net = Seq2SeqNet(
        30, 12, 5, 7, 0.3, cell=cell, bidirectional=bidirectional, attention=attention
    ).double()
    assert_unrolled_matches_fused(net)


@pytest.mark.parametrize("stride", [1, 4, 25])
def test_unrolled_encoder_matches_the_fused_one_behind_a_front_end(stride):
    torch.manual_seed(0)
    net = Seq2SeqNet(30, 12, 5, 7, 0.3, front_end_stride=stride).double()
    assert_unrolled_matches_fused(net)


def test_front_end_turns_blocks_of_tokens_into_encoder_steps():
    torch.manual_seed(0)
    net = Seq2SeqNet(30, 12, embedding_dim=5, hidden_size=7, front_end_stride=4)
    tokens = torch.randint(1, 30, (3, 10))  # 10 tokens: 3 blocks, the last padded
    steps = net.encoder_input(tokens)
    assert steps.shape == (3, 3, 5) and net.encoder_steps(10) == 3
    # A block sees its own tokens only: changing token 9 moves block 3 alone.
    changed = tokens.clone()
    changed[:, 9] = (changed[:, 9] % 29) + 1
    moved = (net.encoder_input(changed) - steps).abs().amax(dim=(0, 2))
    assert moved[:2].max() == 0 and moved[2] > 0
    # Zero padding: the last block equals the conv over [tokens 8, 9, 0-vectors].
    emb = net.source_embedding(tokens[:, 8:])
    w, b = net.front_end.weight, net.front_end.bias
    expected = torch.einsum("bke,fek->bf", emb, w[:, :, :2]) + b
    torch.testing.assert_close(steps[:, 2], expected)


def test_front_end_is_off_by_default_and_refuses_bad_strides():
    assert not hasattr(Seq2SeqNet(10, 6, 4, 5), "front_end")
    with pytest.raises(ValueError, match="front_end_stride must be"):
        Seq2SeqNet(10, 6, front_end_stride=0)


def test_front_end_still_learns():
    X, y = make_data(240, n_tokens=12)
    model = learner(max_epochs=40, lr=1e-2, front_end_stride=4).fit(X, y)
    # x and y are spelled by tokens 0 and 1: both in the first block.
    assert np.abs(model.predict(X) - y).mean() < 0.05


# -- the joint pose model: one scale per target column ---
def test_per_column_scales_decode_x_y_and_yaw_in_one_network():
    X, y = make_data(240, n_tokens=6)
    yaw = (X[:, 2] - 10) * 15.0  # degrees, -90 ... 75
    model = learner(max_epochs=40, lr=1e-2, target_scale=(100, 100, 1)).fit(
        X, np.column_stack([y, yaw])
    )
    assert model.n_outputs_ == 3
    # Centimetre and whole-degree words share one vocabulary.
    assert {-90, 75} <= set(model.target_tokenizer_.words_[N_SPECIAL:])
    pred = model.predict(X)
    assert np.abs(pred[:, :2] - y).mean() < 0.05
    assert np.mean(pred[:, 2] == yaw) > 0.75  # whole-degree words, decoded exactly


def test_per_column_clip_counts_per_column(data):
    X, y = data
    with pytest.warns(DataWarning, match=r"by column \[0, \d+\]") as record:
        Seq2SeqPositionTranslator(
            **TINY, target_scale=(100, 100), target_clip=(1000, 10)
        ).fit(X, y)
    assert "[10.0, 0.1]" in str(record[0].message)


@pytest.mark.parametrize(
    "params, match",
    [
        ({"target_scale": (100, 100, 1)}, "target_scale has 3 value"),
        ({"target_scale": (100, -1)}, "target_scale must hold positive numbers"),
        ({"target_clip": (999, 2.5)}, "target_clip must hold positive ints"),
        ({"target_clip": (999, 0)}, "target_clip must hold positive ints"),
    ],
)
def test_bad_per_column_scales_name_the_parameter(data, params, match):
    X, y = data
    with pytest.raises(ValueError, match=match):
        Seq2SeqPositionTranslator(**TINY, **params).fit(X, y)


def test_gru_carries_one_state_and_bridge_maps_both_directions():
    net = Seq2SeqNet(10, 6, 4, 5, cell="gru", bidirectional=True).eval()
    state = net.encode(torch.randint(0, 10, (3, 7)))
    assert isinstance(state, torch.Tensor) and state.shape == (1, 3, 5)
    net = Seq2SeqNet(10, 6, 4, 5, bidirectional=True, attention="luong").eval()
    (h, c), (values, keys) = net.encode(torch.randint(0, 10, (3, 7)))
    assert h.shape == c.shape == (1, 3, 5)
    assert values.shape == (3, 7, 10) and keys.shape == (3, 7, 5)


def test_default_network_has_no_variant_layers():
    names = {
        name.split(".")[0] for name, _ in Seq2SeqNet(10, 6, 4, 5).named_parameters()
    }
    assert names == {
        "source_embedding",
        "target_embedding",
        "encoder",
        "decoder",
        "head",
    }


@pytest.mark.parametrize("attention", ["luong", "bahdanau"])
def test_attention_still_learns(attention):
    X, y = make_data(n=120, n_tokens=6)
    model = Seq2SeqPositionTranslator(
        embedding_dim=4,
        hidden_size=8,
        max_epochs=6,
        lr=1e-2,
        random_state=0,
        attention=attention,
    ).fit(X, y)
    loss = np.array(model.history_[:, "train_loss"])
    # Falls every epoch (by ~10% over 6 epochs, as fast as without attention).
    assert (np.diff(loss) < 0).all() and loss[-1] < 0.95 * loss[0]


def test_module_refuses_unknown_variants():
    with pytest.raises(ValueError, match="cell must be one of"):
        Seq2SeqNet(10, 6, cell="rnn")
    with pytest.raises(ValueError, match="attention must be one of"):
        Seq2SeqNet(10, 6, attention="dot")


def test_variant_round_trips_through_save_model(data, tmp_path):
    from seq2seq_pose.persistence import load_model, save_model

    X, y = data
    variant = {"cell": "gru", "bidirectional": True, "attention": "bahdanau"}
    model = Seq2SeqPositionTranslator(**SMALL, **variant).fit(X, y)
    save_model(model, tmp_path / "model.skops")
    loaded = load_model(tmp_path / "model.skops")
    assert loaded.net_.module_.attention == "bahdanau"
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
