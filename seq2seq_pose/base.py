"""What estimators of several rooms share: the input check that keeps a
synchronized frame a frame and the mixin of the transformers of synchronized
frames (preprocessing, scan matching, motion targets), and the seeding of a
composite's random parts."""

from __future__ import annotations

import pandas as pd
from sklearn.base import TransformerMixin
from sklearn.utils.validation import (
    _check_feature_names_in,
    check_is_fitted,
    validate_data,
)

from .exceptions import RecordingError


def check_synchronized(estimator, X, *, reset: bool, active: bool):
    """Check the input of a transformer of synchronized frames.

    A DataFrame is returned as is, after its column names and count are
    recorded (``reset=True``) or compared with ``fit`` (without converting it
    to an array, which would copy a whole synchronized frame). Anything else
    is an error while the transformer is ``active``; otherwise it is
    validated as a 2D array and returned, so an inactive transformer (no
    topics to act on) is a pass-through for any array.

    Raises
    ------
    RecordingError
        ``X`` is not a DataFrame while ``active``, or its columns differ from
        those seen in ``fit``.
    """
    name = type(estimator).__name__
    if isinstance(X, pd.DataFrame):
        try:
            validate_data(estimator, X, reset=reset, skip_check_array=True)
        except ValueError as exc:
            raise RecordingError(f"{name}: {exc}") from None
        return X
    if active:
        raise RecordingError(
            f"{name} needs a synchronized frame: a pandas.DataFrame with "
            f"'topic.field' columns, as SyncTopics returns; got {type(X).__name__}"
        )
    return validate_data(estimator, X, reset=reset, ensure_all_finite=False)


class FrameTransformerMixin(TransformerMixin):
    """What the transformers of synchronized frames share: their output
    columns ``columns_`` (learned in ``fit``) and their input tags."""

    def get_feature_names_out(self, input_features=None):
        """The output columns, learned in ``fit``.

        Parameters
        ----------
        input_features : array-like of str, default=None
            Must match the columns seen in ``fit`` when given.

        Returns
        -------
        names : ndarray of str
        """
        check_is_fitted(self)
        _check_feature_names_in(self, input_features)
        return self.columns_.copy()

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        tags.transformer_tags.preserves_dtype = ["float64", "float32"]
        return tags


def set_random_state(estimator, seed, *, overwrite: bool = False):
    """Seed every ``random_state`` parameter of ``estimator``, nested ones too.

    In the manner of scikit-learn's ``_set_random_states``, but every
    parameter named ``random_state`` (or ending in ``__random_state``) gets
    the same ``seed``, so that one number names the whole run. Parameters
    already set are kept unless ``overwrite``; ``seed`` None changes nothing.

    Returns
    -------
    estimator
        The same estimator, for chaining.

    Examples
    --------
    >>> from sklearn.ensemble import BaggingRegressor
    >>> from sklearn.tree import DecisionTreeRegressor
    >>> model = BaggingRegressor(DecisionTreeRegressor(), random_state=3)
    >>> params = set_random_state(model, 0).get_params()
    >>> params["random_state"], params["estimator__random_state"]
    (3, 0)
    """
    if seed is None:
        return estimator
    params = estimator.get_params(deep=True)
    update = {
        key: seed
        for key, value in params.items()
        if (key == "random_state" or key.endswith("__random_state"))
        and (overwrite or value is None)
    }
    if update:
        estimator.set_params(**update)
    return estimator


class RowHookMixin:
    """A row-wise transformer's streaming hook: :meth:`row_transform`, over the
    class's own ``_row_hook(names)``."""

    def row_transform(self, names):
        """This fitted step on one row, in numpy: the streaming row hook.

        :class:`~seq2seq_pose.StreamingPoseEstimator` composes the hooks of a
        pipeline's steps instead of calling ``transform`` on one-row frames
        (whose checks cost more than the arithmetic), and trusts them once
        they gave ``transform``'s values.

        Parameters
        ----------
        names : list of str
            The columns of the input rows.

        Returns
        -------
        hook : tuple or None
            ``(function, output names)``: ``function`` maps a float64 row in
            the order of ``names`` to a new row (or None: a row only
            ``transform`` can report on); None where the columns are not
            those of fit.
        """
        check_is_fitted(self)
        return self._row_hook(names)
