"""The paper's analyses behind ``swarmnav figures``: each figure's data computed from seeded runs, then
drawn by :mod:`swarmnav.figures.drawing`.

Every figure comes from the mission runner (:func:`world_sim.mission.runner.run_mission`) or from the world
and the gossip alone (Fig. 2), seeded by the scenario's seed: the same seed draws the same figures. Each
figure fixes only what the paper fixes for it (e.g. θ = 0.8 for Fig. 9, the Gaussian kernel for
Figs. 6-7); everything else comes from ``--scenario``/``--set``. The paper's figures (Figs. 2-9) draw the
paper's own surface: they pin ``rbf_smoothing`` to 0 (:data:`PAPER_SURFACE`) whatever the scenario says (the
default is auto); the figures beyond the paper take the scenario's. The RRT of Figs. 6-7 is the tree of the
plan the navigator actually used: the mission is run with its planner recorded
(:class:`~swarmnav.figures.missions.PlanRecorder`), and the chosen leg is re-planned with the
recorded arguments and ``with_tree=True``, which must return the same controls.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from scipy.spatial import cKDTree

from robot_navigator.kinematics import rollout
from robot_navigator.planning import plan_path
from world_sim.sim.scenario import Scenario
import swarmnav.figures.drawing as drawing
from swarmnav.figures import FIGURES
from swarmnav.figures.missions import (MissionCache, PlanCall, fitted_points, outcome, progress_series,
                                              surface_grid, trajectory_until)
from swarmnav.figures.network import frozen_network, local_maxima
from swarmnav.figures.smoothing import density_summary, smoothing_density_figure

__all__ = ["FIGURES", "DEFAULT_OBSTACLES", "THETAS", "FigureSettings", "make_figures"]


#: Figure names, in the paper's order, then those beyond the paper; each is written as ``<name>.png``.
#: Obstacles of the tracking figure when the scenario has none (those of the tracking sweep, RESULTS).
TRACKING_OBSTACLES = ((200.0, 130.0, 35.0), (300.0, 190.0, 30.0), (120.0, 60.0, 20.0))
#: actuation_noise = odometry_noise of the tracking figure when the scenario sets neither.
TRACKING_NOISE = 0.1
#: Obstacles of Fig. 7 when the scenario has none: both cut the straight line from start to target.
DEFAULT_OBSTACLES = ((200.0, 120.0, 35.0), (300.0, 170.0, 30.0))
#: The gossip parameters of Fig. 8.
THETAS = (0.02, 0.2, 0.8)
#: What the paper's figures pin: its surface interpolates the heard beliefs (the default smoothing is auto).
PAPER_SURFACE = {"rbf_smoothing": 0.0}


@dataclass(frozen=True)
class FigureSettings:
    """How much work the figures do (``--quick`` shrinks it for tests).

    Attributes
    ----------
    voronoi_epochs : int
        Epochs of gossip after the first detection before the network of Fig. 2 is frozen.
    ml_seeds : int
        Missions of Fig. 9 (seeds seed, seed + 1, ...), each run with noise and without.
    ml_samples : int or None
        M of the ML waypoint; None: the scenario's ``ml_samples``.
    ml_noise : float
        d of Fig. 9 when the scenario's ``loc_noise`` is 0.
    ml_theta : float
        θ of Fig. 9.
    surface_points : int
        Grid points per axis of the contour plots.
    sweeps : str
        Directory of the sweep CSVs that the smoothing_density, targets_k and targets_speed figures read
        (they run no mission; several and moving targets: :mod:`swarmnav.figures.targets`).
    """

    voronoi_epochs: int = 150
    ml_seeds: int = 3
    ml_samples: int | None = None
    ml_noise: float = 10.0
    ml_theta: float = 0.8
    surface_points: int = 121
    sweeps: str = "docs/sweeps"

    @classmethod
    def quick(cls) -> "FigureSettings":
        """The ``--quick`` settings: 30 epochs, one ML seed of 60 samples, 61 x 61 contour grids."""
        return cls(voronoi_epochs=30, ml_seeds=1, ml_samples=60, surface_points=61)


def _segment_clearance(a: np.ndarray, b: np.ndarray, obstacles: Sequence[Sequence[float]]) -> float:
    """min over obstacles of (distance from the segment a-b to the centre) - radius; inf if none."""
    best = math.inf
    ab = b - a
    for ox, oy, r in obstacles:
        c = np.array([ox, oy])
        t = float(np.clip(np.dot(c - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(a + t * ab - c)) - r)
    return best


def _fig2(out: Path, base: Scenario, st: FigureSettings, data: dict) -> None:
    net = frozen_network(base, epochs_after=st.voronoi_epochs)

    def summary(belief: np.ndarray, hops: list) -> dict:
        ends = [int(h[-1]) for h in hops]
        return {"hops": [h.tolist() for h in hops], "hop_end_detects": [bool(net.detected[e]) for e in ends],
                "hop_beliefs": [belief[h].tolist() for h in hops],
                "positive_fraction": float(np.mean(belief > 0)), "argmax_belief": int(np.argmax(belief)),
                "local_maxima": (maxima := local_maxima(net.positions, belief, base.sensor_range)),
                "non_detecting_local_maxima": [i for i in maxima if not net.detected[i]]}

    snap, steady = summary(net.belief, net.hops), summary(net.steady_belief, net.steady_hops)
    data["fig2_voronoi"] = {"epoch": net.epoch, "first_detection": net.first_detection, "theta": base.theta,
                            "detecting": np.flatnonzero(net.detected).tolist(),
                            "steady_iterations": net.steady_iterations, "snapshot": snap, "steady": steady}

    def caption(d: dict) -> str:
        return (f"hops from the 4 corners ending at a detecting sensor: {sum(d['hop_end_detects'])}/4; "
                f"ν > 0: {100 * d['positive_fraction']:.0f}%; non-detecting local maxima of ν: "
                f"{len(d['non_detecting_local_maxima'])}")

    panels = [
        {"beliefs": net.belief, "hops": net.hops,
         "title": f"(a) the mobile network's beliefs at epoch {net.epoch}, frozen\n{caption(snap)}"},
        {"beliefs": net.steady_belief, "hops": net.steady_hops,
         "title": f"(b) the fixed point of Algorithm 1 on this frozen network (links and χ held; "
                  f"{net.steady_iterations} policy-iteration rounds)\n{caption(steady)}"},
    ]
    title = (f"Voronoi partition by sensor belief: epoch {net.epoch}, {net.epoch - net.first_detection} epochs "
             f"after the first detection; θ={base.theta}, N={base.n_sensors}, R_s={base.sensor_range:g}, "
             f"seed {base.seed}")
    drawing.voronoi_figure(out / "fig2_voronoi.png", scenario=base.to_dict(), positions=net.positions,
                           detected=net.detected, panels=panels, title=title)


def _surface_panels(results: dict, scenario: Scenario, n: int, count: int) -> tuple[list, list]:
    panels, checks = [], []
    for i, d in enumerate(results["_decisions"][:count]):
        pts, b = fitted_points(d)
        X, Y, F, surface = surface_grid(pts, b, d["pose"], scenario=scenario, kernel=scenario.kernel, n=n)
        dec = d["decision"]
        origin = np.asarray(d["pose"][:2], dtype=float)
        # F at the chosen waypoint must be the navigator's ν_W, or this is not the robot's surface.
        f_wp = float(surface((np.asarray(dec.waypoint) - origin)[None])[0])
        checks.append({"T": i + 1, "nu_w": float(dec.waypoint_belief), "F_at_waypoint": f_wp,
                       "F_grid_max": float(F.max())})
        panels.append({"X": X, "Y": Y, "F": F, "sensors": pts, "sensor_beliefs": b, "pose": d["pose"],
                       "waypoint": dec.waypoint, "T": i + 1, "nu_w": float(dec.waypoint_belief),
                       "epoch": d["epoch"], "trajectory": trajectory_until(results, i)})
    return panels, checks


def _fig4_fig5(out: Path, base: Scenario, st: FigureSettings, missions: MissionCache, data: dict,
               which: set) -> None:
    s = base.replace(kernel="imq")
    results, _ = missions.get(s)
    scen = results["scenario"]
    if "fig4_surfaces" in which:
        panels, checks = _surface_panels(results, s, st.surface_points, 4)
        data["fig4_surfaces"] = {"panels": checks, "outcome": outcome(results)}
        drawing.surfaces_figure(out / "fig4_surfaces.png", scenario=scen, panels=panels,
                                title=f"Implicit imq surfaces F at successive waypoints (the paper's, "
                                      f"rbf_smoothing 0); θ={s.theta}, seed {s.seed}; mission {outcome(results)}")
    if "fig5_progress" in which:
        series = progress_series(results)
        data["fig5_progress"] = {**series, "outcome": outcome(results),
                                 "monotone": bool(results["waypoint_beliefs_monotone"])}
        drawing.progress_figure(out / "fig5_progress.png", T=np.asarray(series["T"]),
                                nu_w=np.asarray(series["nu_w"]),
                                waypoint_distance=np.asarray(series["waypoint_distance"]),
                                robot_distance=np.asarray(series["robot_distance"]), epsilon=s.epsilon,
                                title=f"imq, θ={s.theta}, seed {s.seed}: {outcome(results)}; "
                                      f"ν_W monotone: {results['waypoint_beliefs_monotone']}")


def _rrt(out: Path, name: str, s: Scenario, st: FigureSettings, missions: MissionCache, data: dict,
         with_obstacles: bool) -> None:
    results, calls = missions.get(s)
    decisions = results["_decisions"]
    if len(calls) != len(decisions):
        raise RuntimeError(f"{name}: recorded {len(calls)} plan_path calls for {len(decisions)} decisions")
    if not any(len(c.plan.controls) for c in calls):
        raise RuntimeError(f"{name}: the mission planned no leg")
    pick, why = _drawn_leg(calls, s.obstacles if with_obstacles else None)
    call = calls[pick]
    replan = plan_path(call.start, call.goal, **{**call.kwargs, "with_tree": True})
    same = np.array_equal(replan.controls, call.plan.controls)
    if not same:
        raise RuntimeError(f"{name}: re-planning leg {pick + 1} with with_tree=True gave a different plan")
    d = decisions[pick]
    pts, b = fitted_points(d)
    X, Y, F, _ = surface_grid(pts, b, d["pose"], scenario=s, kernel="gaussian", n=st.surface_points)
    used = d["decision"].plan
    path_xy = rollout(tuple(call.start), np.asarray(used.controls), s.plan_step)[:, :2]
    clearance = _segment_clearance(*_straight(call), s.obstacles)
    data[name] = {"leg": pick + 1, "legs": len(decisions), "tree_edges": int(len(replan.tree_edges)),
                  "iterations": int(replan.iterations), "exact": bool(used.exact),
                  "goal_distance": float(used.goal_distance), "path_length": float(used.length),
                  "straight_length": float(np.linalg.norm(np.subtract(*_straight(call)))),
                  "straight_line_clearance": None if math.isinf(clearance) else clearance,
                  "outcome": outcome(results), "replan_identical": same,
                  "obstacles": [list(o) for o in s.obstacles]}
    method = getattr(used, "method", "rrt")
    rrt_length = getattr(used, "rrt_length", used.length)
    data[name].update(method=method, rrt_length=float(rrt_length),
                      rrt_exact=bool(getattr(used, "rrt_exact", used.exact)))
    title = (f"RRT (black, {len(replan.tree_edges)} segments, {replan.iterations} iterations) and the path "
             f"T={pick + 1}→T={pick + 2}\n({why}); Gaussian RBF, θ={s.theta}, seed {s.seed}; "
             f"plan {'exact' if used.exact else 'approximate'} ({method}): length {used.length:.0f} "
             f"(RRT branch {rrt_length:.0f}, straight line {data[name]['straight_length']:.0f})\n"
             f"mission {outcome(results)}")
    drawing.rrt_figure(out / f"{name}.png", scenario=results["scenario"], X=X, Y=Y, F=F,
                       tree_edges=replan.tree_edges, path_xy=path_xy, start=call.start, waypoint=call.goal,
                       sensors=pts, title=title)


def _straight(call: PlanCall) -> tuple[np.ndarray, np.ndarray]:
    """The leg's straight line: start (2,) and goal (2,)."""
    return np.asarray(call.start[:2], dtype=float), np.asarray(call.goal, dtype=float)


