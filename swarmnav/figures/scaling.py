"""The ROS scaling figure: discovery and lockstep epoch time against N, per discovery protocol and message
layout, beside the bare-rclpy floor and the issue's goals.

Drawn from the rows ``python -m world_sim.ros_bench --sensors ... --discovery both --detect-in-rx both``
prints on stderr (one JSON object per line; :func:`swarmnav.bench.ros_scale.measure_scale`), collected
into ``docs/sweeps/ros_scaling.jsonl`` (docs/RESULTS.md, "How does the ROS system scale with N?", gives the commands and the load they ran under).

    python -m swarmnav.figures.scaling [--rows docs/sweeps/ros_scaling.jsonl] [--out PNG]

prints the series and draws the figure (also ``swarmnav figures --only ros_scaling``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Sequence

from swarmnav.figures.bench_rows import load_bench_rows

__all__ = ["ROWS_FILE", "GOALS", "load_scaling_rows", "scaling_series", "scaling_figure"]

#: The rows' file in the sweeps directory.
ROWS_FILE = "ros_scaling.jsonl"
#: The issue's goals: discovery seconds at N, epoch seconds at N.
GOALS = {"discovery_s": ((1000, 8.0), (2000, 20.0)), "epoch_s": ((1000, 0.2),)}
_NEEDED = ("n_sensors", "discovery", "mission_discovery_s", "mission_epoch_ms_median")


def load_scaling_rows(path: str | Path) -> list[dict[str, Any]]:
    """The bench rows of ``path`` (JSON lines; blank lines skipped), each checked for the fields drawn."""
    return load_bench_rows(path, _NEEDED)


def scaling_series(rows: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Per series (``<discovery>`` or ``<discovery>, detect in rx``) its points in increasing N: N,
    discovery s, epoch s, the floor's two (None where not measured) and the 1-minute load before.

    Several rows of one series and N (repetitions) are all kept, in their order in ``rows``.
    """
    out: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        name = r["discovery"] + (", detect in rx" if r.get("detect_in_rx") else "")
        floor_epoch = r.get("floor_epoch_ms")
        out.setdefault(name, []).append({
            "n": int(r["n_sensors"]), "discovery_s": r["mission_discovery_s"],
            "epoch_s": None if r["mission_epoch_ms_median"] is None else r["mission_epoch_ms_median"] / 1000,
            "floor_discovery_s": r.get("floor_discovery_s"),
            "floor_epoch_s": None if floor_epoch is None else floor_epoch / 1000,
            "load": (r.get("loadavg_before") or [None])[0]})
    for points in out.values():
        points.sort(key=lambda p: p["n"])  # stable: repetitions keep their order
    return dict(sorted(out.items()))


def scaling_figure(series: dict[str, list[dict[str, Any]]], path: str | Path) -> None:
    """Two log-log panels, discovery and epoch against N: the missions (solid), their floors (dotted, the
    same colour), the goals (black crosses)."""
    from swarmnav.figures.drawing import plt, save_figure

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4))
    for k, (name, points) in enumerate(series.items()):
        colour = f"C{k}"
        for ax, key in ((axes[0], "discovery_s"), (axes[1], "epoch_s")):
            got = [(p["n"], p[key]) for p in points if p[key] is not None]
            floor = [(p["n"], p[f"floor_{key}"]) for p in points if p[f"floor_{key}"] is not None]
            if got:
                ax.plot(*zip(*got), "o-", color=colour, label=name)
            if floor:
                ax.plot(*zip(*floor), "s:", color=colour, alpha=0.6, label=f"{name}: bare-rclpy floor")
    for ax, key, label in ((axes[0], "discovery_s", "discovery, s"), (axes[1], "epoch_s", "lockstep epoch median, s")):
        goals = GOALS[key]
        ax.plot([n for n, _ in goals], [g for _, g in goals], "kx", markersize=10, mew=2, label="goal")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ns = sorted({p["n"] for points in series.values() for p in points} | {n for n, _ in goals})
        ax.set_xticks(ns, [str(n) for n in ns])  # the Ns measured, not log-scale minor labels over each other
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
        ax.set_xlabel("sensors N")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=7)
    fig.suptitle("swarmnav launch --lockstep on 2 shared cores: discovery and epoch against N (load in docs/RESULTS.md)")
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav.figures.scaling", description=__doc__.split("\n")[0])
    p.add_argument("--rows", default=f"docs/sweeps/{ROWS_FILE}", help="the bench rows (JSON lines)")
    p.add_argument("--out", default=None, metavar="PNG", help="also draw the figure here")
    args = p.parse_args(argv)
    try:
        series = scaling_series(load_scaling_rows(args.rows))
    except ValueError as exc:
        print(f"scaling: {exc}", file=sys.stderr)
        return 2
    if args.out:
        scaling_figure(series, args.out)
    for name, points in series.items():
        print(f"{name}: " + "; ".join(
            f"N={p['n']} discovery {p['discovery_s']:.1f} s epoch "
            + ("n/a" if p["epoch_s"] is None else f"{p['epoch_s']:.3f} s") + f" (load {p['load']})" for p in points))
    return 0


if __name__ == "__main__":
    sys.exit(main())
