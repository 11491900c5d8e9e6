"""QuatToYaw: replace the orientation quaternion of a topic by its yaw angle.

Thesis section 3.2.1, eq. 3.1: the networks see the robot's orientation as
the yaw in degrees, ``atan2(2 (qw qz + qx qy), 1 - 2 (qy^2 + qz^2))``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, _fit_context
from sklearn.utils._param_validation import InvalidParameterError
from sklearn.utils.validation import _check_feature_names_in, check_is_fitted

from .._angles import quat_to_yaw, wrap_angle, yaw_for_network
from ..base import FrameTransformerMixin, RowHookMixin, check_synchronized
from ..exceptions import RecordingError
from ..recording import QUAT_FIELDS, column, real_values, require_columns


def quaternion_columns(topic: str) -> list[str]:
    """``["{topic}.qx", "{topic}.qy", "{topic}.qz", "{topic}.qw"]``."""
    return [column(topic, f) for f in QUAT_FIELDS]


def check_quaternions(q: np.ndarray, topic: str, index) -> None:
    """Raise :class:`RecordingError` for rows of ``q`` (n, 4) without an orientation.

    A row is bad when it holds NaN or inf, or is all zeros (no rotation can be
    recovered from it); the message names the topic and the first bad rows
    (labels of ``index``).
    """
    bad = ~np.isfinite(q).all(axis=1) | ~(q != 0).any(axis=1)
    if bad.any():
        rows = list(index[np.flatnonzero(bad)[:5]])
        raise RecordingError(
            f"QuatToYaw: topic {topic!r} has {int(bad.sum())} row(s) with a NaN, "
            f"infinite or all-zero quaternion, at rows {rows}"
        )


def quaternion_block(X: pd.DataFrame, topic: str) -> np.ndarray:
    """The ``(n, 4)`` float64 quaternions of ``topic``; a :class:`RecordingError`
    naming the column that holds text, booleans or other non-numbers."""
    columns = quaternion_columns(topic)
    dtypes = [X[c].dtype for c in columns]
    if all(isinstance(d, np.dtype) and d.kind in "iuf" for d in dtypes):
        return X[columns].to_numpy(np.float64)
    return np.column_stack(
        [real_values(X[c], f"QuatToYaw: column {c!r}") for c in columns]
    )


class QuatToYaw(RowHookMixin, FrameTransformerMixin, BaseEstimator):
    """Replace the ``qx, qy, qz, qw`` columns of each topic by one ``yaw`` column.

    The yaw column ``"{topic}.yaw"`` takes the place of ``"{topic}.qx"``; the
    other quaternion columns are dropped, every other column passes through.
    Quaternions need not be unit length: any scale works (1e-200 or 1e200
    included), only an all-zero quaternion is an error.

    Parameters
    ----------
    topics : tuple of str, default=("odom",)
        Topics whose quaternion is converted. With an empty tuple, any 2D
        array passes through unchanged.
    degrees : bool, default=True
        Yaw in degrees in (-180, 180] (the thesis), else radians in (-pi, pi].

    Attributes
    ----------
    feature_names_in_ : ndarray of str
        Columns seen in ``fit`` (DataFrame input).
    n_features_in_ : int
        Number of columns seen in ``fit``.
    columns_ : ndarray of str
        Output columns, as :meth:`get_feature_names_out` returns them.

    See Also
    --------
    seq2seq_pose._angles.quat_to_yaw : The conversion itself.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> half = np.radians([90.0, 180.0]) / 2
    >>> X = pd.DataFrame({"stamp": [0.0, 0.1], "odom.x": [1.0, 2.0],
    ...                   "odom.qx": 0.0, "odom.qy": 0.0,
    ...                   "odom.qz": np.sin(half), "odom.qw": np.cos(half)})
    >>> QuatToYaw().fit_transform(X)
       stamp  odom.x  odom.yaw
    0    0.0     1.0      90.0
    1    0.1     2.0     180.0
    """

    _parameter_constraints = {"topics": [tuple, list], "degrees": ["boolean"]}

    def __init__(self, topics=("odom",), degrees=True):
        self.topics = topics
        self.degrees = degrees

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Check the quaternion columns of each topic and learn the output columns.

        Parameters
        ----------
        X : pandas.DataFrame
            A synchronized frame (any 2D array when ``topics`` is empty).
        y : None
            Ignored.

        Returns
        -------
        self : QuatToYaw
        """
        topics = list(self.topics)
        if any(not isinstance(t, str) for t in topics) or len(set(topics)) < len(
            topics
        ):
            raise InvalidParameterError(
                "The 'topics' parameter of QuatToYaw must hold distinct topic names "
                f"(str); got {self.topics!r}"
            )
        X = check_synchronized(self, X, reset=True, active=bool(topics))
        if not isinstance(X, pd.DataFrame):
            self.columns_ = _check_feature_names_in(self, None)
            return self
        names = [str(c) for c in X.columns]
        replaced = {}
        for topic in topics:
            require_columns(
                X, quaternion_columns(topic), f"QuatToYaw (topic {topic!r})"
            )
            yaw = column(topic, "yaw")
            if yaw in names:
                raise RecordingError(
                    f"QuatToYaw: the frame already has a column {yaw!r}; "
                    f"remove it or leave {topic!r} out of topics"
                )
            replaced.update(dict.fromkeys(quaternion_columns(topic)[1:]))
            replaced[column(topic, "qx")] = yaw
        self.columns_ = np.asarray(
            [replaced.get(n, n) for n in names if replaced.get(n, n) is not None],
            dtype=object,
        )
        return self

    def _row_hook(self, names):
        """The row hook of :meth:`row_transform`."""
        position = {str(n): i for i, n in enumerate(names)}
        out = [str(n) for n in self.columns_]
        sources = {}
        for topic in self.topics:
            q = quaternion_columns(topic)
            if any(c not in position for c in q):
                return None
            sources[column(topic, "yaw")] = np.asarray([position[c] for c in q])
        keep = np.asarray([position.get(n, -1) for n in out])
        yaws = [(i, sources[n]) for i, n in enumerate(out) if n in sources]
        if len(yaws) != len(sources) or (keep[[i for i, _ in yaws]] != -1).any():
            return None
        degrees = self.degrees

        def row(values):
            out_values = values[np.maximum(keep, 0)]
            for i, q_index in yaws:
                # (4, 1): one-element arrays, as transform computes a row, so
                # that the same vectorized loops give the same bits.
                q = values[q_index][:, None]
                if not np.isfinite(q).all() or not q.any():
                    return None  # transform names the bad quaternion
                yaw = quat_to_yaw(*q)
                if degrees:
                    yaw = wrap_angle(np.degrees(yaw), degrees=True)
                out_values[i] = yaw[0]
            return out_values

        return row, out

    def transform(self, X):
        """Replace each topic's quaternion by its yaw.

        Parameters
        ----------
        X : pandas.DataFrame
            A synchronized frame with the columns seen in ``fit``.

        Returns
        -------
        frame : pandas.DataFrame
            Columns :attr:`columns_`, the index and ``attrs`` of ``X``.

        Raises
        ------
        RecordingError
            A quaternion column that is not numeric, or a quaternion row with
            NaN, inf or all zeros.
        """
        check_is_fitted(self)
        X = check_synchronized(self, X, reset=False, active=bool(self.topics))
        if not isinstance(X, pd.DataFrame):
            return X
        yaws = {}
        for topic in self.topics:
            q = quaternion_block(X, topic)
            check_quaternions(q, topic, X.index)
            yaw = quat_to_yaw(*q.T)
            if self.degrees:
                yaw = wrap_angle(yaw_for_network(yaw), degrees=True)
            yaws[column(topic, "yaw")] = yaw
        dropped = [c for t in self.topics for c in quaternion_columns(t)]
        out = X.drop(columns=dropped)
        for position, name in enumerate(self.columns_):
            if name in yaws:  # in increasing position: earlier inserts stay put
                out.insert(position, name, yaws[name])
        return out
