"""The demo's Markdown report: a metrics table and the figures of thesis chapter 4.

:func:`write_report` writes what :func:`~seq2seq_pose.experiment.run_experiment`
measured into a folder: ``report.md`` with its figures, and ``results.json``
(:func:`results_rows`, the same figures for scripts); :func:`format_table` is
the Markdown table it (and the command line, and the benchmarks) print.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from . import metrics
from ._angles import yaw_from_network
from ._atomic import atomic_write, check_target, write_text
from ._warnings import constant_message

__all__ = [
    "constant_warnings",
    "format_relation_figures",
    "format_table",
    "format_truth_figures",
    "headline",
    "results_rows",
    "smoke_test_note",
    "training_fit_line",
    "write_report",
    "write_results",
]

# results.json: the table's metrics by their key there.
_METRICS = {
    "x RMSE (m)": "x_rmse_m",
    "y RMSE (m)": "y_rmse_m",
    "yaw RMSE (deg, wrapped)": "yaw_rmse_deg",
    "ATE (m)": "ate_m",
}
_STAGES = ("raw", "median", "filtered")
_CONSTANT_HINT = {
    True: "this smoke test's figures say nothing about the method; run the "
    "demo without --fast for the thesis-size experiment",
    False: "these figures are those of a constant, not of a tracking method; "
    "train longer or on more data",
}
ODOMETRY_NOTE = (
    "`odometry`: the raw wheel odometry of the test run (its increments "
    "composed from the reference's first pose), scored against the same "
    "references: the baseline the networks should beat."
)


def format_table(table: pd.DataFrame, digits: int = 3) -> str:
    """A Markdown table of ``table`` (no extra dependency)."""

    def cell(v):
        if isinstance(v, float | np.floating):
            return "" if np.isnan(v) else f"{v:.{digits}f}"
        return str(v)

    header = "| " + " | ".join(map(str, table.columns)) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    body = [
        "| " + " | ".join(cell(v) for v in row) + " |"
        for row in table.itertuples(index=False)
    ]
    return "\n".join([header, rule, *body])


def format_relation_figures(rows: list[dict], total: int, tolerance: float) -> str:
    """The relation errors of :func:`~seq2seq_pose.metrics.relation_figures`
    (one column per row: the estimate, the odometry ...) as a count line and
    a Markdown table.

    Examples
    --------
    >>> row = {"label": "estimate", "count": 1, "n_skipped": 0,
    ...        "translation_mean_m": 0.2, "translation_std_m": 0.0,
    ...        "rotation_mean_deg": 1.0, "rotation_std_deg": 0.0,
    ...        "translation_sq_mean_m2": 0.04, "translation_sq_std_m2": 0.0,
    ...        "rotation_sq_mean_deg2": 1.0, "rotation_sq_std_deg2": 0.0}
    >>> print(format_relation_figures([row], 1, 0.001).splitlines()[0])
    relations scored: 1 of 1 (0 without a pose within 0.001 s of a stamp, left out)
    """
    first = rows[0]
    lines = [
        f"relations scored: {first['count']} of {total} "
        f"({first['n_skipped']} without a pose within {tolerance:g} s of a stamp, "
        "left out)"
    ]
    table = pd.DataFrame(
        {
            "metric": [
                "translational error (m)",
                "rotational error (deg)",
                "squared translational error (m^2)",
                "squared rotational error (deg^2)",
            ],
            **{
                r["label"]: [
                    f"{r['translation_mean_m']:.3f} ± {r['translation_std_m']:.3f}",
                    f"{r['rotation_mean_deg']:.2f} ± {r['rotation_std_deg']:.2f}",
                    f"{r['translation_sq_mean_m2']:.3f} ± "
                    f"{r['translation_sq_std_m2']:.3f}",
                    f"{r['rotation_sq_mean_deg2']:.2f} ± "
                    f"{r['rotation_sq_std_deg2']:.2f}",
                ]
                for r in rows
            },
        }
    )
    lines.append(format_table(table))
    return "\n".join(lines)


def format_truth_figures(rows: list[dict]) -> str:
    """The errors of :func:`~seq2seq_pose.metrics.truth_figures` (one column
    per row) as a count line and a Markdown table.

    Examples
    --------
    >>> row = {"label": "estimate", "count": 2, "ate_rmse_m": 0.1,
    ...        "x_rmse_m": 0.1, "y_rmse_m": 0.0, "yaw_rmse_deg": 1.0,
    ...        "aligned": True}
    >>> print(format_truth_figures([row]).splitlines()[0])
    poses compared with the ground truth: 2, each SE(2)-aligned on it (--align)
    """
    first = rows[0]
    names = [
        ("ATE RMSE (m)", "ate_rmse_m"),
        ("x RMSE (m)", "x_rmse_m"),
        ("y RMSE (m)", "y_rmse_m"),
        ("yaw RMSE (deg)", "yaw_rmse_deg"),
    ]
    table = pd.DataFrame(
        {
            "metric": [n for n, _ in names],
            **{r["label"]: [f"{r[k]:.3f}" for _, k in names] for r in rows},
        }
    )
    how = (
        ", each SE(2)-aligned on it (--align)"
        if first["aligned"]
        else (" (not aligned: poses in another frame need --align)")
    )
    return f"poses compared with the ground truth: {first['count']}{how}\n" + (
        format_table(table)
    )


def horizon_lines(tracker) -> list[str]:
    """What ``seq2seq-pose fit`` prints of a fitted PoseTracker's validation:
    the kept candidate's error beside the raw odometry's per time horizon,
    and a warning line where it is not better.

    Examples
    --------
    >>> class Fitted:
    ...     fit_summary_ = {"selected": "graph (wide)", "by_horizon": {
    ...         1.0: {"trans_m": 0.02, "rot_deg": 0.5, "odometry_trans_m": 0.03,
    ...               "odometry_rot_deg": 0.4}}}
    >>> for line in horizon_lines(Fitted()):
    ...     print(line)
    validation (time-series CV on the training span), graph (wide) vs raw odometry:
      1 s: 0.020 m, 0.50 deg vs 0.030 m, 0.40 deg
    warning: graph (wide) is not better than the raw odometry at 1 s (rotation)
    """
    summary = getattr(tracker, "fit_summary_", None) or {}
    table = summary.get("by_horizon")
    if not table:
        return []
    kept = summary["selected"]
    lines = [
        f"validation (time-series CV on the training span), {kept} vs raw odometry:"
    ]
    worse = []
    for h, row in table.items():
        lines.append(
            f"  {h:g} s: {row['trans_m']:.3f} m, {row['rot_deg']:.2f} deg vs "
            f"{row['odometry_trans_m']:.3f} m, {row['odometry_rot_deg']:.2f} deg"
        )
        parts = [
            what
            for what, a, b in (
                ("translation", row["trans_m"], row["odometry_trans_m"]),
                ("rotation", row["rot_deg"], row["odometry_rot_deg"]),
            )
            if a > b
        ]
        if parts and kept != "odometry":
            worse.append(f"{h:g} s ({', '.join(parts)})")
    if worse:
        lines.append(
            f"warning: {kept} is not better than the raw odometry at {'; '.join(worse)}"
        )
    if "validation_loops" in summary and "graph" in kept:
        lines.append(
            f"loop closures verified in the validation folds: "
            f"{summary['validation_loops']} (none is fine: a run that does not "
            "come back to a place has none)"
        )
    return lines


def training_fit_line(model, recording: dict) -> str:
    """The line ``seq2seq-pose fit`` prints on how a fitted model fits its
    training recording (see :func:`~seq2seq_pose.metrics.training_figures`),
    saying why scans got no pose where the counts differ (the scans the
    synchronization could not match, from its report).

    ``recording`` holds the model's inputs and the ``ground_truth`` topic.
    """
    from .recording import is_laser_frame

    poses = model.predict(recording)
    fig = metrics.training_figures(poses, recording["ground_truth"])
    line = (
        f"training fit: x RMSE {fig['x_rmse_m']:.3f} m, y RMSE {fig['y_rmse_m']:.3f} "
        f"m, yaw RMSE {fig['yaw_rmse_deg']:.2f} deg on {fig['count']} poses"
    )
    reference = getattr(model.sync, "reference", None)
    frame = recording.get(reference)
    if frame is None or not is_laser_frame(frame) or len(frame) == fig["count"]:
        return line
    dropped = _sync_report(model, recording).get("dropped", {})
    why = "; ".join(
        f"{rows} without a {topic} message around them"
        for topic, rows in dropped.items()
        if rows
    )
    return line + (
        f" ({len(frame) - fig['count']} of the {len(frame)} {reference} messages "
        f"got no pose: {why or 'not synchronized'})"
    )


def _sync_report(model, recording: dict) -> dict:
    """The fitted synchronization's report on ``recording`` (see SyncTopics)."""
    try:
        topics = {t: recording[t] for t in model.inputs_}
        return dict(model.sync_.transform(topics).attrs.get("sync", {}))
    except (AttributeError, KeyError, ValueError):
        return {}


