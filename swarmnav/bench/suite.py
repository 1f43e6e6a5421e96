"""``swarmnav bench``: benchmarks that print figures, each beside a floor measured in the same run.

* gossip: sensor-epochs per second of the world + gossip at N = 150, 10^4, 10^5 (area scaled to keep the
  paper's density), against a bare vectorised kernel doing only one KD-tree neighbour query (on positions
  that move every epoch, precomputed) and one biased update per epoch;
* planning: median time per waypoint plan, and plan length over the optimal Dubins length for the same
  start and waypoint (turning radius v/psi);
* ML waypoint with 1000 samples;
* ROS: epoch time at N = 150 in lockstep against bare rclpy publishing the same messages.

These are measurements, not tests: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from swarmnav.cli_common import CliError
from world_sim.sim.scenario import Scenario

# Each benchmark imports what it measures (gossip, OMPL, the RBF surface, rclpy) inside its function, for
# start-up speed: the cli builds this parser for every command.

__all__ = ["bench_gossip", "bench_planning", "bench_ml_waypoint", "add_bench_arguments", "run_bench"]


def _scaled(n: int) -> Scenario:
    side = 500.0 * math.sqrt(n / 150.0)
    return Scenario(n_sensors=n, area_width=side, area_height=side, target=(0.8 * side, 0.4 * side))


class _Floor:
    """The bare kernel: per epoch one neighbour query and one biased update, nothing else.

    ``moving``: the sensors' positions change every epoch, as in the world, but are computed before the
    clock starts (a random walk at the paper's speed, cycling through 32 epochs). Querying one fixed set
    of positions again and again (``moving=False``) measured 20-40 % faster at N = 150, because the CPU
    learns the tree walk; it is reported beside, not used for the ratio.
    """

    def __init__(self, n: int, side: float, d_bar: int, seed: int, *, moving: bool = True) -> None:
        from world_sim.sim.world import random_walk_step

        rng = np.random.default_rng(seed)
        pos = rng.uniform(0, side, size=(n, 2))
        self.ring = []
        for _ in range(32 if moving else 1):
            pos = random_walk_step(pos, rng, speed=5.0, dt=1.0, width=side, height=side)
            self.ring.append(pos)
        self.n, self.beta, self.k = n, 1.0 / (d_bar + 1), 0
        self.belief = rng.random(n) * 0.01
        self.chi = np.zeros(n)
        self.chi[0] = 1.0

    def run(self, epochs: int) -> float:
        """Seconds per epoch over ``epochs`` more epochs."""
        n, beta, chi, belief, ring = self.n, self.beta, self.chi, self.belief, self.ring
        t0 = time.perf_counter()
        for k in range(self.k, self.k + epochs):
            pairs = cKDTree(ring[k % len(ring)]).query_pairs(50.0, output_type="ndarray")
            i = np.concatenate([pairs[:, 0], pairs[:, 1]])
            j = np.concatenate([pairs[:, 1], pairs[:, 0]])
            up = belief[j] > belief[i]
            i, j = i[up], j[up]
            contrib = np.bincount(i, weights=beta * belief[j], minlength=n)
            wsum = np.bincount(i, minlength=n) * beta
            belief = 0.98 * ((1 - wsum) * belief + contrib) + 0.02 * chi
        elapsed = time.perf_counter() - t0
        self.k += epochs
        self.belief = belief
        return elapsed / epochs


def bench_gossip(sizes=(150, 10_000, 100_000), *, seed: int = 0, budget_s: float = 3.0,
                 rounds: int = 5) -> list[dict[str, Any]]:
    """World + gossip sensor-epochs/s beside the bare-kernel floor.

    The world, the floor and the fixed-position floor run in ``rounds`` interleaved blocks of the same
    number of epochs, so that a machine whose speed drifts (this one's does, by tens of per cent within
    minutes) slows all three alike; each figure is the median over the blocks, the ratio the median of
    the blocks' ratios.
    """
    from sensor_agent.gossip import gossip_step
    from world_sim.sim.world import World

    rows = []
    for n in sizes:
        s = _scaled(n)
        d_bar = 12  # the paper density's d_bar (estimate_d_bar gives 10-12); fixed so sizes compare
        rngs = [np.random.default_rng([seed, k]) for k in range(3)]
        world = World(scenario=s, d_bar=d_bar, motion_rng=rngs[0], detect_rng=rngs[1], channel_rng=rngs[2])
        state = {"belief": np.zeros(n)}

        def run_world(epochs: int) -> float:
            belief = state["belief"]
            t0 = time.perf_counter()
            for _ in range(epochs):
                e = world.step_epoch()
                belief = gossip_step(belief, e.detected, e.links, theta=s.theta, d_bar=d_bar)  # as the mission
            state["belief"] = belief
            return (time.perf_counter() - t0) / epochs

        floor, fixed = _Floor(n, s.area_width, d_bar, seed), _Floor(n, s.area_width, d_bar, seed, moving=False)
        # Calibrate the block length to the time budget on a few epochs (which also warm everything up).
        one = max(run_world(3), floor.run(3), fixed.run(3), 1e-6)
        block = max(3, min(20_000, int(budget_s / (3 * rounds * one))))
        w, f, x = [], [], []
        for _ in range(rounds):
            w.append(run_world(block))
            f.append(floor.run(block))
            x.append(fixed.run(block))
        full, fl, fx = statistics.median(w), statistics.median(f), statistics.median(x)
        rows.append({"n": n, "epochs": block * rounds, "rounds": rounds, "epoch_s": full,
                     "sensor_epochs_per_s": n / full, "floor_epoch_s": fl, "floor_sensor_epochs_per_s": n / fl,
                     "ratio_to_floor": statistics.median(b / a for a, b in zip(w, f)),
                     "ratio_range": [min(b / a for a, b in zip(w, f)), max(b / a for a, b in zip(w, f))],
                     "fixed_floor_epoch_s": fx, "ratio_to_fixed_floor": statistics.median(c / a for a, c in zip(w, x))})
    return rows


def bench_planning(legs: int = 40, *, seed: int = 0) -> dict[str, Any]:
    """Median plan time per waypoint and plan length over the Dubins optimum, over random legs."""
    from robot_navigator.planning import dubins_length, plan_path

    s = Scenario()
    rng = np.random.default_rng(seed)
    times, ratios, tight_ratios, rrt_ratios, exact = [], [], [], [], 0
    radius = s.v_max / s.omega_max  # the car at full speed
    tightest = s.v_min / s.omega_max  # the true lower bound for these controls
    for k in range(legs):
        start = (float(rng.uniform(100, 400)), float(rng.uniform(100, 400)), float(rng.uniform(-np.pi, np.pi)))
        ang = rng.uniform(-np.pi, np.pi)
        dist = rng.uniform(60, 150)
        goal = (min(max(start[0] + dist * math.cos(ang), 1.0), 499.0),
                min(max(start[1] + dist * math.sin(ang), 1.0), 499.0))
        t0 = time.perf_counter()
        plan = plan_path(start, goal, bounds=(0.0, 0.0, s.area_width, s.area_height), obstacles=(),
                         v_min=s.v_min, v_max=s.v_max, omega_max=s.omega_max, step=s.plan_step,
                         min_steps=s.plan_min_steps, max_steps=s.plan_max_steps, iterations=s.plan_iterations,
                         goal_tolerance=s.goal_tolerance, seed=k)
        times.append(time.perf_counter() - t0)
        exact += bool(plan.exact)
        length = float(np.sum(plan.controls[:, 0] * plan.controls[:, 2])) if len(plan.controls) else 0.0
        end = plan.states[-1]
        optimal = dubins_length(start, (float(end[0]), float(end[1]), float(end[2])), radius)
        if optimal > 1e-6:
            ratios.append(length / optimal)
            rrt_ratios.append(plan.rrt_length / optimal)
            tight_ratios.append(length / dubins_length(start, (float(end[0]), float(end[1]), float(end[2])),
                                                       tightest))
    return {"legs": legs, "median_plan_s": statistics.median(times), "max_plan_s": max(times),
            "median_length_over_dubins": statistics.median(ratios), "p90_length_over_dubins":
            float(np.percentile(ratios, 90)), "median_rrt_length_over_dubins": statistics.median(rrt_ratios),
            "median_length_over_dubins_tightest": statistics.median(tight_ratios), "tightest_radius": tightest,
            "exact_fraction": exact / legs, "turning_radius": radius}


def bench_ml_waypoint(repeats: int = 5, *, samples: int = 1000, seed: int = 0,
                      kernels: tuple[str, ...] = ("imq", "gaussian", "tps")) -> dict[str, Any]:
    """Time of one ML waypoint with ``samples`` position samples, ~20 neighbours, per RBF kernel."""
    from robot_navigator.ml_waypoint import ml_waypoint

    rng = np.random.default_rng(seed)
    pts = rng.uniform(-150, 150, size=(60, 2))
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= 150][:20]
    beliefs = np.clip(0.3 + 0.001 * pts[:, 0] + 0.0005 * pts[:, 1], 0, 1)
    out: dict[str, Any] = {"samples": samples, "neighbours": int(len(pts)), "kernels": {}}
    for kernel in kernels:
        times = []
        for r in range(repeats):
            t0 = time.perf_counter()
            ml_waypoint(pts, beliefs, noise=10.0, samples=samples, rng=np.random.default_rng(r), kernel=kernel,
                        sigma=50.0, radius=150.0, grid=5.0)
            times.append(time.perf_counter() - t0)
        out["kernels"][kernel] = {"median_s": statistics.median(times), "min_s": min(times)}
    # The paper's default kernel, as the headline figure.
    out["median_s"] = out["kernels"].get("imq", next(iter(out["kernels"].values())))["median_s"]
    return out


def bench_ros(n: int = 150, epochs: int = 30) -> dict[str, Any] | None:
    try:
        from swarmnav.bench.ros_epoch import measure_ros_epoch
    except ImportError as exc:  # the ROS layer is optional for the core benchmarks
        return {"error": f"ROS benchmark unavailable: {exc}"}
    return measure_ros_epoch(n_sensors=n, epochs=epochs, processes=2)


def machine() -> dict[str, Any]:
    import os

    return {"python": platform.python_version(), "platform": platform.platform(), "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine()}


def add_bench_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON document instead of text")
    p.add_argument("--only", choices=("gossip", "planning", "ml", "ros"), action="append",
                   help="run only these benchmarks (repeatable)")
    p.add_argument("--sizes", default="150,10000,100000", help="gossip sizes, comma separated")
    p.add_argument("--budget", type=float, default=3.0, help="seconds of gossip epochs per size (default 3)")


def run_bench(args: argparse.Namespace) -> int:
    """``swarmnav bench``."""
    only = set(args.only or ("gossip", "planning", "ml", "ros"))
    try:
        sizes = tuple(int(v) for v in args.sizes.split(",") if v.strip())
    except ValueError:
        raise CliError(f"--sizes: expected integers separated by commas, got {args.sizes!r}") from None
    out: dict[str, Any] = {"machine": machine()}
    say = (lambda *a: None) if args.json else (lambda *a: print(*a, flush=True))
    if "gossip" in only:
        say("gossip (world + biased gossip) vs bare kernel (one KD-tree query + one biased update):")
        out["gossip"] = bench_gossip(sizes, budget_s=args.budget)
        for r in out["gossip"]:
            say(f"  N={r['n']:>7d}: {r['sensor_epochs_per_s']:>12,.0f} sensor-epochs/s "
                f"(floor {r['floor_sensor_epochs_per_s']:>12,.0f}; ratio {r['ratio_to_floor']:.2f}, "
                f"{r['ratio_range'][0]:.2f}-{r['ratio_range'][1]:.2f} over {r['rounds']} blocks); "
                f"epoch {1e3 * r['epoch_s']:.2f} ms; floor on fixed positions {1e3 * r['fixed_floor_epoch_s']:.3f} ms "
                f"(ratio {r['ratio_to_fixed_floor']:.2f})")
    if "planning" in only:
        out["planning"] = p = bench_planning()
        say(f"planning: median {1e3 * p['median_plan_s']:.1f} ms per waypoint (max {1e3 * p['max_plan_s']:.1f}); "
            f"length / Dubins optimum (radius v_min/psi = {p['tightest_radius']:g}) median "
            f"{p['median_length_over_dubins_tightest']:.3f}; at radius v_max/psi = {p['turning_radius']:g}: median "
            f"{p['median_length_over_dubins']:.3f} "
            f"(p90 {p['p90_length_over_dubins']:.3f}; the RRT's own path before shortcutting "
            f"{p['median_rrt_length_over_dubins']:.3f}); exact {100 * p['exact_fraction']:.0f} %")
    if "ml" in only:
        out["ml_waypoint"] = m = bench_ml_waypoint()
        per = ", ".join(f"{k} {v['median_s']:.3f} s" for k, v in m["kernels"].items())
        say(f"ML waypoint: {m['samples']} samples, {m['neighbours']} neighbours: median per kernel {per}")
    if "ros" in only:
        out["ros"] = r = bench_ros()
        say(f"ROS lockstep at N=150: {json.dumps(r)}")
    if args.json:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":  # pragma: no cover
    ap = argparse.ArgumentParser()
    add_bench_arguments(ap)
    sys.exit(run_bench(ap.parse_args()))
