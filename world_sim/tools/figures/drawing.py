"""Drawing (matplotlib, headless): the mission figure of ``swarmnav run --figure`` (the paper's Fig. 4/6
view: sensors coloured by belief, target, obstacles, the robot's trajectory and its waypoints) and the
paper's figures of §4-§5 of ``swarmnav figures``. Every figure is written atomically
(:func:`msgs_json.files.atomic_write`), in the format its suffix names (:func:`figure_format`).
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
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from matplotlib.path import Path as _MplPath  # noqa: E402
from matplotlib.transforms import Bbox  # noqa: E402
from mpl_toolkits.axes_grid1 import make_axes_locatable  # noqa: E402
from scipy.spatial import Voronoi  # noqa: E402

from msgs_json.files import atomic_write  # noqa: E402
from msgs_json.planar import shown_belief  # noqa: E402

__all__ = ["mission_figure", "save_figure", "figure_format", "FIGURE_FORMATS", "draw_world", "voronoi_cells", "voronoi_figure", "surfaces_figure",
           "progress_figure", "rrt_figure", "theta_figure", "ml_paths_figure"]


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


# ----------------------------------------------------------------------
# The paper's figures of §4-§5 (``swarmnav figures``). Each function draws data that
# world_sim.tools.figures.analyses computed from seeded runs; nothing here runs a simulation.


def voronoi_cells(points: np.ndarray, *, width: float, height: float) -> list[np.ndarray]:
    """Voronoi cells of ``points`` clipped to the rectangle [0, width] x [0, height].

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Distinct points inside the rectangle, N >= 2.

    Returns
    -------
    list of ndarray, each of shape (V_i, 2)
        Cell i as a closed polygon (first vertex repeated last), in the order of ``points``.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise ValueError(f"points: expected shape (N, 2) with N >= 2, got {pts.shape}")
    # Four far points make every real cell bounded, so each can be clipped as a closed polygon.
    far = 10.0 * max(width, height)
    guard = np.array([[-far, -far], [far + width, -far], [far + width, far + height], [-far, far + height]])
    vor = Voronoi(np.vstack([pts, guard]))
    box = Bbox([[0.0, 0.0], [width, height]])
    cells = []
    for i in range(len(pts)):
        region = vor.regions[vor.point_region[i]]
        if not region or -1 in region:  # pragma: no cover - the guard points rule this out
            raise ValueError(f"points: cell {i} is unbounded")
        poly = vor.vertices[region]
        clipped = _MplPath(np.vstack([poly, poly[:1]]), closed=True).clip_to_bbox(box, inside=True)
        cells.append(np.asarray(clipped.vertices, dtype=float))
    return cells


def _belief_norm(values: np.ndarray) -> LogNorm:
    """Log colour scale over the positive beliefs (they span many decades)."""
    pos = values[values > 0]
    top = float(pos.max()) if pos.size else 1.0
    low = float(pos.min()) if pos.size else top * 1e-6
    return LogNorm(vmin=max(low, top * 1e-12), vmax=top)


