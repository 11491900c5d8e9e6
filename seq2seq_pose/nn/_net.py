"""What the two neural estimators share: the skorch net, seeding, devices, data.

:class:`~seq2seq_pose.LSTMOrientationRegressor` and
:class:`~seq2seq_pose.Seq2SeqPositionTranslator` are plain scikit-learn
estimators with explicit parameters. In ``fit`` they build a
:class:`skorch.NeuralNet` (the fitted attribute ``net_``) that owns the training
loop, callbacks, device and history. :class:`NeuralRegressor` holds that
composition once; the subclasses only say which module, criterion and tensors.

Seeding: ``random_state`` draws one seed (scikit-learn semantics: an int is
reproducible, ``None`` draws from numpy's global RNG). Training runs inside
:func:`torch.random.fork_rng` seeded with it, so weight initialization and
dropout are reproducible and the caller's global torch RNG state is restored
afterwards; shuffling uses its own :class:`torch.Generator`. No global torch
setting (threads, flush-denormal, backends) is changed.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from numbers import Integral, Real

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils._param_validation import Interval, InvalidParameterError, StrOptions
from skorch import NeuralNet
from skorch.callbacks import ProgressBar
from skorch.dataset import ValidSplit
from skorch.exceptions import DeviceWarning
from skorch.history import History

from .._warnings import external_stacklevel
from ..exceptions import ParameterError, Seq2SeqPoseError
from ..recording import group_codes
from ._checks import (
    SKORCH_CALLBACKS,
    check_callbacks,
    draw_seed,
    refuse_bools,
    resolve_device,
    seeded_torch,
)

OPTIMIZERS = {
    "adam": torch.optim.Adam,
    "adamw": torch.optim.AdamW,
    "sgd": torch.optim.SGD,
    "rmsprop": torch.optim.RMSprop,
}


# Set by seq2seq_pose.persistence.save_model: while True, NeuralRegressor's
# state holds the network as plain data (numpy weights, module class and
# keyword arguments) instead of the skorch net, so skops can write it without
# pickle. Off by default: joblib/pickle keep the whole net, as before.
PLAIN_STATE: ContextVar[bool] = ContextVar("seq2seq_pose_plain_state", default=False)
NET_STATE_KEY = "_net_state"


# --------------------------------------------------------------------------
# Pure helpers
# --------------------------------------------------------------------------


# Names of skorch's default callbacks, which a user's may not take.


def window_index(
    n_rows: int, window: int, groups: np.ndarray | None = None
) -> np.ndarray:
    """Row indices of each row's moving window, shape ``(n_rows, window)``.

    Row ``i``'s window is rows ``i-window+1 .. i`` (oldest first) of its own
    group; the rows before a group's first row are edge-padded with that
    first row. Rows of a group need not be contiguous, only in time order.

    Examples
    --------
    >>> window_index(4, 3)
    array([[0, 0, 0],
           [0, 0, 1],
           [0, 1, 2],
           [1, 2, 3]])
    >>> window_index(4, 2, groups=np.array(["a", "a", "b", "b"]))
    array([[0, 0],
           [0, 1],
           [2, 2],
           [2, 3]])
    """
    # Only which rows share a group matters here, not the codes' order.
    codes = group_codes(groups, n_rows)
    if codes is None:
        codes = np.zeros(n_rows, dtype=np.intp)
    order = np.argsort(codes, kind="stable")
    sorted_codes = codes[order]
    positions = np.arange(n_rows)
    starts = np.r_[0, np.flatnonzero(np.diff(sorted_codes)) + 1]
    first = starts[np.searchsorted(starts, positions, side="right") - 1]
    lags = np.arange(window - 1, -1, -1)
    source = np.maximum(positions[:, None] - lags, first[:, None])
    index = np.empty((n_rows, window), dtype=np.int64)
    index[order] = order[source]
    return index


def as_tensor(array: np.ndarray, dtype: torch.dtype) -> torch.Tensor:
    """A CPU tensor owning a writable copy only when needed (read-only input)."""
    array = np.ascontiguousarray(array)
    if not array.flags.writeable:
        array = array.copy()
    return torch.from_numpy(array).to(dtype)


# --------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------
class RowDataset(torch.utils.data.Dataset):
    """Rows of ``X`` and ``y`` that a DataLoader fetches a whole batch at a time.

    ``X`` is a tensor or a dict of tensors (passed to the module as keyword
    arguments). With ``index`` of shape ``(n, window)``, item ``i`` is the
    stack of rows ``index[i]``: moving windows are gathered per batch, never
    materialized (a 72 000-row recording is not copied ``window`` times).
    ``__getitems__`` returns the collated batch; use it with
    :func:`collate_batch`.
    """

    def __init__(self, X, y=None, index=None):
        self.X = X
        self.y = y
        self.index = index

    def __len__(self):
        if self.index is not None:
            return len(self.index)
        first = next(iter(self.X.values())) if isinstance(self.X, dict) else self.X
        return len(first)

    def __getitems__(self, indices):
        rows = torch.as_tensor(indices, dtype=torch.long)
        source = rows if self.index is None else self.index[rows]
        if isinstance(self.X, dict):
            Xb = {key: value[source] for key, value in self.X.items()}
        else:
            Xb = self.X[source]
        return Xb, (None if self.y is None else self.y[rows])

    def __getitem__(self, i):
        Xb, yb = self.__getitems__([i])
        if isinstance(Xb, dict):
            Xb = {key: value[0] for key, value in Xb.items()}
        else:
            Xb = Xb[0]
        return Xb, (None if yb is None else yb[0])


def _stopped_early(exc: KeyboardInterrupt) -> bool:
    """Whether ``exc`` is skorch's ``EarlyStopping`` ending training (it
    raises ``KeyboardInterrupt`` for that) rather than a real interrupt."""
    from skorch.callbacks import EarlyStopping

    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return tb is not None and tb.tb_frame.f_code is EarlyStopping.on_epoch_end.__code__


def train_net(net: NeuralNet, dataset) -> None:
    """``net.partial_fit(dataset)``, except that an interrupt propagates.

    skorch's ``partial_fit`` catches every ``KeyboardInterrupt`` and returns
    the net as if training had finished: Ctrl-C (or a callback raising
    ``KeyboardInterrupt``) in the first of 100 epochs gave a "fitted" model
    of one epoch. Only ``EarlyStopping``'s own stop still ends training
    quietly; any other interrupt is re-raised after skorch's handler.
    """
    interrupts = []
    loop = net.fit_loop

    def fit_loop(*args, **kwargs):
        try:
            return loop(*args, **kwargs)
        except KeyboardInterrupt as exc:
            if not _stopped_early(exc):
                interrupts.append(exc)
            raise

    net.fit_loop = fit_loop
    try:
        net.partial_fit(dataset, None)
    finally:
        del net.fit_loop
    if interrupts:
        raise interrupts[0]


def forget_fit(estimator) -> None:
    """Remove the fitted attributes (``name_``) of ``estimator``, so that
    ``check_is_fitted`` says it is not fitted."""
    fitted = [k for k in vars(estimator) if k.endswith("_") and not k.startswith("_")]
    for name in fitted:
        delattr(estimator, name)


def _plain_net_state(net: NeuralNet) -> dict:
    """A fitted skorch net as plain data, what ``_rebuild_net`` needs.

    The optimizer state is not kept: a loaded model predicts, and refitting
    starts a fresh optimizer as ``fit`` always does.
    """
    prefix = "module__"
    params = net.get_params(deep=False)
    return {
        "module": type(net.module_),
        "module_kwargs": {
            k.removeprefix(prefix): v for k, v in params.items() if k.startswith(prefix)
        },
        "criterion": net.criterion,
        "device": str(net.device),
        "n_rows": _split_rows(net.train_split),
        "weights": {
            k: v.detach().cpu().numpy() for k, v in net.module_.state_dict().items()
        },
        "history": _plain(list(net.history)),
    }


def _split_rows(train_split) -> int:
    """Rows the net was fitted on, read back from its ``train_split``."""
    if train_split is None:
        return 2  # no validation split: the count is not needed to rebuild
    train, valid = train_split.cv[0]
    return len(train) + len(valid)


def _plain(value):
    """Nested dicts/lists of Python scalars (skorch's history holds numpy ones)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def collate_batch(batch):
    """The batch :meth:`RowDataset.__getitems__` already collated."""
    return batch


# --------------------------------------------------------------------------
# The shared estimator scaffolding
# --------------------------------------------------------------------------
class NeuralRegressor(RegressorMixin, BaseEstimator):
    """Base of the neural estimators: parameters and the skorch composition.

    Subclasses define ``__init__`` (explicit parameters), ``fit`` and
    ``predict``; they call :meth:`_fit_net` and :meth:`_predict_rows`.
    """

    _parameter_constraints: dict = {
        "max_epochs": [Interval(Integral, 1, None, closed="left")],
        "lr": [Interval(Real, 0, None, closed="neither")],
        "batch_size": [Interval(Integral, 1, None, closed="left")],
        "optimizer": [StrOptions(set(OPTIMIZERS)), type],
        "device": [str, torch.device],
        "random_state": ["random_state"],
        "verbose": ["verbose"],
        "callbacks": [list, tuple, None],
        "validation_fraction": [Interval(Real, 0, 1, closed="neither"), None],
        "net_params": [dict, None],
    }

    # Rows per forward pass in predict (bounded memory, vectorized tensors).
    _predict_chunk = 4096

    # skorch arguments set from explicit parameters: net_params may not set them.
    _owned_net_keys = frozenset(
        {
            "module",
            "optimizer",
            "lr",
            "max_epochs",
            "batch_size",
            "device",
            "callbacks",
            "train_split",
            "verbose",
            "iterator_train__collate_fn",
            "iterator_valid__collate_fn",
        }
    )

    def _check_net_params(self, module_params: Sequence[str]) -> dict:
        """``net_params`` as a dict; an error for keys owned by explicit parameters."""
        net_params = dict(self.net_params or {})
        owned = self._owned_net_keys | {f"module__{p}" for p in module_params}
        clash = sorted(owned.intersection(net_params))
        if clash:
            params = self.get_params(deep=False)

            def hint(key):
                name = key.removeprefix("module__")
                if name in params:
                    return f"{key!r} (use {name}=...)"
                if key == "train_split":
                    return f"{key!r} (use validation_fraction=...)"
                return f"{key!r} (fixed by the estimator)"

            raise InvalidParameterError(
                f"The 'net_params' parameter of {type(self).__name__} may not set "
                f"{', '.join(map(hint, clash))}"
            )
        return net_params

    def _make_net(self, module, module_kwargs: dict, criterion, n_rows: int, seed: int):
        """The skorch net for this fit, not yet initialized."""
        net_params = self._check_net_params(module_kwargs)
        device = resolve_device(self.device, type(self).__name__)
        owner = type(self).__name__
        refuse_bools(self, "max_epochs", "batch_size")
        reserved = (*SKORCH_CALLBACKS, *(["progress_bar"] if self.verbose else []))
        callbacks = copy.deepcopy(check_callbacks(self.callbacks, owner, reserved))
        if self.verbose:
            callbacks.append(("progress_bar", ProgressBar()))
        optimizer = OPTIMIZERS.get(self.optimizer, self.optimizer)
        if not issubclass(optimizer, torch.optim.Optimizer):
            raise InvalidParameterError(
                f"The 'optimizer' parameter of {owner} must be one of "
                f"{sorted(OPTIMIZERS)} or a torch.optim.Optimizer subclass. "
                f"Got {self.optimizer!r} instead."
            )
        kwargs = {
            "module": module,
            "criterion": criterion,
            "optimizer": optimizer,
            "lr": self.lr,
            "max_epochs": self.max_epochs,
            "batch_size": self.batch_size,
            "device": str(device),
            "callbacks": callbacks,
            "train_split": self._train_split(n_rows),
            "verbose": int(self.verbose),
            "iterator_train__shuffle": True,
            "iterator_train__generator": torch.Generator().manual_seed(seed),
            "iterator_train__collate_fn": collate_batch,
            "iterator_valid__collate_fn": collate_batch,
            "iterator_valid__batch_size": self._predict_chunk,
            **{f"module__{key}": value for key, value in module_kwargs.items()},
            **net_params,
        }
        return NeuralNet(**kwargs)

    def _train_split(self, n_rows: int):
        """None, or skorch's ValidSplit holding out the *last* rows.

        A random split would put windows of neighbouring time steps on both
        sides; the contiguous tail is an honest validation set for time series.
        """
        if self.validation_fraction is None:
            return None
        n_valid = round(self.validation_fraction * n_rows)
        if not 0 < n_valid < n_rows:
            raise InvalidParameterError(
                f"The 'validation_fraction' parameter of {type(self).__name__} "
                f"({self.validation_fraction}) must leave at least one training "
                f"and one validation row out of {n_rows}"
            )
        cut = n_rows - n_valid
        return ValidSplit(cv=[(np.arange(cut), np.arange(cut, n_rows))])

    def _fit_net(self, dataset, module, module_kwargs: dict, criterion) -> None:
        """Build, seed and train ``net_`` on ``dataset`` (a :class:`RowDataset`)."""
        seed = draw_seed(self.random_state)
        with self._blame_net_params():
            net = self._make_net(module, module_kwargs, criterion, len(dataset), seed)
        with seeded_torch(seed, torch.device(net.device)):
            with self._blame_net_params(), self._blame_size(module_kwargs):
                net.initialize()
            self._initialize_module(net.module_)
            # net_params can reach the data loaders, criterion and module,
            # which only fail once training starts.
            with self._blame_net_params(RuntimeError), self._blame_training():
                try:
                    train_net(net, dataset)
                except KeyboardInterrupt:
                    forget_fit(self)  # no half-trained estimator passes as fitted
                    raise
        self._check_trained(net)
        # A fitted network predicts (skorch sets the mode again for any
        # further training step): predict need not switch it per call.
        net.module_.train(False)
        self.net_ = net
        self.history_ = net.history

    def _initialize_module(self, module) -> None:
        """Set initial weights of the freshly built ``module`` (a subclass's
        choice; by default torch's initialization stays)."""

    @contextmanager
    def _blame_net_params(self, *more: type[Exception]) -> Iterator[None]:
        """Name ``net_params`` in skorch's complaints about building the net."""
        try:
            yield
        except (TypeError, ValueError, *more) as exc:
            ours = isinstance(exc, InvalidParameterError | Seq2SeqPoseError)
            if not self.net_params or ours:
                raise
            raise InvalidParameterError(
                f"{type(self).__name__}: skorch could not build or train the "
                f"network with net_params={self.net_params!r}: {exc}"
            ) from exc

    @contextmanager
    def _blame_size(self, module_kwargs: dict) -> Iterator[None]:
        """A :class:`ParameterError` naming the sizes of a network too large to
        allocate (torch raises a RuntimeError, or a TypeError for sizes
        beyond int64)."""
        try:
            yield
        except (RuntimeError, MemoryError, OverflowError, TypeError) as exc:
            message = str(exc)
            if isinstance(exc, TypeError) and "Overflow" not in message:
                raise
            if isinstance(exc, RuntimeError) and "allocate" not in message:
                raise
            sizes = ", ".join(
                f"{k}={v!r}"
                for k, v in module_kwargs.items()
                if not isinstance(v, bool | str | None)
            )
            raise ParameterError(
                f"{type(self).__name__}: the network is too large to build with "
                f"{sizes}: {message.splitlines()[0][:200]}"
            ) from exc

    @contextmanager
    def _blame_training(self) -> Iterator[None]:
        """Name the parameters behind two failures inside skorch's loop: an
        optimizer step beyond float32 (a huge ``lr``), and a callback reading
        what the history lacks (``valid_loss`` without a validation set)."""
        try:
            yield
        except RuntimeError as exc:
            if "overflow" not in str(exc):
                raise
            also = f", net_params={self.net_params!r}" if self.net_params else ""
            raise ParameterError(
                f"{type(self).__name__}: the optimizer's step overflows float32 "
                f"with lr={self.lr!r}{also} ({exc}); lower lr"
            ) from exc
        except KeyError as exc:
            if "not found in history" not in str(exc):
                raise
            raise ParameterError(
                f"{type(self).__name__}: a callback of callbacks={self.callbacks!r} "
                f"reads the training history: {exc.args[0]} Entries valid_* need "
                f"a validation set (validation_fraction={self.validation_fraction!r}"
                "; set e.g. validation_fraction=0.2)"
            ) from exc

    def _check_trained(self, net: NeuralNet) -> None:
        """Refuse a network whose weights training made NaN or inf: it would
        predict NaN (or, after an argmax, garbage) for every row."""
        for name, weight in net.module_.named_parameters():
            if not torch.isfinite(weight).all():
                losses = [row.get("train_loss") for row in net.history]
                raise ParameterError(
                    f"{type(self).__name__}: training diverged: weight {name!r} "
                    f"holds NaN or inf after {len(net.history)} epoch(s) "
                    f"(train_loss per epoch: {losses}); lower lr (lr={self.lr!r}) "
                    "or scale the inputs and targets"
                )

    def _to_device(self, tensor: torch.Tensor) -> torch.Tensor:
        return tensor.to(self.net_.device)

    def _predict_rows(
        self, forward: Callable[[torch.Tensor], torch.Tensor], n_rows: int
    ) -> np.ndarray:
        """Concatenate ``forward(rows)`` over chunks of row indices, in eval mode."""
        module = self.net_.module_
        # train() walks every submodule: a cost that one-row (streaming)
        # predictions notice, so only where some submodule is training.
        was_training = module.training
        switch = any(m.training for m in module.modules())
        if switch:
            module.train(False)
        try:
            with torch.inference_mode():
                chunks = [
                    forward(
                        torch.arange(start, min(start + self._predict_chunk, n_rows))
                    )
                    .cpu()
                    .numpy()
                    for start in range(0, n_rows, self._predict_chunk)
                ]
        finally:
            if switch:
                module.train(was_training)
        out = np.concatenate(chunks)
        if out.dtype.kind == "f" and not np.isfinite(out).all():
            # Finite weights can still overflow float32 (e.g. after a huge lr).
            raise ParameterError(
                f"{type(self).__name__}: the network's outputs overflow to NaN or "
                f"inf for {int((~np.isfinite(out)).any(axis=-1).sum())} row(s): its "
                f"weights are too large (trained with lr={self.lr!r}?); refit with "
                "a lower lr"
            )
        return out

    # -- persistence without pickle (see seq2seq_pose.persistence) --
    def __getstate__(self):
        state = super().__getstate__()
        if not PLAIN_STATE.get() or "net_" not in state:
            return state
        state = dict(state)
        net = state.pop("net_")
        state.pop("history_", None)
        state[NET_STATE_KEY] = _plain_net_state(net)
        return state

    def __setstate__(self, state):
        if NET_STATE_KEY in state:
            state = dict(state)
            plain = state.pop(NET_STATE_KEY)
            super().__setstate__(state)
            self.net_ = self._rebuild_net(plain)
            self.history_ = self.net_.history
            return
        super().__setstate__(state)

    def _rebuild_net(self, plain: dict) -> NeuralNet:
        """The fitted skorch net of :func:`_plain_net_state`, ready to predict.

        A net trained on a device this machine lacks is rebuilt on the CPU
        with a :class:`skorch.exceptions.DeviceWarning` (as skorch does when
        unpickling); the ``device`` parameter is kept, so refitting asks for it.
        """
        device = plain["device"]
        try:
            resolve_device(device, type(self).__name__)
        except ParameterError:
            warnings.warn(
                f"{type(self).__name__} was saved with device={device!r}, which "
                "this machine lacks; its network is loaded on the CPU",
                DeviceWarning,
                stacklevel=external_stacklevel(),
            )
            device = "cpu"
        saved_device, self.device = self.device, device
        try:
            net = self._make_net(
                plain["module"],
                plain["module_kwargs"],
                plain["criterion"],
                plain["n_rows"],
                seed=0,
            )
            net.initialize()
        finally:
            self.device = saved_device
        weights = {
            k: torch.from_numpy(np.array(v)) for k, v in plain["weights"].items()
        }
        net.module_.load_state_dict(weights)
        net.history = History(plain["history"])
        return net

    def row_context(self) -> tuple[int, int]:
        """Rows before and after a row that its prediction depends on: none,
        each row is predicted from itself (a windowed network says more)."""
        return 0, 0

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        # A few hundred optimizer steps of a small LSTM do not reach R^2 = 0.5
        # on the i.i.d. data of scikit-learn's check_regressors_train.
        tags.regressor_tags.poor_score = True
        return tags
