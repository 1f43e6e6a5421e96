"""The careful-insiders table and figure: success and path ratio by insider mode, count and ``robust``.

Read from the ``swarmnav sweep`` CSVs of docs/RESULTS.md (one row per mission). The robust=false rows of
constant insiders come from the insiders sweep's ``insiders.csv``: robust=false missions are byte-identical to
those. The robust=true rows are today's rule's (``trust_*.csv``: grounded claims free of the rate bound); ``--previous``
reads those of an earlier rule instead (``trust2_*.csv``: the rate bound on every claim), ``--before`` those of
its first rule (the second-source rule without its sparse-listener exemption, the robot's clip of a lone sensor
to 0).

    python -m swarmnav.figures.insiders [--sweeps docs/sweeps] [--out docs/figures/insiders_robust.png]
                                               [--previous | --before]

prints the Markdown table and draws the figure (also ``swarmnav figures --only insiders_robust``).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from scipy.stats import binom

from swarmnav.tools.sweep import wilson_interval

__all__ = ["SOURCES", "PREVIOUS_SOURCES", "BEFORE_SOURCES", "median_interval", "load_rows", "insider_summary", "insider_table", "insiders_figure"]

#: (file in the sweeps directory, the insider_mode of rows without one, the robust values taken from it).
SOURCES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("careful_insiders_honest.csv", "none", ("false",)),
    ("trust_honest.csv", "none", ("true",)),
    ("insiders.csv", "constant", ("false",)),
    ("careful_insiders.csv", "ramp", ("false",)),
    ("trust_robust.csv", "ramp", ("true",)),
)

#: The same for an earlier rule (the rate bound on every claim heard; measured before grounded claims).
PREVIOUS_SOURCES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("careful_insiders_honest.csv", "none", ("false",)),
    ("trust2_honest.csv", "none", ("true",)),
    ("insiders.csv", "constant", ("false",)),
    ("careful_insiders.csv", "ramp", ("false",)),
    ("trust2_robust.csv", "ramp", ("true",)),
)

#: The same for the first rule (its robust=true missions, measured before the sparse-listener exemption).
BEFORE_SOURCES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("careful_insiders_honest.csv", "none", ("false", "true")),
    ("insiders.csv", "constant", ("false",)),
    ("careful_insiders.csv", "ramp", ("false", "true")),
    ("careful_insiders_robust3.csv", "ramp", ("true",)),
    ("careful_insiders_robust1.csv", "ramp", ("true",)),
)


def median_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """Distribution-free interval of the median: the order statistics x_(j), x_(n-j+1) (1-based).

    The median lies between them unless fewer than j values fall on one side of it: with B ~ Binomial(n, 1/2)
    the count below it, coverage P(j <= B <= n - j) >= level for the j chosen. NaN, NaN for no values.
    """
    x = np.sort(np.asarray(values, dtype=float))
    n = x.size
    if n == 0:
        return (math.nan, math.nan)
    j = int(binom.ppf((1 - level) / 2, n, 0.5))  # the smallest j with P(B <= j) >= (1 - level)/2
    return float(x[max(j - 1, 0)]), float(x[min(n - 1, n - j)])


def _implied(mode: str, robust: tuple[str, ...]) -> dict[str, str]:
    """The keys a source's sweep may have set with ``--set`` (no column): its mode, its one robust value, and
    no insiders for the honest rows."""
    out = {"insider_mode": mode}
    if len(robust) == 1:
        out["robust"] = robust[0]
    if mode == "none":
        out["insiders"] = "0"
    return out


def load_rows(sweeps: str | Path, sources: Sequence[tuple[str, str, tuple[str, ...]]] = SOURCES
              ) -> list[dict[str, str]]:
    """Every mission row of ``sources`` (:data:`SOURCES`) found in ``sweeps``, with ``insider_mode`` filled in.

    A mission (mode, insiders, robust, seed) in two files is taken once, from the first. A key without a
    column (set with ``--set``) takes the value the source implies (:func:`_implied`).
    """
    rows: list[dict[str, str]] = []
    seen: set[tuple[str, ...]] = set()
    for name, mode, robust in sources:
        path = Path(sweeps) / name
        if not path.exists():
            raise ValueError(f"{path}: missing (see docs/RESULTS.md, careful insiders, for the sweep commands)")
        with open(path, newline="") as fh:
            for r in csv.DictReader(fh):
                row = {**_implied(mode, robust), **{k: v for k, v in r.items() if v}}
                if "insiders" not in row or "robust" not in row:
                    raise ValueError(f"{path}: needs an insiders and a robust column (sweep them with --param)")
                key = (row["insider_mode"], row["insiders"], row["robust"], row["seed"])
                if row["robust"] in robust and (mode == "none") == (row["insiders"] == "0") and key not in seen:
                    seen.add(key)
                    rows.append(row)
    return rows


def insider_summary(rows: Sequence[dict[str, str]]) -> list[dict[str, Any]]:
    """One line per (mode, insiders, robust): success with its Wilson interval, median path ratio with its
    order-statistic interval (successful missions), median epochs."""
    groups: dict[tuple[str, int, str], list[dict[str, str]]] = {}
    for r in rows:
        groups.setdefault((r["insider_mode"], int(r["insiders"]), r["robust"]), []).append(r)
    order = {"none": 0, "constant": 1, "ramp": 2, "collude": 3}
    out = []
    for (mode, count, robust), rs in sorted(groups.items(), key=lambda g: (order.get(g[0][0], 9), g[0][1], g[0][2])):
        ok = [r for r in rs if r["success"] == "1"]
        ratios = [float(r["path_ratio"]) for r in ok if r["path_ratio"]]
        lo, hi = wilson_interval(len(ok), len(rs))
        plo, phi = median_interval(ratios)
        out.append({"insider_mode": mode, "insiders": count, "robust": robust, "n": len(rs),
                    "success": len(ok) / len(rs), "ci": (lo, hi),
                    "median_path_ratio": float(np.median(ratios)) if ratios else math.nan, "path_ci": (plo, phi),
                    "median_epochs": float(np.median([float(r["epochs"]) for r in ok])) if ok else math.nan})
    return out


def insider_table(summary: Sequence[dict[str, Any]]) -> str:
    """The Markdown table of RESULTS."""
    lines = ["| insider_mode | insiders | robust | n | success | 95 % CI | median path ratio [95 % CI] | "
             "median epochs to goal |", "|---|---|---|---|---|---|---|---|"]
    for s in summary:
        lines.append(f"| {s['insider_mode']} | {s['insiders']} | {s['robust']} | {s['n']} | "
                     f"{100 * s['success']:.0f} % | [{100 * s['ci'][0]:.1f}, {100 * s['ci'][1]:.1f}] % | "
                     f"{s['median_path_ratio']:.3f} [{s['path_ci'][0]:.3f}, {s['path_ci'][1]:.3f}] | "
                     f"{s['median_epochs']:.0f} |")
    return "\n".join(lines) + "\n"


def insiders_figure(summary: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Success (Wilson 95 %) and median path ratio per mode and count, plain beside robust."""
    from swarmnav.figures.drawing import plt, save_figure

    groups = list(dict.fromkeys((s["insider_mode"], s["insiders"]) for s in summary))  # summary order
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    x = np.arange(len(groups))
    for offset, robust, colour in ((-0.18, "false", "tab:red"), (0.18, "true", "tab:blue")):
        got = [next((s for s in summary if (s["insider_mode"], s["insiders"], s["robust"]) == (*g, robust)), None)
               for g in groups]
        have = [i for i, s in enumerate(got) if s is not None]
        rate = np.array([100 * got[i]["success"] for i in have])
        err = np.array([[rate[k] - 100 * got[i]["ci"][0], 100 * got[i]["ci"][1] - rate[k]]
                        for k, i in enumerate(have)]).T
        axes[0].bar(x[have] + offset, rate, width=0.36, yerr=err, capsize=3, color=colour,
                    label=f"robust={robust}")
        med = np.array([got[i]["median_path_ratio"] for i in have])
        perr = np.array([[med[k] - got[i]["path_ci"][0], got[i]["path_ci"][1] - med[k]]
                         for k, i in enumerate(have)]).T
        axes[1].errorbar(x[have] + offset, med, yerr=perr, fmt="o", capsize=3, color=colour,
                         label=f"robust={robust}")
    labels = ["honest" if m == "none" else f"{m} ×{c}" for m, c in groups]
    for ax in axes:
        ax.set_xticks(x, labels, rotation=30, ha="right")
        ax.legend(loc="best", fontsize=8)
    axes[0].set_ylabel("success, % (Wilson 95 %)")
    axes[0].axhline(95, color="grey", lw=0.8, ls="--")
    axes[0].axhline(90, color="grey", lw=0.8, ls=":")
    axes[1].set_ylabel("median path ratio of successes (95 % CI)")
    fig.suptitle("Insiders: constant claim, ramp (passes the rate bound), collude (a pack); 100 seeds each")
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav.figures.insiders", description=__doc__.split("\n")[0])
    p.add_argument("--sweeps", default="docs/sweeps", help="directory of the sweep CSVs")
    p.add_argument("--out", default=None, metavar="PNG", help="also draw the figure here")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--previous", action="store_true", help="robust=true rows of the rule before the grounded claims")
    which.add_argument("--before", action="store_true", help="robust=true rows of the first rule")
    args = p.parse_args(argv)
    sources = BEFORE_SOURCES if args.before else PREVIOUS_SOURCES if args.previous else SOURCES
    try:
        summary = insider_summary(load_rows(args.sweeps, sources))
        if args.out:
            insiders_figure(summary, args.out)
    except ValueError as exc:
        print(f"insiders: {exc}", file=sys.stderr)
        return 2
    print(insider_table(summary), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