def _drawn_leg(calls: Sequence[PlanCall], obstacles: Sequence[Sequence[float]] | None) -> tuple[int, str]:
    """The leg Fig. 6 (``obstacles`` None) or Fig. 7 draws, and why it was chosen."""
    if obstacles is None:
        pick = _longest_leg(calls)
        return pick, "the longest leg after the first" if pick > 0 else "the longest leg"
    legs = [i for i, c in enumerate(calls) if len(c.plan.controls)]
    # The leg whose straight line cuts deepest into an obstacle: the one where planning around matters.
    pick = min(legs, key=lambda i: (_segment_clearance(*_straight(calls[i]), obstacles), i))
    why = ("the leg whose straight line cuts deepest into an obstacle"
           if _segment_clearance(*_straight(calls[pick]), obstacles) < 0 else
           "no leg's straight line crosses an obstacle; the one passing closest")
    return pick, why


def _longest_leg(calls: Sequence[PlanCall]) -> int:
    """Index of the longest planned leg after the first (which starts in the corner, where three
    quarters of the robot's neighbourhood lie outside the area), or of the first if it is the only one."""
    def length(i: int) -> float:
        c = calls[i]
        return math.hypot(c.goal[0] - c.start[0], c.goal[1] - c.start[1])

    legs = [i for i, c in enumerate(calls) if len(c.plan.controls)]
    later = [i for i in legs if i > 0] or legs
    return max(later, key=lambda i: (length(i), -i))


