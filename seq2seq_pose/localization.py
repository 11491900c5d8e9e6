"""Localization by integrated motion: the recommended estimator of the toolkit.

An absolute pose — and ``pose - odometry``, the drift accumulated since the
start — is not a function of the current scan anywhere outside the places
seen in training, so a model that learns it cannot transfer to a new path.
What *is* a function of local data is the motion between consecutive scans.
:class:`PoseTracker` therefore estimates the body-frame increment of every
row and integrates it from a known start pose. It has several ways to get
the increment, and chooses among them by time-series cross-validation on the
training span (``selected_``), so that where the odometry is already the
best it keeps the odometry:

- ``"odometry"``: the raw odometry increments;
- ``"calibrated odometry"``: the odometry increments with a learned linear
  correction ``u + A u``;
- ``"scan matching"``: scan-to-local-map registration
  (:class:`~seq2seq_pose.scan_matching.ScanMatcher`), falling back to the
  odometry where a registration is not trusted;
- ``"learned"``: the matched increments with a learned linear correction from
  the matched and odometry increments (learning the residual of the matcher);
- ``"network"`` (when a ``network`` is given): the odometry increments
  plus a learned network's correction of them, from consecutive scans
  (:mod:`seq2seq_pose.motion`);
- ``"fused"``: a complementary filter, the odometry's motion pulled towards
  the matched trajectory with a gain fitted on the training rows: smooth
  odometry at short range, the matcher at long range;
- ``"map"``: the matched motion, with every scan also registered to a map of
  the training span (its scans placed at their target poses) and moved onto
  that registration where it is trusted. Where the robot comes back to a
  place it saw in training, the drift of the chain is removed (what no
  increment can do); elsewhere it is the scan matching. The map is the part
  of this model that is learned: it transfers to a new run in the same
  building, not to a new building (where the CV of a new fit decides
  again).

The corrections are fitted on windows of ``window`` rows: over a window, the
relative motion of the targets is compared with that of the integrated
increments, linearized in the correction (so that the noise of a per-row
target, e.g. a dense ground truth that follows the odometry between sparse
corrected poses, averages out), and solved by ridge least squares.

Every candidate is scored on the validation blocks of the time-series split
by a relation error (after Kümmerle et al. 2009): the motion between two rows
``h`` seconds apart, for every ``h`` in ``horizons``, compared with that of
the targets; the mean translational error (m) plus ``rotation_weight`` times
the mean rotational error (rad), averaged over the horizons.
"""

from __future__ import annotations

import time
from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context, clone
from sklearn.utils._param_validation import HasMethods, Interval
from sklearn.utils.validation import check_is_fitted

from . import geometry
from ._compat import NewParametersLoadAsDefaults
from ._warnings import warn
from .exceptions import ConfigError, DataWarning, RecordingError
from .recording import STAMP
from .scan_matching import (
    MATCH_TOPIC,
    ScanMatcher,
    _beams,
    _MapRegistration,
    _Registration,
    map_points,
    odometry_poses,
)

__all__ = [
    "CANDIDATES",
    "PoseTracker",
    "TrackerStream",
    "odometry_between",
    "relation_score",
]

CANDIDATES = (
    "odometry",
    "calibrated odometry",
    "scan matching",
    "learned",
    "fused",
    "map",
)
_NEEDS_MATCHING = {"scan matching", "learned", "fused", "map"}


