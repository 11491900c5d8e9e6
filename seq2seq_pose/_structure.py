"""Pipeline structure: the stages of a prediction and the rows it depends on.

The estimators say it themselves: a
:class:`~seq2seq_pose.MedianSlopeFilter` (and an
:class:`~seq2seq_pose.OdometryRelative` around one) has ``predict_stages``,
and the filters, the networks and ``OdometryRelative`` have ``row_context``.
The two functions here read it through a scikit-learn ``Pipeline``, so the
chunked prediction of :class:`~seq2seq_pose.PoseModel`, the streaming
estimator, the demo and the benchmarks ask one place. They are public as
:func:`seq2seq_pose.pipelines.predict_stages` and
:func:`seq2seq_pose.pipelines.row_context`.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np
from sklearn.pipeline import Pipeline


def predict_stages(estimator, X) -> dict[str, np.ndarray]:
    """Predictions of ``estimator`` on ``X`` per filter stage.

    Parameters
    ----------
    estimator : estimator
        Fitted: a :class:`~seq2seq_pose.MedianSlopeFilter`, an
        :class:`~seq2seq_pose.OdometryRelative` around a pipeline ending in
        one, or a ``Pipeline`` whose last step is either.
    X : array-like or pandas.DataFrame
        The rows to predict, as ``estimator.predict`` takes them.

    Returns
    -------
    stages : dict of str to ndarray
        ``{"raw": ..., "median": ..., "filtered": ...}``; ``"filtered"`` is
        what ``predict`` returns.
    """
    if hasattr(estimator, "predict_stages"):
        return estimator.predict_stages(X)
    return estimator[-1].predict_stages(estimator[:-1].transform(X))


def row_context(estimator) -> tuple[int, int]:
    """Rows before and after a row that its prediction depends on.

    Summed along a pipeline; each step says its own through a
    ``row_context()`` method (the network windows, the median/slope filters,
    ``OdometryRelative``); a step without one reaches back ``window - 1`` rows
    when it has an int ``window``, plus the context of its fitted inner
    ``estimator_``; anything else works row by row.

    Parameters
    ----------
    estimator : estimator or Pipeline

    Returns
    -------
    left, right : int
        Rows of history and of future.

    Examples
    --------
    >>> from seq2seq_pose.pipelines import make_position_pipeline
    >>> row_context(make_position_pipeline())
    (45, 44)
    """
    if isinstance(estimator, Pipeline):
        contexts = [row_context(step) for _, step in estimator.steps]
        return sum(c[0] for c in contexts), sum(c[1] for c in contexts)
    method = getattr(estimator, "row_context", None)
    if callable(method):
        left, right = method()
        return int(left), int(right)
    left, right = 0, 0
    window = getattr(estimator, "window", None)
    if isinstance(window, Integral):
        left += int(window) - 1
    inner = getattr(estimator, "estimator_", None)
    if inner is not None:
        inner_left, inner_right = row_context(inner)
        left, right = left + inner_left, right + inner_right
    return left, right
