"""Does the ROS system keep up in real time? Success and missed tx against N, from a ``--transport ros`` sweep.

Drawn from the rows of ``swarmnav sweep --transport ros --epoch-rate 10 --param n_sensors=150,500,1000 ...``
(docs/RESULTS.md gives the whole command): per N, the success rate with its 95 % Wilson interval, and the
fraction of sensor-epochs whose tx missed its epoch: every mission's, their mean, and their median with its
95 % order-statistic interval; and the machine's load when the launches started (real time shares the CPU).

    python -m swarmnav.figures.realtime [--rows docs/sweeps/realtime_10hz.csv] [--out PNG]

prints the table and draws the figure (also ``swarmnav figures --only ros_realtime``).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any, Sequence

__all__ = ["ROWS_FILE", "load_rows", "realtime_table", "table_markdown", "realtime_figure", "draw"]

#: The sweep's CSV in the sweeps directory.
ROWS_FILE = "realtime_10hz.csv"
_NEEDED = ("n_sensors", "success", "missed_tx_frac", "late_tx_frac", "epoch_ms_p90", "discovery_s", "epoch_rate_hz")


def load_rows(path: str | Path) -> list[dict[str, str]]:
    """The sweep's rows; a file without the columns drawn is a one-line ValueError naming it."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    missing = [k for k in _NEEDED if rows and k not in rows[0]]
    if not rows or missing:
        raise ValueError(f"{path}: not a --transport ros sweep over n_sensors "
                         f"({'no rows' if not rows else 'no ' + ', '.join(missing)})")
    return rows


def realtime_table(rows: Sequence[dict[str, str]]) -> list[dict[str, Any]]:
    """Per N (ascending): missions, success rate and interval, missed and late tx, epoch p90, discovery."""
    import numpy as np

    from swarmnav.tools.sweep import median_interval, wilson_interval

    out = []
    for n in sorted({int(r["n_sensors"]) for r in rows}):
        rs = [r for r in rows if int(r["n_sensors"]) == n]
        ok = sum(r["success"] == "1" for r in rs)
        missed = [float(r["missed_tx_frac"]) for r in rs]
        lo, hi = wilson_interval(ok, len(rs))
        mlo, mhi = median_interval(missed)
        out.append({"n_sensors": n, "missions": len(rs), "epoch_rate_hz": rs[0]["epoch_rate_hz"],
                    "success_rate": ok / len(rs), "success_ci": (lo, hi), "missed": missed,
                    "missed_mean": float(np.mean(missed)), "missed_median": float(np.median(missed)),
                    "missed_median_ci": None if mlo is None else (mlo, mhi),
                    "late_mean": float(np.mean([float(r["late_tx_frac"]) for r in rs])),
                    "epoch_p90_ms_median": float(np.median([float(r["epoch_ms_p90"]) for r in rs])),
                    "discovery_s_median": float(np.median([float(r["discovery_s"]) for r in rs])),
                    "load_1min_range": _range([float(r["load_1min"]) for r in rs if r.get("load_1min")])})
    return out


def _range(values: Sequence[float]) -> tuple[float, float, float] | None:
    """(min, median, max), or None without values."""
    import numpy as np

    return None if not values else (min(values), float(np.median(values)), max(values))


def table_markdown(table: Sequence[dict[str, Any]]) -> str:
    """The table as Markdown (percentages)."""
    lines = ["| N | missions | success [95% CI] | missed tx: mean | missed tx: median [95% CI] | late tx: mean | "
             "epoch p90 ms (median) | discovery s (median) | load: min, median, max |", "|---|---|---|---|---|---|---|---|---|"]
    for t in table:
        ci = t["missed_median_ci"]
        lines.append(f"| {t['n_sensors']} | {t['missions']} | {100 * t['success_rate']:.0f} % "
                     f"[{100 * t['success_ci'][0]:.0f}, {100 * t['success_ci'][1]:.0f}] | "
                     f"{100 * t['missed_mean']:.2f} % | {100 * t['missed_median']:.2f} % "
                     f"{'–' if ci is None else f'[{100 * ci[0]:.2f}, {100 * ci[1]:.2f}]'} | "
                     f"{100 * t['late_mean']:.2f} % | {t['epoch_p90_ms_median']:.0f} | {t['discovery_s_median']:.1f} | "
                     f"{'–' if t['load_1min_range'] is None else ', '.join(f'{v:.1f}' for v in t['load_1min_range'])} |")
    return "\n".join(lines) + "\n"


def realtime_figure(table: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Two panels against N: success (Wilson intervals) and missed tx (each mission, mean, median interval)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = [t["n_sensors"] for t in table]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    rate = [100 * t["success_rate"] for t in table]
    err = [[max(0.0, r - 100 * t["success_ci"][0]) for r, t in zip(rate, table)],
           [max(0.0, 100 * t["success_ci"][1] - r) for r, t in zip(rate, table)]]
    ax1.errorbar(ns, rate, yerr=err, fmt="o-", capsize=4, color="tab:blue")
    ax1.set_ylim(0, 105)
    ax1.set_xlabel("sensors N")
    ax1.set_ylabel("success (%), 95 % Wilson interval")
    ax1.set_title(f"success at {table[0]['epoch_rate_hz']} Hz ({table[0]['missions']} seeds per N)")
    for t in table:
        ax2.scatter([t["n_sensors"]] * len(t["missed"]), [100 * m for m in t["missed"]], s=12, alpha=0.5,
                    color="tab:gray")
        ci = t["missed_median_ci"]
        if ci is not None:
            ax2.vlines(t["n_sensors"], 100 * ci[0], 100 * ci[1], color="tab:red", lw=3, alpha=0.6)
    ax2.plot(ns, [100 * t["missed_median"] for t in table], "s-", color="tab:red", label="median (95 % interval)")
    ax2.plot(ns, [100 * t["missed_mean"] for t in table], "^--", color="tab:orange", label="mean")
    ax2.set_xlabel("sensors N")
    ax2.set_ylabel("missed tx (% of sensor-epochs)")
    ax2.set_title("tx that missed their epoch (each mission in grey)")
    ax2.legend()
    for ax in (ax1, ax2):
        ax.set_xticks(ns)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw(out: Path, sweeps: str | Path, data: dict) -> None:
    """``swarmnav figures``' entry: ``ros_realtime.png`` in ``out`` from the sweep in ``sweeps``."""
    table = realtime_table(load_rows(Path(sweeps) / ROWS_FILE))
    realtime_figure(table, Path(out) / "ros_realtime.png")
    data["ros_realtime"] = [{k: v for k, v in t.items() if k != "missed"} for t in table]


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav.figures.realtime", description=__doc__.split("\n")[0])
    p.add_argument("--rows", default=f"docs/sweeps/{ROWS_FILE}", help="the sweep's CSV")
    p.add_argument("--out", default="docs/figures/ros_realtime.png", help="the figure")
    args = p.parse_args(argv)
    try:
        table = realtime_table(load_rows(args.rows))
    except (OSError, ValueError) as exc:
        print(f"realtime: {exc}", file=sys.stderr)
        return 2
    print(table_markdown(table), end="")
    realtime_figure(table, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
