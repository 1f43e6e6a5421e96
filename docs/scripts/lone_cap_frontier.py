"""How loud may a lone claim be? The ``capped`` trust rule at several caps, honest and against careful insiders.

Each row is the paper's mission (``world_sim/scenarios/paper.yaml``) with ``robust: true``, ``trust: capped`` and
``dead_end_decisions: 0``,
run in process for seeds 0 .. --seeds - 1, with ``sensor_agent.trust.LONE_CLAIM_CAP`` set to each cap in turn
(the rule reads it when a mission starts). The settings are those of the trust goals: the honest swarm at
N = 150 and at N = 60, and ramping insiders at N = 150::

    PYTHONPATH=. python docs/scripts/lone_cap_frontier.py --caps 1e-5,3e-4,1e-3,5e-3,2e-2 --seeds 100 --jobs 2 \\
        --csv docs/sweeps/lone_cap_frontier.csv --figure docs/figures/lone_cap_frontier.png

With ``--from-csv`` it reads the missions back instead of running them, and prints the table (and draws the
figure) from them.
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing as mp
import sys
from pathlib import Path

import numpy as np

#: (row name, scenario overrides): the goals' settings.
SETTINGS = (("N = 150, no insiders", {"insiders": 0}),
            ("N = 60, no insiders", {"insiders": 0, "n_sensors": 60}),
            ("N = 150, ramp × 1", {"insiders": 1, "insider_mode": "ramp"}),
            ("N = 150, ramp × 3", {"insiders": 3, "insider_mode": "ramp"}))
FIELDS = ["setting", "cap", "seed", "success", "path_ratio"]


def _one(job: tuple[str, float, dict, int]) -> tuple[str, float, int, int, float | None]:
    import sensor_agent.trust as trust
    from world_sim.mission.runner import run_mission
    from world_sim.sim.scenario import load_scenario

    name, cap, keys, seed = job
    trust.LONE_CLAIM_CAP = cap  # this worker's rule reads it at each mission's start
    paper = Path(__file__).resolve().parents[2] / "world_sim" / "scenarios" / "paper.yaml"
    # The robot's dead ends off: the cap alone, as it was measured.
    s = load_scenario(paper, overrides={"robust": True, "trust": "capped", "dead_end_decisions": 0, **keys}, seed=seed)
    r = run_mission(s)
    return name, cap, seed, int(bool(r["success"])), r.get("path_ratio")


def _read(path: str) -> list[tuple[str, float, int, int, float | None]]:
    with open(path, newline="") as f:
        return [(r["setting"], float(r["cap"]), int(r["seed"]), int(r["success"]),
                 float(r["path_ratio"]) if r["path_ratio"] not in ("", "None") else None) for r in csv.DictReader(f)]


def table(rows: list[tuple]) -> list[str]:
    """Markdown rows: per setting and cap, success with its 95 % Wilson interval and the median path ratio."""
    from swarmnav.tools.sweep_summary import wilson_interval

    out = ["| setting | cap | n | success [95 % CI] | median path ratio of the successes |", "|---|---|---|---|---|"]
    for name, _ in SETTINGS:
        for cap in sorted({r[1] for r in rows}):
            got = [r for r in rows if r[0] == name and r[1] == cap]
            if not got:
                continue
            k = sum(r[3] for r in got)
            lo, hi = (100 * x for x in wilson_interval(k, len(got)))
            ratios = [r[4] for r in got if r[3] and r[4] is not None]
            med = f"{np.median(ratios):.3f}" if ratios else "–"
            out.append(f"| {name} | {cap:g} | {len(got)} | {100 * k / len(got):.0f} % [{lo:.1f}, {hi:.1f}] | {med} |")
    return out


def figure(rows: list[tuple], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    caps = sorted({r[1] for r in rows})
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for name, _ in SETTINGS:
        success, ratio = [], []
        for cap in caps:
            got = [r for r in rows if r[0] == name and r[1] == cap]
            success.append(100 * sum(r[3] for r in got) / max(1, len(got)))
            ratios = [r[4] for r in got if r[3] and r[4] is not None]
            ratio.append(np.median(ratios) if ratios else np.nan)
        ax1.plot(caps, success, marker="o", label=name)
        ax2.plot(caps, ratio, marker="o", label=name)
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_xlabel("cap on a claim with no second source")
        ax.grid(True, alpha=0.3)
    ax1.set_ylabel("success, %")
    ax2.set_ylabel("median path ratio of the successes")
    ax1.legend(fontsize=8)
    fig.suptitle("trust: capped, paper's mission, robust")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--caps", default="1e-5,3e-4,1e-3,5e-3,2e-2", help="comma-separated caps, each in (0, 1]")
    p.add_argument("--seeds", type=int, default=100)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--csv", default=None, help="also write one line per mission here")
    p.add_argument("--from-csv", default=None, help="read the missions from this file instead of running them")
    p.add_argument("--figure", default=None, help="draw success and path ratio against the cap here")
    a = p.parse_args(argv)
    if a.from_csv:
        rows = _read(a.from_csv)
    else:
        try:
            caps = [float(c) for c in a.caps.split(",")]
        except ValueError:
            p.error(f"--caps: expected comma-separated numbers, got {a.caps!r}")
        if not all(0.0 < c <= 1.0 for c in caps):
            p.error(f"--caps: each cap must be in (0, 1], got {a.caps!r}")
        if a.seeds < 1 or a.jobs < 1:
            p.error("--seeds and --jobs: must be >= 1")
        jobs = [(name, cap, keys, seed) for name, keys in SETTINGS for cap in caps for seed in range(a.seeds)]
        with mp.get_context("fork").Pool(a.jobs) as pool:
            rows = pool.map(_one, jobs, chunksize=2)
        if a.csv:
            with open(a.csv + ".part", "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(FIELDS)
                w.writerows(rows)
            Path(a.csv + ".part").replace(a.csv)
    print("\n".join(table(rows)))
    if a.figure:
        figure(rows, a.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