def headline(result: dict) -> str:
    """The first figure of an evaluation result (``seq2seq-pose evaluate
    --json``): the estimate's ATE RMSE, else its relation error; for titles.

    Examples
    --------
    >>> headline({"ground_truth": {"estimate": {"ate_rmse_m": 0.1234}}})
    'ATE RMSE 0.123 m'
    """
    if "ground_truth" in result:
        return f"ATE RMSE {result['ground_truth']['estimate']['ate_rmse_m']:.3f} m"
    relations = result["relations"]["estimate"]
    return (
        f"relation error {relations['translation_mean_m']:.3f} m, "
        f"{relations['rotation_mean_deg']:.2f} deg"
    )


def smoke_test_note(result) -> str | None:
    """The line that says a ``fast`` result is a smoke test (its
    ``smoke_test``); None otherwise."""
    return getattr(result, "smoke_test", "") or None


def constant_warnings(result, share: float = 0.05) -> list[str]:
    """A warning line for each filter stage whose predictions are (nearly)
    constant on the test run (:func:`~seq2seq_pose._warnings.warn_if_constant`'s
    test against the target); empty when they move."""
    if not result.xy_stages or "target" not in result.truth:
        return []
    truth = result.truth["target"]
    by_message: dict[str, list[str]] = {}
    for stage, xy in result.xy_stages.items():
        xy = np.asarray(xy)
        predicted = pd.DataFrame(
            {
                "x": xy[:, 0],
                "y": xy[:, 1],
                "yaw": yaw_from_network(np.asarray(result.yaw_stages[stage])),
            }
        )
        message = constant_message(
            predicted,
            truth,
            what="{stages}",
            share=share,
            hint=_CONSTANT_HINT[bool(getattr(result, "fast", False))],
        )
        if message is not None:
            by_message.setdefault(message, []).append(stage)
    return [
        "Warning: " + message.replace("{stages}", f"the test run ({', '.join(stages)})")
        for message, stages in by_message.items()
    ]


