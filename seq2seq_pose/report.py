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


REPORT_FILES = (
    "report.md",
    "yaw.png",
    "x.png",
    "y.png",
    "error.png",
    "trajectory.png",
)


def check_report_folder(out, *, overwrite: bool = False) -> Path:
    """``out`` as a Path once :func:`write_report` may write there:
    ``FileExistsError`` if it holds a report and ``overwrite`` is False."""
    from ._atomic import check_target

    out = Path(out)
    for name in REPORT_FILES:
        check_target(out / name, overwrite=overwrite, owner="write_report")
    return out


def write_report(result, out, *, overwrite: bool = False) -> Path:
    """Write ``report.md`` and its figures into the folder ``out``.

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
    from ._atomic import atomic_write, write_text
    from .plotting import plot_axis, plot_error, plot_trajectory

    out = check_report_folder(out, overwrite=overwrite)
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

        try:
            for name, fig in figures.items():
                with atomic_write(
                    out / name, "wb", overwrite=overwrite, owner="write_report"
                ) as fh:
                    fig.savefig(fh, format="png", dpi=110)
                lines += [f"![{name[:-4]}]({name})", ""]
        finally:
            for fig in figures.values():
                plt.close(fig)
    path = out / "report.md"
    write_text(path, "\n".join(lines), overwrite=overwrite, owner="write_report")
    return path
