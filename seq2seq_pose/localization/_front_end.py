"""The front end: scan-to-local-map registration, as a transformer of
synchronized frames.

Each laser row becomes 2D points (z = 0) in the laser frame, from its ranges
and the geometry SyncTopics keeps in ``frame.attrs["laser"]``. The scan is
registered to a local map — the points of the last ``keyframes`` keyframe
scans, placed at their matched poses — starting from the previous matched
pose moved by the odometry increment, first with a wide correspondence
distance (to pull in a poor guess), then with a narrow one (for accuracy).

A registration is **trusted** only when it converged, a share of at least
``min_inlier_ratio`` of the scan's points found a map point within the narrow
distance, and its correction of the odometry guess is within
``max_correction``; otherwise the row falls back to the odometry increment
(the usual failure of scan matching is a few wrong registrations that
dominate every long-range error, so catching them matters as much as the
accuracy of the good ones). After ``reset_after`` untrusted rows in a row the
map is started again from the current scan, so that one bad stretch does not
leave the matcher registering against a map it has left.

The output is one row per input row: the body-frame increments since the
previous row of the odometry (``odom.dx, odom.dy, odom.dyaw``) and of the
matcher (``match.dx, match.dy, match.dyaw``), the inlier share
(``match.inliers``) and whether the row was trusted (``match.ok``). Angles
are radians. :func:`seq2seq_pose.geometry.integrate` turns increments back
into poses.
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from .. import geometry
from .._compat import NewParametersLoadAsDefaults
from ..base import FrameTransformerMixin
from ..exceptions import ParameterError, RecordingError
from ..recording import (
    STAMP,
    column,
    is_range_field,
    laser_changes,
    laser_topics,
    split_column,
    synced_poses,
    topic_columns,
)
from ._registration import ScanToLocalMap, _backend
from ._trust import TRUST_FEATURES

__all__ = ["INCREMENT_FIELDS", "MATCH_TOPIC", "ScanMatcher", "odometry_poses"]

INCREMENT_FIELDS = ("dx", "dy", "dyaw")
MATCH_TOPIC = "match"


def odometry_poses(X: pd.DataFrame, topic: str = "odom") -> np.ndarray:
    """``(n, 3)`` odometry poses ``x, y, yaw`` (radians) of a synchronized frame
    (:func:`seq2seq_pose.recording.synced_poses`, under the matcher's name).

    Examples
    --------
    >>> import pandas as pd
    >>> X = pd.DataFrame({"odom.x": [0.0, 1.0], "odom.y": [0.0, 0.0],
    ...                   "odom.qx": 0.0, "odom.qy": 0.0,
    ...                   "odom.qz": [0.0, 1.0], "odom.qw": [1.0, 0.0]})
    >>> odometry_poses(X).round(4).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 3.1416]]
    """
    return synced_poses(X, topic)


def _beams(columns, topic: str) -> list[str]:
    """The range columns of laser ``topic``, in beam order."""
    return [
        c for c in topic_columns(columns, topic) if is_range_field(split_column(c)[1])
    ]


def _mount(mount) -> np.ndarray:
    """The laser's pose in the base frame, validated (None: the origin)."""
    if mount is None:
        return np.zeros(3)
    value = np.asarray(mount, np.float64)
    if value.shape != (3,) or not np.isfinite(value).all():
        raise ParameterError(
            f"ScanMatcher: mount must be 3 finite numbers (x, y, yaw); got {mount!r}"
        )
    return value


