"""The tables of RESULTS' shadows section, from the sweep's CSV.

    python docs/scripts/shadows_table.py docs/sweeps/shadows.csv

The CSV is ``swarmnav sweep --param disc_coverage=0,0.1,0.2,0.3 --param obstacles_block_radio=false,true``.
Per grid point: success with its 95 % Wilson interval; median first awareness (the epoch of the robot's
first waypoint, results.json's ``first_aware_epoch``, over every mission that had one) and median path ratio
(successful missions) with 95 % distribution-free intervals from order statistics (the ranks of the
binomial(n, 1/2) 2.5 % and 97.5 % quantiles). Then, paired by seed (each seed meets the same discs with the
key false and true): the median change of first awareness and of path ratio that the shadows make.
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict

import numpy as np
from scipy.stats import binom

from swarmnav.tools.sweep import wilson_interval


def median_interval(values: list[float]) -> tuple[float, float, float] | None:
    """Median and its 95 % order-statistic interval (None for no values)."""
    if not values:
        return None
    x = np.sort(np.asarray(values, dtype=float))
    n = x.size
    lo = max(int(binom.ppf(0.025, n, 0.5)), 1)  # 1-based rank of the lower end
    return float(np.median(x)), float(x[lo - 1]), float(x[n - lo])


def _fmt(m: tuple[float, float, float] | None, digits: int) -> str:
    return "–" if m is None else f"{m[0]:.{digits}f} [{m[1]:.{digits}f}, {m[2]:.{digits}f}]"


def main(path: str) -> None:
    rows = list(csv.DictReader(open(path)))
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["disc_coverage"], r["obstacles_block_radio"])].append(r)
    print("| covered | discs block radio | n | success | 95 % CI | median first aware [95 % CI] | "
          "median path ratio [95 % CI] | failures: reason |")
    print("|---|---|---|---|---|---|---|---|")
    for (cov, block), rs in groups.items():
        ok = [r for r in rs if r["success"] == "1"]
        lo, hi = wilson_interval(len(ok), len(rs))
        aware = median_interval([float(r["first_aware_epoch"]) for r in rs if r["first_aware_epoch"]])
        ratio = median_interval([float(r["path_ratio"]) for r in ok if r["path_ratio"]])
        reasons = defaultdict(int)
        for r in rs:
            if r["success"] != "1":
                reasons[r["reason"].split(" reached")[0]] += 1
        failed = ", ".join(f"{k}: {v}" for k, v in reasons.items()) or "–"
        print(f"| {float(cov):.0%} | {block} | {len(rs)} | {100 * len(ok) / len(rs):.0f} % | "
              f"[{100 * lo:.1f}, {100 * hi:.1f}] % | {_fmt(aware, 1)} | {_fmt(ratio, 3)} | {failed} |")
    print()
    print("| covered | seeds | shadows delay first awareness | median change of first aware [95 % CI] | "
          "median change of path ratio, both reached [95 % CI] |")
    print("|---|---|---|---|---|")
    for cov in dict.fromkeys(r["disc_coverage"] for r in rows):
        off = {r["seed"]: r for r in groups[(cov, "false")]}
        on = {r["seed"]: r for r in groups[(cov, "true")]}
        seeds = sorted(set(off) & set(on), key=int)
        both = [s for s in seeds if off[s]["first_aware_epoch"] and on[s]["first_aware_epoch"]]
        d_aware = [float(on[s]["first_aware_epoch"]) - float(off[s]["first_aware_epoch"]) for s in both]
        reached = [s for s in seeds if off[s]["success"] == on[s]["success"] == "1"]
        d_ratio = [float(on[s]["path_ratio"]) - float(off[s]["path_ratio"]) for s in reached]
        later = sum(d > 0 for d in d_aware)
        print(f"| {float(cov):.0%} | {len(seeds)} | {later} of {len(both)} | {_fmt(median_interval(d_aware), 1)} | "
              f"{_fmt(median_interval(d_ratio), 3)} |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    main(sys.argv[1])