def _leg_obstacle(s: Scenario, missions: MissionCache) -> tuple[float, float, float]:
    """A disc across the middle of the leg of Fig. 6 (:func:`_longest_leg`) of the obstacle-free mission.

    With it, that leg's waypoint stays free (it is a fifth of the leg away from the disc), so the
    navigator very likely picks it again and the RRT has to go around: the situation of Fig. 7.
    """
    _, calls = missions.get(s)
    if not any(len(c.plan.controls) for c in calls):
        return DEFAULT_OBSTACLES[0]
    c = calls[_longest_leg(calls)]
    length = math.hypot(c.goal[0] - c.start[0], c.goal[1] - c.start[1])
    mx, my = 0.5 * (c.start[0] + c.goal[0]), 0.5 * (c.start[1] + c.goal[1])
    # The robot must not start inside it (the scenario refuses that).
    room = math.hypot(mx - s.robot_start[0], my - s.robot_start[1]) - 10.0
    return (mx, my, max(5.0, round(min(0.3 * length, room), 1)))


def _fig8(out: Path, base: Scenario, missions: MissionCache, data: dict) -> None:
    series = []
    for theta in THETAS:
        results, _ = missions.get(base.replace(kernel="imq", theta=theta))
        p = progress_series(results)
        series.append({"theta": theta, "T": p["T"], "nu_w": p["nu_w"],
                       "label": f"θ = {theta}: {outcome(results)}",
                       "outcome": outcome(results), "epochs": results["epochs"],
                       "first_aware_epoch": results["first_aware_epoch"]})
    data["fig8_theta"] = series
    drawing.theta_figure(out / "fig8_theta.png", series=series,
                         title=f"ν_W against T for three gossip parameters θ (imq, seed {base.seed})")


