"""PoseTracker: poses by fused motion, the recommended estimator of the toolkit.

An absolute pose is not a function of the current scan outside the places
seen in training, so a model that learns it cannot transfer to a new path;
the motion between consecutive scans is. :class:`PoseTracker` estimates the
poses of a run from a known start, from several sources: the odometry, scan
matching against a local map, registrations to the map of the training span
and loop closures inside the run, fused in a pose graph whose noise models
are learned on the training span (the ``"graph"`` candidate, :mod:`._fusion`).
Simpler candidates (:mod:`._candidates`) are scored beside it by time-series
cross-validation, per time horizon, and a candidate is kept only where it is
no worse than the raw odometry at every horizon: where the odometry is the
best source, it stays. ``docs/localization.md`` explains the choices.
"""

from __future__ import annotations

import copy
import time
from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context, clone
from sklearn.utils._param_validation import HasMethods, Interval
from sklearn.utils.metaestimators import _BaseComposition
from sklearn.utils.validation import check_is_fitted

from .. import geometry
from .._compat import NewParametersLoadAsDefaults
from .._warnings import warn
from ..exceptions import DataWarning, ParameterError, RecordingError
from ..metrics import anchor_rows, anchor_spacing, relation_score
from ..recording import STAMP, motion_between
from ._candidates import NEEDS_MATCHING, SINGLE_SOURCES, _Method
from ._front_end import ScanMatcher, _beams, odometry_poses
from ._fusion import GraphCandidate
from ._noise import fit_noise_models
from ._selection import (
    choose_trust,
    fit_summary,
    fold_summary,
    learned_noise,
    time_series_blocks,
)

__all__ = ["CANDIDATES", "PoseTracker", "odometry_between", "relation_score"]

CANDIDATES = (
    *SINGLE_SOURCES,
    "graph",
    "graph without map",
    "gaussian graph",
    "untrained graph",
)
# name -> (uses the map, robust motion factors, learns its noise). The
# gaussian graph trusts its motion noise models without a robust loss: where
# the sources are never grossly wrong (a simulator, a clean building) a
# robust loss only throws information away, and the validation folds tell
# which. The untrained graph is what a model without ground truth runs
# (default noise, no map): the learned noise is kept only where the folds
# find it helps.
_GRAPHS = {
    "graph": (True, True, True),
    "graph without map": (False, True, True),
    "gaussian graph": (True, False, True),
    "untrained graph": (False, True, False),
}
# A candidate within this of the odometry at a horizon does it no harm: the
# folds' own noise (m, degrees), beside the relative harm_tolerance.
_HARM_FLOOR = (0.001, 0.01)


# The body-frame motion of an odometry topic between two stamps, under the
# name of earlier releases (the data model's home is seq2seq_pose.recording).
odometry_between = motion_between


