"""Registration trust learned on the training span: a classifier of registrations.

The fixed tests of a registration (converged, ``min_inlier_ratio`` of the
points within the distance, a small residual, a bounded correction) are one
rule for every building. :class:`RegistrationTrust` learns instead, from the
registrations of the training span, which ones agreed with the targets, on
what every registration already has (:data:`TRUST_FEATURES`):

- ``converged``: whether small_gicp converged (0 or 1);
- ``inliers``: small_gicp's share of the (downsampled) scan points with a map
  point within the narrow distance;
- ``fitness``: the mean squared distance (m²) of those scan points to their
  nearest map point, over the points within the distance;
- ``overlap``: the share of the scan points with a map point within three
  times the distance (a scan that sees a new room has a low overlap and a
  good fit; a scan on the wrong wall a high overlap and a poor fit);
- ``hessian_min``: the smallest eigenvalue of the translation block of the
  point-to-line normal matrix of the inlier points, per point (0 in a
  corridor, whose length no line constrains; 0.5 where lines of every
  direction are seen);
- ``hessian_cond``: log10 of the condition number of the full normal matrix
  (x, y, yaw);
- ``correction_m``, ``correction_rad``: how far the registration moved its
  guess;
- ``points``: the number of scan points.

The tracker labels each registration the fixed tests trust by whether it
agreed with the targets (:func:`trust_labels`) and lets the classifier veto
them only where the time-series cross-validation of the training span
scores better with it (``PoseTracker.fit_summary_["trust"]``). A veto, not a
replacement: a classifier that also admitted what the fixed tests reject
validated marginally better on Intel's training folds and admitted wrong
map registrations in places its map had not seen, metres off on the test
span; the fixed tests bound what a registration may be, the classifier
learns which of those to doubt.
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin, _fit_context
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from .. import geometry

__all__ = [
    "LABEL_TOLERANCE",
    "TRUST_FEATURES",
    "RegistrationTrust",
    "registration_features",
    "trust_labels",
    "trust_tolerance",
]

TRUST_FEATURES = (
    "converged",
    "inliers",
    "fitness",
    "overlap",
    "hessian_min",
    "hessian_cond",
    "correction_m",
    "correction_rad",
    "points",
)
# Features spread over decades: the classifier reads their logarithm.
_LOG = {"fitness": 1e-6, "correction_m": 1e-3, "correction_rad": 1e-4, "points": 1.0}
# A registration agrees with the targets within this (m, rad).
LABEL_TOLERANCE = (0.1, np.radians(2.0))
# The overlap counts scan points within this many times the distance.
_OVERLAP = 3.0
# Neighbouring beams farther apart than this (m) do not share a line.
_EDGE = 0.5


def registration_features(result, n_source, tree, points, matched, guess, distance):
    """The :data:`TRUST_FEATURES` of one registration, as an array.

    Parameters
    ----------
    result : small_gicp.RegistrationResult
        The registration (its ``converged``, ``num_inliers``).
    n_source : int
        Downsampled points of the scan (small_gicp's inlier share).
    tree : small_gicp.KdTree
        The map's search tree.
    points : ndarray of shape (m, 3)
        The scan's points in the laser frame, in beam order (z = 0).
    matched, guess : ndarray of shape (3,)
        The registered laser pose in the map's frame, and its guess.
    distance : float
        The narrow correspondence distance (m) of the registration.

    Returns
    -------
    features : ndarray of shape (len(TRUST_FEATURES),)
    """
    # Written out element by element: this runs once per registration, and
    # numpy's per-call overhead would cost more than the registration.
    x, y = points[:, 0], points[:, 1]
    c, s = np.cos(matched[2]), np.sin(matched[2])
    placed = np.zeros_like(points)
    placed[:, 0] = c * x - s * y + matched[0]
    placed[:, 1] = s * x + c * y + matched[1]
    _, sq = tree.batch_nearest_neighbor_search(placed)
    sq = np.asarray(sq, np.float64)
    near = sq <= distance * distance
    n_near = int(near.sum())
    # Line normals through the neighbouring beams (beam order), at the
    # inlier points; rows of d(residual)/d(x, y, yaw) in the scan's frame
    # (the eigenvalues do not depend on the frame).
    tx, ty = x[2:] - x[:-2], y[2:] - y[:-2]
    length = np.sqrt(tx * tx + ty * ty)
    use = near[1:-1] & (length > 1e-9) & (length < 2 * _EDGE)
    lowest, cond = 0.0, 12.0
    if use.sum() >= 3:
        inv = 1.0 / length[use]
        nx, ny = -ty[use] * inv, tx[use] * inv
        r = ny * x[1:-1][use] - nx * y[1:-1][use]
        k = 1.0 / len(nx)
        a, b, d = (nx @ nx) * k, (nx @ ny) * k, (ny @ ny) * k
        e, f, g = (nx @ r) * k, (ny @ r) * k, (r @ r) * k
        lowest = 0.5 * (a + d) - np.sqrt(0.25 * (a - d) ** 2 + b * b)
        eig = np.linalg.eigvalsh(np.array([[a, b, e], [b, d, f], [e, f, g]]))
        cond = float(np.log10(eig[-1] / max(eig[0], 1e-12)))
    correction = geometry.relative(guess, matched)
    return np.array(
        [
            float(result.converged),
            max(result.num_inliers, 0) / max(n_source, 1),
            float(sq[near].mean()) if n_near else distance**2,
            float((sq <= (_OVERLAP * distance) ** 2).mean()) if len(sq) else 0.0,
            max(float(lowest), 0.0),
            cond,
            float(np.hypot(correction[0], correction[1])),
            float(abs(correction[2])),
            float(len(points)),
        ]
    )


def trust_labels(measured, truth, tolerance=LABEL_TOLERANCE) -> np.ndarray:
    """Whether each registered pose agreed with its target pose.

    Parameters
    ----------
    measured, truth : array-like of shape (n, 3)
        The registered poses (or relative poses) and the targets', ``x, y,
        yaw`` (radians).
    tolerance : tuple of 2 float, default=LABEL_TOLERANCE
        Largest translation (m) and rotation (rad) error of an agreeing
        registration (0.1 m and 2°).

    Returns
    -------
    labels : ndarray of shape (n,) of bool

    Examples
    --------
    >>> trust_labels([[1.0, 0.0, 0.0], [1.5, 0.0, 0.0]],
    ...              [[1.02, 0.0, 0.0], [1.0, 0.0, 0.0]]).tolist()
    [True, False]
    """
    measured = np.asarray(measured, np.float64).reshape(-1, 3)
    truth = np.asarray(truth, np.float64).reshape(-1, 3)
    error = geometry.relative(truth, measured)
    return (np.hypot(error[:, 0], error[:, 1]) <= tolerance[0]) & (
        np.abs(error[:, 2]) <= tolerance[1]
    )


class RegistrationTrust(ClassifierMixin, BaseEstimator):
    """Which registrations to trust: a logistic regression on their features.

    Standardized features (the logarithm of ``fitness``, ``correction_m``,
    ``correction_rad`` and ``points`` where the columns are named so) into a
    logistic regression: cheap to fit on thousands of registrations and to
    apply to one per scan online (:meth:`trusted_one` reads the fitted
    coefficients directly).

    Parameters
    ----------
    C : float, default=1.0
        Inverse L2 penalty of the logistic regression.
    threshold : float, default=0.5
        A registration is trusted when its probability of agreeing is at
        least this.
    class_weight : {"balanced"}, dict or None, default=None
        Weights of the classes in the fit (``LogisticRegression``'s).
    random_state : int, RandomState instance or None, default=None
        Passed to the logistic regression (its solver is deterministic;
        kept for the scikit-learn contract of the models that use one).

    Attributes
    ----------
    classes_ : ndarray of shape (2,)
        The labels seen in ``fit`` (False, True for :func:`trust_labels`).
    model_ : LogisticRegression
        The fitted regression, on the standardized features.
    scaler_ : StandardScaler
        The standardization.
    n_features_in_ : int
    feature_names_in_ : ndarray of str
        The columns of ``X`` in ``fit`` (when a DataFrame).

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> rng = np.random.default_rng(0)
    >>> good = rng.random(50) < 0.5
    >>> X = pd.DataFrame({"inliers": np.where(good, 0.9, 0.3) + 0.05 * rng.random(50),
    ...                   "fitness": np.where(good, 1e-3, 1e-2)})
    >>> trust = RegistrationTrust(random_state=0).fit(X, good)
    >>> bool((trust.predict(X) == good).all())
    True
    >>> list(trust.get_feature_names_out())
    ['inliers', 'fitness']
    """

    _parameter_constraints = {
        "C": [Interval(Real, 0, None, closed="neither")],
        "threshold": [Interval(Real, 0, 1, closed="both")],
        "class_weight": [StrOptions({"balanced"}), dict, None],
        "random_state": ["random_state", Integral, None],
    }

    def __init__(self, *, C=1.0, threshold=0.5, class_weight=None, random_state=None):
        self.C = C
        self.threshold = threshold
        self.class_weight = class_weight
        self.random_state = random_state

    def _logs(self) -> tuple[np.ndarray, np.ndarray]:
        names = getattr(self, "feature_names_in_", None)
        if names is None:
            return np.zeros(0, int), np.zeros(0)
        cols = [j for j, n in enumerate(names) if n in _LOG]
        return np.array(cols, int), np.array([_LOG[names[j]] for j in cols])

    def _prepare(self, X: np.ndarray) -> np.ndarray:
        X = np.array(X, np.float64)
        cols, eps = self._log_cols_
        if len(cols):
            X[:, cols] = np.log(np.maximum(X[:, cols], 0.0) + eps)
        return X

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Fit on registrations' features and whether each agreed.

        Parameters
        ----------
        X : DataFrame or array-like of shape (n, n_features)
            Features of the registrations (:data:`TRUST_FEATURES` by name).
        y : array-like of shape (n,)
            Whether each agreed with the targets (two classes).

        Returns
        -------
        self : RegistrationTrust
        """
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        self._log_cols_ = self._logs()
        Z = self._prepare(X)
        self.scaler_ = StandardScaler().fit(Z)
        self.model_ = LogisticRegression(
            C=self.C, class_weight=self.class_weight, random_state=self.random_state
        ).fit(self.scaler_.transform(Z), y)
        self.classes_ = self.model_.classes_
        return self

    def decision_function(self, X) -> np.ndarray:
        """Log-odds that each registration agrees."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return self.model_.decision_function(self.scaler_.transform(self._prepare(X)))

    def predict_proba(self, X) -> np.ndarray:
        """Probabilities of the classes (``classes_`` order) of each registration."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return self.model_.predict_proba(self.scaler_.transform(self._prepare(X)))

    def predict(self, X) -> np.ndarray:
        """The class of each registration: the second class at ``threshold``."""
        proba = self.predict_proba(X)
        if len(self.classes_) != 2:
            return self.classes_[np.argmax(proba, axis=1)]
        return self.classes_[(proba[:, 1] >= self.threshold).astype(int)]

    def trusted(self, features) -> np.ndarray:
        """Whether to trust each row of a ``(n, n_features)`` array (NaN: no).

        For labels ``False, True`` (:func:`trust_labels`): the probability of
        ``True`` at least ``threshold``.
        """
        check_is_fitted(self)
        x = np.asarray(features, np.float64).reshape(-1, self.n_features_in_)
        ok = np.isfinite(x).all(axis=1)
        if len(self.classes_) != 2:
            return np.zeros(len(x), dtype=bool)
        # The same arithmetic row by row as online (trusted_one), so that the
        # stream and the offline prediction trust the same registrations.
        z = (self._prepare(np.where(ok[:, None], x, 0.0)) - self.scaler_.mean_) / (
            self.scaler_.scale_
        )
        coef, b = self.model_.coef_[0], self.model_.intercept_[0]
        logit = np.array([float(row @ coef + b) for row in z])
        return ok & self._passes(logit)

    def _passes(self, logit):
        # p >= threshold  <=>  logit >= log(t / (1 - t)).
        t = self.threshold
        if t <= 0.0 or t >= 1.0:
            return np.full(np.shape(logit), t <= 0.0)
        return logit >= np.log(t / (1.0 - t))

    def trusted_one(self, features) -> bool:
        """:meth:`trusted` of one registration, from the coefficients (fast)."""
        check_is_fitted(self)
        x = np.asarray(features, np.float64).reshape(1, -1)
        if not np.isfinite(x).all() or len(self.classes_) != 2:
            return False
        z = (self._prepare(x)[0] - self.scaler_.mean_) / self.scaler_.scale_
        logit = float(z @ self.model_.coef_[0] + self.model_.intercept_[0])
        return bool(self._passes(logit))

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """The names of the features the classifier reads."""
        check_is_fitted(self)
        names = getattr(self, "feature_names_in_", None)
        if names is None:
            names = [f"x{j}" for j in range(self.n_features_in_)]
        return np.asarray(names, dtype=object)


def features_frame(features) -> pd.DataFrame:
    """An ``(n, len(TRUST_FEATURES))`` array as a frame with the feature names."""
    return pd.DataFrame(
        np.asarray(features, np.float64).reshape(-1, len(TRUST_FEATURES)),
        columns=list(TRUST_FEATURES),
    )


# Fewer registrations of either class than this: nothing to learn from, the
# fixed tests stay.
MIN_CLASS = 10


def fit_trust(features, labels, random_state=None):
    """A fitted :class:`RegistrationTrust`, or None when a class has too few."""
    features = np.asarray(features, np.float64).reshape(-1, len(TRUST_FEATURES))
    labels = np.asarray(labels, bool)
    keep = np.isfinite(features).all(axis=1)
    features, labels = features[keep], labels[keep]
    if min(labels.sum(), (~labels).sum()) < MIN_CLASS:
        return None
    return RegistrationTrust(random_state=random_state).fit(
        features_frame(features), labels
    )


def trust_tolerance(target_noise) -> tuple[float, float]:
    """The labels' tolerance (m, rad) for targets with the given own noise.

    :data:`LABEL_TOLERANCE` (0.1 m, 2°), widened to three sigmas of the
    targets' own noise of a relative pose (``sqrt(2)`` times the sigmas)
    where the targets are noisier: a label says whether the registration
    went wrong, not whether the target did.

    Parameters
    ----------
    target_noise : array-like of shape (2,)
        Sigmas of the targets' own noise: m per axis, rad
        (``PoseTracker.target_noise_``).

    Returns
    -------
    tolerance : tuple of 2 float
        Metres and radians, for :func:`trust_labels`.

    Examples
    --------
    >>> import numpy as np
    >>> m, rad = trust_tolerance([0.0, np.radians(1.0)])
    >>> m, round(float(np.degrees(rad)), 2)
    (0.1, 4.24)
    """
    noise = 3 * np.sqrt(2) * np.asarray(target_noise, np.float64)
    return (
        float(max(LABEL_TOLERANCE[0], noise[0])),
        float(max(LABEL_TOLERANCE[1], noise[1])),
    )


def front_labels(
    data, truth, rows, tolerance=LABEL_TOLERANCE
) -> tuple[np.ndarray, np.ndarray]:
    """Features and labels of the front end's registrations on ``rows`` that
    the fixed tests trust: its motion from the keyframe against the
    targets' (keyframes in ``rows``)."""
    rows = np.asarray(rows)
    anchor = data["candidate_anchor"][rows]
    use = (anchor >= rows[0]) & np.isfinite(data["trust_features"][rows]).all(axis=1)
    use &= data["ok"][rows] > 0
    k, a = rows[use], anchor[use]
    target = geometry.relative(truth[a], truth[k])
    labels = trust_labels(data["candidate_motion"][k], target, tolerance)
    return data["trust_features"][k], labels


def map_labels(
    tries, truth, before, tolerance=LABEL_TOLERANCE
) -> tuple[np.ndarray, np.ndarray]:
    """Features and labels of map registrations ``(row, pose, features,
    fixed verdict)`` of rows before ``before`` that the fixed tests trust:
    the registered pose against the row's target."""
    tries = [t for t in tries if t[0] < before and t[3]]
    if not tries:
        return np.zeros((0, len(TRUST_FEATURES))), np.zeros(0, bool)
    rows = np.array([t[0] for t in tries])
    poses = np.array([t[1] for t in tries])
    features = np.array([t[2] for t in tries])
    return features, trust_labels(poses, truth[rows], tolerance)


def apply_front_trust(trust, data) -> dict:
    """``data`` with the front end's trust (``ok``, ``match``, ``anchor``,
    ``anchor_motion``) where ``trust`` does not veto what the fixed tests
    trust."""
    if trust is None or "trust_features" not in data:
        return data
    ok = trust.trusted(data["trust_features"]) & (data["candidate_anchor"] >= 0)
    ok &= np.asarray(data["ok"]) > 0
    out = dict(data)
    out["ok"] = ok.astype(np.float64)
    out["match"] = np.where(ok[:, None], data["candidate_match"], data["match"])
    out["anchor"] = np.where(ok, data["candidate_anchor"], -1)
    out["anchor_motion"] = np.where(ok[:, None], data["candidate_motion"], 0.0)
    return out


def trusted_step(trust, stepper, u_match, ok, anchor):
    """One streamed row's ``(ok, u_match, anchor)`` under ``trust`` (as
    :func:`apply_front_trust` offline); ``stepper`` the ScanToLocalMap."""
    if trust is None:
        return ok, u_match, anchor
    if not ok or stepper.candidate is None:
        return False, u_match, None
    u, row, motion = stepper.candidate
    if row < 0 or not trust.trusted_one(stepper.features()):
        return False, u_match, None
    return True, u, (row, motion)
