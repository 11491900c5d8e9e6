"""Motion targets: what a network can learn that transfers to a new path.

An absolute pose is not a function of the current scan outside the places
seen in training; the motion between two consecutive scans is. This module
turns a synchronized frame into consecutive-scan inputs
(:class:`MotionFeatures`: per laser, how every beam changed since the
previous row, or both rows, and the odometry increment) and poses into
per-row body-frame increment targets (:func:`motion_targets`, optionally as
the correction of the odometry increment). A network fitted on them predicts
increments, which :func:`seq2seq_pose.geometry.integrate` turns back into
poses from a known start; :class:`~seq2seq_pose.localization.PoseTracker`
does that as its ``"network"`` candidate, and
:func:`seq2seq_pose.pipelines.make_motion_pipeline` builds such networks from
the thesis's two (the LSTM regressor, and the seq2seq translator with
millimetre words).
"""

from __future__ import annotations

from numbers import Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from . import geometry
from .base import FrameTransformerMixin
from .exceptions import RecordingError
from .localization._front_end import INCREMENT_FIELDS, _beams
from .recording import LASER_PREFIX, column, laser_topics, synced_poses

__all__ = ["MotionFeatures", "motion_targets"]


def motion_targets(poses, odometry=None) -> np.ndarray:
    """Per-row body-frame increments of ``poses`` (minus the odometry's).

    Parameters
    ----------
    poses : array-like of shape (n, 3)
        ``x, y, yaw`` (radians) in time order, e.g. the ground truth.
    odometry : array-like of shape (n, 3) or None, default=None
        Odometry poses on the same rows: when given, the targets are the
        corrections ``u_truth - u_odometry`` of the odometry increments.

    Returns
    -------
    targets : ndarray of shape (n, 3)
        ``dx, dy, dyaw`` (m, m, rad); row 0 is zero.

    Examples
    --------
    >>> import numpy as np
    >>> truth = np.array([[0.0, 0.0, 0.0], [0.11, 0.0, 0.0]])
    >>> odom = np.array([[5.0, 5.0, 0.0], [5.1, 5.0, 0.0]])
    >>> motion_targets(truth, odom).round(6).tolist()
    [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]]
    """
    targets = geometry.increments(poses)
    if odometry is not None:
        odom = geometry.increments(odometry)
        targets = targets - odom
        targets[:, 2] = geometry.wrap_angle(targets[:, 2])
    return targets


class MotionFeatures(FrameTransformerMixin, BaseEstimator):
    """Consecutive-scan inputs: beam changes since the previous row, odometry increment.

    Parameters
    ----------
    mode : {"difference", "pair"}, default="difference"
        ``"difference"``: per laser and beam, ``range(t) - range(t-1)``
        (columns ``{laser}.delta_0000`` ...); ``"pair"``: both scans
        (``{laser}.range_*`` and ``{laser}.previous_*``).
    odometry : str, default="odom"
        Odometry topic (``x, y`` and ``yaw`` or a quaternion): its increment
        ``odom.dx, odom.dy, odom.dyaw`` (m, rad) since the previous row is
        appended.
    clip : float, default=1.0
        Largest |change| (m) of a beam kept in ``"difference"`` mode: a beam
        that jumps from a near to a far wall shows an edge, not the motion.

    Attributes
    ----------
    lasers_ : list of str
        The laser topics.
    columns_ : ndarray of str
        Output columns.

    Examples
    --------
    >>> import pandas as pd
    >>> X = pd.DataFrame({"scan.range_0000": [1.0, 1.2], "odom.x": [0.0, 0.1],
    ...                   "odom.y": 0.0, "odom.yaw": 0.0})
    >>> MotionFeatures().fit_transform(X).round(6).to_dict(orient="list")
    {'scan.delta_0000': [0.0, 0.2], 'odom.dx': [0.0, 0.1], 'odom.dy': [0.0, 0.0], \
'odom.dyaw': [0.0, 0.0]}
    """

    _parameter_constraints = {
        "mode": [StrOptions({"difference", "pair"})],
        "odometry": [str],
        "clip": [Interval(Real, 0, None, closed="neither")],
    }

    def __init__(self, *, mode="difference", odometry="odom", clip=1.0):
        self.mode = mode
        self.odometry = odometry
        self.clip = clip

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn the laser topics and output columns of a synchronized frame.

        Parameters
        ----------
        X : pandas.DataFrame
            Synchronized frame (laser and odometry topics), rows in time order.
        y : None
            Ignored.

        Returns
        -------
        self : MotionFeatures
        """
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "MotionFeatures needs a synchronized pandas.DataFrame, got "
                f"{type(X).__name__}"
            )
        self.lasers_ = laser_topics(X.columns)
        if not self.lasers_:
            raise RecordingError(
                "MotionFeatures: the frame has no laser columns "
                f"({{topic}}.{LASER_PREFIX}*)"
            )
        synced_poses(X.iloc[:1], self.odometry, "MotionFeatures input")  # columns
        self._beams = {t: _beams(X.columns, t) for t in self.lasers_}
        names = []
        for topic, beams in self._beams.items():
            index = [b.rsplit(LASER_PREFIX, 1)[1] for b in beams]
            if self.mode == "difference":
                names += [column(topic, f"delta_{i}") for i in index]
            else:
                names += beams + [column(topic, f"previous_{i}") for i in index]
        names += [column(self.odometry, f) for f in INCREMENT_FIELDS]
        self.columns_ = np.asarray(names, dtype=object)
        self.feature_names_in_ = np.asarray(X.columns, dtype=object)
        self.n_features_in_ = len(X.columns)
        return self

    def transform(self, X):
        """The consecutive-scan features of every row (row 0: no change).

        Parameters
        ----------
        X : pandas.DataFrame
            With the columns of ``fit``.

        Returns
        -------
        features : pandas.DataFrame
        """
        check_is_fitted(self)
        parts = []
        for beams in self._beams.values():
            ranges = X[beams].to_numpy(np.float64)
            previous = np.vstack([ranges[:1], ranges[:-1]])
            if self.mode == "difference":
                with np.errstate(invalid="ignore"):
                    delta = np.clip(ranges - previous, -self.clip, self.clip)
                parts.append(np.nan_to_num(delta, nan=0.0))
            else:
                parts += [ranges, previous]
        poses = synced_poses(X, self.odometry, "MotionFeatures input")
        parts.append(geometry.increments(poses))
        return pd.DataFrame(np.hstack(parts), columns=self.columns_, index=X.index)
