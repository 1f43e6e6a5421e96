"""``swarmnav figures``: the figures of §4-§5 of Jha et al. (2016), regenerated from seeded runs.

=====================  =====================================================================
file                   what it shows (paper figure)
=====================  =====================================================================
fig2_voronoi.png       frozen network: Voronoi cells by belief, best-neighbour hops (Fig. 2)
fig4_surfaces.png      the robot's imq surface F at four successive waypoints (Fig. 4)
fig5_progress.png      ν_W and the distance to the goal against T (Fig. 5)
fig6_rrt.png           RRT and path of one leg over Gaussian-RBF contours (Fig. 6)
fig7_rrt_obstacles.png the same with circular obstacles (Fig. 7)
fig8_theta.png         ν_W against T for θ = 0.02, 0.2, 0.8 (Fig. 8)
fig9_ml_paths.png      maximum-likely paths under localisation noise d, beside d = 0 (Fig. 9)
=====================  =====================================================================

Every figure comes from the mission runner (:func:`world_sim.mission.run_mission`) or from the world and
the gossip alone (Fig. 2), seeded by the scenario's seed: the same seed draws the same figures. Each
figure fixes only what the paper fixes for it (e.g. θ = 0.8 for Fig. 9, the Gaussian kernel for
Figs. 6-7); everything else comes from ``--scenario``/``--set``. The RRT of Figs. 6-7 is the tree of the
plan the navigator actually used: the mission is run with ``plan_path`` recorded, and the chosen leg is
re-planned with the recorded arguments and ``with_tree=True``, which must return the same controls.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np
from scipy.spatial import cKDTree

from robot_navigator import navigator as _navigator_module
from robot_navigator.kinematics import rollout
from robot_navigator.planner import Plan, plan_path
from robot_navigator.surface import fit_surface
from sensor_agent.gossip import closed_form, gossip_step, interaction_matrix
from world_sim.tools import drawing as figures
from world_sim.mission.runner import run_mission
from world_sim.sim.setup import setup_mission
from world_sim.sim.scenario import Scenario

__all__ = ["FIGURES", "DEFAULT_OBSTACLES", "THETAS", "FigureSettings", "FrozenNetwork", "PlanCall",
           "add_figures_arguments", "run_figures", "best_neighbour_hops", "frozen_network",
           "progress_series", "surface_grid", "recording_plans", "make_figures"]

#: Figure names, in the paper's order; each is written as ``<name>.png``.
FIGURES = ("fig2_voronoi", "fig4_surfaces", "fig5_progress", "fig6_rrt", "fig7_rrt_obstacles",
           "fig8_theta", "fig9_ml_paths")
#: Obstacles of Fig. 7 when the scenario has none: both cut the straight line from start to target.
DEFAULT_OBSTACLES = ((200.0, 120.0, 35.0), (300.0, 170.0, 30.0))
#: The gossip parameters of Fig. 8.
THETAS = (0.02, 0.2, 0.8)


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
    """

    voronoi_epochs: int = 150
    ml_seeds: int = 3
    ml_samples: int | None = None
    ml_noise: float = 10.0
    ml_theta: float = 0.8
    surface_points: int = 121

    @classmethod
    def quick(cls) -> "FigureSettings":
        """The ``--quick`` settings: 30 epochs, one ML seed of 60 samples, 61 x 61 contour grids."""
        return cls(voronoi_epochs=30, ml_seeds=1, ml_samples=60, surface_points=61)


# ----------------------------------------------------------------------
# Fig. 2: the frozen network.

@dataclass(frozen=True)
class FrozenNetwork:
    """One epoch of the sensor network, frozen (Fig. 2).

    Attributes
    ----------
    positions : ndarray, shape (N, 2)
    belief : ndarray, shape (N,)
        ν after the epoch's gossip step.
    detected : ndarray of bool, shape (N,)
        χ of the epoch.
    epoch : int
    first_detection : int
        The first epoch in which any sensor detected the target.
    hops : list of ndarray of int
        Best-neighbour sequences from the sensor nearest each corner (lower left, lower right, upper
        right, upper left).
    steady_belief : ndarray, shape (N,)
        The fixed point of Algorithm 1 on this one network (positions, links and χ held fixed), reached
        from ``belief``: the setting of Propositions 4.1.1-4.1.2.
    steady_iterations : int
        Policy-iteration rounds it took (see ``_steady_state``).
    steady_hops : list of ndarray of int
        Best-neighbour sequences over ``steady_belief``, from the same corner sensors.
    """

    positions: np.ndarray
    belief: np.ndarray
    detected: np.ndarray
    epoch: int
    first_detection: int
    hops: list
    steady_belief: np.ndarray
    steady_iterations: int
    steady_hops: list


