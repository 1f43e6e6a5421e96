"""The mission figure of ``swarmnav run --figure``, ``launch --figure`` and ``replay --figure`` (the paper's
Fig. 4/6 view: sensors coloured by belief, target, obstacles, the robot's trajectory and its waypoints),
headless matplotlib. Every figure is written atomically (:func:`msgs_json.files.atomic_write`), in the
format its suffix names (:func:`figure_format`).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")  # headless: figures are files, never windows
import matplotlib.figure  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from msgs_json.files import atomic_write  # noqa: E402
from msgs_json.planar import shown_belief  # noqa: E402

__all__ = ["mission_figure", "save_figure", "figure_format", "FIGURE_FORMATS", "draw_world"]


#: The file formats this matplotlib writes (suffix without the dot: description).
FIGURE_FORMATS: dict[str, str] = matplotlib.figure.Figure().canvas.get_supported_filetypes()


def figure_format(path: str | Path) -> str:
    """The format ``path``'s suffix names (``mission.pdf`` -> ``pdf``), one of :data:`FIGURE_FORMATS`.

    Raises
    ------
    ValueError
        No suffix, or one matplotlib cannot write (one line listing those it can), or ``.pgf`` without the
        TeX program it needs.
    """
    suffix = Path(path).suffix
    fmt = suffix[1:].lower()
    if fmt not in FIGURE_FORMATS:
        known = ", ".join(f".{k}" for k in sorted(FIGURE_FORMATS))
        what = f"matplotlib cannot write {suffix!r} files" if suffix else "no file suffix to name the format"
        raise ValueError(f"{path}: {what} (use one of {known})")
    if fmt == "pgf":
        import shutil

        # Listed whatever the machine has, but drawn by a TeX program: found out now, not after a mission.
        tex = matplotlib.rcParams["pgf.texsystem"]
        if shutil.which(tex) is None:
            raise ValueError(f"{path}: matplotlib writes .pgf with {tex}, which is not installed")
    return fmt


def save_figure(fig: "plt.Figure", path: str | Path, *, dpi: int = 120) -> None:
    """Save ``fig`` at ``path`` in the format of its suffix (atomically: a reader never sees half a file),
    then close it.

    Raises
    ------
    ValueError
        A suffix matplotlib cannot write (:func:`figure_format`); nothing is written.
    """
    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=dpi, bbox_inches="tight", format=figure_format(path))
    finally:
        plt.close(fig)
    atomic_write(path, buf.getvalue())


def draw_world(ax: "plt.Axes", scenario: dict, *, positions: np.ndarray | None = None,
               beliefs: np.ndarray | None = None, colorbar: bool = True) -> None:
    """Area, obstacles, target and (optionally) sensors coloured by belief on ``ax``.

    With several targets (``scenario["targets"]``) each is drawn where it starts, and the sensors by their
    highest belief over the targets.
    """
    w, h = scenario["area_width"], scenario["area_height"]
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    for x, y, r in scenario.get("obstacles", []):
        ax.add_patch(Circle((x, y), r, facecolor="0.6", edgecolor="0.2", alpha=0.8, zorder=1))
    if positions is not None:
        b = np.zeros(len(positions)) if beliefs is None else shown_belief(beliefs)
        sc = ax.scatter(positions[:, 0], positions[:, 1], c=b, cmap="viridis", s=14, zorder=2,
                        vmin=0.0, vmax=max(float(b.max()), 1e-12))
        if colorbar:
            plt.colorbar(sc, ax=ax, fraction=0.046, pad=0.04, label="belief ν")
    targets = scenario.get("targets") or [scenario["target"]]
    for k, (tx, ty) in enumerate(targets):
        ax.add_patch(Circle((tx, ty), scenario["epsilon"], fill=False, edgecolor="red", linestyle="--", zorder=3))
        ax.plot([tx], [ty], marker="*", color="red", markersize=14, zorder=4,
                label=("target" if len(targets) == 1 else "targets") if k == 0 else None)


def mission_figure(results: dict[str, Any], path: str | Path, *, decisions: Sequence[dict] = (),
                   final_positions: np.ndarray | None = None, final_beliefs: np.ndarray | None = None) -> None:
    """Draw a finished mission to ``path`` (in the format of its suffix, see :func:`figure_format`).

    Parameters
    ----------
    results : dict
        A results.json mapping (``scenario``, ``trajectory``, ``waypoints`` …).
    decisions : sequence of dict, optional
        The runner's decisions (``keep_decisions=True``); the last one's sensor positions are drawn.
    final_positions, final_beliefs : ndarray, optional
        Sensors to draw, if not taken from ``decisions``.
    """
    scenario = results["scenario"]
    if final_positions is None and decisions:
        final_positions = decisions[-1]["positions"]
        if final_beliefs is None:
            final_beliefs = decisions[-1]["belief"]
    fig, ax = plt.subplots(figsize=(7, 6.2))
    draw_world(ax, scenario, positions=final_positions, beliefs=final_beliefs)
    traj = np.asarray(results["trajectory"], dtype=float).reshape(-1, 3)
    ax.plot(traj[:, 0], traj[:, 1], color="black", linewidth=1.5, zorder=5, label="trajectory")
    wps = np.asarray(results["waypoints"], dtype=float).reshape(-1, 2)
    if len(wps):
        ax.plot(wps[:, 0], wps[:, 1], "o", color="orange", markeredgecolor="black", markersize=6, zorder=6,
                label="waypoints")
    sx, sy = scenario["robot_start"]
    ax.add_patch(Circle((sx, sy), scenario["robot_range"], fill=False, edgecolor="0.5", linestyle=":",
                        zorder=1))
    ax.plot([sx], [sy], "s", color="black", markersize=6, zorder=6, label="start")
    met = [e["visited_at"] for e in results.get("targets", ()) if e.get("visited_at") is not None]
    if met and scenario.get("target_speed"):  # moving targets: where each was when the robot came
        met = np.asarray(met, dtype=float)
        ax.plot(met[:, 0], met[:, 1], "x", color="red", markersize=9, zorder=6, label="targets when visited")
    ratio = results.get("path_ratio")
    ax.set_title(f"{'reached' if results['success'] else 'failed: ' + results['reason']} in "
                 f"{results['epochs']} epochs; θ={scenario['theta']}, kernel={scenario['kernel']}"
                 + (f", path/straight={ratio:.2f}" if ratio else ""), fontsize=9)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    save_figure(fig, path)