class ScanMatcher(NewParametersLoadAsDefaults, FrameTransformerMixin, BaseEstimator):
    """Body-frame motion of every row by scan-to-local-map registration.

    Parameters
    ----------
    scan : str or None, default=None
        Laser topic registered; None: the only laser topic of the frame (an
        error when there are several).
    odometry : str, default="odom"
        Odometry topic of the synchronized frame (``x, y`` and ``yaw`` or a
        quaternion): its increments are the initial guesses and the fallback.
    registration : {"ICP", "GICP", "PLANE_ICP"}, default="ICP"
        small_gicp's registration. Point-to-point ICP suits flat 2D points
        (GICP and point-to-plane need a surface that a flat scan lacks).
    downsampling : float, default=0.05
        Voxel size (m) of the scan and map points.
    coarse_distance : float, default=1.5
        Correspondence distance (m) of a first, wide registration from the
        odometry guess, which pulls in a poor guess; 0 never does it.
    coarse : {"always", "when_poor"}, default="always"
        Whether the wide registration always comes first, or only when the
        narrow one from the guess finds too few inliers (wide
        correspondences in a small room can bias the result).
    max_correspondence_distance : float, default=0.2
        Correspondence distance (m) of the final registration; also the
        distance within which a point counts as an inlier.
    max_range : float, default=30.0
        Beams at or beyond this range (m) are not used.
    keyframes : int, default=10
        Scans in the local map.
    keyframe_distance, keyframe_angle : float, default=0.3, 0.1745
        Motion (m, rad) since the last keyframe after which a trusted scan
        becomes a keyframe.
    min_inlier_ratio : float, default=0.6
        Share of the scan's points that must find a map point.
    max_residual : float, default=0.4
        Largest root-mean-square residual of the inliers, as a share of
        ``max_correspondence_distance``, of a trusted registration.
    max_correction : tuple of 2 float, default=(1.0, 0.6)
        Largest correction (m, rad) of the odometry guess that is trusted.
    reset_after : int, default=3
        Untrusted rows in a row after which the map restarts.
    retry : bool, default=True
        When the registration from the odometry guess is not trusted, register
        again from the matcher's own last increment (constant velocity) and
        from no motion, and keep the first that is trusted. Odometry that lags
        the scans (a few stale messages, then one catch-up jump: MIT CSAIL
        turns 85° in one row after four rows of none) otherwise gives a guess
        beyond ``max_correction``, and the row falls back to that odometry.
    max_iterations : int, default=30
        Iterations of each registration.
    mount : tuple of 3 float or None, default=None
        The laser's pose ``(x, y, yaw)`` in the base frame (m, rad), so that
        the matched laser motion becomes the base's; None is the base's own
        origin (as for the Freiburg recordings, whose laser poses are the
        robot's). :func:`~seq2seq_pose.make_model` passes the laser frame's
        ``attrs["mount"]`` when it has one.

    Attributes
    ----------
    scan_ : str
        The laser topic.
    geometry_ : dict
        Its ``angle_min, angle_increment, range_min, range_max``.
    columns_ : ndarray of str
        ``stamp`` (when the input has it), the odometry and matched
        increments, ``match.inliers`` and ``match.ok``.
    n_features_in_, feature_names_in_
        The input columns.

    Examples
    --------
    >>> from seq2seq_pose import SyncTopics
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> run = make_monarch_run(duration=10.0, random_state=0)
    >>> X = SyncTopics(reference="scan2").fit_transform(
    ...     {t: run[t] for t in ("scan2", "odom")})
    >>> out = ScanMatcher(scan="scan2").fit_transform(X)
    >>> list(out.columns)[1:4]
    ['odom.dx', 'odom.dy', 'odom.dyaw']
    >>> bool(out["match.ok"].mean() > 0.9)
    True
    """

    _parameter_constraints = {
        "scan": [str, None],
        "odometry": [str],
        "registration": [StrOptions({"ICP", "GICP", "PLANE_ICP"})],
        "downsampling": [Interval(Real, 0, None, closed="neither")],
        "coarse_distance": [Interval(Real, 0, None, closed="left")],
        "coarse": [StrOptions({"always", "when_poor"})],
        "max_correspondence_distance": [Interval(Real, 0, None, closed="neither")],
        "max_range": [Interval(Real, 0, None, closed="neither")],
        "keyframes": [Interval(Integral, 1, None, closed="left")],
        "keyframe_distance": [Interval(Real, 0, None, closed="left")],
        "keyframe_angle": [Interval(Real, 0, None, closed="left")],
        "min_inlier_ratio": [Interval(Real, 0, 1, closed="both")],
        "max_residual": [Interval(Real, 0, 1, closed="right")],
        "max_correction": [tuple, list],
        "reset_after": [Interval(Integral, 1, None, closed="left")],
        "retry": ["boolean"],
        "max_iterations": [Interval(Integral, 1, None, closed="left")],
        "mount": [tuple, list, None],
    }

    def __init__(
        self,
        *,
        scan=None,
        odometry="odom",
        registration="ICP",
        downsampling=0.05,
        coarse_distance=1.5,
        coarse="always",
        max_correspondence_distance=0.2,
        max_range=30.0,
        keyframes=10,
        keyframe_distance=0.3,
        keyframe_angle=0.1745,
        min_inlier_ratio=0.6,
        max_residual=0.4,
        max_correction=(1.0, 0.6),
        reset_after=3,
        retry=True,
        max_iterations=30,
        mount=None,
    ):
        self.scan = scan
        self.odometry = odometry
        self.registration = registration
        self.downsampling = downsampling
        self.coarse_distance = coarse_distance
        self.coarse = coarse
        self.max_correspondence_distance = max_correspondence_distance
        self.max_range = max_range
        self.keyframes = keyframes
        self.keyframe_distance = keyframe_distance
        self.keyframe_angle = keyframe_angle
        self.min_inlier_ratio = min_inlier_ratio
        self.max_residual = max_residual
        self.max_correction = max_correction
        self.reset_after = reset_after
        self.retry = retry
        self.max_iterations = max_iterations
        self.mount = mount

    def _params(self) -> dict:
        """The registration settings, read from the parameters as they are now
        (so that ``set_params`` takes effect without a refit, as for every
        other setting of the matcher)."""
        params = {
            name: getattr(self, name)
            for name in self._parameter_constraints
            if name not in ("scan", "odometry")
        }
        params["mount"] = _mount(self.mount)
        return params

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn the laser topic, its geometry and the output columns.

        Parameters
        ----------
        X : pandas.DataFrame
            A synchronized frame (:class:`~seq2seq_pose.SyncTopics`) with the
            laser and odometry topics; the laser geometry in
            ``X.attrs["laser"]``.
        y : None
            Ignored.

        Returns
        -------
        self : ScanMatcher
        """
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "ScanMatcher needs a synchronized pandas.DataFrame (the output of "
                f"SyncTopics), got {type(X).__name__}"
            )
        if len(self.max_correction) != 2:
            raise ParameterError(
                "ScanMatcher: max_correction must be (metres, radians); got "
                f"{self.max_correction!r}"
            )
        _mount(self.mount)  # validated here, read by _params
        _backend()
        lasers = laser_topics(X.columns)
        if self.scan is None:
            if len(lasers) != 1:
                raise RecordingError(
                    f"ScanMatcher: scan=None needs exactly one laser topic in the "
                    f"frame, found {lasers}; name one with scan=..."
                )
            self.scan_ = lasers[0]
        elif self.scan not in lasers:
            raise RecordingError(
                f"ScanMatcher: scan={self.scan!r} is not a laser topic of the "
                f"frame (laser topics: {lasers})"
            )
        else:
            self.scan_ = self.scan
        geometry_ = X.attrs.get("laser", {}).get(self.scan_)
        if geometry_ is None:
            raise RecordingError(
                f"ScanMatcher: no geometry of laser {self.scan_!r} in the frame's "
                "attrs['laser'] (synchronize the recording with SyncTopics)"
            )
        self.geometry_ = dict(geometry_)
        odometry_poses(X.iloc[:1], self.odometry)  # the columns are there
        self.feature_names_in_ = np.asarray(X.columns, dtype=object)
        self.n_features_in_ = len(X.columns)
        names = [
            *([STAMP] if STAMP in X.columns else []),
            *(column(self.odometry, f) for f in INCREMENT_FIELDS),
            *(column(MATCH_TOPIC, f) for f in INCREMENT_FIELDS),
            column(MATCH_TOPIC, "inliers"),
            column(MATCH_TOPIC, "ok"),
        ]
        self.columns_ = np.asarray(names, dtype=object)
        return self

    def laser_changes(self, X) -> list[str]:
        """How the laser of the frame ``X`` differs from the one fitted on
        (geometry and beam count; empty where it is the same)."""
        check_is_fitted(self)
        now = X.attrs.get("laser", {}).get(self.scan_, {})
        fitted = len(_beams(self.feature_names_in_, self.scan_))
        before = {**self.geometry_, "beams": fitted}
        after = {**now, "beams": len(_beams(X.columns, self.scan_))}
        return laser_changes(before, after)

    def register(self, X, features=True):
        """Register every row, in order, from a fresh map: the arrays.

        ``features=False`` leaves ``trust_features`` NaN (they cost about as
        much as a registration; only a learned trust reads them).

        Returns
        -------
        odometry : ndarray of shape (n, 3)
            The odometry increments of the rows.
        registered : dict
            ``match`` ``(n, 3)`` increments, ``inliers`` ``(n,)``, ``ok``
            ``(n,)`` bool, and each trusted row's ``anchor`` (the row of its
            keyframe, -1 where untrusted) and ``anchor_motion`` ``(n, 3)``
            (from that keyframe, see
            :class:`~seq2seq_pose.localization.ScanToLocalMap`); for a learned
            trust, each row's registration whether trusted or not:
            ``trust_features`` ``(n, len(TRUST_FEATURES))`` (NaN where none),
            ``candidate_match``, ``candidate_anchor`` and
            ``candidate_motion`` (as ``match``, ``anchor``, ``anchor_motion``).
        """
        check_is_fitted(self)
        ranges_cols = _beams(X.columns, self.scan_)
        expected = len(_beams(self.feature_names_in_, self.scan_))
        if len(ranges_cols) != expected:
            raise RecordingError(
                f"ScanMatcher: laser {self.scan_!r} has {len(ranges_cols)} beams "
                f"in the frame, {expected} in fit"
            )
        ranges = X[ranges_cols].to_numpy(np.float64)
        odom = geometry.increments(odometry_poses(X, self.odometry))
        registration = ScanToLocalMap(self._params(), self.geometry_, ranges.shape[1])
        n = len(X)
        out = {
            "match": np.zeros((n, 3)),
            "inliers": np.zeros(n),
            "ok": np.zeros(n, dtype=bool),
            "anchor": np.full(n, -1),
            "anchor_motion": np.zeros((n, 3)),
            "trust_features": np.full((n, len(TRUST_FEATURES)), np.nan),
            "candidate_match": np.zeros((n, 3)),
            "candidate_anchor": np.full(n, -1),
            "candidate_motion": np.zeros((n, 3)),
        }
        for k in range(n):
            out["match"][k], out["inliers"][k], out["ok"][k] = registration.step(
                ranges[k], odom[k]
            )
            if registration.anchor is not None:
                out["anchor"][k], out["anchor_motion"][k] = registration.anchor
            if registration.candidate is not None:
                if features:
                    out["trust_features"][k] = registration.features()
                u, row, motion = registration.candidate
                out["candidate_match"][k] = u
                out["candidate_anchor"][k], out["candidate_motion"][k] = row, motion
        return odom, out

    def transform(self, X):
        """Register every row, in order, from a fresh map.

        Parameters
        ----------
        X : pandas.DataFrame
            A synchronized frame with the columns of ``fit``, rows in time
            order (one run).

        Returns
        -------
        frame : pandas.DataFrame
            The columns of ``get_feature_names_out()``.
        """
        odom, registered = self.register(X)
        matched, inliers, ok = (registered[k] for k in ("match", "inliers", "ok"))
        out = {}
        if STAMP in X.columns:
            out[STAMP] = X[STAMP].to_numpy(np.float64)
        for j, f in enumerate(INCREMENT_FIELDS):
            out[column(self.odometry, f)] = odom[:, j]
        for j, f in enumerate(INCREMENT_FIELDS):
            out[column(MATCH_TOPIC, f)] = matched[:, j]
        out[column(MATCH_TOPIC, "inliers")] = inliers
        out[column(MATCH_TOPIC, "ok")] = ok.astype(np.float64)
        frame = pd.DataFrame(out, index=X.index)
        return frame[list(self.columns_)]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        return tags