def relation_score(
    stamps, truth, poses, horizons=(1.0, 10.0, 100.0), rotation_weight=1.0
):
    """Relation error of ``poses`` against ``truth`` over several horizons.

    For every horizon ``h`` (seconds) and every row ``i``, the motion to the
    first row at least ``h`` later is compared with that of ``truth``.

    Parameters
    ----------
    stamps : array-like of shape (n,)
        Increasing stamps (s).
    truth, poses : array-like of shape (n, 3)
        ``x, y, yaw`` (radians).
    horizons : sequence of float, default=(1.0, 10.0, 100.0)
        Time differences (s); those longer than the span are skipped.
    rotation_weight : float, default=1.0
        Metres per radian of rotational error.

    Returns
    -------
    score : dict
        ``score`` (the mean over the horizons of translational + weighted
        rotational error), ``trans_m`` and ``rot_deg`` per horizon.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(100.0)
    >>> truth = np.column_stack([t, 0 * t, 0 * t])
    >>> relation_score(t, truth, truth)["score"]
    0.0
    """
    t = np.asarray(stamps, np.float64)
    truth, poses = np.asarray(truth, np.float64), np.asarray(poses, np.float64)
    trans, rot = {}, {}
    for h in horizons:
        j = np.searchsorted(t, t + h)
        i = np.flatnonzero(j < len(t))
        if i.size == 0:
            continue
        j = j[i]
        err = geometry.relative(
            geometry.relative(truth[i], truth[j]),
            geometry.relative(poses[i], poses[j]),
        )
        trans[h] = float(np.hypot(err[:, 0], err[:, 1]).mean())
        rot[h] = float(np.abs(err[:, 2]).mean())
    if not trans:
        return {"score": np.inf, "trans_m": {}, "rot_deg": {}}
    score = float(np.mean([trans[h] + rotation_weight * rot[h] for h in trans]))
    return {
        "score": score,
        "trans_m": trans,
        "rot_deg": {h: float(np.degrees(r)) for h, r in rot.items()},
    }


def odometry_between(odometry: pd.DataFrame, t0: float, t1: float) -> np.ndarray:
    """Body-frame motion ``(dx, dy, dyaw)`` of an odometry topic from ``t0`` to ``t1``.

    The topic (``stamp, x, y`` and ``yaw`` or a quaternion) is interpolated
    linearly, yaw unwrapped, and held at its ends.

    Examples
    --------
    >>> import pandas as pd
    >>> odom = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                      "yaw": [0.0, 0.0]})
    >>> odometry_between(odom, 0.0, 0.5).tolist()
    [0.5, 0.0, 0.0]
    """
    from .io._ground_truth import pose_frame_of

    poses = pose_frame_of(odometry, "odometry")
    stamps = poses[STAMP].to_numpy(np.float64)
    values = poses[["x", "y", "yaw"]].to_numpy(np.float64, copy=True)
    values[:, 2] = np.unwrap(values[:, 2])
    at = np.column_stack([np.interp([t0, t1], stamps, v) for v in values.T])
    return geometry.relative(at[0], at[1])


def _fit_correction(base, features, truth, window, alpha):
    """``A`` (3 x p) so that ``base + features @ A.T`` moves like ``truth``.

    Over each block of ``window`` rows, the relative motion of ``truth`` is
    compared with that of the integrated ``base`` increments; a correction
    ``delta_k = A f_k`` of row ``k`` moves the block's end (in the frame of
    its start) by ``J_k delta_k`` to first order, with ``J_k = [[R(phi),
    perp(p_end - p_k)], [0, 0, 1]]``: linear in ``A``.
    """
    n, p = features.shape
    rows, rhs = [], []
    for a in range(0, n - window, window):
        b = a + window
        local = geometry.integrate(np.zeros(3), base[a : b + 1])  # frame of row a
        want = geometry.relative(truth[a], truth[b])
        have = local[-1]
        e = np.array(
            [*(want[:2] - have[:2]), geometry.angle_difference(want[2], have[2])]
        )
        k = np.arange(1, window + 1)
        phi = local[k - 1, 2]  # heading before each step
        c, s = np.cos(phi), np.sin(phi)
        lever = local[-1, :2] - local[k, :2]
        J = np.zeros((window, 3, 3))
        J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1] = c, -s, s, c
        J[:, 0, 2], J[:, 1, 2] = -lever[:, 1], lever[:, 0]
        J[:, 2, 2] = 1.0
        design = np.einsum("kij,kq->ijq", J, features[a + 1 : b + 1]).reshape(3, 3 * p)
        rows.append(design)
        rhs.append(e)
    if not rows:
        return np.zeros((3, p))
    D, e = np.vstack(rows), np.concatenate(rhs)
    scale = np.sqrt((D**2).mean(axis=0))
    scale[scale < 1e-12] = 1.0  # a feature that never moves (dy of a diff drive)
    Ds = D / scale
    gram = Ds.T @ Ds + alpha * len(e) * np.eye(Ds.shape[1])
    coef = np.linalg.lstsq(gram, Ds.T @ e, rcond=None)[0]
    return (coef / scale).reshape(3, p)


_GAINS = (0.01, 0.03, 0.1, 0.3)  # of the complementary filter ("fused")