def best_neighbour_hops(positions: np.ndarray, belief: np.ndarray, start: int, *, radius: float,
                        rtol: float = 1e-9) -> np.ndarray:
    """The sequence of sensors that the best-neighbour rule visits from ``start``.

    From the current sensor, move to its neighbour (within ``radius``) of maximum belief while that belief
    is higher than the current one by more than ``rtol`` relatively (Proposition 4.1.2: the sequence is
    monotone in ν). The tolerance keeps rounding noise between sensors of equal belief (which the fixed
    point of Algorithm 1 has) from counting as an increase.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
    belief : ndarray, shape (N,)
    start : int
        Index of the first sensor.
    radius : float
        Neighbourhood radius (the sensor range R_s).
    rtol : float
        >= 0.

    Returns
    -------
    ndarray of int, shape (H,)
        The visited sensors, ``start`` first; beliefs strictly increase along it.
    """
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"positions: expected shape (N, 2), got {pos.shape}")
    b = np.asarray(belief, dtype=float)
    if b.shape != (pos.shape[0],):
        raise ValueError(f"belief: expected shape ({pos.shape[0]},), got {b.shape}")
    if not 0 <= int(start) < pos.shape[0]:
        raise ValueError(f"start: expected an index in [0, {pos.shape[0]}), got {start!r}")
    if not radius > 0:
        raise ValueError(f"radius: must be > 0, got {radius!r}")
    if not rtol >= 0:
        raise ValueError(f"rtol: must be >= 0, got {rtol!r}")
    tree = cKDTree(pos)
    seq = [int(start)]
    # Strictly increasing beliefs cannot revisit a sensor, so the walk ends after at most N hops.
    while True:
        here = seq[-1]
        nbrs = np.asarray([j for j in tree.query_ball_point(pos[here], radius) if j != here], dtype=int)
        if nbrs.size == 0:
            break
        best = nbrs[np.argmax(b[nbrs])]  # ties: the first in query order, which is deterministic
        if not b[best] > b[here] * (1.0 + rtol):
            break
        seq.append(int(best))
    return np.asarray(seq, dtype=int)


def frozen_network(scenario: Scenario, *, epochs_after: int) -> FrozenNetwork:
    """Run the world and the gossip until ``epochs_after`` epochs after the first detection, then freeze.

    The network is frozen at the first epoch at least ``epochs_after`` after the first detection in which
    some sensor detects the target, so the figure has a detecting sensor to lead to.

    Parameters
    ----------
    scenario : Scenario
        Its seed fixes the world (the same streams as :func:`world_sim.mission.run_mission`).
    epochs_after : int
        >= 0.
    """
    if epochs_after < 0:
        raise ValueError(f"epochs_after: must be >= 0, got {epochs_after!r}")
    setup = setup_mission(scenario)
    s, world = setup.scenario, setup.world
    belief = np.zeros(s.n_sensors)
    first = None
    while world.epoch < s.max_epochs:
        e = world.step_epoch()
        belief = gossip_step(belief, e.detected, e.links, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip,
                             weighting=s.weighting)
        if first is None and e.detected.any():
            first = e.index
        if first is not None and e.index - first >= epochs_after and e.detected.any():
            corners = np.array([[0.0, 0.0], [s.area_width, 0.0], [s.area_width, s.area_height],
                                [0.0, s.area_height]])
            _, starts = cKDTree(e.positions).query(corners)
            steady, iterations = _steady_state(belief, e, s)

            def hops_over(b: np.ndarray) -> list:
                return [best_neighbour_hops(e.positions, b, int(i), radius=s.sensor_range) for i in starts]

            return FrozenNetwork(positions=e.positions, belief=belief.copy(), detected=e.detected.copy(),
                                 epoch=e.index, first_detection=first, hops=hops_over(belief),
                                 steady_belief=steady, steady_iterations=iterations,
                                 steady_hops=hops_over(steady))
    raise RuntimeError(f"frozen_network: no detection {epochs_after} epochs after the first within "
                       f"max_epochs={s.max_epochs}")