def _number(value):
    value = float(value)
    return value if np.isfinite(value) else None


def results_rows(result) -> list[dict]:
    """The figures of ``result`` as records for ``results.json``.

    One record per method (the networks, ``"odometry"`` for the raw wheel
    odometry: stage ``"raw"`` only), reference and stage, with ``x_rmse_m``,
    ``y_rmse_m``, ``yaw_rmse_deg`` (wrapped), ``ate_m``, ``fit_s`` and
    ``predict_s`` (None where not measured). On OptiOdom: one record per run
    and odometry (``"nominal"``, ``"calibrated"``), against the motion capture.
    """
    if result.dataset == "optiodom":
        return _optiodom_rows(result)
    timings = result.timings
    fit = [v for k, v in timings.items() if k.startswith("fit ")]
    seconds = {
        result.method: (sum(fit) if fit else None, timings.get("predict")),
        "odometry": (0.0, timings.get("odometry")),
    }
    table = result.table
    rows = []
    if "reference" not in table.columns:  # not the demo's table layout
        return rows
    for reference in dict.fromkeys(table["reference"]):
        part = table[table["reference"] == reference].set_index("metric")
        for method, stages in ((result.method, _STAGES), ("odometry", ("raw",))):
            for stage in stages:
                column = stage if method != "odometry" else "odometry"
                if column not in part.columns:
                    continue
                values = {
                    key: _number(part.at[metric, column])
                    if metric in part.index
                    else None
                    for metric, key in _METRICS.items()
                }
                if all(v is None for v in values.values()):
                    continue
                fit_s, predict_s = seconds[method]
                rows.append(
                    {
                        "method": method,
                        "reference": reference,
                        "stage": stage,
                        **values,
                        "fit_s": None if fit_s is None else _number(fit_s),
                        "predict_s": None if predict_s is None else _number(predict_s),
                    }
                )
    return rows