def _complementary(odom, match, ok, gain):
    """Increments of a complementary filter: odometry at short range, matching at long.

    Each row moves the pose by the odometry increment, then pulls it by
    ``gain`` of the way towards the matched chain (both chains start at the
    same pose; rows whose registration was not trusted pull nothing): the
    odometry's smooth short-range motion, the matcher's long-range drift.
    """
    n = len(odom)
    fused, matched = np.zeros((n, 3)), geometry.integrate(np.zeros(3), match)
    pose = np.zeros(3)
    for k in range(1, n):
        pose = geometry.compose(pose, odom[k])
        if ok[k]:
            pose = geometry.compose(pose, gain * geometry.relative(pose, matched[k]))
        fused[k] = pose
    return geometry.increments(fused)


class _Method:
    """One way to get increments: ``fit(data, truth, rows)``, then
    ``increments(data, rows)``."""

    # Defaults of attributes added later: a method in an older model file
    # has none of them.
    points = None
    map_distance = 0.2

    def __init__(
        self,
        name,
        window,
        alpha,
        horizons=(1.0, 10.0),
        network=None,
        map_distance=0.2,
    ):
        self.name, self.window, self.alpha = name, window, alpha
        self.map_distance = map_distance
        self.horizons = horizons
        self.A, self.gain = None, None
        self.network, self.net = network, None
        self.points = None  # of the "map" candidate: (m, 2)

    def _parts(self, data, rows):
        odom, match = data["odom"][rows], data.get("match")
        match = None if match is None else match[rows]
        if self.name == "odometry":
            return odom, None
        if self.name == "calibrated odometry":
            return odom, odom
        if self.name == "scan matching":
            return match, None
        if self.name == "learned":
            return match, np.hstack([match, odom])
        return odom, None  # fused: the filter below

    def fit(self, data, truth, rows, stamps=None):
        if self.name == "map":
            matcher = data["matcher"]
            self.points = map_points(
                data["ranges"][rows], truth[rows], matcher._params(), matcher.geometry_
            )
            return self
        if self.name == "network":
            # The network learns the correction of the odometry increment.
            target = geometry.increments(truth[rows]) - data["odom"][rows]
            target[0] = 0.0
            target[:, 2] = geometry.wrap_angle(target[:, 2])
            self.net = clone(self.network).fit(data["X"].iloc[rows], target)
            return self
        if self.name == "fused":
            # The gain that scores best on the fitting rows themselves.
            t = np.arange(len(rows), dtype=float) if stamps is None else stamps[rows]
            scores = {}
            for gain in _GAINS:
                self.gain = gain
                poses = geometry.integrate(truth[rows[0]], self.increments(data, rows))
                scores[gain] = relation_score(t, truth[rows], poses, self.horizons)[
                    "score"
                ]
            self.gain = min(scores, key=scores.get)
            return self
        base, features = self._parts(data, rows)
        if features is not None:
            self.A = _fit_correction(
                base, features, truth[rows], self.window, self.alpha
            )
        return self

    def poses(self, data, rows, start):
        """Poses of ``rows`` from the pose ``start`` of the first."""
        if self.name != "map":
            return geometry.integrate(start, self.increments(data, rows))
        localizer = self.localizer(data["matcher"], data["ranges"].shape[1])
        ranges, match = data["ranges"][rows], data["match"][rows]
        poses = np.empty((len(rows), 3))
        poses[0] = pose = np.asarray(start, np.float64)
        for k in range(1, len(rows)):
            pose, _ = localizer.correct(ranges[k], geometry.compose(pose, match[k]))
            poses[k] = pose
        return poses

    def localizer(self, matcher, n_beams) -> _MapRegistration:
        params = {**matcher._params(), "max_correspondence_distance": self.map_distance}
        return _MapRegistration(params, matcher.geometry_, n_beams, self.points)

    def increments(self, data, rows):
        if self.name == "map":  # the chain it corrects
            return data["match"][rows]
        if self.name == "network":
            correction = np.asarray(self.net.predict(data["X"].iloc[rows]), float)
            return data["odom"][rows] + correction.reshape(len(rows), 3)
        if self.name == "fused":
            return _complementary(
                data["odom"][rows], data["match"][rows], data["ok"][rows], self.gain
            )
        base, features = self._parts(data, rows)
        if features is None:
            return base
        return base + features @ self.A.T

    def summary(self):
        if self.points is not None:
            return {"map_points": len(self.points)}
        if self.gain is not None:
            return {"gain": self.gain}
        return None if self.A is None else {"A": np.round(self.A, 6).tolist()}