def voronoi_figure(path: str | Path, *, scenario: dict, positions: np.ndarray, detected: np.ndarray,
                   panels: Sequence[dict], title: str) -> None:
    """Fig. 2: Voronoi cells coloured by belief, the target and best-neighbour hop sequences.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
    detected : ndarray of bool, shape (N,)
        Sensors that detect the target in the frozen epoch.
    panels : sequence of dict
        One panel each: ``beliefs`` ndarray (N,), ``hops`` (sequence of int index arrays, start first),
        ``title``.
    """
    w, h = scenario["area_width"], scenario["area_height"]
    cells = voronoi_cells(positions, width=w, height=h)
    # Constrained layout: two-line panel titles about as wide as their panels, a two-line suptitle and a
    # colour-bar label next to the neighbour's y label overlapped at fixed margins.
    fig, axes = plt.subplots(1, len(panels), figsize=(7.0 * len(panels), 6.6), squeeze=False, layout="constrained")
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")  # grey: ν = 0, not heard of the target
    det = np.asarray(detected, dtype=bool)
    colours = ["tab:orange", "tab:pink", "white", "tab:cyan"]
    for ax, panel in zip(axes[0], panels):
        beliefs = np.asarray(panel["beliefs"], dtype=float)
        coll = PolyCollection(cells, array=np.ma.masked_less_equal(beliefs, 0.0), cmap=cmap,
                              norm=_belief_norm(beliefs), edgecolors="white", linewidths=0.4, zorder=1)
        ax.add_collection(coll)
        # In axes coordinates: as tall as the equal-aspect axes, and inside their tight box, so the layout
        # engine keeps the next panel's labels clear of this bar's label.
        fig.colorbar(coll, cax=ax.inset_axes((1.02, 0.0, 0.04, 1.0)), label="belief ν (log scale; grey = 0)")
        ax.plot(positions[:, 0], positions[:, 1], ".", color="black", markersize=2, zorder=2)
        if det.any():
            ax.plot(positions[det, 0], positions[det, 1], "o", markerfacecolor="none", markeredgecolor="red",
                    markersize=10, markeredgewidth=1.6, zorder=4, label="detecting sensor (χ = 1)")
        tx, ty = scenario["target"]
        ax.plot([tx], [ty], "o", color="red", markersize=7, zorder=5, label="target")
        for k, seq in enumerate(panel["hops"]):
            xy = positions[np.asarray(seq, dtype=int)]
            c = colours[k % len(colours)]
            ax.plot(xy[:, 0], xy[:, 1], "-", color=c, linewidth=2.0, zorder=3)
            ax.plot(xy[:, 0], xy[:, 1], "o", color=c, markersize=3.5, markeredgecolor="black",
                    markeredgewidth=0.4, zorder=3)
            ax.plot(xy[:1, 0], xy[:1, 1], "s", color=c, markersize=7, markeredgecolor="black", zorder=4)
            ax.plot(xy[-1:, 0], xy[-1:, 1], "X", color=c, markersize=9, markeredgecolor="black", zorder=4)
        ax.set_xlim(0, w)
        ax.set_ylim(0, h)
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_title(panel["title"], fontsize=8.5)
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    fig.suptitle(title + "\nsquares: sensor nearest each corner; X: where its best-neighbour hops stop",
                 fontsize=10)
    save_figure(fig, path)


def _colorbar(ax: "plt.Axes", mappable: Any, label: str) -> None:
    """A colour bar exactly as tall as ``ax`` (equal-aspect axes shrink; fraction-based bars do not)."""
    cax = make_axes_locatable(ax).append_axes("right", size="4%", pad=0.08)
    ax.figure.colorbar(mappable, cax=cax, label=label)


def _robot(ax: "plt.Axes", pose: Sequence[float], *, length: float, label: str | None = "robot") -> None:
    """The robot as a dot with an arrow along its heading."""
    x, y, yaw = (float(v) for v in pose[:3])
    ax.annotate("", xy=(x + length * np.cos(yaw), y + length * np.sin(yaw)), xytext=(x, y),
                arrowprops=dict(arrowstyle="-|>", color="red", lw=1.8), zorder=6)
    ax.plot([x], [y], "o", color="red", markeredgecolor="black", markersize=7, zorder=6, label=label,
            linestyle="none")


def _disc_outline(ax: "plt.Axes", centre: Sequence[float], radius: float, **kw: Any) -> None:
    ax.add_patch(Circle((centre[0], centre[1]), radius, fill=False, **kw))


