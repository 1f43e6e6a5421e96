"""The shadows figure of ``swarmnav figures`` (``shadows_network.png``): one mission among discs, with the
discs transparent to radio (left) and blocking it (right, ``obstacles_block_radio``).

Each panel shows the swarm at the epoch the robot first became aware (its first waypoint): the links the
sensors used that epoch (grey), on the right also the pairs within R_s that a disc blocked (red), the
sensors coloured by belief, and the whole trajectory. The discs are the scenario's, or, when it has none,
the seeded random layout of ``swarmnav sweep --param disc_coverage=0.2`` for the scenario's seed
(:func:`swarmnav.tools.discs.coverage_obstacles`), so the figure shows a mission of the shadows sweep.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
import matplotlib.pyplot as plt

from world_sim.mission.core import EpochRecord
from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import Scenario
from world_sim.sim.world import blocked_links
from swarmnav.tools.discs import coverage_obstacles
from swarmnav.figures.drawing import draw_world, save_figure

__all__ = ["FIGURE_COVERAGE", "shadow_panels", "shadows_figure", "draw_shadows"]

#: The coverage of the random layout drawn when the scenario has no obstacles.
FIGURE_COVERAGE = 0.2


class _Epochs:
    """An observer of the mission core keeping every closed epoch's positions, links and beliefs."""

    def __init__(self) -> None:
        self.epochs: dict[int, dict[str, np.ndarray]] = {}

    def see(self, action: Any) -> None:
        if isinstance(action, EpochRecord):
            e = action.epoch
            self.epochs[e.index] = {"positions": e.positions, "rows": e.links.rows.copy(),
                                    "cols": e.links.indices.copy(), "belief": action.belief.copy()}

    def close(self, results: Any) -> None:  # noqa: ARG002 (the observer protocol)
        pass


def shadow_panels(base: Scenario) -> tuple[Scenario, list[dict[str, Any]]]:
    """The two missions of the figure: the scenario with its discs (see the module docstring), run with
    ``obstacles_block_radio`` false and true.

    Returns
    -------
    scenario : Scenario
        The scenario drawn (its obstacles set, the key false).
    panels : list of dict
        Per mission: ``block`` (the key), its results' ``success``, ``epochs``, ``first_aware_epoch``,
        ``path_ratio``, ``trajectory`` (P, 3) and ``waypoints``, and at the first-aware epoch ``epoch``,
        ``positions`` (N, 2), ``belief`` (N,), ``links`` (L, 2) (directed, receiver first) and ``blocked``
        (B, 2, 2), the segments of the pairs in range that a disc blocks (none when the key is false).
    """
    obstacles = base.obstacles or coverage_obstacles(base, FIGURE_COVERAGE, base.seed)
    scenario = base.replace(obstacles=obstacles, obstacles_block_radio=False)
    panels = []
    for block in (False, True):
        s = scenario.replace(obstacles_block_radio=block)
        seen = _Epochs()
        r = run_mission(s, observers=[seen])
        epoch = r["first_aware_epoch"] or max(seen.epochs, default=0)
        snap = seen.epochs.get(epoch)
        panel = {"block": block, "success": r["success"], "epochs": r["epochs"],
                 "first_aware_epoch": r["first_aware_epoch"], "path_ratio": r["path_ratio"],
                 "trajectory": r["trajectory"], "waypoints": r["waypoints"], "epoch": epoch,
                 "shadows": r.get("shadows")}
        if snap is not None:
            pos = snap["positions"]
            panel.update(positions=pos.tolist(), belief=snap["belief"].tolist(),
                         links=np.column_stack([snap["rows"], snap["cols"]]).tolist(),
                         blocked=blocked_links(pos, s).tolist())
        panels.append(panel)
    return scenario, panels


def draw_shadows(out: Path, base: Scenario, data: dict[str, Any]) -> None:
    """Compute and draw ``shadows_network.png`` into ``out``; its numbers go in ``data["shadows_network"]``."""
    scenario, panels = shadow_panels(base)
    shadows_figure(out / "shadows_network.png", scenario=scenario.to_dict(), panels=panels)
    data["shadows_network"] = {"obstacles": [list(o) for o in scenario.obstacles], "panels": [
        {k: p[k] for k in ("block", "success", "epochs", "first_aware_epoch", "path_ratio", "epoch", "shadows")}
        | {"links": len(p.get("links", [])), "blocked": len(p.get("blocked", []))} for p in panels]}


def shadows_figure(path: str | Path, *, scenario: dict, panels: list[dict[str, Any]]) -> None:
    """Two panels side by side (see the module docstring), written to ``path``."""
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2))
    for ax, p in zip(axes, panels):
        pos = np.asarray(p.get("positions", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
        draw_world(ax, scenario, positions=pos if len(pos) else None,
                   beliefs=np.asarray(p["belief"]) if len(pos) else None, colorbar=False)
        if len(pos):
            links = np.asarray(p["links"], dtype=int).reshape(-1, 2)
            ax.add_collection(LineCollection(pos[links], colors="0.45", linewidths=0.5, zorder=1.5,
                                             label="links used"))
            blocked = np.asarray(p["blocked"], dtype=float).reshape(-1, 2, 2)
            if len(blocked):
                ax.add_collection(LineCollection(blocked, colors="red", linewidths=0.7, zorder=1.6,
                                                 label="blocked by a disc"))
        traj = np.asarray(p["trajectory"], dtype=float).reshape(-1, 3)
        ax.plot(traj[:, 0], traj[:, 1], color="black", linewidth=1.5, zorder=5, label="trajectory")
        ratio = f"{p['path_ratio']:.2f}" if p["path_ratio"] else "–"
        outcome = f"reached in {p['epochs']} epochs" if p["success"] else f"failed after {p['epochs']} epochs"
        ax.set_title(f"{'discs block radio and sensing' if p['block'] else 'radio passes through the discs'}\n"
                     f"first aware at epoch {p['first_aware_epoch']} (network shown), {outcome}, "
                     f"path ratio {ratio}", fontsize=9)
        ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    save_figure(fig, path)