def _fig9(out: Path, base: Scenario, st: FigureSettings, missions: MissionCache, data: dict) -> None:
    noise = base.loc_noise if base.loc_noise > 0 else st.ml_noise
    samples = st.ml_samples if st.ml_samples is not None else base.ml_samples
    runs, rows = [], []
    for k in range(st.ml_seeds):
        seed = base.seed + k
        common = dict(kernel="imq", theta=st.ml_theta, seed=seed)
        ml, _ = missions.get(base.replace(loc_noise=noise, ml_samples=samples, **common))
        exact, _ = missions.get(base.replace(loc_noise=0.0, **common))
        clouds = [d["decision"].ml_samples for d in ml["_decisions"] if d["decision"].ml_samples is not None]
        ml_t = np.asarray(ml["trajectory"])[:, :2]
        ex_t = np.asarray(exact["trajectory"])[:, :2]
        # Steady-state deviation: how far the ML path strays from the d = 0 path, point by point.
        gap = cKDTree(ex_t).query(ml_t)[0]
        rows.append({"seed": seed, "ml": outcome(ml), "exact": outcome(exact),
                     "ml_path_length": ml["path_length"], "exact_path_length": exact["path_length"],
                     "ml_final_distance": ml["final_distance"], "exact_final_distance": exact["final_distance"],
                     "max_gap": float(gap.max()), "mean_gap": float(gap.mean())})
        runs.append({"seed": seed, "ml": ml_t, "exact": ex_t, "ml_waypoints": ml["waypoints"],
                     "ml_clouds": clouds if k == 0 else [],
                     "ml_label": f"seed {seed}, d={noise:g}: {outcome(ml)}",
                     "exact_label": f"seed {seed}, d=0: {outcome(exact)}"})
    data["fig9_ml_paths"] = {"noise": noise, "samples": samples, "theta": st.ml_theta, "runs": rows}
    drawing.ml_paths_figure(out / "fig9_ml_paths.png", scenario=base.replace(theta=st.ml_theta).to_dict(),
                            runs=runs,
                            title=f"ML paths (solid) under localisation noise d={noise:g}, ML samples "
                                  f"N={samples}, θ={st.ml_theta}, imq; dashed: same seeds with d=0\n"
                                  f"(dots: the ML waypoint samples of seed {base.seed})")