def surfaces_figure(path: str | Path, *, scenario: dict, panels: Sequence[dict], title: str) -> None:
    """Fig. 4: the robot's implicit surface F at successive waypoints, one panel each (2 x 2).

    Each panel is a dict with ``X``, ``Y`` (P, P) grid, ``F`` (P, P) masked outside the neighbourhood,
    ``sensors`` (M, 2) heard sensors, ``sensor_beliefs`` (M,), ``pose`` (3,), ``waypoint`` (2,),
    ``T`` (waypoint index), ``nu_w``, ``epoch`` and ``trajectory`` (Q, 2), the path driven so far.
    """
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 9.6))
    for ax, panel in zip(axes.flat, list(panels) + [None] * (4 - len(panels))):
        if panel is None:
            ax.axis("off")
            ax.text(0.5, 0.5, "no further waypoint\n(mission ended)", ha="center", va="center",
                    transform=ax.transAxes)
            continue
        pose, wp, rr = panel["pose"], panel["waypoint"], scenario["robot_range"]
        cs = ax.contourf(panel["X"], panel["Y"], panel["F"], levels=14, cmap="viridis", zorder=1)
        ax.contour(panel["X"], panel["Y"], panel["F"], levels=14, colors="black", linewidths=0.3, zorder=2)
        _colorbar(ax, cs, "F")
        _disc_outline(ax, pose, rr, edgecolor="0.3", linestyle=":", zorder=2)
        for x, y, r in scenario.get("obstacles", []):
            ax.add_patch(Circle((x, y), r, facecolor="0.6", edgecolor="0.2", zorder=3))
        traj = np.asarray(panel["trajectory"], dtype=float).reshape(-1, 2)
        ax.plot(traj[:, 0], traj[:, 1], "-", color="white", linewidth=1.2, zorder=3)
        s = np.asarray(panel["sensors"])
        ax.scatter(s[:, 0], s[:, 1], c="white", edgecolors="black", s=16, linewidths=0.6, zorder=4,
                   label=f"heard sensors ({len(s)})")
        _robot(ax, pose, length=0.15 * rr)
        ax.plot([wp[0]], [wp[1]], "*", color="orange", markeredgecolor="black", markersize=15, zorder=5,
                label="waypoint argmax F")
        tx, ty = scenario["target"]
        ax.plot([tx], [ty], "x", color="red", markersize=8, zorder=5, label="target (unknown to robot)")
        ax.set_xlim(pose[0] - rr * 1.05, pose[0] + rr * 1.05)
        ax.set_ylim(pose[1] - rr * 1.05, pose[1] + rr * 1.05)
        ax.set_aspect("equal")
        ax.set_title(f"T = {panel['T']} (epoch {panel['epoch']}): ν_W = {panel['nu_w']:.3g}", fontsize=9)
        ax.legend(loc="lower left", fontsize=6, framealpha=0.8)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)


def progress_figure(path: str | Path, *, T: np.ndarray, nu_w: np.ndarray, waypoint_distance: np.ndarray,
                    robot_distance: np.ndarray, epsilon: float, title: str) -> None:
    """Fig. 5: (a) ν_W against T, (b) distance to the goal against T.

    Parameters
    ----------
    T : ndarray of int, shape (K,)
        Waypoint index, 1-based.
    nu_w, waypoint_distance, robot_distance : ndarray, shape (K,)
        ν_W of waypoint T, its distance to the target, and the robot's distance when it chose it.
    """
    fig, (a, b) = plt.subplots(1, 2, figsize=(10.5, 4.0))
    a.plot(T, nu_w, "o-", color="tab:blue")
    a.set_xlabel("T (waypoint index)")
    a.set_ylabel("ν_W")
    a.set_title("(a) belief of the estimated waypoints", fontsize=9)
    inset = a.inset_axes([0.58, 0.12, 0.38, 0.38])
    inset.semilogy(T, np.maximum(nu_w, 1e-300), "o-", color="tab:blue", markersize=3)
    inset.set_title("log scale", fontsize=7)
    inset.tick_params(labelsize=6)
    b.plot(T, robot_distance, "s-", color="black", label="robot at decision T")
    b.plot(T, waypoint_distance, "o--", color="tab:orange", label="waypoint T")
    b.axhline(epsilon, color="red", linestyle=":", label="ε")
    b.set_xlabel("T (waypoint index)")
    b.set_ylabel("distance to the target")
    b.set_title("(b) Euclidean distance to the goal", fontsize=9)
    b.legend(fontsize=7)
    for ax in (a, b):
        ax.set_xticks(T)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)


