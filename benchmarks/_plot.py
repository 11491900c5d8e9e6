"""results.json -> accuracy.png: the headline accuracy of each configuration."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROLE_COLORS = {"peer": "C0", "thesis": "C1", "improved": "C2", "published": "0.6"}


def _headline(rows, reference=None, value="ate_m"):
    picked = [
        r
        for r in rows
        if r.get("headline") and (reference is None or r["reference"] == reference)
    ]
    return [(f"{r['config']} [{r['stage']}]", r.get(value), r["role"]) for r in picked]


def _panels(sec: dict) -> list:
    panels = []
    room = sec.get("room", {})
    if room.get("status") == "ok":
        refs = {r.get("reference") for r in room["rows"]}
        ref = "true pose" if "true pose" in refs else "target"
        panels.append((f"Thesis room: ATE vs {ref} (m)", _headline(room["rows"], ref)))
    intel = sec.get("intel", {})
    if intel.get("status") == "ok":
        bars = _headline(intel["rows"], value="rel_trans_mean_m")
        bars += [
            (
                f"{p['method']} (published, not rerun, full run)",
                p["trans_mean_m"],
                "published",
            )
            for p in intel["published"]
        ]
        panels.append(("Intel, test span: relation error, translational (m)", bars))
    opti = sec.get("optiodom", {})
    if opti.get("status") == "ok":
        mean = opti["rows"][-1]
        bars = [(k, mean[k], "peer") for k in mean if "position" in k]
        panels.append(("OptiOdom: position RMS (m), mean over held-out runs", bars))
    return panels


def write_plot(results: dict, path: Path) -> bool:
    """Horizontal bars of the headline accuracy of each section that has one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    panels = [p for p in _panels(results["sections"]) if p[1]]
    if not panels:
        return False
    heights = [1.0 + 0.35 * len(bars) for _, bars in panels]
    fig, axes = plt.subplots(
        len(panels),
        1,
        figsize=(9, sum(heights)),
        squeeze=False,
        gridspec_kw={"height_ratios": heights},
    )
    for ax, (title, bars) in zip(axes[:, 0], panels):
        values = np.array([np.nan if b[1] is None else b[1] for b in bars], float)
        y = np.arange(len(bars))[::-1]
        ax.barh(y, np.nan_to_num(values), color=[ROLE_COLORS[b[2]] for b in bars])
        for yi, v in zip(y, values):
            ax.text(
                0 if np.isnan(v) else v,
                yi,
                " n/a" if np.isnan(v) else f" {v:.3g}",
                va="center",
                fontsize=8,
            )
        ax.set_yticks(y, [b[0] for b in bars], fontsize=8)
        if np.all(values[np.isfinite(values)] > 0) and np.isfinite(values).any():
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_title(title, fontsize=10)
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in ROLE_COLORS.values()]
    fig.legend(handles, list(ROLE_COLORS), loc="lower right", fontsize=8, ncols=4)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def write_trajectories(name: str, paths: dict, path: Path) -> bool:
    """The test-span trajectories of one recording, over one another (x, y)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not paths:
        return False
    styles = {
        "dense target": {"color": "0.2", "lw": 2.5, "alpha": 0.35},
        "raw odometry": {"color": "C3", "lw": 0.8},
        "scan matching": {"color": "C0", "lw": 0.8},
        "make_model preset=best": {"color": "C2", "lw": 0.9},
    }
    fig, ax = plt.subplots(figsize=(7, 7))
    for label, xy in paths.items():
        ax.plot(xy[:, 0], xy[:, 1], label=label, **styles.get(label, {"lw": 0.8}))
    target = paths.get("dense target")
    if target is not None:  # the odometry can leave the building: frame on it
        lo, hi = target.min(axis=0), target.max(axis=0)
        pad = 0.15 * (hi - lo).max()
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{name}: last 40 % of the run, from its first pose")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


# The rows of the error-against-gap figure (the localization section's names),
# with their styles: the metric's floor, the odometry, the recommended model
# and the peers with no training.
GAP_STYLES = {
    "dense target (metric floor)": {"color": "0.3", "ls": ":", "marker": "."},
    "raw odometry": {"color": "C3", "marker": "s"},
    "make_model preset=best": {"color": "C2", "marker": "o", "lw": 2.0},
    "graph (untrained)": {"color": "C0", "marker": "^"},
    "KISS-ICP (odometry prediction)": {"color": "C1", "marker": "v"},
}
GAP_RECORDINGS = {"intel": "Intel lab", "mit_csail": "MIT CSAIL"}


def write_gap_plot(name: str, rows: list, path: Path) -> bool:
    """Mean translation error per time-gap bin of the relations, one line per
    method of :data:`GAP_STYLES` that has ``by_gap_fine`` (log-log axes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = [
        (r["method"], r["by_gap_fine"])
        for r in rows
        if r.get("method") in GAP_STYLES and r.get("by_gap_fine")
    ]
    if not lines:
        return False
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for method, bins in lines:
        gap = np.array([b["median_gap_s"] for b in bins], float)
        err = np.array([np.nan if b["trans_m"] is None else b["trans_m"] for b in bins])
        ok = np.isfinite(gap) & np.isfinite(err) & (gap > 0) & (err > 0)
        ax.plot(gap[ok], err[ok], label=method, ms=4, **GAP_STYLES[method])
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time between the two poses of a relation (s, median of the bin)")
    ax.set_ylabel("mean translation error (m)")
    title = GAP_RECORDINGS.get(name, name)
    ax.set_title(f"{title}, test span: relation error against its time gap")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def write_gap_plots(results: dict, folder: Path) -> list[Path]:
    """``gap_error_<recording>.png`` in ``folder`` for each Freiburg recording
    of the localization section; the paths written."""
    section = results.get("sections", {}).get("localization", {})
    if section.get("status") != "ok":
        return []
    written = []
    for name in GAP_RECORDINGS:
        rows = section.get(name, {}).get("rows", [])
        path = Path(folder) / f"gap_error_{name}.png"
        if write_gap_plot(name, rows, path):
            written.append(path)
    return written