def _smoothing_density(out: Path, st: FigureSettings, data: dict) -> None:
    summary = density_summary(st.sweeps)
    data["smoothing_density"] = summary
    smoothing_density_figure(out / "smoothing_density.png", summary=summary,
                             title="rbf_smoothing 0, 0.01 and auto (leave-one-out) against density "
                                   "(N = 150: 100 seeds; denser: 10 seeds)")


def _targets_k(out: Path, st: FigureSettings, data: dict) -> None:
    from swarmnav.figures import targets as several  # here: python -m ...targets runs it as __main__

    rows = several.read_sweep(Path(st.sweeps) / several.K_SWEEP)
    data["targets_k"] = several.targets_k_figure(
        out / "targets_k.png", rows, title="Several targets: the robot visits every one (100 seeds per K; "
        "95 % Wilson / order-statistic intervals)")


def _targets_speed(out: Path, st: FigureSettings, data: dict) -> None:
    from swarmnav.figures import targets as several

    rows = several.read_sweep(Path(st.sweeps) / several.SPEED_SWEEP)
    data["targets_speed"] = several.targets_speed_figure(
        out / "targets_speed.png", rows, title="Moving targets: each walks like a sensor at target_speed "
        "(100 seeds per point; 95 % Wilson / order-statistic intervals)")


def _fig_tracking(out: Path, base: Scenario, missions: MissionCache, data: dict) -> None:
    noise = base.actuation_noise or base.odometry_noise or TRACKING_NOISE
    # The closed loop of docs/RESULTS.md's section on it: the escape that points away and a 3 sigma margin
    # (the defaults are the tangent escape and 2.5 sigma, "Where is the frontier of success against collisions").
    s = base.replace(obstacles=base.obstacles or TRACKING_OBSTACLES, actuation_noise=base.actuation_noise or noise,
                     odometry_noise=base.odometry_noise or noise, escape_turn="away", margin_sigmas=3.0)
    panels, rows = [], []
    for tracking in ("open_loop", "closed_loop"):
        r, calls = missions.get(s.replace(tracking=tracking))
        hits = r["collisions"]["entries"]
        label = (f"{tracking}: {outcome(r)}, path ratio {r['path_ratio']:.2f},\nmean tracking error "
                 f"{r['tracking_error']['mean']:.1f}, final odometry error {r['odometry_error']['final']:.1f}, "
                 f"{hits} disc entr{'y' if hits == 1 else 'ies'}")
        inflated = [tuple(o) for o in calls[-1].kwargs["obstacles"]] if calls and tracking == "closed_loop" else []
        panels.append({"trajectory": np.asarray(r["trajectory"])[:, :2], "odometry": np.asarray(r["odometry"])[:, :2],
                       "waypoints": r["waypoints"], "inflated": inflated, "label": label})
        rows.append({"tracking": tracking, "success": r["success"], "path_ratio": r["path_ratio"],
                     "tracking_error": r["tracking_error"], "odometry_error": r["odometry_error"],
                     "collisions": r["collisions"], "inflated_last": inflated})
    data["fig_tracking"] = {"actuation_noise": s.actuation_noise, "odometry_noise": s.odometry_noise, "runs": rows}
    drawing.tracking_figure(out / "fig_tracking.png", scenario=s.to_dict(), panels=panels,
                            title=f"Noisy motion (actuation_noise = {s.actuation_noise:g}, odometry_noise = "
                                  f"{s.odometry_noise:g}, seed {s.seed}): open loop (the paper's plans as sent) "
                                  f"and Kanayama's tracker on odometry\n(dotted: the discs of the last closed-loop "
                                  f"plan, inflated by 3σ of the robot's position error)")


def _insiders(out: Path, st: FigureSettings, data: dict) -> None:
    """From the sweeps, not from missions run here: 1 400 missions are a sweep's work, not a figure's."""
    from swarmnav.figures.insiders import insider_summary, insiders_figure, load_rows

    summary = insider_summary(load_rows(st.sweeps))
    insiders_figure(summary, out / "insiders_robust.png")
    data["insiders_robust"] = [{k: v for k, v in s.items()} for s in summary]