class PoseTracker(NewParametersLoadAsDefaults, RegressorMixin, BaseEstimator):
    """Poses by integrated body-frame motion, the method chosen by time-series CV.

    Parameters
    ----------
    matcher : ScanMatcher, list of ScanMatcher or None, default=None
        The scan matcher of the matching candidates; None is
        ``ScanMatcher()``. With several, every matching candidate is scored
        with each (``"scan matching (matcher 1)"``, ...), so the matcher's
        settings are chosen on the training span too.
    candidates : sequence of str or None, default=None
        Among :data:`CANDIDATES`; None is all of them.
    odometry : str, default="odom"
        Odometry topic of the synchronized frame.
    n_splits : int, default=3
        Time-series folds: the training rows are cut into ``n_splits + 1``
        consecutive blocks; fold ``i`` fits on blocks ``0..i-1`` and scores
        block ``i``.
    horizons : sequence of float, default=(1.0, 10.0, 100.0)
        Relation horizons (s) of the score, see :func:`relation_score`.
    rotation_weight : float, default=1.0
        Metres per radian in the score.
    window : int, default=25
        Rows per block in the fit of the corrections.
    alpha : float, default=1e-3
        Ridge penalty of the corrections (on standardized features).
    network : estimator or None, default=None
        A regressor from the synchronized frame to the correction of the
        odometry increment (``(n, 3)``, :func:`~seq2seq_pose.motion.motion_targets`),
        e.g. :func:`~seq2seq_pose.pipelines.make_motion_pipeline`; when given,
        the ``"network"`` candidate (the odometry increments plus its
        correction) joins the others. It is fitted once per fold, so it
        multiplies the fitting time.
    map_distance : float, default=0.2
        Correspondence distance (m) of the ``"map"`` candidate's registration
        of each scan to the map of the training span (also its inlier
        distance): wide enough to take in the drift of the matched chain
        where the robot comes back into the map, narrow enough not to pull a
        scan onto a neighbouring wall. 0.2 m scored best of 0.1, 0.2 and
        0.3 m in the time-series CV of the Intel lab's training span, with
        either matcher setting of ``make_model(preset="best")``.

    Attributes
    ----------
    selected_ : str
        The candidate chosen (lowest mean validation score), with its matcher
        index when several are given.
    cv_results_ : dict
        Per candidate: ``score`` (mean), ``fold_scores``, and the per-horizon
        errors of the folds.
    correction_ : dict or None
        What the chosen candidate fitted, refitted on all rows: its
        correction matrix ``{"A": ...}``, the filter's ``{"gain": ...}``, or
        the size of the map ``{"map_points": ...}``.
    map_points_ : ndarray of shape (m, 2) or None
        The map of the training span (``x, y`` in the targets' frame, m),
        when ``"map"`` is chosen.
    matcher_ : ScanMatcher or None
        Fitted, when the chosen candidate uses scan matching.
    fit_seconds_ : dict
        Wall time of the matching pass and of the selection.

    Examples
    --------
    >>> import numpy as np
    >>> from seq2seq_pose import SyncTopics
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> run = make_monarch_run(duration=30.0, random_state=0)
    >>> X = SyncTopics(reference="scan2", method="linear").fit_transform(
    ...     {t: run[t] for t in ("scan2", "odom", "ground_truth")})
    >>> y = X[["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]].to_numpy()
    >>> tracker = PoseTracker(candidates=["odometry", "calibrated odometry"],
    ...                       horizons=(1.0, 5.0)).fit(X, y)
    >>> tracker.selected_ in ("odometry", "calibrated odometry")
    True
    >>> tracker.predict(X, start=y[0]).shape == (len(X), 3)
    True
    """

    _parameter_constraints = {
        "matcher": [HasMethods(["fit", "transform"]), list, tuple, None],
        "candidates": [list, tuple, None],
        "odometry": [str],
        "n_splits": [Interval(Integral, 1, None, closed="left")],
        "horizons": [list, tuple],
        "rotation_weight": [Interval(Real, 0, None, closed="left")],
        "window": [Interval(Integral, 2, None, closed="left")],
        "alpha": [Interval(Real, 0, None, closed="left")],
        "network": [HasMethods(["fit", "predict"]), None],
        "map_distance": [Interval(Real, 0, None, closed="neither")],
    }

    # PoseModel gives the start pose of the predicted span to predict().
    predicts_from_start = True

    def __init__(
        self,
        *,
        matcher=None,
        candidates=None,
        odometry="odom",
        n_splits=3,
        horizons=(1.0, 10.0, 100.0),
        rotation_weight=1.0,
        window=25,
        alpha=1e-3,
        network=None,
        map_distance=0.2,
    ):
        self.matcher = matcher
        self.candidates = candidates
        self.odometry = odometry
        self.n_splits = n_splits
        self.horizons = horizons
        self.rotation_weight = rotation_weight
        self.window = window
        self.alpha = alpha
        self.network = network
        self.map_distance = map_distance

    def _candidates(self) -> list[str]:
        known = [*CANDIDATES, "network"]
        if self.candidates is None:
            names = [*CANDIDATES, *(["network"] if self.network is not None else [])]
        else:
            names = list(self.candidates)
        unknown = [c for c in names if c not in known]
        if unknown or not names:
            raise ConfigError(
                f"PoseTracker: candidates must be a non-empty subset of "
                f"{known}; got {self.candidates!r}"
            )
        if "network" in names and self.network is None:
            raise ConfigError(
                "PoseTracker: the 'network' candidate needs network=... (e.g. "
                "pipelines.make_motion_pipeline())"
            )
        return names

    def _keep(
        self, X, selected, options, data, matchers=(None,), truth=None, stamps=None
    ):
        """Refit the selected candidate on all rows; set the fitted attributes."""
        self.selected_ = selected
        name, j = options[selected]
        self.method_ = self._method(name)
        self.method_.fit(data[j], truth, np.arange(len(X)), stamps)
        self.correction_ = self.method_.summary()
        self.matcher_ = matchers[j] if name in _NEEDS_MATCHING else None
        self.n_features_in_ = X.shape[1]
        self.feature_names_in_ = np.asarray(X.columns, dtype=object)
        return self

    def _method(self, name: str) -> _Method:
        return _Method(
            name,
            self.window,
            self.alpha,
            self.horizons,
            self.network,
            self.map_distance,
        )

    def _matchers(self) -> list:
        if self.matcher is None:
            return [ScanMatcher()]
        if isinstance(self.matcher, (list, tuple)):
            if not self.matcher:
                raise ConfigError("PoseTracker: matcher=[] names no scan matcher")
            return list(self.matcher)
        return [self.matcher]

    def _data(self, X, matcher=None) -> dict:
        data = {"odom": geometry.increments(odometry_poses(X, self.odometry)), "X": X}
        if matcher is not None:
            out = matcher.transform(X)
            data["match"] = out[
                [f"{MATCH_TOPIC}.{f}" for f in ("dx", "dy", "dyaw")]
            ].to_numpy()
            data["ok"] = out[f"{MATCH_TOPIC}.ok"].to_numpy()
            data["ranges"] = X[_beams(X.columns, matcher.scan_)].to_numpy(np.float64)
            data["matcher"] = matcher
        return data

    @staticmethod
    def _stamps(X) -> np.ndarray:
        if STAMP in X.columns:
            return X[STAMP].to_numpy(np.float64)
        return np.arange(len(X), dtype=np.float64)

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y):
        """Score every candidate on time-series folds, keep the best, refit it.

        Parameters
        ----------
        X : pandas.DataFrame
            Synchronized frame (laser and odometry topics), rows in time order.
        y : array-like of shape (n, 3)
            Target poses ``x, y, yaw`` (radians) on the rows of ``X``.

        Returns
        -------
        self : PoseTracker
        """
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "PoseTracker needs a synchronized pandas.DataFrame, got "
                f"{type(X).__name__}"
            )
        truth = np.asarray(y, np.float64)
        if truth.shape != (len(X), 3) or not np.isfinite(truth).all():
            raise RecordingError(
                f"PoseTracker: y must be {len(X)} finite rows of x, y, yaw "
                f"(radians); got shape {truth.shape}"
            )
        names = self._candidates()
        self.fit_seconds_, self.cv_results_ = {}, {}
        # As many folds as the rows allow, up to n_splits: a short recording
        # still gets a validated choice rather than an error.
        n_splits = min(self.n_splits, len(X) // (2 * self.window) - 1)
        if n_splits < 1:
            if "odometry" not in names:
                raise RecordingError(
                    f"PoseTracker: {len(X)} rows are too few to validate on: one "
                    f"fold needs {4 * self.window} rows (window={self.window})"
                )
            # Nothing can be validated: the odometry, which needs no fit, is
            # the one choice that does no harm.
            warn(
                f"PoseTracker: {len(X)} rows are too few to validate on (one "
                f"fold needs {4 * self.window}); keeping the odometry",
                DataWarning,
            )
            options = {"odometry": ("odometry", 0)}
            return self._keep(X, "odometry", options, [self._data(X)], truth=truth)
        if n_splits < self.n_splits:
            warn(
                f"PoseTracker: {len(X)} rows allow {n_splits} time-series "
                f"fold(s) of at least {2 * self.window} rows, not n_splits="
                f"{self.n_splits}",
                DataWarning,
            )
        blocks = np.array_split(np.arange(len(X)), n_splits + 1)
        start = time.perf_counter()
        matchers = [None]
        if _NEEDS_MATCHING & set(names):
            matchers = [
                clone(m).set_params(odometry=self.odometry).fit(X)
                for m in self._matchers()
            ]
        data = [self._data(X, m) for m in matchers]
        self.fit_seconds_["matching"] = time.perf_counter() - start
        start = time.perf_counter()
        stamps = self._stamps(X)
        options = {}  # label -> (candidate, matcher index)
        for name in names:
            uses = range(len(matchers)) if name in _NEEDS_MATCHING else [0]
            for j in uses:
                label = name if len(uses) == 1 else f"{name} (matcher {j})"
                options[label] = (name, j)
                folds = []
                for i in range(1, len(blocks)):
                    train, val = np.concatenate(blocks[:i]), blocks[i]
                    method = self._method(name)
                    method.fit(data[j], truth, train, stamps)
                    poses = method.poses(data[j], val, truth[val[0]])
                    folds.append(
                        relation_score(
                            stamps[val],
                            truth[val],
                            poses,
                            self.horizons,
                            self.rotation_weight,
                        )
                    )
                self.cv_results_[label] = {
                    "score": float(np.mean([f["score"] for f in folds])),
                    "fold_scores": [f["score"] for f in folds],
                    "folds": folds,
                }
        # Ties go to the earlier (simpler) candidate: odometry first.
        selected = min(options, key=lambda c: self.cv_results_[c]["score"])
        self._keep(X, selected, options, data, matchers, truth, stamps)
        self.fit_seconds_["selection"] = time.perf_counter() - start
        return self

    @property
    def map_points_(self):
        check_is_fitted(self)
        return self.method_.points

    def predict_increments(self, X, start=None) -> np.ndarray:
        """Body-frame increments ``dx, dy, dyaw`` of every row (row 0: zero).

        ``start`` (the pose of row 0, None: its odometry pose) matters only
        to the ``"map"`` candidate, whose registrations to the map depend on
        where the run starts in it.
        """
        check_is_fitted(self)
        if self.method_.name == "map":
            return geometry.increments(self.predict(X, start=start))
        data = self._data(X, self.matcher_)
        return self.method_.increments(data, np.arange(len(X)))

    def predict(self, X, start=None) -> np.ndarray:
        """Poses ``x, y, yaw`` (radians) integrated from ``start``.

        Parameters
        ----------
        X : pandas.DataFrame
            Synchronized frame, rows in time order (one run).
        start : array-like of shape (3,) or None, default=None
            Pose of row 0; None is the odometry pose of row 0 (the result is
            then in the odometry's frame).

        Returns
        -------
        poses : ndarray of shape (n, 3)
        """
        check_is_fitted(self)
        if start is None:
            start = odometry_poses(X.iloc[:1], self.odometry)[0]
        data = self._data(X, self.matcher_)
        start = np.asarray(start, np.float64).reshape(3)
        return self.method_.poses(data, np.arange(len(X)), start)

    def stream(self, start) -> TrackerStream:
        """An online tracker: one scan and odometry pose in, one pose out.

        Parameters
        ----------
        start : array-like of shape (3,)
            The pose of the first row.

        Returns
        -------
        stream : TrackerStream
            Its ``update(ranges, odometry_pose)`` gives the poses
            :meth:`predict` gives for the same rows (to rounding).
        """
        check_is_fitted(self)
        return TrackerStream(self, start)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.target_tags.multi_output = True
        return tags


class TrackerStream:
    """A fitted :class:`PoseTracker` run online, row by row (see ``stream``).

    Each ``update`` registers the scan against the matcher's local map (when
    the selected method matches), moves the pose by the selected method's
    increment (for ``"map"``, then registers it to the map of the training
    span) and returns it: what a ROS laser callback calls with the latest
    odometry pose. The ``"network"`` candidate reads windows of rows and is
    not streamed.

    Examples
    --------
    >>> import numpy as np
    >>> from seq2seq_pose import SyncTopics
    >>> from seq2seq_pose.datasets import make_monarch_run
    >>> run = make_monarch_run(duration=20.0, random_state=0)
    >>> X = SyncTopics(reference="scan2", method="linear").fit_transform(
    ...     {t: run[t] for t in ("scan2", "odom", "ground_truth")})
    >>> y = X[["ground_truth.x", "ground_truth.y", "ground_truth.yaw"]].to_numpy()
    >>> tracker = PoseTracker(candidates=["odometry"], horizons=(1.0,)).fit(X, y)
    >>> stream = tracker.stream(start=y[0])
    >>> odom = odometry_poses(X)
    >>> ranges = X.filter(like="scan2.range_").to_numpy()
    >>> poses = [stream.update(r, o) for r, o in zip(ranges, odom)]
    >>> bool(np.allclose(poses, tracker.predict(X, start=y[0])))
    True
    """

    def __init__(self, tracker: PoseTracker, start):
        method = tracker.method_
        if method.name == "network":
            raise ConfigError(
                "PoseTracker.stream: the 'network' candidate reads windows of "
                "rows; predict offline, or refit with other candidates"
            )
        self.method = method
        self.start = np.asarray(start, np.float64).reshape(3)
        self.registration = None
        if tracker.matcher_ is not None:
            self.registration = (tracker.matcher_._params(), tracker.matcher_.geometry_)
        self.matcher = tracker.matcher_
        self._map = None  # built on the first scan, which gives the beam count
        self.reset()

    def reset(self) -> TrackerStream:
        """Start again at the start pose (a new run)."""
        self.pose = self.start.copy()
        self.fused = np.zeros(3)  # the complementary filter's chain
        self.matched = np.zeros(3)  # the matcher's chain
        self.odometry = None
        self.rows = 0
        self._matcher = None
        return self

    def update(self, ranges, odometry_pose) -> np.ndarray:
        """The pose after one more row: its scan ranges and odometry pose.

        Parameters
        ----------
        ranges : array-like of shape (n_beams,)
            The scan of the matcher's laser (ignored when no matching is
            selected).
        odometry_pose : array-like of shape (3,)
            ``x, y, yaw`` (radians) of the odometry at the scan.

        Returns
        -------
        pose : ndarray of shape (3,)
            ``x, y, yaw`` (radians).
        """
        odom = np.asarray(odometry_pose, np.float64).reshape(3)
        u_odom = (
            np.zeros(3)
            if self.odometry is None
            else geometry.relative(self.odometry, odom)
        )
        self.odometry = odom
        data = {"odom": u_odom[None]}
        if self.registration is not None:
            if self._matcher is None:
                params, geometry_ = self.registration
                self._matcher = _Registration(params, geometry_, len(ranges))
            u_match, _, ok = self._matcher.step(np.asarray(ranges, float), u_odom)
            data.update(match=u_match[None], ok=np.array([float(ok)]))
        if self.method.name == "map":
            if self._map is None:
                self._map = self.method.localizer(self.matcher, len(ranges))
            if self.rows > 0:  # row 0 is the start pose
                guess = geometry.compose(self.pose, data["match"][0])
                self.pose, _ = self._map.correct(np.asarray(ranges, float), guess)
            self.rows += 1
            return self.pose.copy()
        if self.method.name == "fused":
            self.fused = geometry.compose(self.fused, u_odom)
            self.matched = geometry.compose(self.matched, data["match"][0])
            if data["ok"][0]:
                pull = self.method.gain * geometry.relative(self.fused, self.matched)
                self.fused = geometry.compose(self.fused, pull)
            self.pose = geometry.compose(self.start, self.fused)
        else:
            step = self.method.increments(data, np.arange(1))[0]
            self.pose = geometry.compose(self.pose, step)
        return self.pose.copy()