def _steady_state(belief: np.ndarray, epoch, s: Scenario, *, max_rounds: int = 200) -> tuple[np.ndarray, int]:
    """The fixed point of one epoch's gossip (same links, same χ), found by policy iteration.

    Under biased gossip Π depends on ν only through which neighbours are higher. Given Π, its fixed point
    is Eq. 2 exactly (``closed_form``); when Π of that fixed point gives it back, it is the fixed point of
    Algorithm 1 on this network. Iterating the update instead would leave the beliefs of cut-off sensors
    decaying like (1 - θ)^k, positive for tens of thousands of steps, where the fixed point has 0.

    Returns
    -------
    belief : ndarray, shape (N,)
    rounds : int
        Policy-iteration rounds (each one closed-form solve), until the beliefs change by less than 1e-12
        of the largest.
    """
    kw = dict(d_bar=s.d_bar, gossip=s.gossip, weighting=s.weighting)
    chi = epoch.detected.astype(float)
    b = np.asarray(belief, dtype=float)
    for k in range(1, max_rounds + 1):
        nb = np.clip(closed_form(interaction_matrix(b, epoch.adjacency, **kw), chi, s.theta), 0.0, 1.0)
        # Links between sensors of equal belief may flip with rounding from round to round; they carry
        # no weight difference at the fixed point, so convergence is judged on the beliefs.
        if float(np.max(np.abs(nb - b))) <= 1e-12 * max(float(nb.max()), 1e-300):
            return nb, k
        b = nb
    raise RuntimeError(f"frozen_network: policy iteration on the frozen network did not settle in "
                       f"{max_rounds} rounds (theta={s.theta})")


# ----------------------------------------------------------------------
# Missions and their data.

@dataclass(frozen=True)
class PlanCall:
    """One call of ``plan_path`` by the navigator: its arguments and its result."""

    start: tuple
    goal: tuple
    kwargs: dict
    plan: Plan


@contextlib.contextmanager
def recording_plans() -> Iterator[list[PlanCall]]:
    """Record every ``plan_path`` call the navigator makes while the context is open.

    The navigator's own call is wrapped (not re-implemented), so the recorded arguments are exactly the
    ones it used, whatever seed derivation or options it has. It rebinds a module attribute, so it is not
    for use from several threads at once.

    Yields
    ------
    list of PlanCall
        Filled in call order while the context is open.
    """
    calls: list[PlanCall] = []
    original = _navigator_module.plan_path

    def recorder(start, goal, **kwargs):
        plan = original(start, goal, **kwargs)
        calls.append(PlanCall(start=tuple(start), goal=tuple(goal), kwargs=dict(kwargs), plan=plan))
        return plan

    _navigator_module.plan_path = recorder
    try:
        yield calls
    finally:
        _navigator_module.plan_path = original


class _Missions:
    """Missions by scenario, each run once; the navigator's plan calls recorded alongside."""

    def __init__(self) -> None:
        self._done: dict[Scenario, tuple[dict, list[PlanCall]]] = {}
        self.wall_s = 0.0

    def get(self, scenario: Scenario) -> tuple[dict, list[PlanCall]]:
        if scenario not in self._done:
            t0 = time.perf_counter()
            with recording_plans() as calls:
                results = run_mission(scenario, keep_decisions=True)
            self.wall_s += time.perf_counter() - t0
            self._done[scenario] = (results, calls)
        return self._done[scenario]


def progress_series(results: dict) -> dict[str, list]:
    """The data of Fig. 5 from one mission's results.

    Returns
    -------
    dict
        ``T`` (1-based waypoint index), ``nu_w`` (ν_W of each waypoint), ``waypoint_distance`` (the
        waypoint's distance to the target, results' ``distance_to_target``) and, when the results carry
        ``_decisions``, ``robot_distance`` (the robot's distance to the target when it chose waypoint T).
    """
    nu = [float(v) for v in results["waypoint_beliefs"]]
    out: dict[str, list] = {"T": list(range(1, len(nu) + 1)), "nu_w": nu,
                            "waypoint_distance": [float(v) for v in results["distance_to_target"]]}
    decisions = results.get("_decisions")
    if decisions is not None:
        tx, ty = results["scenario"]["target"]
        out["robot_distance"] = [float(math.hypot(d["pose"][0] - tx, d["pose"][1] - ty)) for d in decisions]
    return out


