"""The checks the network estimators share: seeds and devices, sizes,
callbacks, non-numeric and non-finite input."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from numbers import Integral

import numpy as np
import torch
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import InvalidParameterError
from skorch.callbacks import Callback

from ..exceptions import ParameterError, RecordingError, Seq2SeqPoseError
from ..recording import first_non_numeric


def draw_seed(random_state) -> int:
    """One int seed from a scikit-learn ``random_state`` (int, RandomState, None)."""
    return int(check_random_state(random_state).randint(np.iinfo(np.int32).max))


@contextmanager
def seeded_torch(seed: int, device: torch.device) -> Iterator[None]:
    """Seed torch for the block, then restore the caller's RNG state."""
    devices = []
    if device.type == "cuda":
        devices = [
            device.index if device.index is not None else torch.cuda.current_device()
        ]
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(seed)
        yield


def resolve_device(device, owner: str) -> torch.device:
    """``device`` as a ``torch.device``; a clear error if unknown or unavailable."""
    try:
        resolved = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise InvalidParameterError(
            f"The 'device' parameter of {owner} must be a torch device such as "
            f"'cpu' or 'cuda'. Got {device!r} instead."
        ) from exc
    available = {
        "cuda": torch.cuda.is_available,
        "mps": lambda: torch.backends.mps.is_available(),
    }.get(resolved.type, lambda: True)
    if not available():
        raise ParameterError(
            f"{owner}(device={device!r}): no {resolved.type} device is available "
            f"to this torch build ({torch.__version__}); use device='cpu'"
        )
    return resolved


def check_positive_ints(value, name: str, owner: str) -> tuple[int, ...]:
    """A non-empty sequence of positive ints as a tuple, else a parameter error."""
    ok = isinstance(value, Sequence) and not isinstance(value, str) and len(value) > 0
    ok = ok and all(isinstance(v, Integral) and not isinstance(v, bool) for v in value)
    if not ok or min(value) < 1:
        raise InvalidParameterError(
            f"The {name!r} parameter of {owner} must be a non-empty tuple of "
            f"positive ints, one per LSTM layer. Got {value!r} instead."
        )
    return tuple(int(v) for v in value)


SKORCH_CALLBACKS = ("epoch_timer", "train_loss", "valid_loss", "print_log")


def check_callbacks(callbacks, owner: str, reserved=SKORCH_CALLBACKS) -> list:
    """``callbacks`` as a list, each a skorch callback (instance or class) or a
    ``(name, callback)`` pair with a name of its own (not in ``reserved``);
    else a parameter error naming ``callbacks``."""
    items = list(callbacks or [])
    names: list[str] = []
    for item in items:
        pair = isinstance(item, tuple | list) and len(item) == 2
        if pair and isinstance(item[0], str):
            if item[0] in names or item[0] in reserved:
                raise InvalidParameterError(
                    f"The 'callbacks' parameter of {owner} names two callbacks "
                    f"{item[0]!r} (or one like a callback of the net's own: "
                    f"{list(reserved)}); give each a unique name"
                )
            names.append(item[0])
            item = item[1]
        is_class = isinstance(item, type) and issubclass(item, Callback)
        if not (is_class or isinstance(item, Callback)):
            raise InvalidParameterError(
                f"The 'callbacks' parameter of {owner} must hold skorch callbacks "
                "(instances, classes or (name, callback) pairs), e.g. "
                f"[skorch.callbacks.EarlyStopping()]. Got {item!r} in {callbacks!r}."
            )
    return items


@contextmanager
def name_non_numeric(owner: str, **arrays) -> Iterator[None]:
    """Turn a failed conversion to numbers (scikit-learn's ``could not convert
    string to float: 'a'``) into a :class:`RecordingError` naming the
    argument and column."""
    try:
        yield
    except ValueError as exc:
        if isinstance(exc, Seq2SeqPoseError) or not (
            "convert" in str(exc) or "strings" in str(exc)
        ):
            raise
        for argument, values in arrays.items():
            found = first_non_numeric(values)
            if found is not None:
                column, row, value = found
                raise RecordingError(
                    f"{owner}: {argument} holds non-numeric values, first "
                    f"{value!r} in column {column!r}, row {row}"
                ) from exc
            dtype = getattr(values, "dtype", None)
            if dtype is not None and dtype.kind in "US":  # numbers as text
                raise RecordingError(
                    f"{owner}: {argument} holds numbers as text (dtype {dtype}) "
                    f"from column 0 on; convert it, e.g. {argument}.astype(float)"
                ) from exc
        raise


def refuse_bools(estimator, *names: str) -> None:
    """An :class:`InvalidParameterError` for a bool among the int parameters
    ``names``: ``Interval(Integral, ...)`` lets them through (bool is an int)."""
    for name in names:
        value = getattr(estimator, name)
        if isinstance(value, bool):
            raise InvalidParameterError(
                f"The {name!r} parameter of {type(estimator).__name__} must be an "
                f"int >= 1, not a bool. Got {value!r} instead."
            )


def check_finite(X: np.ndarray, feature_names, owner: str) -> None:
    """Raise a :class:`RecordingError` naming the first column with NaN or inf."""
    bad = ~np.isfinite(X)
    if not bad.any():
        return
    columns = np.flatnonzero(bad.any(axis=0))
    col = int(columns[0])
    row = int(np.flatnonzero(bad[:, col])[0])
    kind = "NaN" if np.isnan(X[row, col]) else "inf"
    name = f" ({feature_names[col]!r})" if feature_names is not None else ""
    raise RecordingError(
        f"{owner}: X contains {kind} in column {col}{name}, first at row {row} "
        f"({int(bad.sum())} non-finite values in {columns.size} column(s)). "
        "The network needs finite inputs: fill invalid laser ranges first "
        "(LidarDecimator(fill=...)) or drop those rows."
    )
