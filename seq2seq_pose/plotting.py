"""The figures of thesis chapter 4, with matplotlib (the ``plot`` extra).

Each function draws on a new figure (or given axes) and returns the figure,
so scripts save it and notebooks show it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

STAGE_LABELS = {
    "raw": "prediction",
    "median": "median filtered",
    "filtered": "median + slope filtered",
}


def _pyplot():
    try:
        import matplotlib

        if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
            matplotlib.use("Agg")  # headless: robots and CI have no screen
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - plot extra missing
        raise ImportError(
            "plotting needs matplotlib: pip install 'seq2seq_pose[plot]'"
        ) from exc
    return plt


def plot_axis(stamps, truth, stages: Mapping[str, np.ndarray], *, name: str, unit: str):
    """Ground truth against the prediction of one axis, one panel per stage.

    Parameters
    ----------
    stamps : array-like of shape (n,)
        Seconds; plotted from the first one.
    truth : array-like of shape (n,)
        The ground truth of the axis.
    stages : mapping of str to array-like of shape (n,)
        ``"raw"``, ``"median"``, ``"filtered"`` (any subset, in order).
    name, unit : str
        Axis label, e.g. ``"x"`` and ``"m"``.

    Returns
    -------
    figure : matplotlib.figure.Figure

    Examples
    --------
    >>> t = np.arange(10.0)
    >>> fig = plot_axis(t, t, {"raw": t + 1, "filtered": t}, name="x", unit="m")
    >>> len(fig.axes)
    2
    """
    plt = _pyplot()
    t = np.asarray(stamps, float)
    t = t - t[0]
    fig, axes = plt.subplots(
        len(stages), 1, figsize=(9, 2.4 * len(stages)), sharex=True, squeeze=False
    )
    for ax, (stage, values) in zip(axes[:, 0], stages.items()):
        ax.plot(t, truth, color="tab:blue", lw=1.2, label="ground truth")
        ax.plot(
            t, values, color="tab:orange", lw=0.8, label=STAGE_LABELS.get(stage, stage)
        )
        ax.set_ylabel(f"{name} ({unit})")
        ax.legend(loc="upper right", fontsize="small")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    return fig


def plot_error(stamps, errors: Mapping[str, np.ndarray], *, unit: str = "m"):
    """Euclidean error over time (thesis Fig. 4.14), one line per method.

    Examples
    --------
    >>> fig = plot_error(np.arange(5.0), {"filtered": np.ones(5)})
    >>> fig.axes[0].get_ylabel()
    'error (m)'
    """
    plt = _pyplot()
    t = np.asarray(stamps, float)
    t = t - t[0]
    fig, ax = plt.subplots(figsize=(9, 3))
    for i, (label, values) in enumerate(errors.items()):
        ax.plot(
            t, values, color=f"C{i + 1}", lw=0.9, label=STAGE_LABELS.get(label, label)
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"error ({unit})")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    return fig


def plot_trajectory(xy_true, trajectories: Mapping[str, np.ndarray], room=None):
    """The xy trajectory over the room map.

    Parameters
    ----------
    xy_true : array-like of shape (n, 2)
        Ground-truth positions.
    trajectories : mapping of str to array-like of shape (n, 2)
        Estimated positions by label.
    room : Room or None, default=None
        A :class:`~seq2seq_pose.datasets.Room` in the frame of the poses
        (e.g. ``thesis_room().in_start_frame()``), drawn underneath.

    Examples
    --------
    >>> xy = np.c_[np.arange(5.0), np.zeros(5)]
    >>> fig = plot_trajectory(xy, {"prediction": xy + 0.1})
    >>> fig.axes[0].get_aspect()
    1.0
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    if room is not None:
        outline = np.vstack([room.boundary, room.boundary[:1]])
        ax.plot(outline[:, 0], outline[:, 1], color="black", lw=1.5)
        for name, polygon in room.obstacles.items():
            ax.fill(polygon[:, 0], polygon[:, 1], color="0.75", ec="0.4")
            cx, cy = polygon.mean(axis=0)
            ax.text(cx, cy, name, ha="center", va="center", fontsize="x-small")
    xy_true = np.asarray(xy_true, float)
    ax.plot(
        xy_true[:, 0], xy_true[:, 1], color="tab:blue", lw=1.2, label="ground truth"
    )
    for i, (label, xy) in enumerate(trajectories.items()):
        xy = np.asarray(xy, float)
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            color=f"C{i + 1}",
            lw=0.8,
            label=STAGE_LABELS.get(label, label),
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_trajectories(est, odom=None, truth=None, *, title: str = "trajectories"):
    """Estimated poses, optionally the odometry and the ground truth, in xy.

    Each trajectory is SE(2)-aligned on the ground truth (or, without one,
    the odometry on the estimate), so that trajectories in other frames
    overlay; the title says which was aligned on which, after ``title``
    (e.g. the recording's name and the score).

    Parameters
    ----------
    est : pandas.DataFrame
        ``stamp, x, y, yaw`` of the estimate.
    odom, truth : pandas.DataFrame or None, default=None
        The same layout; the reference is interpolated at the others' stamps.
    title : str, default="trajectories"

    Examples
    --------
    >>> import pandas as pd
    >>> est = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                     "yaw": 0.0})
    >>> plot_trajectories(est, truth=est, title="run").axes[0].get_title()
    'run (SE(2)-aligned on the ground truth)'
    """
    from .metrics import align_se2
    from .recording import poses_at

    plt = _pyplot()
    ref = truth if truth is not None else est
    fig, ax = plt.subplots(figsize=(7, 6))
    if truth is not None:
        ax.plot(truth["x"], truth["y"], "k-", lw=1.2, label="ground truth")
        title += " (SE(2)-aligned on the ground truth)"
    for frame, label, style in ((est, "estimate", "C0-"), (odom, "odometry", "C1--")):
        if frame is None:
            continue
        xy = frame[["x", "y"]].to_numpy()
        if frame is not ref:
            target = poses_at(ref, frame["stamp"].to_numpy())[["x", "y"]]
            xy = align_se2(xy, target.to_numpy()).aligned
        ax.plot(xy[:, 0], xy[:, 1], style, lw=1.0, label=label)
    if truth is None and odom is not None:
        title += " (odometry SE(2)-aligned on the estimate)"
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    return fig


def save_figure(fig, path, *, dpi: int = 120, overwrite: bool = True) -> None:
    """Write ``fig`` as a PNG, atomically, and close it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "f.png"
    >>> save_figure(plot_error([0.0, 1.0], {"x": [0.1, 0.2]}), path)
    >>> path.read_bytes()[:4]
    b'\\x89PNG'
    """
    from ._atomic import atomic_write

    plt = _pyplot()
    try:
        with atomic_write(path, "wb", overwrite=overwrite) as fh:
            fig.savefig(fh, format="png", dpi=dpi)
    finally:
        plt.close(fig)
