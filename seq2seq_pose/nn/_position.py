"""Seq2SeqPositionTranslator: x, y "translated" from token sentences (thesis §3.3.2)."""

from __future__ import annotations

import warnings
from numbers import Integral, Real

import numpy as np
import torch
from sklearn.base import _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from .._warnings import external_stacklevel
from ..exceptions import DataWarning, RecordingError
from ..preprocessing import END_ID, N_SPECIAL, START_ID, CmTokenizer
from ..preprocessing._tokenizer import UNK_ID
from ._checks import check_finite, name_non_numeric
from ._modules import ATTENTIONS, CELLS, Seq2SeqNet, SequenceCrossEntropy
from ._net import NeuralRegressor, RowDataset, as_tensor

MAX_TOKEN_ID = 2**31


class Seq2SeqPositionTranslator(NeuralRegressor):
    """LSTM encoder-decoder from token ids to positions (thesis Fig. 3.5, §3.3.2).

    Each row of ``X`` is a *sentence*: the integer token ids of one time step
    (in the pipelines, the thesis input vector through
    :class:`~seq2seq_pose.CmTokenizer`). The embedded sentence runs through
    an LSTM encoder; its final ``(h, c)`` initialize an LSTM decoder that
    reads the embedded target ``[START_, x, y]`` (teacher forcing) and, through
    a dense layer and a softmax over the target vocabulary, predicts
    ``[x, y, _END]``; the loss is the cross-entropy. ``predict`` decodes
    greedily with the trained weights (§3.3.2.B): the decoder starts from
    ``START_`` and is fed its own previous prediction. Training is a
    :class:`skorch.NeuralNet` built in ``fit`` (``net_``).

    The target vocabulary is built in ``fit`` from the training positions in
    centimetres (an internal ``CmTokenizer(scale=target_scale,
    clip=target_clip)``, ``target_tokenizer_``); the thesis got 371 words.

    Parameters
    ----------
    embedding_dim : int, default=64
        Width of the input and target embeddings (not stated in the thesis).
    hidden_size : int, default=100
        Width of the encoder and decoder LSTMs (thesis: 100).
    max_epochs : int, default=20
        Training epochs. The thesis does not state them (it reports 2.5 h of
        training). 20 keeps both pipelines of the demo within minutes on a
        small CPU (``docs/method.md`` has the timings); on the simulated
        runs the test error after the filters falls steadily up to 20 epochs
        and the loss is still falling: more epochs help
        where time allows (``benchmarks/bench_estimators.py --curve``).
    lr : float, default=1e-3
        Learning rate (the Keras default of Adam; the thesis names neither).
    batch_size : int, default=64
        Sentences per training batch.
    optimizer : {"adam", "adamw", "sgd", "rmsprop"} or torch optimizer class, \
default="adam"
        Optimizer; further arguments through ``net_params``.
    device : str or torch.device, default="cpu"
        Where to train and predict (``"cuda"``). A model pickled on a GPU
        loads and predicts on a CPU-only machine, with a skorch
        ``DeviceWarning``.
    random_state : int, RandomState instance or None, default=None
        Seeds weight initialization, dropout and shuffling (a forked torch
        RNG: the global torch RNG state is left as it was). The same int gives
        identical predictions on CPU.
    verbose : int, default=0
        0: silent. >0: skorch prints the epoch table and shows a progress bar.
    callbacks : list of skorch callbacks or None, default=None
        Extra skorch callbacks (e.g. ``EarlyStopping``, ``Checkpoint``), copied
        in each ``fit``; ``EarlyStopping`` needs ``validation_fraction``.
    target_scale : float or array-like of float of shape (n_outputs,), default=100
        Target words are ``round(y * target_scale)``: centimetres for metres.
        One scale per target column decodes mixed units in one network, e.g.
        ``(100, 100, 1)`` for x, y in centimetres and yaw in whole degrees
        (the joint pose model, :func:`~seq2seq_pose.pipelines.make_pose_pipeline`).
    target_clip : int, array-like of int of shape (n_outputs,) or None, default=999
        Largest absolute target word: ±9.99 m with the defaults (the thesis).
        Clipped training targets are counted in a
        :class:`~seq2seq_pose.DataWarning`; a 30 m building needs
        ``target_clip=3000``. None: no clipping (the vocabulary is the
        training words, so every decoded word is still a real value).
    validation_fraction : float in (0, 1) or None, default=None
        Hold out the *last* fraction of the rows (contiguous: neighbouring
        time steps are nearly identical sentences) as skorch's validation
        set (``valid_loss``). None: train on all rows.
    net_params : dict or None, default=None
        Further :class:`skorch.NeuralNet` arguments, e.g.
        ``{"module__dropout": 0.1, "criterion__label_smoothing": 0.1}``.
        Keys set by the parameters above are refused.
    cell : {"lstm", "gru"}, default="lstm"
        Recurrent cell of the encoder and decoder (thesis: LSTM). The thesis
        names GRU cells as future work (§5.2); a GRU carries one state ``h``.
    bidirectional : bool, default=False
        Bidirectional encoder (§5.2). Its final forward and backward states
        are concatenated and mapped to ``hidden_size`` by a linear bridge
        (one for ``h``, one for ``c`` with LSTM cells) to initialize the
        decoder; a sum would force both directions into one space.
    attention : {"luong", "bahdanau"} or None, default=None
        Attention of the decoder over all encoder outputs (§5.2; thesis:
        none). ``"luong"``: a "general" score between the decoder output and
        the projected encoder outputs after each decoder step, then
        ``tanh(W [context, output])`` feeds the dense layer. ``"bahdanau"``:
        an additive score from the previous decoder state before each step;
        the context is concatenated to the decoder input.
    front_end_stride : int or None, default=None
        A learned front end: a strided ``Conv1d`` over the embedded sentence
        turns each block of ``front_end_stride`` neighbouring tokens into one
        encoder step (196 thesis tokens -> 25 steps at 8), which cuts the
        encoder's sequential work, and so training and decoding time, by
        about that factor. None: the thesis encoder, one step per token.
    embedding_init : {"random", "numeric"}, default="random"
        Initial weights of the embeddings and of the dense layer, which the
        thesis does not state. ``"random"``: torch's defaults (normal
        embeddings, uniform dense layer). ``"numeric"``: the rows of the
        numeric words get sinusoidal codes of the word's rank (the ids of a
        :class:`~seq2seq_pose.CmTokenizer` are sorted by value, so
        neighbouring ids are neighbouring centimetres), at 32 (input and
        target embeddings) or 50 (dense layer) wavelengths from 3 to 2000
        ranks; the dense layer's rows are scaled by 0.1. Neighbouring words
        then start with similar codes and the dense layer scores a decoder
        state highest at the word whose code it resembles, so the network
        starts out knowing that the words are ordered numbers; with few
        epochs this is what lets it follow the target instead of predicting
        one frequent word (``seq2seq-pose demo --fast``; see the method page).
        The architecture and loss are the thesis's either way.

    Attributes
    ----------
    net_ : skorch.NeuralNet
        The trained net; ``net_.module_`` is the :class:`Seq2SeqNet`.
    history_ : skorch.History
        Loss per epoch (and batch), ``net_.history``.
    target_tokenizer_ : CmTokenizer
        The target vocabulary (``words_``, ``vocabulary_``).
    n_target_words_ : int
        Target vocabulary size, the 4 reserved tokens included.
    n_input_words_ : int
        Input vocabulary size: the largest input id seen in ``fit`` + 1 (at
        least 4). Larger ids at ``predict`` are read as ``UNK_ID``.
    n_outputs_ : int
        Target columns (tokens decoded per row): 2 for x, y; 3 for x, y, yaw.
    n_features_in_ : int
        Tokens per input sentence.
    feature_names_in_ : ndarray of str
        Column names of ``X`` seen in ``fit``, when it had them.

    Notes
    -----
    ``X`` must hold non-negative integer ids below ``2**31`` (an integer
    array, or floats with integral values); anything else is refused with an
    error naming the column, as are NaN, inf and text. At the x and y decoding steps the
    reserved tokens (``<PAD>``, ``<UNK>``, ``START_``, ``_END``) are excluded
    from the argmax, so every prediction is a real position; decoding is
    batched over rows (a loop over the 2 decoder steps only), in chunks of
    256 rows (faster than larger chunks on CPU: the encoder outputs stay in
    cache). From 16 rows on, the thesis encoder runs as a loop that looks the
    input side of each step up in a per-word table (``Seq2SeqNet``'s
    ``_encode_final_state``: two fifths less arithmetic than ``nn.LSTM``,
    the same state up to float rounding).

    On CPU the encoder is trained step by step (``Seq2SeqNet(unroll="auto")``):
    over ~200 steps the gradient decays into float32 subnormals, on which
    the fused ``nn.LSTM`` backward runs ~10x slower; the unrolled encoder
    flushes gradients below 1e-30 to zero (no effect on the updates). The
    unrolled encoder covers GRU cells, both directions and the outputs
    attention needs; it computes what ``nn.LSTM`` / ``nn.GRU`` compute.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = rng.integers(4, 30, size=(40, 6))
    >>> y = np.column_stack([X[:, 0] / 10, X[:, 1] / 20])
    >>> model = Seq2SeqPositionTranslator(embedding_dim=8, hidden_size=8,
    ...                                   max_epochs=2, random_state=0)
    >>> model.fit(X, y).predict(X[:3]).shape
    (3, 2)
    """

    _parameter_constraints: dict = {
        **NeuralRegressor._parameter_constraints,
        "embedding_dim": [Interval(Integral, 1, None, closed="left")],
        "hidden_size": [Interval(Integral, 1, None, closed="left")],
        "target_scale": [Interval(Real, 0, None, closed="neither"), "array-like"],
        "target_clip": [Interval(Integral, 1, None, closed="left"), "array-like", None],
        "cell": [StrOptions(set(CELLS))],
        "bidirectional": ["boolean"],
        "attention": [StrOptions(set(ATTENTIONS)), None],
        "front_end_stride": [Interval(Integral, 1, None, closed="left"), None],
        "embedding_init": [StrOptions({"random", "numeric"})],
    }
    # Measured on 2 cores (benchmarks/bench_estimators.py, thesis encoder):
    # 3735 rows/s at 256 rows, 4946 at 1024, 5575 at 2048, 5647 at 4096.
    _predict_chunk = 2048

    def __init__(
        self,
        embedding_dim=64,
        hidden_size=100,
        max_epochs=20,
        lr=1e-3,
        batch_size=64,
        optimizer="adam",
        device="cpu",
        random_state=None,
        verbose=0,
        callbacks=None,
        target_scale=100,
        target_clip=999,
        validation_fraction=None,
        net_params=None,
        cell="lstm",
        bidirectional=False,
        attention=None,
        front_end_stride=None,
        embedding_init="random",
    ):
        self.embedding_dim = embedding_dim
        self.hidden_size = hidden_size
        self.max_epochs = max_epochs
        self.lr = lr
        self.batch_size = batch_size
        self.optimizer = optimizer
        self.device = device
        self.random_state = random_state
        self.verbose = verbose
        self.callbacks = callbacks
        self.target_scale = target_scale
        self.target_clip = target_clip
        self.validation_fraction = validation_fraction
        self.net_params = net_params
        self.cell = cell
        self.bidirectional = bidirectional
        self.attention = attention
        self.front_end_stride = front_end_stride
        self.embedding_init = embedding_init

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Train the encoder-decoder with teacher forcing.

        Parameters
        ----------
        X : array-like of int of shape (n_samples, n_tokens)
            Non-negative token ids, one sentence per row.
        y : array-like of shape (n_samples, n_outputs) or (n_samples,)
            Positions in metres (x, y), tokenized internally.

        Returns
        -------
        self : Seq2SeqPositionTranslator
        """
        y_shape = None if y is None else np.asarray(y).shape
        if y_shape is not None and not 1 <= len(y_shape) <= 2:
            raise ValueError(
                f"{type(self).__name__}: y must be positions of shape (n_samples, "
                f"n_outputs) or (n_samples,), got shape {y_shape}"
            )
        with name_non_numeric(type(self).__name__, X=X, y=y):
            X, y = validate_data(
                self,
                X,
                y,
                dtype="numeric",
                ensure_all_finite=False,
                multi_output=True,
                y_numeric=True,
            )
        tokens = self._check_tokens(X)
        self.n_input_words_ = max(int(tokens.max()) + 1, N_SPECIAL)
        y2d = np.asarray(y, dtype=np.float64).reshape(len(y), -1)
        self._single_output = np.ndim(y) == 1
        self.n_outputs_ = y2d.shape[1]
        target_ids = self._fit_target_tokenizer(y2d)
        n = len(tokens)
        start = np.full((n, 1), START_ID, dtype=np.int64)
        end = np.full((n, 1), END_ID, dtype=np.int64)
        dataset = RowDataset(
            {
                "tokens": as_tensor(tokens, torch.long),
                "decoder_input": torch.from_numpy(np.hstack([start, target_ids])),
            },
            torch.from_numpy(np.hstack([target_ids, end])),
        )
        module_kwargs = {
            "n_input_words": self.n_input_words_,
            "n_target_words": self.n_target_words_,
            "embedding_dim": self.embedding_dim,
            "hidden_size": self.hidden_size,
            "cell": self.cell,
            "bidirectional": bool(self.bidirectional),
            "attention": self.attention,
            "front_end_stride": self.front_end_stride,
        }
        self._fit_net(dataset, Seq2SeqNet, module_kwargs, SequenceCrossEntropy)
        return self

    def _initialize_module(self, module) -> None:
        """``embedding_init="numeric"``: sinusoidal codes of the word ranks."""
        if self.embedding_init != "numeric":
            return
        with torch.no_grad():
            for weight, scale in (
                (module.source_embedding.weight, 1.0),
                (module.target_embedding.weight, 1.0),
                (module.head.weight, 0.1),
            ):
                n_words = weight.shape[0] - N_SPECIAL
                codes = rank_codes(n_words, weight.shape[1]) * scale
                weight[N_SPECIAL:] = codes.to(weight)

    def predict(self, X):
        """Positions in metres, greedily decoded for every row of ``X``.

        Parameters
        ----------
        X : array-like of int of shape (n_samples, n_tokens)
            Non-negative token ids; ids the input vocabulary of ``fit`` does
            not cover are read as ``UNK_ID``.

        Returns
        -------
        y_pred : ndarray of float64 of shape (n_samples, n_outputs_)
            (``(n_samples,)`` if ``y`` was 1D in ``fit``.)
        """
        check_is_fitted(self)
        with name_non_numeric(type(self).__name__, X=X):
            X = validate_data(
                self, X, reset=False, dtype="numeric", ensure_all_finite=False
            )
        tokens = as_tensor(self._check_tokens(X), torch.long)
        # A new tensor: never write into the caller's array.
        tokens = tokens.masked_fill(tokens >= self.n_input_words_, UNK_ID)
        banned = torch.arange(N_SPECIAL)
        ids = self._predict_rows(
            lambda chunk: self.net_.module_.greedy_decode(
                self._to_device(tokens[chunk]),
                n_steps=self.n_outputs_,
                start_id=START_ID,
                banned=banned,
            ),
            len(tokens),
        )
        positions = self.target_tokenizer_.inverse_transform(ids)
        return positions[:, 0] if self._single_output else positions

    # -- input and target checks --------------------------------------------
    def _check_tokens(self, X: np.ndarray) -> np.ndarray:
        """``X`` as int64 token ids, or an error naming the first bad column."""
        name = type(self).__name__
        names = getattr(self, "feature_names_in_", None)
        if X.dtype.kind not in "biuf":
            raise RecordingError(
                f"{name} takes integer token ids (e.g. from CmTokenizer); X has "
                f"dtype {X.dtype}"
            )
        if X.dtype.kind == "f":
            check_finite(X, names, name)
            _refuse(X != np.rint(X), "Non-integer", X, names, name)
        _refuse(X < 0, "Negative", X, names, name)
        # Beyond any vocabulary (an embedding row each), and float ids beyond
        # int64 would wrap to negative ids in the cast below.
        _refuse(X >= MAX_TOKEN_ID, "Too large (>= 2**31)", X, names, name)
        return np.ascontiguousarray(X, dtype=np.int64)

    def _per_column(self, name: str, n_outputs: int):
        """``target_scale`` / ``target_clip`` as the target tokenizer takes it:
        a scalar, or a dict naming the columns ``x0, x1, ...``."""
        value = getattr(self, name)
        if value is None or np.ndim(value) == 0:
            return value
        values = np.asarray(value).ravel()
        if len(values) != n_outputs:
            raise ValueError(
                f"{type(self).__name__}: {name} has {len(values)} value(s) but y "
                f"has {n_outputs} column(s); give one per target column or a scalar"
            )
        kind = Real if name == "target_scale" else Integral
        for v in values:
            bad = not isinstance(v.item(), kind) or isinstance(v.item(), bool)
            if bad or not np.isfinite(v) or v <= 0 or (kind is Integral and v < 1):
                raise ValueError(
                    f"{type(self).__name__}: {name} must hold positive "
                    f"{'numbers' if kind is Real else 'ints'}, got {value!r}"
                )
        return {f"x{i}": v.item() for i, v in enumerate(values)}

    def _fit_target_tokenizer(self, y: np.ndarray) -> np.ndarray:
        """Fit ``target_tokenizer_`` on ``y`` and return the target ids."""
        n_outputs = y.shape[1]
        tokenizer = CmTokenizer(
            scale=self._per_column("target_scale", n_outputs),
            clip=self._per_column("target_clip", n_outputs),
        )
        with warnings.catch_warnings():
            # Reported below in the estimator's own terms.
            warnings.simplefilter("ignore", DataWarning)
            ids = tokenizer.fit_transform(y)
        n_clipped = int(tokenizer.n_clipped_.sum())
        if n_clipped:
            limit = np.asarray(self.target_clip) / np.asarray(self.target_scale)
            warnings.warn(
                f"{type(self).__name__}: {n_clipped} of {y.size} target value(s) "
                f"lie beyond ±{np.round(limit, 6).tolist()} (target_clip="
                f"{self.target_clip} / target_scale={self.target_scale}) and were "
                "clipped, by column "
                f"{tokenizer.n_clipped_.tolist()}; raise target_clip (e.g. 3000 "
                "for ±30 m)",
                DataWarning,
                stacklevel=external_stacklevel(),
            )
        self.target_tokenizer_ = tokenizer
        self.n_target_words_ = len(tokenizer.words_)
        return ids

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        # Token ids: the common checks then feed rounded non-negative ints.
        tags.input_tags.categorical = True
        tags.input_tags.positive_only = True
        tags.target_tags.multi_output = True
        return tags


def rank_codes(n_words: int, width: int) -> torch.Tensor:
    """Sinusoidal codes ``(n_words, width)`` of the ranks ``0 .. n_words - 1``.

    ``width // 2`` angular frequencies, log-spaced between one turn per
    ~12 600 ranks and one per ~19 ranks (wavelengths 2000 to 3 ranks, in
    radians per rank ``1/2000 .. 1/3``); the sines, then the cosines (a
    last zero column for an odd width). Codes of neighbouring ranks are
    close, and the dot product of two codes peaks where the ranks agree.

    Examples
    --------
    >>> codes = rank_codes(5, 4)
    >>> codes.shape
    torch.Size([5, 4])
    >>> bool((codes[0] @ codes.T).argmax() == 0)
    True
    """
    half = width // 2
    omega = torch.logspace(np.log10(1 / 2000), np.log10(1 / 3), max(half, 1))[:half]
    ranks = torch.arange(n_words, dtype=torch.float64)[:, None]
    codes = [torch.sin(ranks * omega), torch.cos(ranks * omega)]
    if width % 2:
        codes.append(torch.zeros(n_words, 1, dtype=torch.float64))
    return torch.cat(codes, dim=1).float()


def _refuse(bad: np.ndarray, what: str, X: np.ndarray, names, owner: str) -> None:
    """Raise a :class:`RecordingError` naming the first column where ``bad``."""
    if not bad.any():
        return
    col = int(np.flatnonzero(bad.any(axis=0))[0])
    row = int(np.flatnonzero(bad[:, col])[0])
    label = f" ({names[col]!r})" if names is not None else ""
    raise RecordingError(
        f"{what} values in data passed to {owner}, which takes non-negative "
        f"integer token ids (e.g. from CmTokenizer): {int(bad.sum())} of them, "
        f"first {X[row, col].item()!r} in column {col}{label}, row {row}"
    )