def surface_grid(points: np.ndarray, beliefs: np.ndarray, pose: Sequence[float], *, scenario: Scenario,
                 kernel: str, n: int) -> tuple[np.ndarray, np.ndarray, np.ma.MaskedArray, Callable]:
    """F of the robot at ``pose`` on a grid over its neighbourhood (world frame).

    The surface is fitted exactly as the navigator fits it: to the heard sensors' offsets from the robot,
    with the scenario's sigma and smoothing. Points outside the disc of ``robot_range``, outside the area
    or inside an obstacle (the robot's free space, §5) are masked.

    Parameters
    ----------
    points : ndarray, shape (M, 2)
        Heard sensor positions, world (= odometry) frame.
    beliefs : ndarray, shape (M,)
    pose : (x, y, yaw)
    n : int
        Grid points per axis.

    Returns
    -------
    X, Y : ndarray, shape (n, n)
    F : masked ndarray, shape (n, n)
    surface : callable
        The fitted F, taking offsets from the robot, (K, 2) -> (K,).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    origin = np.asarray(pose[:2], dtype=float)
    surface = fit_surface(pts - origin, beliefs, kernel=kernel, sigma=scenario.rbf_sigma,
                          smoothing=scenario.rbf_smoothing)
    r = scenario.robot_range
    axis = np.linspace(-r, r, int(n))
    dx, dy = np.meshgrid(axis, axis)
    offsets = np.column_stack([dx.ravel(), dy.ravel()])
    values = surface(offsets).reshape(dx.shape)
    X, Y = dx + origin[0], dy + origin[1]
    mask = (dx ** 2 + dy ** 2 > r ** 2) | (X < 0) | (X > scenario.area_width) | (Y < 0) | \
        (Y > scenario.area_height)
    for ox, oy, orad in scenario.obstacles:
        mask |= np.hypot(X - ox, Y - oy) <= orad
    return X, Y, np.ma.masked_array(values, mask=mask), surface


def _heard(decision: dict) -> tuple[np.ndarray, np.ndarray]:
    """The points and beliefs the navigator fitted at one decision (odometry frame)."""
    pts = np.asarray(decision["decision"].surface_points, dtype=float).reshape(-1, 2)
    return pts, np.asarray(decision["belief"], dtype=float)[np.asarray(decision["heard_ids"], dtype=int)]


def _trajectory_until(results: dict, decision_index: int) -> np.ndarray:
    """The driven trajectory (Q, 2) up to the pose of decision ``decision_index``."""
    traj = np.asarray(results["trajectory"], dtype=float).reshape(-1, 3)
    pose = np.asarray(results["_decisions"][decision_index]["pose"], dtype=float)
    hit = np.flatnonzero(np.all(np.isclose(traj, pose, rtol=0, atol=1e-9), axis=1))
    return traj[: (hit[-1] + 1 if hit.size else 1), :2]


def _outcome(results: dict) -> str:
    if results["success"]:
        return f"reached in {results['epochs']} epochs"
    return f"failed ({results['reason']})"


def _segment_clearance(a: np.ndarray, b: np.ndarray, obstacles: Sequence[Sequence[float]]) -> float:
    """min over obstacles of (distance from the segment a-b to the centre) - radius; inf if none."""
    best = math.inf
    ab = b - a
    for ox, oy, r in obstacles:
        c = np.array([ox, oy])
        t = float(np.clip(np.dot(c - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(a + t * ab - c)) - r)
    return best


# ----------------------------------------------------------------------
# The figures.

def _fig2(out: Path, base: Scenario, st: FigureSettings, data: dict) -> None:
    net = frozen_network(base, epochs_after=st.voronoi_epochs)

    def summary(belief: np.ndarray, hops: list) -> dict:
        ends = [int(h[-1]) for h in hops]
        return {"hops": [h.tolist() for h in hops], "hop_end_detects": [bool(net.detected[e]) for e in ends],
                "hop_beliefs": [belief[h].tolist() for h in hops],
                "positive_fraction": float(np.mean(belief > 0)), "argmax_belief": int(np.argmax(belief)),
                "local_maxima": (maxima := _local_maxima(net.positions, belief, base.sensor_range)),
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
    figures.voronoi_figure(out / "fig2_voronoi.png", scenario=base.to_dict(), positions=net.positions,
                           detected=net.detected, panels=panels, title=title)


def _local_maxima(positions: np.ndarray, belief: np.ndarray, radius: float) -> list[int]:
    """Sensors with ν > 0 and no neighbour within ``radius`` of higher belief (where hops stop)."""
    tree = cKDTree(positions)
    out = []
    for i, nbrs in enumerate(tree.query_ball_point(positions, radius)):
        others = [j for j in nbrs if j != i]
        if belief[i] > 0 and (not others or belief[others].max() <= belief[i] * (1.0 + 1e-9)):
            out.append(i)
    return out


def _surface_panels(results: dict, scenario: Scenario, n: int, count: int) -> tuple[list, list]:
    panels, checks = [], []
    for i, d in enumerate(results["_decisions"][:count]):
        pts, b = _heard(d)
        X, Y, F, surface = surface_grid(pts, b, d["pose"], scenario=scenario, kernel=scenario.kernel, n=n)
        dec = d["decision"]
        origin = np.asarray(d["pose"][:2], dtype=float)
        # F at the chosen waypoint must be the navigator's ν_W, or this is not the robot's surface.
        f_wp = float(surface((np.asarray(dec.waypoint) - origin)[None])[0])
        checks.append({"T": i + 1, "nu_w": float(dec.waypoint_belief), "F_at_waypoint": f_wp,
                       "F_grid_max": float(F.max())})
        panels.append({"X": X, "Y": Y, "F": F, "sensors": pts, "sensor_beliefs": b, "pose": d["pose"],
                       "waypoint": dec.waypoint, "T": i + 1, "nu_w": float(dec.waypoint_belief),
                       "epoch": d["epoch"], "trajectory": _trajectory_until(results, i)})
    return panels, checks


def _fig4_fig5(out: Path, base: Scenario, st: FigureSettings, missions: _Missions, data: dict,
               which: set) -> None:
    s = base.replace(kernel="imq")
    results, _ = missions.get(s)
    scen = results["scenario"]
    if "fig4_surfaces" in which:
        panels, checks = _surface_panels(results, s, st.surface_points, 4)
        data["fig4_surfaces"] = {"panels": checks, "outcome": _outcome(results)}
        figures.surfaces_figure(out / "fig4_surfaces.png", scenario=scen, panels=panels,
                                title=f"Implicit imq surfaces F at successive waypoints; θ={s.theta}, "
                                      f"seed {s.seed}; mission {_outcome(results)}")
    if "fig5_progress" in which:
        series = progress_series(results)
        data["fig5_progress"] = {**series, "outcome": _outcome(results),
                                 "monotone": bool(results["waypoint_beliefs_monotone"])}
        figures.progress_figure(out / "fig5_progress.png", T=np.asarray(series["T"]),
                                nu_w=np.asarray(series["nu_w"]),
                                waypoint_distance=np.asarray(series["waypoint_distance"]),
                                robot_distance=np.asarray(series["robot_distance"]), epsilon=s.epsilon,
                                title=f"imq, θ={s.theta}, seed {s.seed}: {_outcome(results)}; "
                                      f"ν_W monotone: {results['waypoint_beliefs_monotone']}")


def _rrt(out: Path, name: str, s: Scenario, st: FigureSettings, missions: _Missions, data: dict,
         with_obstacles: bool) -> None:
    results, calls = missions.get(s)
    decisions = results["_decisions"]
    if len(calls) != len(decisions):
        raise RuntimeError(f"{name}: recorded {len(calls)} plan_path calls for {len(decisions)} decisions")
    legs = [i for i, c in enumerate(calls) if len(c.plan.controls)]
    if not legs:
        raise RuntimeError(f"{name}: the mission planned no leg")

    def straight(i: int) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(calls[i].start[:2], dtype=float), np.asarray(calls[i].goal, dtype=float)

    if with_obstacles:
        # The leg whose straight line cuts deepest into an obstacle: the one where planning around matters.
        pick = min(legs, key=lambda i: (_segment_clearance(*straight(i), s.obstacles), i))
        why = ("the leg whose straight line cuts deepest into an obstacle"
               if _segment_clearance(*straight(pick), s.obstacles) < 0 else
               "no leg's straight line crosses an obstacle; the one passing closest")
    else:
        pick = _longest_leg(calls)
        why = "the longest leg after the first" if pick > 0 else "the longest leg"
    call = calls[pick]
    replan = plan_path(call.start, call.goal, **{**call.kwargs, "with_tree": True})
    same = np.array_equal(replan.controls, call.plan.controls)
    if not same:
        raise RuntimeError(f"{name}: re-planning leg {pick + 1} with with_tree=True gave a different plan")
    d = decisions[pick]
    pts, b = _heard(d)
    X, Y, F, _ = surface_grid(pts, b, d["pose"], scenario=s, kernel="gaussian", n=st.surface_points)
    used = d["decision"].plan
    path_xy = rollout(tuple(call.start), np.asarray(used.controls), s.plan_step)[:, :2]
    clearance = _segment_clearance(*straight(pick), s.obstacles)
    data[name] = {"leg": pick + 1, "legs": len(decisions), "tree_edges": int(len(replan.tree_edges)),
                  "iterations": int(replan.iterations), "exact": bool(used.exact),
                  "goal_distance": float(used.goal_distance), "path_length": float(used.length),
                  "straight_length": float(np.linalg.norm(np.subtract(*straight(pick)))),
                  "straight_line_clearance": None if math.isinf(clearance) else clearance,
                  "outcome": _outcome(results), "replan_identical": same,
                  "obstacles": [list(o) for o in s.obstacles]}
    method = getattr(used, "method", "rrt")
    rrt_length = getattr(used, "rrt_length", used.length)
    data[name].update(method=method, rrt_length=float(rrt_length),
                      rrt_exact=bool(getattr(used, "rrt_exact", used.exact)))
    title = (f"RRT (black, {len(replan.tree_edges)} segments, {replan.iterations} iterations) and the path "
             f"T={pick + 1}→T={pick + 2}\n({why}); Gaussian RBF, θ={s.theta}, seed {s.seed}; "
             f"plan {'exact' if used.exact else 'approximate'} ({method}): length {used.length:.0f} "
             f"(RRT branch {rrt_length:.0f}, straight line {data[name]['straight_length']:.0f})\n"
             f"mission {_outcome(results)}")
    figures.rrt_figure(out / f"{name}.png", scenario=results["scenario"], X=X, Y=Y, F=F,
                       tree_edges=replan.tree_edges, path_xy=path_xy, start=call.start, waypoint=call.goal,
                       sensors=pts, title=title)


def _longest_leg(calls: Sequence[PlanCall]) -> int:
    """Index of the longest planned leg after the first (which starts in the corner, where three
    quarters of the robot's neighbourhood lie outside the area), or of the first if it is the only one."""
    def length(i: int) -> float:
        c = calls[i]
        return math.hypot(c.goal[0] - c.start[0], c.goal[1] - c.start[1])

    legs = [i for i, c in enumerate(calls) if len(c.plan.controls)]
    later = [i for i in legs if i > 0] or legs
    return max(later, key=lambda i: (length(i), -i))


def _leg_obstacle(s: Scenario, missions: _Missions) -> tuple[float, float, float]:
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


def _fig8(out: Path, base: Scenario, missions: _Missions, data: dict) -> None:
    series = []
    for theta in THETAS:
        results, _ = missions.get(base.replace(kernel="imq", theta=theta))
        p = progress_series(results)
        series.append({"theta": theta, "T": p["T"], "nu_w": p["nu_w"],
                       "label": f"θ = {theta}: {_outcome(results)}",
                       "outcome": _outcome(results), "epochs": results["epochs"],
                       "first_aware_epoch": results["first_aware_epoch"]})
    data["fig8_theta"] = series
    figures.theta_figure(out / "fig8_theta.png", series=series,
                         title=f"ν_W against T for three gossip parameters θ (imq, seed {base.seed})")


def _fig9(out: Path, base: Scenario, st: FigureSettings, missions: _Missions, data: dict) -> None:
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
        rows.append({"seed": seed, "ml": _outcome(ml), "exact": _outcome(exact),
                     "ml_path_length": ml["path_length"], "exact_path_length": exact["path_length"],
                     "ml_final_distance": ml["final_distance"], "exact_final_distance": exact["final_distance"],
                     "max_gap": float(gap.max()), "mean_gap": float(gap.mean())})
        runs.append({"seed": seed, "ml": ml_t, "exact": ex_t, "ml_waypoints": ml["waypoints"],
                     "ml_clouds": clouds if k == 0 else [],
                     "ml_label": f"seed {seed}, d={noise:g}: {_outcome(ml)}",
                     "exact_label": f"seed {seed}, d=0: {_outcome(exact)}"})
    data["fig9_ml_paths"] = {"noise": noise, "samples": samples, "theta": st.ml_theta, "runs": rows}
    figures.ml_paths_figure(out / "fig9_ml_paths.png", scenario=base.replace(theta=st.ml_theta).to_dict(),
                            runs=runs,
                            title=f"ML paths (solid) under localisation noise d={noise:g}, ML samples "
                                  f"N={samples}, θ={st.ml_theta}, imq; dashed: same seeds with d=0\n"
                                  f"(dots: the ML waypoint samples of seed {base.seed})")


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
    missions = _Missions()
    data: dict[str, Any] = {"scenario": base.to_dict(), "timings": {}}

    def timed(name: str, fn: Callable[[], None]) -> None:
        t0 = time.perf_counter()
        fn()
        data["timings"][name] = round(time.perf_counter() - t0, 3)
        if log is not None:
            log(f"{name}: {data['timings'][name]:.1f} s")

    if "fig2_voronoi" in which:
        timed("fig2_voronoi", lambda: _fig2(out, base, st, data))
    if which & {"fig4_surfaces", "fig5_progress"}:
        timed("fig4_surfaces+fig5_progress", lambda: _fig4_fig5(out, base, st, missions, data, which))
    gauss = base.replace(kernel="gaussian", obstacles=())
    if "fig6_rrt" in which:
        timed("fig6_rrt", lambda: _rrt(out, "fig6_rrt", gauss, st, missions, data, False))
    if "fig7_rrt_obstacles" in which:
        obstacles = base.obstacles or DEFAULT_OBSTACLES + (_leg_obstacle(gauss, missions),)
        timed("fig7_rrt_obstacles", lambda: _rrt(out, "fig7_rrt_obstacles", gauss.replace(obstacles=obstacles),
                                                 st, missions, data, True))
    if "fig8_theta" in which:
        timed("fig8_theta", lambda: _fig8(out, base, missions, data))
    if "fig9_ml_paths" in which:
        timed("fig9_ml_paths", lambda: _fig9(out, base, st, missions, data))
    data["timings"]["missions"] = round(missions.wall_s, 3)
    return data


# ----------------------------------------------------------------------
# Command line.

def add_figures_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``swarmnav figures`` (the scenario arguments are added by world_sim.cli)."""
    p.add_argument("--out", default="docs/figures", metavar="DIR", help="directory of the PNGs (default: "
                   "docs/figures)")
    p.add_argument("--quick", action="store_true",
                   help="less work (fewer gossip epochs for Fig. 2, one ML seed with 60 samples, coarser "
                        "contours) for tests and previews")
    p.add_argument("--only", action="append", default=[], metavar="NAME", choices=FIGURES,
                   help="draw only this figure (repeatable)")
    p.add_argument("--data", metavar="FILE.json", help="also write the numbers behind the figures here")


def run_figures(args: argparse.Namespace) -> int:
    """``swarmnav figures``: draw the figures; 0 on success."""
    from world_sim.cli import scenario_from_args
    from world_sim.mission.results import write_results

    base = scenario_from_args(args)
    settings = FigureSettings.quick() if args.quick else FigureSettings()
    t0 = time.perf_counter()
    data = make_figures(base, args.out, settings=settings, only=args.only or None,
                        log=lambda line: print(line, file=sys.stderr))
    data["timings"]["total"] = round(time.perf_counter() - t0, 3)
    if args.data:
        write_results(args.data, data)
    print(f"wrote {len([f for f in FIGURES if not args.only or f in args.only])} figures to {args.out} in "
          f"{data['timings']['total']:.1f} s")
    return 0

