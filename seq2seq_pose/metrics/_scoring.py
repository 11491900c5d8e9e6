"""Scorers for ``GridSearchCV(scoring=...)`` and :func:`get_scorer` by name."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np
import pandas as pd
from sklearn.metrics import get_scorer as _sklearn_get_scorer
from sklearn.metrics import make_scorer

from ..preprocessing import SyncTopics
from ..recording import STAMP
from ._errors import ate, rmse, yaw_rmse


# --------------------------------------------------------------------------
# scorers
# --------------------------------------------------------------------------
def _mean_rmse(y_true, y_pred) -> float:
    return float(np.mean(rmse(y_true, y_pred)))


def _ate_rmse(y_true, y_pred) -> float:
    return ate(y_true, y_pred).rmse


rmse_scorer = make_scorer(_mean_rmse, greater_is_better=False)
"""Scorer: minus the RMSE averaged over the output axes."""

ate_scorer = make_scorer(_ate_rmse, greater_is_better=False)
"""Scorer: minus the RMSE of the position errors (targets x, y first)."""

yaw_rmse_scorer = make_scorer(yaw_rmse, greater_is_better=False)
"""Scorer: minus the wrapped yaw RMSE, targets in radians."""

yaw_rmse_degrees_scorer = make_scorer(yaw_rmse, greater_is_better=False, degrees=True)
"""Scorer: minus the wrapped yaw RMSE, targets in degrees (``QuatToYaw`` default)."""

SCORERS: Mapping[str, Callable] = MappingProxyType(
    {
        "neg_rmse": rmse_scorer,
        "neg_ate": ate_scorer,
        "neg_yaw_rmse": yaw_rmse_scorer,
        "neg_yaw_rmse_degrees": yaw_rmse_degrees_scorer,
    }
)


def get_scorer_names() -> list[str]:
    """Names :func:`get_scorer` knows besides scikit-learn's.

    Examples
    --------
    >>> get_scorer_names()
    ['neg_ate', 'neg_rmse', 'neg_yaw_rmse', 'neg_yaw_rmse_degrees']
    """
    return sorted(SCORERS)


def get_scorer(name: str) -> Callable:
    """A scorer by name: ours (:func:`get_scorer_names`), else scikit-learn's.

    Examples
    --------
    >>> get_scorer("neg_ate") is ate_scorer
    True
    >>> get_scorer("r2")
    make_scorer(r2_score, response_method='predict')
    """
    if not isinstance(name, str) and not callable(name) and name is not None:
        raise ValueError(
            f"get_scorer: name must be a scorer name (str), a callable or None, "
            f"got {name!r}"
        )
    if name in SCORERS:
        return SCORERS[name]
    try:
        return _sklearn_get_scorer(name)
    except ValueError:
        raise ValueError(
            f"unknown scorer {name!r}: use one of {get_scorer_names()} or a "
            "scikit-learn scorer name (sklearn.metrics.get_scorer_names())"
        ) from None


def poses_at(stamps: np.ndarray, poses: pd.DataFrame) -> pd.DataFrame:
    """``poses`` (``stamp, x, y, yaw``) at ``stamps``, nearest message first.

    Examples
    --------
    >>> poses = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0],
    ...                       "y": [0.0, 0.0], "yaw": [0.0, 0.5]})
    >>> poses_at(np.array([0.9]), poses).to_numpy().tolist()
    [[1.0, 0.0, 0.5]]
    """
    frame = SyncTopics(reference="ref", method="nearest").fit_transform(
        {"ref": pd.DataFrame({STAMP: stamps}), "pose": poses}
    )
    return frame[["pose.x", "pose.y", "pose.yaw"]].set_axis(["x", "y", "yaw"], axis=1)
