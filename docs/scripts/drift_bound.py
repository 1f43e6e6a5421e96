"""An upper bound on closed-loop success under the clearance rule, from the odometry's own covariance.

    PYTHONPATH=. python docs/scripts/drift_bound.py [--runs 200] [--seed 0] [--figure docs/figures/drift_bound.png]

The mission of docs/RESULTS.md ("Does closed-loop tracking keep a noisy robot off the obstacles?") (start (1, 1), target (400, 200), epsilon 20, discs (200, 130, 35),
(300, 190, 30), (120, 60, 20)). The target lies 70.5 from the edge of the disc (300, 190, 30), so every
point within epsilon of it is at most c_max = 90.5 from that edge, and every path from the start to the
target passes that disc at some least clearance c <= c_max. At the point of least clearance the path was
closing in on the disc (the start is 323.7 from its edge), so the clearance rule
(:mod:`robot_navigator.clearance`) let the robot drive there only if c exceeded its margin,
k sigma of the clearance: k sqrt(t0^2 + u' P u), P the odometry's reported position covariance, u the
direction to the disc's centre -- at the least clearance the robot moves tangentially, so u is across
its track -- and t0 the tracker's stationary part. That point lies at least 323.7 - c along the path.

A lower bound on that margin: drive straight, closed loop, for 323.7 - c from the start, headed at the
disc's side (no turn at all: turning only adds to P, and a longer path too), with both noises at sigma,
and read the cross-track variance of the covariance the odometry reports. A run is *feasible* at
multiple k if some c <= c_max has k sqrt(t0^2 + e' P e) <= c. The fraction of feasible runs bounds the
success of any mission under the rule at multiple k from above (up to the discreteness of c and the
Monte Carlo error). Prints, per sigma and k, that fraction with its 95 % Wilson interval and the median
least margin.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from robot_navigator.tracking import tracking_sigma
from world_sim.sim.robot import Motion, drive
from swarmnav.tools.sweep import wilson_interval

START, DISC, C_MAX = (1.0, 1.0), (300.0, 190.0, 30.0), 90.5
V_MIN, V_MAX, OMEGA_MAX, STEP = 2.0, 10.0, 0.5, 0.5
CLEARANCES = np.arange(20.0, C_MAX + 1e-9, 5.0)
SIGMAS, MULTIPLES = (0.1, 0.2), (3.0,)


def least_margins(sigma: float, rng: np.random.Generator) -> np.ndarray:
    """sqrt(t0^2 + e' P e) after a straight closed-loop drive of 323.7 - c, for each c of CLEARANCES."""
    edge = math.hypot(DISC[0] - START[0], DISC[1] - START[1]) - DISC[2]
    yaw = math.atan2(DISC[1] - DISC[2] - START[1], DISC[0] - START[0])  # at the disc's lower edge
    motion = Motion(tracking="closed_loop", actuation_noise=sigma, odometry_noise=sigma, v_min=V_MIN, v_max=V_MAX,
                    omega_max=OMEGA_MAX, actuation_rng=rng, odometry_rng=rng)
    t0 = tracking_sigma(actuation_noise=sigma, v_max=V_MAX, omega_max=OMEGA_MAX, step=STEP, leg_length=0.0)
    state = rng.bit_generator.state
    out = []
    for c in CLEARANCES:
        rng.bit_generator.state = state  # the same draws: each length is a prefix of the same drive
        length = edge - c
        leg = drive((START[0], START[1], yaw), np.array([[V_MAX, 0.0, length / V_MAX]]), step=STEP,
                    epoch_duration=1.0, target=(1e9, 1e9), epsilon=1.0, motion=motion)
        heading = leg.odometry[-1, 2]
        e = np.array([-math.sin(heading), math.cos(heading)])
        out.append(math.sqrt(t0 ** 2 + float(e @ leg.odometry_cov[:2, :2] @ e)))
    return np.asarray(out)


def turned_margin(sigma: float, rng: np.random.Generator, turn: float) -> float:
    """As :func:`least_margins` at c = c_max, the drive starting with a turn of ``turn`` rad at omega_max."""
    edge = math.hypot(DISC[0] - START[0], DISC[1] - START[1]) - DISC[2]
    yaw = math.atan2(DISC[1] - DISC[2] - START[1], DISC[0] - START[0])
    motion = Motion(tracking="closed_loop", actuation_noise=sigma, odometry_noise=sigma, v_min=V_MIN, v_max=V_MAX,
                    omega_max=OMEGA_MAX, actuation_rng=rng, odometry_rng=rng)
    t0 = tracking_sigma(actuation_noise=sigma, v_max=V_MAX, omega_max=OMEGA_MAX, step=STEP, leg_length=0.0)
    controls = np.array([[V_MIN, OMEGA_MAX, turn / OMEGA_MAX], [V_MAX, 0.0, (edge - C_MAX) / V_MAX]])
    leg = drive((START[0], START[1], yaw - turn), controls, step=STEP, epoch_duration=1.0, target=(1e9, 1e9),
                epsilon=1.0, motion=motion)
    heading = leg.odometry[-1, 2]
    e = np.array([-math.sin(heading), math.cos(heading)])
    return math.sqrt(t0 ** 2 + float(e @ leg.odometry_cov[:2, :2] @ e))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--figure", metavar="PNG", help="draw the margins against c_max")
    a = p.parse_args(argv)
    drawn: dict[str, np.ndarray] = {}
    print("| sigma | k | feasible runs [95 % CI] | sigma across the track at c = 90.5: median, 99th percentile |\n"
          "|---|---|---|---|")
    for sigma in SIGMAS:
        rng = np.random.default_rng([a.seed, int(round(sigma * 1000))])
        m = np.array([least_margins(sigma, rng) for _ in range(a.runs)])  # (runs, C)
        drawn[f"σ = {sigma:g}\nstraight"] = 3.0 * m[:, -1]
        for k in MULTIPLES:
            ok = int(np.count_nonzero((k * m <= CLEARANCES[None, :]).any(axis=1)))
            lo, hi = wilson_interval(ok, a.runs)
            print(f"| {sigma:g} | {k:g} | {100 * ok / a.runs:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | "
                  f"{np.median(m[:, -1]):.1f}, {np.percentile(m[:, -1], 99):.1f} |")
    print("\nThe same drive begun with one turn at omega_max (what a plan's arc or an escape adds):\n")
    print("| sigma | turn | 3 sigma across the track at c = 90.5: median, 99th percentile |\n|---|---|---|")
    for sigma in SIGMAS:
        rng = np.random.default_rng([a.seed, int(round(sigma * 1000)), 1])
        for turn in (math.pi / 2, math.pi):
            m = 3.0 * np.array([turned_margin(sigma, rng, turn) for _ in range(a.runs)])
            drawn[f"σ = {sigma:g}\n{math.degrees(turn):.0f}° turn"] = m
            print(f"| {sigma:g} | {math.degrees(turn):.0f}° | {np.median(m):.1f}, {np.percentile(m, 99):.1f} |")
    if a.figure:
        from swarmnav.figures.drawing import plt, save_figure

        fig, ax = plt.subplots(figsize=(9.0, 3.8))
        ax.boxplot(list(drawn.values()), whis=(1, 99), showfliers=False)
        ax.set_xticks(range(1, len(drawn) + 1), labels=list(drawn))
        ax.axhline(C_MAX, color="tab:red", lw=1.0, ls="--", label=f"c_max = {C_MAX} (the target's edge + ε)")
        ax.set_ylabel("3σ across the track where the path passes\nthe disc (300, 190, 30) at clearance c_max")
        ax.set_title(f"The clearance rule's margin after the shortest drive there ({a.runs} runs each; "
                     "whiskers 1-99 %)", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, axis="y")
        fig.tight_layout()
        save_figure(fig, a.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
