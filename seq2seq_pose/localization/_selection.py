"""How the tracker chooses on its time-series folds: the folds' summary, the
noise of the map and loop factors from out-of-fold registrations, the
learned registration trust where it validates better than the fixed tests,
and the summary of what was kept (``fit_summary_``)."""

from __future__ import annotations

import numpy as np

from .._warnings import warn
from ..exceptions import DataWarning, RecordingError
from ._noise import fit_pose_noise
from ._trust import fit_trust, front_labels, map_labels, trust_tolerance

__all__ = [
    "choose_trust",
    "fit_summary",
    "fold_summary",
    "learned_noise",
    "time_series_blocks",
]


def time_series_blocks(n, n_splits, window, names):
    """The ``n_splits + 1`` consecutive blocks of ``n`` rows of the tracker's
    time-series folds (fewer where the rows allow fewer of ``2 * window``
    rows), or None when too few rows to validate on (``names``: the
    candidates; without the odometry among them, an error)."""
    # As many folds as the rows allow, up to n_splits: a short recording
    # still gets a validated choice rather than an error.
    folds = min(n_splits, n // (2 * window) - 1)
    if folds < 1:
        if "odometry" not in names:
            raise RecordingError(
                f"PoseTracker: {n} rows are too few to validate on: one "
                f"fold needs {4 * window} rows (window={window})"
            )
        # Nothing can be validated: the odometry, which needs no fit, is
        # the one choice that does no harm.
        warn(
            f"PoseTracker: {n} rows are too few to validate on (one fold "
            f"needs {4 * window}); keeping the odometry",
            DataWarning,
        )
        return None
    if folds < n_splits:
        warn(
            f"PoseTracker: {n} rows allow {folds} time-series fold(s) of "
            f"at least {2 * window} rows, not n_splits={n_splits}",
            DataWarning,
        )
    return np.array_split(np.arange(n), folds + 1)


def fold_summary(folds) -> dict:
    """Mean score and per-horizon errors of a candidate over its folds."""
    horizons = dict.fromkeys(h for f in folds for h in f["trans_m"])
    return {
        "score": float(np.mean([f["score"] for f in folds])),
        "fold_scores": [f["score"] for f in folds],
        "trans_m": {
            h: float(np.mean([f["trans_m"][h] for f in folds if h in f["trans_m"]]))
            for h in horizons
        },
        "rot_deg": {
            h: float(np.mean([f["rot_deg"][h] for f in folds if h in f["rot_deg"]]))
            for h in horizons
        },
        "folds": folds,
    }


def learned_noise(residuals) -> dict:
    """Sigmas of the map and loop factors from out-of-fold registrations."""
    learned = {}
    for key in ("map", "loop"):
        if len(residuals[key]) >= 10:
            measured, truth = (np.array(v) for v in zip(*residuals[key]))
            learned[key] = fit_pose_noise(measured, truth)
    return learned


def fit_summary(tracker, sources, trained, residuals=None, trust=None) -> dict:
    """A fitted tracker's ``fit_summary_``: what it kept and fused
    (``sources``), whether it was ``trained``, the registrations of its
    validation folds (``residuals``), the registration ``trust`` chosen, and
    the kept candidate's and the odometry's validation errors per horizon."""
    summary = {"selected": tracker.selected_, "fused": sources, "trained": trained}
    if trust is not None:  # a pose graph's registration trust
        summary["trust"] = trust
    if residuals is not None:
        summary["validation_loops"] = len(residuals["loop"])
        summary["validation_map_registrations"] = len(residuals["map"])
        summary["target_noise"] = [float(v) for v in tracker.target_noise_]
        summary["target_spacing_s"] = float(tracker.target_spacing_)
    if tracker.cv_results_:
        trusted = summary.get("trust", {}).get("cv_label")
        kept = tracker.cv_results_[trusted or tracker.selected_]
        odo = tracker.cv_results_["odometry"]
        summary["by_horizon"] = {
            h: {
                "trans_m": kept["trans_m"][h],
                "rot_deg": kept["rot_deg"][h],
                "odometry_trans_m": odo["trans_m"][h],
                "odometry_rot_deg": odo["rot_deg"][h],
            }
            for h in odo["trans_m"]
            if h in kept["trans_m"]
        }
    return summary


def choose_trust(
    tracker, label, name, uses_map, data, truth, stamps, blocks, tries, anchors
):
    """Learned registration trust for the kept graph, where it validates.

    A learned trust vetoes registrations the fixed tests trust. Per fold,
    a :class:`RegistrationTrust` of the front end is trained on the
    fitting blocks' registrations and one of the map on the map
    registrations of the earlier folds' validation blocks (out of fold:
    the map of a fitting block holds its own scans); the graph is scored
    on the validation block with each, the last fold first (a variant
    not better there is not scored further). A variant is kept only
    where its score on the last fold and its mean score beat the fixed
    tests' by more than ``harm_tolerance`` (relative) and it does no harm
    at any horizon. ``uses_map``: whether the graph has a map (None: the
    candidate is not a graph). Returns the ``(front end, map)`` classifiers
    (None: the fixed tests) and the summary of the choice
    (``fit_summary_["trust"]``), or ``(None, None)`` for a candidate that is
    not a graph.
    """
    if uses_map is None or "trust_features" not in data:
        return None, None
    tolerance = trust_tolerance(tracker.target_noise_)
    folds = range(1, len(blocks))
    front = [
        fit_trust(*front_labels(data, truth, np.concatenate(blocks[:i]), tolerance), 0)
        for i in folds
    ]
    maps = [
        fit_trust(*map_labels(tries, truth, blocks[i][0], tolerance), 0)
        if uses_map
        else None
        for i in folds
    ]
    fixed = tracker.cv_results_[label]
    # Better by more than the folds can tell apart (harm_tolerance): a
    # wrong veto of the map's registrations costs metres over a long
    # span, more than a validation block shows.
    tol = tracker.harm_tolerance
    bar = (1 - tol) * fixed["score"]
    # Where the fixed tests themselves do harm, the score decides.
    must_be_harmless = tracker._harmless(fixed)

    def key_of(variant):
        return f"{label} + learned trust ({variant})"

    def validate(use_front, use_map):
        """The variant's fold summary; None where it already fails to
        beat the fixed tests by the bar on the last fold (the one fitted
        on the most rows), where the other folds are not run."""
        results = {}
        for i, f, m in reversed(list(zip(folds, front, maps))):
            f, m = (f if use_front else None), (m if use_map else None)
            train, val = np.concatenate(blocks[:i]), blocks[i]
            # Rows the fold reads (the noise fit too), but the first one.
            rows = np.arange(1, val[-1] + 1)
            fixed_ok = data["ok"][rows] > 0
            same_front = f is None or np.array_equal(
                f.trusted(data["trust_features"][rows])
                & (data["candidate_anchor"][rows] >= 0)
                & fixed_ok,
                fixed_ok,
            )
            if same_front and m is None:  # the fixed tests' very run
                results[i] = fixed["folds"][i - 1]
            else:
                method = tracker._method(name)
                method.front_trust, method.map_trust = f, m
                method.fit(data, truth, train, stamps)
                run, _ = method.run_rows(data, val, truth[val[0]])
                poses = run.trajectory()
                results[i] = tracker._score(stamps, truth, val, poses, anchors)
            last = fixed["folds"][i - 1]["score"]
            if len(results) == 1 and results[i]["score"] >= (1 - tol) * last:
                return None
        return fold_summary([results[i] for i in folds])

    scores = {"fixed": fixed["score"]}
    better, stopped, untrained = [], [], []

    def score(variant, use_front, use_map):
        """Validate a variant; note it as better, or stopped on the last fold."""
        result = validate(use_front, use_map)
        if result is None:
            stopped.append(variant)
            return
        tracker.cv_results_[key_of(variant)] = result
        result["harmless"] = tracker._harmless(result)
        scores[variant] = result["score"]
        if (result["harmless"] or not must_be_harmless) and result["score"] < bar:
            better.append(variant)

    variants = {"front end": (True, False), "map": (False, True)}
    for variant, (use_front, use_map) in list(variants.items()):
        if all(c is None for c in (front if use_front else maps)):
            untrained.append(variant)  # too few of a class, or no map
            continue
        score(variant, use_front, use_map)
    if len(better) == 2:  # both help alone: together too?
        variants["front end + map"] = (True, True)
        score("front end + map", True, True)
    best = min(better, key=scores.get, default="fixed")
    use_front, use_map = variants.get(best, (False, False))
    every = np.arange(len(truth))
    kept = (
        fit_trust(*front_labels(data, truth, every, tolerance), 0)
        if use_front
        else None,
        fit_trust(*map_labels(tries, truth, len(truth), tolerance), 0)
        if use_map
        else None,
    )
    summary = {
        "front end": "fixed" if kept[0] is None else "learned",
        "map": "fixed" if kept[1] is None else "learned",
        "kept": best,
        "scores": scores,
        "not_better_on_the_last_fold": stopped,
        "no_classifier": untrained,
        "label_tolerance": [float(tolerance[0]), float(np.degrees(tolerance[1]))],
        "cv_label": None if best == "fixed" else key_of(best),
    }
    return kept, summary