class PoseTracker(
    NewParametersLoadAsDefaults, _BaseComposition, RegressorMixin, BaseEstimator
):
    """Poses of a run from a known start: every motion source fused, or the best one.

    Parameters
    ----------
    matchers : list of (str, ScanMatcher) or None, default=None
        Named scan matchers (the front end); every matching candidate is
        scored with each (``"graph (wide)"``, ...), so the matcher's settings
        are chosen on the training span too. Their parameters are this
        estimator's (``get_params``: ``wide__max_range``, ...). None is
        ``matcher``'s.
    matcher : ScanMatcher, list of ScanMatcher or None, default=None
        The matchers unnamed (labels ``"(matcher 0)"``, ...): the form of
        earlier releases. None with ``matchers=None`` is one ``ScanMatcher()``.
    candidates : sequence of str or None, default=None
        Among :data:`CANDIDATES` (and ``"network"``); None is all of them.
    odometry : str, default="odom"
        Odometry topic of the synchronized frame.
    n_splits : int, default=3
        Time-series folds: the training rows are cut into ``n_splits + 1``
        consecutive blocks; fold ``i`` fits on blocks ``0..i-1`` and scores
        block ``i``.
    horizons : sequence of float, default=(0.5, 1.0, 10.0, 100.0)
        Relation horizons (s) of the score, see
        :func:`~seq2seq_pose.metrics.relation_score`.
    rotation_weight : float, default=1.0
        Metres per radian in the score.
    harm_tolerance : float, default=0.05
        A candidate is kept only where its validation error at every horizon,
        in translation and in rotation, is at most ``1 + harm_tolerance``
        times the raw odometry's plus what the targets' own noise can hide
        (twice its sigma, estimated on the training span: a dense ground
        truth that follows the odometry between sparse corrections favours
        the odometry by that much; at least 1 mm and 0.01°); else the best
        candidate that is, down to the odometry itself. A target anchored on
        the odometry (:func:`~seq2seq_pose.metrics.anchor_rows`) is related
        between its corrected poses only: between them it is the odometry
        itself and can only favour it.
    window : int, default=25
        Rows per block in the fit of the linear corrections.
    alpha : float, default=1e-3
        Ridge penalty of the corrections (on standardized features).
    network : estimator or None, default=None
        A regressor from the synchronized frame to the correction of the
        odometry increment (:func:`~seq2seq_pose.motion.motion_targets`);
        when given, the ``"network"`` candidate joins the others.
    map_distance : float, default=0.2
        Correspondence distance (m) of the registration of each scan to the
        map of the training span (also its inlier distance).
    loops : dict or None, default=None
        Overrides of :data:`~seq2seq_pose.localization.LOOP_DEFAULTS` for the
        loop closures of the graph.
    robust : float, default=3.0
        Scale (in sigmas) of the Cauchy loss of the graph's motion factors
        (odometry, matcher); its map and loop factors have scale 1.
    graph_rows : int, default=6000
        Rows one pose graph holds (10 minutes of a 10 Hz laser). On longer
        runs its rows are then frozen at their smoothed poses and a new graph
        goes on from its last pose: memory and the time per row stay bounded
        (iSAM2's update time grows with the rows it holds), and a loop closed
        on a frozen place still corrects the new poses, but no longer moves
        the frozen ones (see :class:`~seq2seq_pose.localization.FusionRun`).

    Attributes
    ----------
    selected_ : str
        The candidate kept, with its matcher's name.
    cv_results_ : dict
        Per candidate: ``score`` (mean), ``fold_scores``, ``trans_m`` and
        ``rot_deg`` per horizon (mean over the folds), ``harmless``
        (no worse than the odometry at every horizon) and ``folds``.
    target_spacing_ : float
        Seconds between the corrected poses of an anchored target (0: the
        target is measured at every row).
    target_noise_ : ndarray of shape (2,)
        Sigmas (m per axis, rad) of the targets' own noise, estimated on the
        training span (:func:`~seq2seq_pose.localization.fit_noise_models`).
    fit_summary_ : dict
        ``selected``, ``fused`` (the sources of the kept candidate), whether
        it was ``trained``, the ``loops`` and map registrations found in the
        validation folds, per horizon the kept candidate's and the
        odometry's validation errors, and for a pose graph ``trust``: which
        registration trust was kept for the front end's and the map's
        registrations (``"learned"``: a
        :class:`~seq2seq_pose.localization.RegistrationTrust` trained on the
        training span, where the folds score better with it; else
        ``"fixed"``: the matcher's tests), with each variant's score.
    correction_ : dict or None
        What the kept candidate fitted (noise models, map size, gains, which
        registration trust).
    map_points_ : ndarray of shape (m, 2) or None
        The map of the training span, when the kept candidate uses one.
    matcher_ : ScanMatcher or None
        Fitted, when the kept candidate uses scan matching.
    fit_seconds_ : dict
        Wall time of the matching pass (``"matching"``), of each candidate's
        time-series CV (``"cv <label>"``) and of the selection as a whole
        (``"selection"``, the CVs included).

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
        "matchers": [list, None],
        "matcher": [HasMethods(["fit", "transform"]), list, tuple, None],
        "candidates": [list, tuple, None],
        "odometry": [str],
        "n_splits": [Interval(Integral, 1, None, closed="left")],
        "horizons": [list, tuple],
        "rotation_weight": [Interval(Real, 0, None, closed="left")],
        "harm_tolerance": [Interval(Real, 0, None, closed="left")],
        "window": [Interval(Integral, 2, None, closed="left")],
        "alpha": [Interval(Real, 0, None, closed="left")],
        "network": [HasMethods(["fit", "predict"]), None],
        "map_distance": [Interval(Real, 0, None, closed="neither")],
        "loops": [dict, None],
        "robust": [Interval(Real, 0, None, closed="neither")],
        "graph_rows": [Interval(Integral, 2, None, closed="left")],
    }

    # PoseModel gives the start pose of the predicted span to predict().
    predicts_from_start = True

    def __init__(
        self,
        *,
        matchers=None,
        matcher=None,
        candidates=None,
        odometry="odom",
        n_splits=3,
        horizons=(0.5, 1.0, 10.0, 100.0),
        rotation_weight=1.0,
        harm_tolerance=0.05,
        window=25,
        alpha=1e-3,
        network=None,
        map_distance=0.2,
        loops=None,
        robust=3.0,
        graph_rows=6000,
    ):
        self.matchers = matchers
        self.matcher = matcher
        self.candidates = candidates
        self.odometry = odometry
        self.n_splits = n_splits
        self.horizons = horizons
        self.rotation_weight = rotation_weight
        self.harm_tolerance = harm_tolerance
        self.window = window
        self.alpha = alpha
        self.network = network
        self.map_distance = map_distance
        self.loops = loops
        self.robust = robust
        self.graph_rows = graph_rows

    # Named matchers are parameters too (as a Pipeline's steps).
    def get_params(self, deep=True):
        return self._get_params("matchers", deep=deep)

    def set_params(self, **params):
        self._set_params("matchers", **params)
        return self

    def _candidates(self) -> list[str]:
        known = [*CANDIDATES, "network"]
        if self.candidates is None:
            names = [*CANDIDATES, *(["network"] if self.network is not None else [])]
        else:
            names = list(self.candidates)
        unknown = [c for c in names if c not in known]
        if unknown or not names:
            raise ParameterError(
                f"PoseTracker: candidates must be a non-empty subset of "
                f"{known}; got {self.candidates!r}"
            )
        if "network" in names and self.network is None:
            raise ParameterError(
                "PoseTracker: the 'network' candidate needs network=... (e.g. "
                "pipelines.make_motion_pipeline())"
            )
        return names

    def _named_matchers(self) -> list[tuple[str, object]]:
        """``(label, matcher)`` pairs: the names given, or ``matcher j``."""
        if self.matchers is not None:
            if self.matcher is not None:
                raise ParameterError(
                    "PoseTracker: give matchers=[(name, ScanMatcher), ...] or "
                    "matcher=..., not both"
                )
            pairs = list(self.matchers)
            if not pairs or not all(
                isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str)
                for p in pairs
            ):
                raise ParameterError(
                    "PoseTracker: matchers must be a non-empty list of (name, "
                    f"ScanMatcher) pairs; got {self.matchers!r}"
                )
            self._validate_names([name for name, _ in pairs])
            return pairs
        if self.matcher is None:
            return [("matcher 0", ScanMatcher())]
        if isinstance(self.matcher, (list, tuple)):
            if not self.matcher:
                raise ParameterError("PoseTracker: matcher=[] names no scan matcher")
            return [(f"matcher {j}", m) for j, m in enumerate(self.matcher)]
        return [("matcher 0", self.matcher)]

    def _method(self, name: str, learned=None):
        if name in _GRAPHS:
            use_map, robust, trained = _GRAPHS[name]
            return GraphCandidate(
                use_map=use_map,
                loops=self.loops,
                robust=self.robust if robust else None,  # None: Gaussian
                learned=learned if trained else None,
                trained=trained,
                map_distance=self.map_distance,
                name=name,
                segment=self.graph_rows,
            )
        return _Method(
            name,
            self.window,
            self.alpha,
            self.horizons,
            self.network,
            self.map_distance,
        )

    def _data(self, X, matcher=None, features=True) -> dict:
        data = {"odom": geometry.increments(odometry_poses(X, self.odometry)), "X": X}
        if matcher is not None:
            _, registered = matcher.register(X, features=features)
            data.update(registered)
            data["ok"] = registered["ok"].astype(np.float64)
            data["ranges"] = X[_beams(X.columns, matcher.scan_)].to_numpy(np.float64)
            data["matcher"] = matcher
        return data

    @staticmethod
    def _stamps(X) -> np.ndarray:
        if STAMP in X.columns:
            return X[STAMP].to_numpy(np.float64)
        return np.arange(len(X), dtype=np.float64)

    def _keep(self, X, label, name, data, truth, stamps=None, learned=None, trust=None):
        """Refit the candidate kept on all rows; set the fitted attributes."""
        self.selected_ = label
        self.method_ = self._method(name, learned)
        if trust is not None:  # a pose graph's learned registration trust
            self.method_.front_trust, self.method_.map_trust = trust
        self.method_.fit(data, truth, np.arange(len(X)), stamps)
        self.correction_ = self.method_.summary()
        self.matcher_ = data.get("matcher") if name in NEEDS_MATCHING else None
        self.n_features_in_ = X.shape[1]
        self.feature_names_in_ = np.asarray(X.columns, dtype=object)
        return self

    def _check_X(self, X) -> None:
        if not isinstance(X, pd.DataFrame):
            raise RecordingError(
                "PoseTracker needs a synchronized pandas.DataFrame, got "
                f"{type(X).__name__}"
            )

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y=None):
        """Score every candidate on time-series folds, keep the best harmless one.

        Parameters
        ----------
        X : pandas.DataFrame
            Synchronized frame (laser and odometry topics), rows in time order.
        y : array-like of shape (n, 3) or None
            Target poses ``x, y, yaw`` (radians) on the rows of ``X``. None
            (no ground truth): the graph of the first matcher with default
            noise and no map, nothing selected.

        Returns
        -------
        self : PoseTracker
        """
        self._check_X(X)
        names = self._candidates()
        self.fit_seconds_, self.cv_results_ = {}, {}
        if y is None:
            return self._fit_untrained(X, names)
        truth = np.asarray(y, np.float64)
        if truth.shape != (len(X), 3) or not np.isfinite(truth).all():
            raise RecordingError(
                f"PoseTracker: y must be {len(X)} finite rows of x, y, yaw "
                f"(radians); got shape {truth.shape}"
            )
        blocks = time_series_blocks(len(X), self.n_splits, self.window, names)
        if blocks is None:
            self._keep(X, "odometry", "odometry", self._data(X), truth)
            return self._summarize(X, trained=True)
        start = time.perf_counter()
        pairs = [(None, None)]
        if NEEDS_MATCHING & set(names):
            pairs = [
                (label, clone(m).set_params(odometry=self.odometry).fit(X))
                for label, m in self._named_matchers()
            ]
        data = [self._data(X, m) for _, m in pairs]
        self.fit_seconds_["matching"] = time.perf_counter() - start
        start = time.perf_counter()
        stamps = self._stamps(X)
        # A target anchored on the odometry is scored between its corrected
        # poses only: between them it is the odometry itself.
        anchors = anchor_rows(stamps, data[0]["odom"], truth)
        options = {}
        residuals = [{"map": [], "loop": [], "tries": []} for _ in pairs]
        for name in dict.fromkeys(["odometry", *names]):  # the reference first
            uses = range(len(pairs)) if name in NEEDS_MATCHING else [0]
            for j in uses:
                label = (
                    name if name not in NEEDS_MATCHING else f"{name} ({pairs[j][0]})"
                )
                if len(pairs) == 1 and name in NEEDS_MATCHING and self.matchers is None:
                    label = name  # one unnamed matcher: the label of old releases
                options[label] = (name, j)
                started = time.perf_counter()
                folds = [
                    self._validate_fold(
                        name, data[j], truth, stamps, blocks, i, residuals[j], anchors
                    )
                    for i in range(1, len(blocks))
                ]
                self.cv_results_[label] = fold_summary(folds)
                self.fit_seconds_[f"cv {label}"] = time.perf_counter() - started
        if "odometry" not in names:
            options.pop("odometry")
        self.target_noise_ = self._target_noise(data[0], truth)
        self.target_spacing_ = anchor_spacing(stamps, data[0]["odom"], truth)
        label = self._select(options)
        name, j = options[label]
        learned = learned_noise(residuals[j])
        uses_map = _GRAPHS[name][0] if name in _GRAPHS else None
        trust, trust_summary = choose_trust(
            self,
            label,
            name,
            uses_map,
            data[j],
            truth,
            stamps,
            blocks,
            residuals[j]["tries"],
            anchors,
        )
        self._keep(X, label, name, data[j], truth, stamps, learned, trust)
        self.fit_seconds_["selection"] = time.perf_counter() - start
        return self._summarize(X, True, residuals[j], trust_summary)

    def _validate_fold(self, name, data, truth, stamps, blocks, i, residuals, anchors):
        """Fit on blocks ``0..i-1``, score block ``i`` (between the target's
        ``anchors`` where it has them); keep the graph's registrations (out
        of fold) for its noise models."""
        train, val = np.concatenate(blocks[:i]), blocks[i]
        method = self._method(name)
        method.fit(data, truth, train, stamps)
        if isinstance(method, GraphCandidate):
            method.record = method.use_map  # map registrations, for the trust
            run, _ = method.run_rows(data, val, truth[val[0]])
            poses = run.trajectory()
            residuals["tries"].extend((val[k], *rest) for k, *rest in run.map_tries)
            for k, z in run.map_hits:
                residuals["map"].append((z, truth[val[k]]))
            for a, k, z in run.loop_hits:
                residuals["loop"].append(
                    (z, geometry.relative(truth[val[a]], truth[val[k]]))
                )
        else:
            poses = method.poses(data, val, truth[val[0]])
        return self._score(stamps, truth, val, poses, anchors)

    def _score(self, stamps, truth, val, poses, anchors):
        """The relation score of ``poses`` of the rows ``val`` (between the
        target's ``anchors`` where it has them)."""
        rows = anchors[(anchors >= val[0]) & (anchors <= val[-1])]
        return relation_score(
            stamps[val],
            truth[val],
            poses,
            self.horizons,
            self.rotation_weight,
            rows=rows - val[0] if len(rows) >= 2 else None,
        )

    @staticmethod
    def _target_noise(data, truth) -> np.ndarray:
        anchors = data.get("anchor")
        models = fit_noise_models(
            data["odom"], truth, anchors, data.get("anchor_motion")
        )
        return models["targets"]

    def _harmless(self, r) -> bool:
        """Whether validation results ``r`` are no worse than the odometry's
        at every judged horizon (see ``harm_tolerance``)."""
        reference = self.cv_results_["odometry"]
        tol = self.harm_tolerance
        floor_m = max(_HARM_FLOOR[0], 2 * self.target_noise_[0])
        floor_deg = max(_HARM_FLOOR[1], np.degrees(2 * self.target_noise_[1]))
        return all(
            r["trans_m"].get(h, np.inf) <= (1 + tol) * reference["trans_m"][h] + floor_m
            and r["rot_deg"].get(h, np.inf)
            <= (1 + tol) * reference["rot_deg"][h] + floor_deg
            for h in reference["trans_m"]
        )

    def _select(self, options) -> str:
        """The best-scoring candidate no worse than the odometry at any horizon."""
        for label in self.cv_results_:
            self.cv_results_[label]["harmless"] = self._harmless(
                self.cv_results_[label]
            )
        harmless = [c for c in options if self.cv_results_[c]["harmless"]]
        if not harmless:  # the odometry is no candidate
            if len(options) > 1:
                warn(
                    "PoseTracker: no candidate is as good as the raw odometry at "
                    "every horizon of the validation folds; keeping the best score",
                    DataWarning,
                )
            harmless = list(options)
        # Ties go to the earlier (simpler) candidate: odometry first.
        return min(harmless, key=lambda c: self.cv_results_[c]["score"])

    def _fit_untrained(self, X, names):
        """No ground truth: the graph with default noise, or the odometry."""
        pairs = self._named_matchers()
        label, matcher = pairs[0]
        if "graph without map" in names or "graph" in names:
            try:
                fitted = clone(matcher).set_params(odometry=self.odometry).fit(X)
            except RecordingError:
                fitted = None  # no laser: the odometry
            if fitted is not None:
                self._keep(
                    X,
                    f"graph without map ({label})",
                    "graph without map",
                    self._data(X, fitted),
                    None,
                )
                return self._summarize(X, trained=False)
        self._keep(X, "odometry", "odometry", self._data(X), None)
        return self._summarize(X, trained=False)

    def _summarize(self, X, trained, residuals=None, trust=None):
        """``fit_summary_``: what was kept, what it fuses, how it validated."""
        name = self.method_.name
        if name in _GRAPHS:
            uses_map = _GRAPHS[name][0]
            sources = ["odometry", "scan matching", *(["map"] * uses_map)]
            sources.append("loop closures")
        else:
            sources = {"calibrated odometry": ["odometry (calibrated)"]}.get(
                name, [name]
            )
        self.fit_summary_ = fit_summary(self, sources, trained, residuals, trust)
        return self

    @property
    def map_points_(self):
        check_is_fitted(self)
        return getattr(self.method_, "points", None)

    def predict(self, X, start=None, smooth=True) -> np.ndarray:
        """Poses ``x, y, yaw`` (radians) of every row, from ``start``.

        Parameters
        ----------
        X : pandas.DataFrame
            Synchronized frame, rows in time order (one run).
        start : array-like of shape (3,) or None, default=None
            Pose of row 0; None is the odometry pose of row 0 (the result is
            then in the odometry's frame).
        smooth : bool, default=True
            For the graph: every row as the optimized graph has it at the end
            of the run (smoothed; loop closures correct the poses before
            them). False: each row as the graph had it at its own time, what
            :meth:`stream` gives online.

        Returns
        -------
        poses : ndarray of shape (n, 3)
        """
        return self.predict_chunks([X], start=start, smooth=smooth)

    def predict_chunks(self, frames, start=None, smooth=True) -> np.ndarray:
        """:meth:`predict` of one run given as consecutive frames.

        The rows go through one :meth:`stream`, so that only one frame's
        beams are in memory at a time (a 2-hour recording's are ~300 MiB);
        the poses are those of ``predict`` on the frames put together. The
        ``"network"`` candidate reads windows of rows: its frames are put
        together.

        Parameters
        ----------
        frames : iterable of pandas.DataFrame
            Synchronized frames of consecutive rows of one run, in time order.
        start, smooth
            As in :meth:`predict`.

        Returns
        -------
        poses : ndarray of shape (n, 3)
            Every row of every frame, in order.
        """
        check_is_fitted(self)
        frames = iter(frames)
        first = next(frames, None)
        if first is None:
            raise RecordingError("PoseTracker.predict_chunks: no frames to predict")
        self._check_X(first)
        if start is None:
            start = odometry_poses(first.iloc[:1], self.odometry)[0]
        start = np.asarray(start, np.float64).reshape(3)
        if not np.isfinite(start).all():
            raise RecordingError(
                f"PoseTracker.predict: start pose {start} is not finite"
            )
        matcher, method = self._for_laser(first)
        if method.name == "network":
            rest = list(frames)
            X = pd.concat([first, *rest], ignore_index=True) if rest else first
            X.attrs = first.attrs
            return method.poses(self._data(X, matcher), np.arange(len(X)), start)
        from ._stream import stream_frames

        return stream_frames(self, (method, matcher), start, first, frames, smooth)

    def _for_laser(self, X):
        """The matcher and candidate for ``X``'s laser: as fitted, or, where the
        laser differs from the training laser, a matcher refitted on its
        geometry and the candidate without the map of the training span."""
        matcher = self.matcher_
        if matcher is None:
            return None, self.method_
        changes = matcher.laser_changes(X)
        if not changes:
            return matcher, self.method_
        warn(
            f"PoseTracker: laser {matcher.scan_!r} differs from the training laser "
            f"({'; '.join(changes)}): the scan matching and the pose graph work "
            "on its own geometry; the map of the training span is not used",
            DataWarning,
        )
        refit = clone(matcher).fit(X)
        method = copy.copy(self.method_)
        method.points = None
        if isinstance(method, GraphCandidate):
            method.use_map = False
        return refit, method

    def stream(self, start):
        """An online tracker: one scan and odometry pose in, one pose out.

        Parameters
        ----------
        start : array-like of shape (3,)
            The pose of the first row.

        Returns
        -------
        stream : TrackerStream
            Its ``update(ranges, odometry_pose)`` gives the poses
            ``predict(X, start, smooth=False)`` gives for the same rows.
        """
        from ._stream import TrackerStream

        check_is_fitted(self)
        return TrackerStream(self, start)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.target_tags.multi_output = True
        return tags