def _optiodom_rows(result) -> list[dict]:
    rows = []
    for record in result.table.to_dict(orient="records"):
        for method in ("nominal", "calibrated"):
            rows.append(
                {
                    "method": method,
                    "reference": "motion capture",
                    "stage": "raw",
                    "run": str(record["run"]),
                    "x_rmse_m": None,
                    "y_rmse_m": None,
                    "yaw_rmse_deg": _number(record[f"{method} yaw RMS (deg)"]),
                    "ate_m": _number(record[f"{method} position RMS (m)"]),
                    "fit_s": None,
                    "predict_s": None,
                }
            )
    return rows


def write_results(result, out, *, overwrite: bool = False) -> Path:
    """Write ``results.json`` (:func:`results_rows` and the run's settings,
    timings and warnings) into the folder ``out``; returns its path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    document = {
        "dataset": result.dataset,
        "method": getattr(result, "method", None),
        "fast": bool(getattr(result, "fast", False)),
        "smoke_test": smoke_test_note(result) is not None,
        "timings_s": {k: _number(v) for k, v in result.timings.items()},
        "warnings": constant_warnings(result),
        "rows": results_rows(result),
    }
    path = out / "results.json"
    write_text(
        path,
        json.dumps(document, indent=2, allow_nan=False) + "\n",
        overwrite=overwrite,
        owner="write_report",
    )
    return path


REPORT_FILES = (
    "report.md",
    "yaw.png",
    "x.png",
    "y.png",
    "error.png",
    "trajectory.png",
    "results.json",
)


def check_report_folder(out, *, overwrite: bool = False) -> Path:
    """``out`` as a Path once :func:`write_report` may write there:
    ``FileExistsError`` if it holds a report and ``overwrite`` is False."""
    out = Path(out)
    for name in REPORT_FILES:
        check_target(out / name, overwrite=overwrite, owner="write_report")
    return out


def write_report(result, out, *, overwrite: bool = False) -> Path:
    """Write ``report.md``, its figures and ``results.json`` into ``out``.

    Each file is written atomically (a failure leaves the old file, or
    nothing), ``report.md`` last.

    Parameters
    ----------
    result : ExperimentResult
        What :func:`~seq2seq_pose.experiment.run_experiment` returned.
    out : str or path-like
        The folder; made if missing.
    overwrite : bool, default=False
        Replace the files of an earlier report; without it, a folder that
        holds one raises ``FileExistsError`` before anything is written.

    Returns
    -------
    path : pathlib.Path
        The report file.
    """
    from .plotting import plot_axis, plot_error, plot_trajectory

    out = check_report_folder(out, overwrite=overwrite)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# seq2seq_pose demo: {result.dataset}", ""]
    note = smoke_test_note(result)
    if note is not None:
        lines += [f"**{note}**", ""]
    for warning in constant_warnings(result):
        lines += [f"**{warning}**", ""]
    lines += [format_table(result.table), ""]
    if "odometry" in result.table.columns:
        lines += [ODOMETRY_NOTE, ""]
    lines += [
        "Timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.timings.items()),
        "",
    ]
    if result.xy_stages:
        truth = result.truth["target"]
        axes = {
            "yaw": (np.degrees(truth["yaw"]), result.yaw_stages, "deg"),
            "x": (truth["x"], {s: v[:, 0] for s, v in result.xy_stages.items()}, "m"),
            "y": (truth["y"], {s: v[:, 1] for s, v in result.xy_stages.items()}, "m"),
        }
        figures = {
            f"{name}.png": plot_axis(result.stamps, true, stages, name=name, unit=unit)
            for name, (true, stages, unit) in axes.items()
        }
        figures |= {
            "error.png": plot_error(
                result.stamps,
                {
                    s: metrics.euclidean_error(truth[["x", "y"]].to_numpy(), v)
                    for s, v in result.xy_stages.items()
                },
            ),
            "trajectory.png": plot_trajectory(
                # on simulated data, the collision-free true path under both
                result.truth.get("true pose", truth)[["x", "y"]].to_numpy(),
                {
                    **(
                        {"training target": truth[["x", "y"]].to_numpy()}
                        if "true pose" in result.truth
                        else {}
                    ),
                    "filtered": result.xy_stages["filtered"],
                },
                room=result.room,
            ),
        }
        import matplotlib.pyplot as plt

        # Each figure names its run and its score, so that a copied figure
        # still says what it shows.
        error = metrics.euclidean_error(
            truth[["x", "y"]].to_numpy(), result.xy_stages["filtered"]
        )
        title = (
            f"demo {result.dataset} ({result.method}): mean position error "
            f"{float(np.mean(error)):.3f} m (filtered)"
        )
        try:
            for name, fig in figures.items():
                fig.suptitle(title, fontsize="medium")
                fig.tight_layout()
                with atomic_write(
                    out / name, "wb", overwrite=overwrite, owner="write_report"
                ) as fh:
                    fig.savefig(fh, format="png", dpi=110)
                lines += [f"![{name[:-4]}]({name})", ""]
        finally:
            for fig in figures.values():
                plt.close(fig)
    write_results(result, out, overwrite=overwrite)
    path = out / "report.md"
    write_text(path, "\n".join(lines), overwrite=overwrite, owner="write_report")
    return path


def unmatched_note(recording: dict, poses, inputs=None) -> str:
    """A line on the reference laser's messages that got no pose (those the
    synchronization drops at the edges: stamped after the last, or before the
    first, message of another input topic), or ``""``; ``inputs`` (None: every
    topic) are the topics the model read."""
    stamps = poses["stamp"].to_numpy() if len(poses) else np.empty(0)
    lasers = [k for k, f in recording.items() if "range_0000" in f.columns]
    inputs = [k for k in (inputs or recording) if k in recording]
    for key in lasers:
        laser = recording[key]["stamp"].to_numpy()
        missing = laser[~np.isin(laser, stamps)]
        if not 0 < 2 * missing.size < laser.size:  # not the reference laser
            continue
        reasons = []
        for other in inputs:
            t = recording[other]["stamp"].to_numpy()
            if other == key or not len(t):
                continue
            after, before = int(np.sum(missing > t[-1])), int(np.sum(missing < t[0]))
            if after:
                reasons.append(f"{after} after the last {other!r} message")
            if before:
                reasons.append(f"{before} before the first {other!r} message")
        why = f" (stamped {', '.join(reasons)})" if reasons else ""
        return (
            f"note: {missing.size} of {laser.size} {key!r} messages got no pose"
            f"{why}: no motion to interpolate there\n"
        )
    return ""
