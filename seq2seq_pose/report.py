"""The demo's Markdown report: a metrics table and the figures of thesis chapter 4.

:func:`write_report` writes what :func:`~seq2seq_pose.experiment.run_experiment`
measured into a folder; :func:`format_table` is the Markdown table it (and the
command line, and the benchmarks) print.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import metrics

__all__ = ["format_table", "write_report"]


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


def write_report(result, out) -> Path:
    """Write ``report.md`` and its figures into the folder ``out``.

    Parameters
    ----------
    result : ExperimentResult
        What :func:`~seq2seq_pose.experiment.run_experiment` returned.
    out : str or path-like
        The folder; made if missing.

    Returns
    -------
    path : pathlib.Path
        The report file.
    """
    from .plotting import plot_axis, plot_error, plot_trajectory

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        f"# seq2seq_pose demo: {result.dataset}",
        "",
        format_table(result.table),
        "",
    ]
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

        for name, fig in figures.items():
            fig.savefig(out / name, dpi=110)
            plt.close(fig)
            lines += [f"![{name[:-4]}]({name})", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