def rrt_figure(path: str | Path, *, scenario: dict, X: np.ndarray, Y: np.ndarray, F: np.ndarray,
               tree_edges: np.ndarray, path_xy: np.ndarray, start: Sequence[float], waypoint: Sequence[float],
               sensors: np.ndarray, title: str) -> None:
    """Figs. 6-7: the RRT (black) and the path between two waypoints over the surface's contours.

    Parameters
    ----------
    X, Y, F : ndarray, shape (P, P)
        F masked outside the robot's free neighbourhood.
    tree_edges : ndarray, shape (E, 2, 2)
    path_xy : ndarray, shape (Q, 2)
        The planned (= driven) path, densely sampled.
    start : (x, y, yaw)
    waypoint : (x, y)
    sensors : ndarray, shape (M, 2)
        The sensors the surface was fitted to.
    """
    edges = np.asarray(tree_edges).reshape(-1, 2)
    ends = np.vstack([edges, np.asarray(start[:2], dtype=float)[None], np.asarray(waypoint, dtype=float)[None]])
    lo, hi = ends.min(axis=0), ends.max(axis=0)
    pad = 0.08 * float(max(hi - lo)) + 10.0
    lo, hi = lo - pad, hi + pad
    # Size the figure to the plotted box so that the equal-aspect axes fill it.
    width = 8.0
    fig, ax = plt.subplots(figsize=(width, min(9.0, max(3.5, width * (hi[1] - lo[1]) / (hi[0] - lo[0]))) + 1.0))
    cs = ax.contour(X, Y, F, levels=16, cmap="viridis", linewidths=1.0, zorder=1)
    _colorbar(ax, cs, "F (Gaussian RBF)")
    if len(tree_edges):
        ax.add_collection(LineCollection(np.asarray(tree_edges), colors="black", linewidths=0.35, alpha=0.7,
                                         zorder=2))
    for x, y, r in scenario.get("obstacles", []):
        ax.add_patch(Circle((x, y), r, facecolor="0.55", edgecolor="0.1", alpha=0.9, zorder=3))
    ax.plot(path_xy[:, 0], path_xy[:, 1], "-", color="red", linewidth=2.2, zorder=4, label="path")
    s = np.asarray(sensors)
    ax.plot(s[:, 0], s[:, 1], ".", color="tab:blue", markersize=4, zorder=3, label="heard sensors")
    span = float(np.hypot(waypoint[0] - start[0], waypoint[1] - start[1]))
    _robot(ax, start, length=max(0.12 * span, 5.0), label="robot at T_i")
    ax.plot([waypoint[0]], [waypoint[1]], "*", color="orange", markeredgecolor="black", markersize=16,
            zorder=5, label="waypoint T_i")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    fig.suptitle(title, fontsize=9)
    ax.legend(loc="best", fontsize=7, framealpha=0.85)
    save_figure(fig, path)


def theta_figure(path: str | Path, *, series: Sequence[dict], title: str) -> None:
    """Fig. 8: ν_W against T for several θ; linear and log axes side by side.

    Each entry of ``series``: ``theta``, ``T`` (K,), ``nu_w`` (K,), ``label``.
    """
    fig, (a, b) = plt.subplots(1, 2, figsize=(10.5, 4.0))
    for entry in series:
        T, nu = np.asarray(entry["T"]), np.asarray(entry["nu_w"], dtype=float)
        a.plot(T, nu, "o-", label=entry["label"])
        b.semilogy(T, np.maximum(nu, 1e-300), "o-", label=entry["label"])
    a.set_ylabel("ν_W")
    b.set_ylabel("ν_W (log scale)")
    longest = max((len(e["T"]) for e in series), default=0)
    for ax in (a, b):
        ax.set_xlabel("T (waypoint index)")
        ax.set_xticks(range(1, longest + 1))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)


