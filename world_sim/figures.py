"""The mission figure (the paper's Fig. 4/6 view): sensors coloured by belief, target, obstacles,
the robot's trajectory and its waypoints. Written atomically as PNG.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")  # headless: figures are files, never windows
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

__all__ = ["mission_figure", "save_figure", "draw_world"]


def save_figure(fig: "plt.Figure", path: str | Path, *, dpi: int = 120) -> None:
    """Save ``fig`` as PNG via a temporary file and a rename, then close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        plt.close(fig)


def draw_world(ax: "plt.Axes", scenario: dict, *, positions: np.ndarray | None = None,
               beliefs: np.ndarray | None = None, colorbar: bool = True) -> None:
    """Area, obstacles, target and (optionally) sensors coloured by belief on ``ax``."""
    w, h = scenario["area_width"], scenario["area_height"]
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    for x, y, r in scenario.get("obstacles", []):
        ax.add_patch(Circle((x, y), r, facecolor="0.6", edgecolor="0.2", alpha=0.8, zorder=1))
    if positions is not None:
        b = np.zeros(len(positions)) if beliefs is None else np.asarray(beliefs)
        sc = ax.scatter(positions[:, 0], positions[:, 1], c=b, cmap="viridis", s=14, zorder=2,
                        vmin=0.0, vmax=max(float(b.max()), 1e-12))
        if colorbar:
            plt.colorbar(sc, ax=ax, fraction=0.046, pad=0.04, label="belief ν")
    tx, ty = scenario["target"]
    ax.add_patch(Circle((tx, ty), scenario["epsilon"], fill=False, edgecolor="red", linestyle="--", zorder=3))
    ax.plot([tx], [ty], marker="*", color="red", markersize=14, zorder=4, label="target")


def mission_figure(results: dict[str, Any], path: str | Path, *, decisions: Sequence[dict] = (),
                   final_positions: np.ndarray | None = None, final_beliefs: np.ndarray | None = None) -> None:
    """Draw a finished mission to ``path`` (PNG).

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
    ratio = results.get("path_ratio")
    ax.set_title(f"{'reached' if results['success'] else 'failed: ' + results['reason']} in "
                 f"{results['epochs']} epochs; θ={scenario['theta']}, kernel={scenario['kernel']}, "
                 f"path/straight={ratio:.2f}" if ratio else f"{results['reason']}", fontsize=9)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    save_figure(fig, path)
