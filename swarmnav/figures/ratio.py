"""The N = 150 authenticated lockstep epoch beside its bare-rclpy String floor, run by run, per tree measured.

Drawn from the rows ``python -m world_sim.ros_bench --sensors 150 --auth on --floor string --repeat 5 --rows
docs/sweeps/ros_ratio.jsonl --label TREE`` appends (one JSON line per bench run:
:func:`swarmnav.bench.ros_epoch.measure_ros_epoch`'s report and its label); docs/RESULTS.md ("What does the ROS transport cost?") gives the commands and the
load they ran under.

    python -m swarmnav.figures.ratio [--rows docs/sweeps/ros_ratio.jsonl] [--out PNG]

prints each row's runs and ratio and draws the figure (also ``swarmnav figures --only ros_ratio``).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from pathlib import Path
from typing import Any, Sequence

from swarmnav.figures.bench_rows import load_bench_rows

__all__ = ["ROWS_FILE", "GOAL", "load_ratio_rows", "ratio_series", "ratio_figure", "median_interval", "pooled"]

#: The rows' file in the sweeps directory.
ROWS_FILE = "ros_ratio.jsonl"
#: The issue's goal: the authenticated epoch at most this many times the String floor of the same messages.
GOAL = 1.2
_NEEDED = ("label", "runs", "mission_epoch_ms_auth_on", "floor_string_signed_epoch_ms")


def load_ratio_rows(path: str | Path) -> list[dict[str, Any]]:
    """The bench rows of ``path`` (JSON lines; blank lines skipped), each checked for the fields drawn."""
    return load_bench_rows(path, _NEEDED)


def ratio_series(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per row: its label, each repetition's mission span and String floor (signed sizes) medians in ms,
    the medians of those, their ratio, and the 1-minute loads the runs started at."""
    out = []
    for r in rows:
        mission = [run for run in r["runs"] if run["kind"] == "auth_on"]
        floor = [run for run in r["runs"] if run["kind"] == "floor_string_signed"]
        out.append({"label": r["label"], "mission_ms": [run["epoch_ms_median"] for run in mission],
                    "floor_ms": [run["epoch_ms_median"] for run in floor],
                    "mission_median_ms": r["mission_epoch_ms_auth_on"],
                    "floor_median_ms": r["floor_string_signed_epoch_ms"],
                    "ratio": r["mission_epoch_ms_auth_on"] / r["floor_string_signed_epoch_ms"],
                    "loads": [run.get("load_1min") for run in r["runs"]],
                    # Floor and mission of one repetition ran back to back: their ratio is the paired figure.
                    "repetition_ratios": [m["epoch_ms_median"] / f["epoch_ms_median"] for m, f in zip(mission, floor)]})
    return out


def median_interval(values: Sequence[float]) -> tuple[float, float, float]:
    """An order-statistic interval of the median of ``values``: (low, high, coverage).

    The widest-but-one pair of order statistics (x_(k), x_(n+1-k)) whose coverage, 1 - 2 P(Bin(n, 1/2) < k), is
    at least 95 %; with fewer than 6 values none is, and the range (k = 1) is given with its coverage
    (5 values: 93.75 %).
    """
    if len(values) < 2:
        raise ValueError(f"values: expected at least 2, got {len(values)}")
    x, n = sorted(values), len(values)
    below = [math.comb(n, j) / 2 ** n for j in range(n + 1)]
    k = 1
    while sum(below[:k + 1]) * 2 <= 0.05:  # P(X <= k) small enough: the next pair inward still covers 95 %
        k += 1
    return x[k - 1], x[n - k], 1.0 - 2.0 * sum(below[:k])


def pooled(series: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per tree (a row's label up to its first comma): every repetition's ratio, their median and interval."""
    out: dict[str, list[float]] = {}
    for s in series:
        out.setdefault(s["label"].split(",")[0], []).extend(s["repetition_ratios"])
    result = {}
    for tree, ratios in out.items():
        lo, hi, cover = median_interval(ratios) if len(ratios) >= 2 else (math.nan, math.nan, math.nan)
        result[tree] = {"ratios": ratios, "median": statistics.median(ratios), "low": lo, "high": hi,
                        "coverage": cover}
    return result


def ratio_figure(series: Sequence[dict[str, Any]], path: str | Path) -> None:
    """One panel per row: each repetition's mission span (circles) and floor (squares), the medians (lines)
    and the goal, ``GOAL`` x the floor's median (dashed)."""
    from swarmnav.figures.drawing import plt, save_figure

    fig, axes = plt.subplots(1, len(series), figsize=(4.2 * len(series), 4.0), sharey=True, squeeze=False)
    for ax, s in zip(axes[0], series):
        ax.plot(range(1, len(s["mission_ms"]) + 1), s["mission_ms"], "o", color="C0", label="mission span, signed")
        ax.plot(range(1, len(s["floor_ms"]) + 1), s["floor_ms"], "s", color="C1",
                label="String floor, signed sizes")
        ax.axhline(s["mission_median_ms"], color="C0", lw=1)
        ax.axhline(s["floor_median_ms"], color="C1", lw=1)
        ax.axhline(GOAL * s["floor_median_ms"], color="k", ls="--", lw=1, label=f"goal: {GOAL} x floor")
        ax.set_title(f"{s['label']}: ratio {s['ratio']:.2f}", fontsize=9)
        ax.set_xticks(range(1, max(len(s["mission_ms"]), len(s["floor_ms"]), 1) + 1))
        ax.set_xlabel("repetition")
        ax.grid(True, alpha=0.3)
    top = max(v for s in series for v in [*s["mission_ms"], *s["floor_ms"], GOAL * s["floor_median_ms"]])
    axes[0][0].set_ylim(0, 1.1 * top)  # shared: every point of every panel in view
    axes[0][0].set_ylabel("epoch median, ms")
    axes[0][0].legend(loc="upper left", fontsize=7)
    fig.suptitle("N = 150 lockstep epoch, signed, beside bare rclpy (2 shared cores; load: docs/RESULTS.md)", fontsize=10)
    fig.subplots_adjust(top=0.84)
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav.figures.ratio", description=__doc__.split("\n")[0])
    p.add_argument("--rows", default=f"docs/sweeps/{ROWS_FILE}", help="the bench rows (JSON lines)")
    p.add_argument("--out", default=None, metavar="PNG", help="also draw the figure here")
    args = p.parse_args(argv)
    try:
        series = ratio_series(load_ratio_rows(args.rows))
    except ValueError as exc:
        print(f"ratio: {exc}", file=sys.stderr)
        return 2
    if args.out:
        ratio_figure(series, args.out)
    for s in series:
        print(f"{s['label']}: mission " + ", ".join(f"{v:.1f}" for v in s["mission_ms"]) + " ms; floor "
              + ", ".join(f"{v:.1f}" for v in s["floor_ms"]) + f" ms; medians {s['mission_median_ms']:.1f} / "
              f"{s['floor_median_ms']:.1f} ms: ratio {s['ratio']:.2f}")
    for tree, p in pooled(series).items():
        print(f"{tree}: {len(p['ratios'])} repetitions, ratio per repetition (mission / floor run back to back) "
              f"median {p['median']:.2f}, {100 * p['coverage']:.1f} % interval {p['low']:.2f}-{p['high']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