def _ratio(out: Path, st: FigureSettings, data: dict) -> None:
    """The N = 150 authenticated epoch beside its String floor, from the bench's rows (docs/sweeps)."""
    from swarmnav.figures.ratio import ROWS_FILE, load_ratio_rows, ratio_figure, ratio_series

    series = ratio_series(load_ratio_rows(Path(st.sweeps) / ROWS_FILE))
    ratio_figure(series, out / "ros_ratio.png")
    data["ros_ratio"] = series


def _realtime(out: Path, st: FigureSettings, data: dict) -> None:
    """Success and missed tx against N at 10 Hz, from the --transport ros sweep (docs/sweeps)."""
    from swarmnav.figures.realtime import draw

    draw(out, st.sweeps, data)


def _scaling(out: Path, st: FigureSettings, data: dict) -> None:
    """From the ROS bench's rows (docs/sweeps): an hour of launches is the bench's work, not a figure's."""
    from swarmnav.figures.scaling import ROWS_FILE, load_scaling_rows, scaling_figure, scaling_series

    series = scaling_series(load_scaling_rows(Path(st.sweeps) / ROWS_FILE))
    scaling_figure(series, out / "ros_scaling.png")
    data["ros_scaling"] = series


def make_figures(base: Scenario, out: str | Path, *, settings: FigureSettings | None = None,
                 only: Sequence[str] | None = None,
                 log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Draw the figures into ``out`` and return the numbers behind them.

    Parameters
    ----------
    base : Scenario
        The scenario every figure starts from (see the module docstring for what each figure fixes).
    out : path
        Directory of the PNGs (created).
    settings : FigureSettings, optional
    only : sequence of str, optional
        A subset of :data:`FIGURES`.
    log : callable, optional
        Receives one line per figure drawn (name and seconds).

    Returns
    -------
    dict
        Per figure, the data drawn (JSON-serialisable), plus ``"timings"`` in seconds.
    """
    st = settings or FigureSettings()
    which = set(FIGURES if not only else only)
    unknown = which - set(FIGURES)
    if unknown:
        raise ValueError(f"only: unknown figure(s) {', '.join(sorted(unknown))} (known: {', '.join(FIGURES)})")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    missions = MissionCache()
    data: dict[str, Any] = {"scenario": base.to_dict(), "timings": {}}
    beyond = base  # the figures beyond the paper: the scenario as given
    base = base.replace(**PAPER_SURFACE)  # the paper's figures: its own surface

    def timed(name: str, fn: Callable[[], None]) -> None:
        t0 = time.perf_counter()
        fn()
        data["timings"][name] = round(time.perf_counter() - t0, 3)
        if log is not None:
            log(f"{name}: {data['timings'][name]:.1f} s")

    gauss = base.replace(kernel="gaussian", obstacles=())

    def fig7() -> None:
        obstacles = base.obstacles or DEFAULT_OBSTACLES + (_leg_obstacle(gauss, missions),)
        _rrt(out, "fig7_rrt_obstacles", gauss.replace(obstacles=obstacles), st, missions, data, True)

    def shadows() -> None:
        from swarmnav.figures.shadows import draw_shadows  # beyond the paper: its own module

        draw_shadows(out, beyond, data)

    # In drawing order; a name joined by "+" draws those figures at once (fig 5 is fig 4's missions).
    drawers: list[tuple[str, Callable[[], None]]] = [
        ("fig2_voronoi", lambda: _fig2(out, base, st, data)),
        ("fig4_surfaces+fig5_progress", lambda: _fig4_fig5(out, base, st, missions, data, which)),
        ("fig6_rrt", lambda: _rrt(out, "fig6_rrt", gauss, st, missions, data, False)),
        ("fig7_rrt_obstacles", fig7),
        ("fig8_theta", lambda: _fig8(out, base, missions, data)),
        ("fig9_ml_paths", lambda: _fig9(out, base, st, missions, data)),
        ("fig_tracking", lambda: _fig_tracking(out, beyond, missions, data)),
        ("smoothing_density", lambda: _smoothing_density(out, st, data)),
        ("shadows_network", shadows),
        ("targets_k", lambda: _targets_k(out, st, data)),
        ("targets_speed", lambda: _targets_speed(out, st, data)),
        ("insiders_robust", lambda: _insiders(out, st, data)),
        ("ros_scaling", lambda: _scaling(out, st, data)),
        ("ros_ratio", lambda: _ratio(out, st, data)),
        ("ros_realtime", lambda: _realtime(out, st, data)),
    ]
    for name, draw in drawers:
        if which & set(name.split("+")):
            timed(name, draw)
    data["timings"]["missions"] = round(missions.wall_s, 3)
    return data
