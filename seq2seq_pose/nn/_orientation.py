"""LSTMOrientationRegressor: the robot's yaw from moving windows (thesis §3.3.1)."""

from __future__ import annotations

import warnings
from numbers import Integral

import numpy as np
import torch
from sklearn.base import _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from .._warnings import external_stacklevel
from ..recording import group_codes
from ._checks import (
    check_finite,
    check_positive_ints,
    name_non_numeric,
    refuse_bools,
)
from ._modules import StackedLSTM
from ._net import NeuralRegressor, RowDataset, as_tensor, window_index


class LSTMOrientationRegressor(NeuralRegressor):
    """Stacked LSTM over moving windows of rows -> one yaw per row (thesis Fig. 3.4).

    Each row of ``X`` is one time step (in the pipelines: the standardized
    thesis input vector of ~197 values). Row ``i`` is predicted from the
    window of rows ``i-window+1 .. i``; windows are built inside, lazily
    (gathered per batch), so the input is never copied ``window`` times.
    The network is LSTM(11) -> LSTM(5) -> LSTM(1) -> Dense(1, linear) on the
    last step, trained with the mean squared error (thesis: 50 epochs).
    Training is a :class:`skorch.NeuralNet` built in ``fit`` (``net_``).

    Parameters
    ----------
    window : int, default=7
        Rows per window (the thesis: 7, the row and its 6 predecessors).
        The first ``window - 1`` rows of a recording have incomplete windows,
        which are *edge-padded*: the missing earlier rows repeat the first row
        (of the group, with ``groups``). ``fit`` needs at least ``window``
        rows; ``predict`` accepts any number (a single row is a window of
        copies of itself).
    hidden_sizes : tuple of int, default=(11, 5, 1)
        Width of each stacked LSTM layer, input side first.
    max_epochs : int, default=50
        Training epochs (thesis: 50).
    lr : float, default=1e-3
        Learning rate (the Keras default of Adam; the thesis names neither).
    batch_size : int, default=64
        Windows per training batch.
    optimizer : {"adam", "adamw", "sgd", "rmsprop"} or torch optimizer class, \
default="adam"
        Optimizer; further arguments through ``net_params``
        (``{"optimizer__weight_decay": 1e-4}``).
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
    target : {"degrees", "sincos"}, default="degrees"
        ``y`` is the yaw in degrees either way. ``"degrees"`` (thesis)
        regresses the angle itself, which jumps by 360 at ±180. ``"sincos"``
        regresses ``(sin, cos)`` of the yaw with a final Dense of size 2 and
        returns ``atan2`` in degrees: no jump, wrap-aware (use a last hidden
        size >= 2: from one unit the two outputs lie on a line).
    scale_target : bool, default=True
        With ``target="degrees"``, standardize ``y`` for training and undo it
        in ``predict``. The thesis does not say; without it a 1-unit last
        layer must learn a weight of ~100 at ``lr=1e-3``, far slower.
    validation_fraction : float in (0, 1) or None, default=None
        Hold out the *last* fraction of the rows (a contiguous tail: a random
        split would leak neighbouring windows) as skorch's validation set,
        reported as ``valid_loss``. None: train on all rows, as the thesis.
    net_params : dict or None, default=None
        Further :class:`skorch.NeuralNet` arguments, e.g.
        ``{"iterator_train__shuffle": False, "module__dropout": 0.1,
        "criterion": torch.nn.HuberLoss}``. Keys set by the parameters above
        are refused.

    Attributes
    ----------
    net_ : skorch.NeuralNet
        The trained net; ``net_.module_`` is the :class:`StackedLSTM`.
    history_ : skorch.History
        Loss per epoch (and batch), ``net_.history``.
    y_mean_, y_scale_ : float
        The target standardization (0 and 1 without it).
    n_features_in_ : int
        Number of columns of ``X`` seen in ``fit``.
    feature_names_in_ : ndarray of str
        Column names of ``X`` seen in ``fit``, when it had them.

    Notes
    -----
    Rows must be in time order. With ``groups`` (a recording label per row,
    passed to ``fit`` and ``predict``, or routed with
    ``set_fit_request(groups=True)`` / ``set_predict_request(groups=True)``)
    windows never cross a group boundary; without it all rows are one
    recording. Predictions are made in chunks of 4096 rows.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(60, 4))
    >>> y = 30 * X[:, 0]
    >>> model = LSTMOrientationRegressor(max_epochs=2, random_state=0).fit(X, y)
    >>> model.predict(X[:5]).shape
    (5,)
    """

    _parameter_constraints: dict = {
        **NeuralRegressor._parameter_constraints,
        "window": [Interval(Integral, 1, None, closed="left")],
        "hidden_sizes": [tuple, list],
        "target": [StrOptions({"degrees", "sincos"})],
        "scale_target": ["boolean"],
    }

    def __init__(
        self,
        window=7,
        hidden_sizes=(11, 5, 1),
        max_epochs=50,
        lr=1e-3,
        batch_size=64,
        optimizer="adam",
        device="cpu",
        random_state=None,
        verbose=0,
        callbacks=None,
        target="degrees",
        scale_target=True,
        validation_fraction=None,
        net_params=None,
    ):
        self.window = window
        self.hidden_sizes = hidden_sizes
        self.max_epochs = max_epochs
        self.lr = lr
        self.batch_size = batch_size
        self.optimizer = optimizer
        self.device = device
        self.random_state = random_state
        self.verbose = verbose
        self.callbacks = callbacks
        self.target = target
        self.scale_target = scale_target
        self.validation_fraction = validation_fraction
        self.net_params = net_params

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, groups=None):
        """Train the network on the windows of ``X`` to predict ``y``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Finite rows in time order (standardize them first).
        y : array-like of shape (n_samples,)
            Yaw of each row in degrees.
        groups : array-like of shape (n_samples,), default=None
            Recording of each row; windows do not cross groups.

        Returns
        -------
        self : LSTMOrientationRegressor
        """
        name = type(self).__name__
        hidden_sizes = check_positive_ints(self.hidden_sizes, "hidden_sizes", name)
        refuse_bools(self, "window")
        with name_non_numeric(name, X=X, y=y):
            X, y = validate_data(
                self, X, y, dtype=np.float32, ensure_all_finite=False, y_numeric=True
            )
            y = np.asarray(y, dtype=np.float64)
        self._check_X(X)
        if X.shape[0] < self.window:
            raise ValueError(
                f"{name}.fit needs at least window={self.window} rows (time "
                f"steps) to build one full window; got n_samples = {X.shape[0]}"
            )
        groups = group_codes(groups, X.shape[0], name)
        targets = self._encode_target(y)
        limit = np.finfo(np.float32).max
        scaling = (y, targets, [self.y_mean_, self.y_scale_])
        if not all((np.abs(v) <= limit).all() for v in scaling):
            # Finite in float64, yet beyond float32 (the network's dtype) or
            # so large that the standardization overflows: NaN predictions.
            raise ValueError(
                f"{name}: y (yaw in degrees) holds values too large to train on "
                f"(largest |y| = {np.abs(y).max():.3g}; target={self.target!r}, "
                f"scale_target={self.scale_target!r})"
            )
        if self.target == "sincos" and hidden_sizes[-1] < 2:
            warnings.warn(
                f"{name}(target='sincos', hidden_sizes={hidden_sizes}): from a "
                "last LSTM layer of 1 unit the (sin, cos) outputs lie on a line "
                "and cannot cover the circle; use e.g. hidden_sizes=(11, 5, 2)",
                UserWarning,
                stacklevel=external_stacklevel(),
            )
        dataset = RowDataset(
            as_tensor(X, torch.float32),
            torch.from_numpy(targets.astype(np.float32)),
            torch.from_numpy(window_index(X.shape[0], self.window, groups)),
        )
        module_kwargs = {
            "n_features": X.shape[1],
            "hidden_sizes": hidden_sizes,
            "n_outputs": targets.shape[1],
        }
        self._fit_net(dataset, StackedLSTM, module_kwargs, torch.nn.MSELoss)
        return self

    def row_context(self) -> tuple[int, int]:
        """Rows before and after a row that its prediction depends on: the
        ``window - 1`` rows of history of its window, none after.

        Examples
        --------
        >>> LSTMOrientationRegressor(window=7).row_context()
        (6, 0)
        """
        return int(self.window) - 1, 0

    def predict(self, X, groups=None):
        """Yaw in degrees of each row of ``X``, from its window.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Finite rows in time order.
        groups : array-like of shape (n_samples,), default=None
            Recording of each row; windows do not cross groups.

        Returns
        -------
        y_pred : ndarray of float64 of shape (n_samples,)
        """
        check_is_fitted(self)
        with name_non_numeric(type(self).__name__, X=X):
            X = validate_data(
                self, X, reset=False, dtype=np.float32, ensure_all_finite=False
            )
        self._check_X(X)
        groups = group_codes(groups, X.shape[0], type(self).__name__)
        rows = as_tensor(X, torch.float32)
        index = torch.from_numpy(window_index(X.shape[0], self.window, groups))
        out = self._predict_rows(
            lambda chunk: self.net_.module_(self._to_device(rows[index[chunk]])),
            X.shape[0],
        )
        return self._decode_target(out.astype(np.float64))

    # -- target encoding ----------------------------------------------------
    def _encode_target(self, y: np.ndarray) -> np.ndarray:
        """Training targets ``(n, 1)`` or ``(n, 2)`` from the yaw in degrees."""
        self.y_mean_, self.y_scale_ = 0.0, 1.0
        if self.target == "sincos":
            radians = np.deg2rad(y)
            return np.column_stack([np.sin(radians), np.cos(radians)])
        if self.scale_target:
            std = float(y.std())
            self.y_mean_, self.y_scale_ = float(y.mean()), (std if std > 0 else 1.0)
        return ((y - self.y_mean_) / self.y_scale_)[:, None]

    def _decode_target(self, out: np.ndarray) -> np.ndarray:
        if self.target == "sincos":
            return np.rad2deg(np.arctan2(out[:, 0], out[:, 1]))
        return out[:, 0] * self.y_scale_ + self.y_mean_

    def _check_X(self, X: np.ndarray) -> None:
        check_finite(X, getattr(self, "feature_names_in_", None), type(self).__name__)