def ml_paths_figure(path: str | Path, *, scenario: dict, runs: Sequence[dict], title: str) -> None:
    """Fig. 9: trajectories of ML missions (noise d) beside the same seeds with d = 0.

    Each entry of ``runs``: ``seed``, ``ml`` (P, 2) and ``exact`` (Q, 2) trajectories, ``ml_waypoints``
    (K, 2), ``ml_clouds`` (list of (S, 2) ML waypoint samples), ``ml_label``, ``exact_label``.
    """
    fig, ax = plt.subplots(figsize=(7.6, 6.6))
    draw_world(ax, scenario, colorbar=False)
    colours = ["tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:olive"]
    for k, run in enumerate(runs):
        c = colours[k % len(colours)]
        for cloud in run["ml_clouds"]:
            cloud = np.asarray(cloud).reshape(-1, 2)
            ax.plot(cloud[:, 0], cloud[:, 1], ".", color=c, markersize=1, alpha=0.12, zorder=2)
        ml, ex = np.asarray(run["ml"]), np.asarray(run["exact"])
        ax.plot(ml[:, 0], ml[:, 1], "-", color=c, linewidth=1.8, zorder=4, label=run["ml_label"])
        ax.plot(ex[:, 0], ex[:, 1], "--", color=c, linewidth=1.2, zorder=4, label=run["exact_label"])
        wps = np.asarray(run["ml_waypoints"]).reshape(-1, 2)
        ax.plot(wps[:, 0], wps[:, 1], "o", color=c, markeredgecolor="black", markersize=5, zorder=5)
    sx, sy = scenario["robot_start"]
    ax.plot([sx], [sy], "s", color="black", markersize=6, zorder=6, label="start")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=6.5, framealpha=0.85)
    save_figure(fig, path)


def tracking_figure(path: str | Path, *, scenario: dict, panels: Sequence[dict], title: str) -> None:
    """Noisy motion, open loop beside closed loop: the true path, the odometry, the discs planned against.

    Each entry of ``panels``: ``trajectory`` (P, 2) true and ``odometry`` (P, 2) estimated positions,
    ``waypoints`` (K, 2), ``inflated`` (discs (x, y, r) the last plan avoided), ``label``.
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 6.0), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        draw_world(ax, scenario, colorbar=False)
        for x, y, r in panel["inflated"]:
            _disc_outline(ax, (x, y), r, edgecolor="0.3", linestyle=":", linewidth=1.0, zorder=2)
        true, odo = np.asarray(panel["trajectory"]), np.asarray(panel["odometry"])
        ax.plot(true[:, 0], true[:, 1], "-", color="tab:blue", linewidth=1.8, zorder=4, label="true path")
        ax.plot(odo[:, 0], odo[:, 1], "--", color="tab:orange", linewidth=1.3, zorder=4, label="odometry")
        wps = np.asarray(panel["waypoints"]).reshape(-1, 2)
        ax.plot(wps[:, 0], wps[:, 1], "o", color="tab:orange", markeredgecolor="black", markersize=4, zorder=5,
                label="waypoints (odometry frame)")
        sx, sy = scenario["robot_start"]
        ax.plot([sx], [sy], "s", color="black", markersize=6, zorder=6, label="start")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_title(panel["label"], fontsize=8.5)
        ax.legend(loc="upper left", fontsize=6.5, framealpha=0.85)
    fig.suptitle(title, fontsize=9.5)
    save_figure(fig, path)
