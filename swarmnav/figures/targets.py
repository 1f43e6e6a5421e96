"""Several and moving targets: the statistics of their two sweeps, their tables and their two figures.

The sweeps are ordinary ``swarmnav sweep`` CSVs (one row per mission, 100 seeds per grid point):

* ``targets.csv``, over ``targets`` (K = 1, 2, 3, 5 fixed targets): success, epochs to the last visit and
  the path against the shortest tour (``path_ratio``: the path over the shortest straight-line tour a robot
  that knew the targets would drive, :func:`world_sim.mission.targets.shortest_tour`);
* ``target_speed.csv``, over ``targets`` (one and three) x ``target_speed`` (0 to v_min): success, epochs;
* ``target_motion.csv``, K = 3 moving targets over ``target_motion`` (random_walk, heading) x
  ``target_speed`` (2, 20): success, epochs, path against the shortest tour of the targets' starts.

Rates carry 95 % Wilson intervals, medians 95 % order-statistic intervals (the binomial ranks around the
median, distribution-free). ``python -m swarmnav.figures.targets [SWEEPS_DIR]`` prints the first two
tables; ``swarmnav figures`` draws ``targets_k.png`` and ``targets_speed.png`` from the same CSVs.
``python -m swarmnav.figures.targets --motion [SWEEPS_DIR] [--figure PNG]`` prints the third and
draws ``targets_motion.png``.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.stats import binom

from swarmnav.tools.sweep import wilson_interval

__all__ = ["K_SWEEP", "SPEED_SWEEP", "median_interval", "group_stats", "read_sweep", "k_table", "speed_table",
           "targets_k_figure", "targets_speed_figure", "MOTION_SWEEP", "motion_table", "targets_motion_figure"]

#: The CSV files, in the sweeps directory.
K_SWEEP, SPEED_SWEEP, MOTION_SWEEP = "targets.csv", "target_speed.csv", "target_motion.csv"


def median_interval(values: Sequence[float], level: float = 0.95) -> tuple[float | None, float | None, float | None]:
    """(median, low, high): the sample median and a distribution-free interval from order statistics.

    The interval is [x_(j), x_(k)] with j, k the binomial(n, 1/2) quantiles of (1 - level)/2 and its
    complement (1-based ranks, clipped to 1..n), which covers the true median with probability >= ``level``
    (up to the discreteness of the ranks).
    """
    x = np.sort(np.asarray(values, dtype=float))
    n = x.size
    if n == 0:
        return None, None, None
    alpha = (1.0 - level) / 2.0
    j = int(max(1, binom.ppf(alpha, n, 0.5)))
    k = int(min(n, binom.ppf(1.0 - alpha, n, 0.5) + 1))
    return float(np.median(x)), float(x[j - 1]), float(x[k - 1])


def read_sweep(path: str | Path) -> list[dict[str, str]]:
    """The rows of a sweep CSV; a missing file is a one-line ValueError saying how to make it."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: no such sweep (docs/RESULTS.md, section on several targets, gives the command)")
    with open(p, newline="") as fh:
        return list(csv.DictReader(fh))


def _k_of(targets: str) -> int:
    return len(json.loads(targets))


def group_stats(rows: Sequence[Mapping[str, str]]) -> dict[str, Any]:
    """n, success rate with its Wilson interval, and the medians (with intervals) of epochs and path ratio
    over the successful missions."""
    ok = [r for r in rows if r["success"] == "1"]
    lo, hi = wilson_interval(len(ok), len(rows))
    return {"n": len(rows), "success": len(ok) / len(rows) if rows else 0.0, "success_ci": (lo, hi),
            "epochs": median_interval([float(r["epochs"]) for r in ok]),
            "path_ratio": median_interval([float(r["path_ratio"]) for r in ok if r["path_ratio"]])}


def _groups(rows: Sequence[Mapping[str, str]], keys: Sequence[str]) -> dict[tuple, list]:
    out: dict[tuple, list] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r)
    return out


def _cell(m: tuple, digits: int) -> str:
    med, lo, hi = m
    return "–" if med is None else f"{med:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _rate(st: Mapping[str, Any]) -> str:
    lo, hi = st["success_ci"]
    return f"{100 * st['success']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def k_stats(rows: Sequence[Mapping[str, str]]) -> list[dict[str, Any]]:
    """Per K (ascending): ``k`` and :func:`group_stats`."""
    groups = _groups(rows, ["targets"])
    return sorted(({"k": _k_of(t), **group_stats(rs)} for (t,), rs in groups.items()), key=lambda s: s["k"])


def speed_stats(rows: Sequence[Mapping[str, str]]) -> list[dict[str, Any]]:
    """Per (K, speed), K then speed ascending: ``k``, ``speed`` and :func:`group_stats`."""
    groups = _groups(rows, ["targets", "target_speed"])
    stats = [{"k": _k_of(t), "speed": float(v), **group_stats(rs)} for (t, v), rs in groups.items()]
    return sorted(stats, key=lambda s: (s["k"], s["speed"]))


def k_table(rows: Sequence[Mapping[str, str]]) -> str:
    """Markdown: per K, success, epochs to the last visit and path / shortest tour, with 95 % intervals."""
    lines = ["| K | n | success [95 % CI] | median epochs [95 % CI] | median path / shortest tour [95 % CI] |",
             "|---|---|---|---|---|"]
    for s in k_stats(rows):
        lines.append(f"| {s['k']} | {s['n']} | {_rate(s)} | {_cell(s['epochs'], 0)} | {_cell(s['path_ratio'], 2)} |")
    return "\n".join(lines) + "\n"


def speed_table(rows: Sequence[Mapping[str, str]]) -> str:
    """Markdown: per K and target speed, success and epochs, with 95 % intervals."""
    lines = ["| K | target_speed | n | success [95 % CI] | median epochs [95 % CI] | median path / tour [95 % CI] |",
             "|---|---|---|---|---|---|"]
    for s in speed_stats(rows):
        lines.append(f"| {s['k']} | {s['speed']:g} | {s['n']} | {_rate(s)} | {_cell(s['epochs'], 0)} | "
                     f"{_cell(s['path_ratio'], 2)} |")
    return "\n".join(lines) + "\n"


def motion_stats(rows: Sequence[Mapping[str, str]]) -> list[dict[str, Any]]:
    """Per (motion, speed), motion then speed ascending: ``motion``, ``speed``, ``k`` and :func:`group_stats`."""
    groups = _groups(rows, ["target_motion", "target_speed"])
    stats = [{"motion": m, "speed": float(v), "k": _k_of(rs[0]["targets"]) if "targets" in rs[0] else 3,
              **group_stats(rs)} for (m, v), rs in groups.items()]
    return sorted(stats, key=lambda s: (s["motion"], s["speed"]))


def motion_table(rows: Sequence[Mapping[str, str]]) -> str:
    """Markdown: per target motion and speed, success, epochs and path / tour, with 95 % intervals."""
    lines = ["| target_motion | target_speed | K | n | success [95 % CI] | median epochs [95 % CI] | "
             "median path / shortest tour [95 % CI] |", "|---|---|---|---|---|---|---|"]
    for s in motion_stats(rows):
        lines.append(f"| {s['motion']} | {s['speed']:g} | {s['k']} | {s['n']} | {_rate(s)} | "
                     f"{_cell(s['epochs'], 0)} | {_cell(s['path_ratio'], 2)} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- figures
def _errorbars(ax: Any, x: np.ndarray, triples: Sequence[tuple], **kw: Any) -> None:
    med = np.array([np.nan if t[0] is None else t[0] for t in triples])
    lo = np.array([np.nan if t[1] is None else t[1] for t in triples])
    hi = np.array([np.nan if t[2] is None else t[2] for t in triples])
    ax.errorbar(x, med, yerr=[med - lo, hi - med], capsize=3, marker="o", **kw)


def _rates(ax: Any, x: np.ndarray, stats: Sequence[Mapping[str, Any]], **kw: Any) -> None:
    rate = np.array([100 * s["success"] for s in stats])
    lo = np.array([100 * s["success_ci"][0] for s in stats])
    hi = np.array([100 * s["success_ci"][1] for s in stats])
    ax.errorbar(x, rate, yerr=[rate - lo, hi - rate], capsize=3, marker="o", **kw)


def targets_k_figure(path: str | Path, rows: Sequence[Mapping[str, str]], *, title: str) -> list[dict[str, Any]]:
    """Success, epochs and path / shortest tour against K (95 % intervals); returns the statistics drawn."""
    from swarmnav.figures.drawing import plt, save_figure

    stats = k_stats(rows)
    k = np.array([s["k"] for s in stats])
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(13.0, 3.8))
    _rates(a, k, stats)
    a.set_ylabel("success (%)")
    a.set_ylim(0, 105)
    _errorbars(b, k, [s["epochs"] for s in stats])
    b.set_ylabel("epochs, median")
    b.set_title("epochs until every target is visited", fontsize=9)
    _errorbars(c, k, [s["path_ratio"] for s in stats])
    c.axhline(1.0, color="0.5", lw=0.8, ls="--")
    c.set_ylabel("path / shortest tour, median")
    c.set_title("path against the tour of a robot that knew the targets", fontsize=9)
    for ax in (a, b, c):
        ax.set_xlabel("K (targets)")
        ax.set_xticks(k)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return stats


def _speed_panels(a: Any, b: Any, c: Any, v: np.ndarray, stats: Sequence[Mapping[str, Any]], label: str) -> None:
    """One line of the three panels against target_speed (success, epochs, path / tour), the panels labelled."""
    _rates(a, v, stats, label=label)
    _errorbars(b, v, [s["epochs"] for s in stats], label=label)
    _errorbars(c, v, [s["path_ratio"] for s in stats], label=label)
    a.set_ylabel("success (%)")
    a.set_ylim(0, 105)
    b.set_ylabel("epochs, median")
    b.set_title("epochs until every target is visited", fontsize=9)
    c.set_ylabel("path / shortest tour, median")
    c.set_title("path against the tour of the targets' starts", fontsize=9)


def targets_speed_figure(path: str | Path, rows: Sequence[Mapping[str, str]], *, title: str,
                         v_min: float = 2.0) -> list[dict[str, Any]]:
    """Success, epochs and path / tour against target_speed, one line per K (95 % intervals); returns the
    statistics drawn."""
    from swarmnav.figures.drawing import plt, save_figure

    stats = speed_stats(rows)
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(13.0, 3.8))
    for k in sorted({s["k"] for s in stats}):
        mine = [s for s in stats if s["k"] == k]
        v = np.array([s["speed"] for s in mine])
        label = f"K = {k}"
        _speed_panels(a, b, c, v, mine, label)
    for ax in (a, b, c):
        ax.axvline(v_min, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel(f"target_speed (dotted: the robot's v_min = {v_min:g})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return stats


def targets_motion_figure(path: str | Path, rows: Sequence[Mapping[str, str]], *, title: str) -> list[dict[str, Any]]:
    """Success, epochs and path / tour against target_speed, one line per target_motion (95 % intervals)."""
    from swarmnav.figures.drawing import plt, save_figure

    stats = motion_stats(rows)
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(13.0, 3.8))
    for i, motion in enumerate(sorted({s["motion"] for s in stats})):
        mine = [s for s in stats if s["motion"] == motion]
        v = np.array([s["speed"] for s in mine]) * (1.0 + 0.04 * (2 * i - 1))  # side by side
        _speed_panels(a, b, c, v, mine, motion)
    c.axhline(1.0, color="0.5", lw=0.8, ls="--")
    for ax in (a, b, c):
        ax.set_xscale("log")
        ax.minorticks_off()
        ax.set_xticks([2, 20], labels=["2", "20"])
        ax.set_xlabel("target_speed")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return stats


def main(argv: Sequence[str] | None = None) -> int:
    """Print both tables from the sweeps in ``argv[0]`` (default docs/sweeps); ``--motion``: the third."""
    args = list(sys.argv[1:] if argv is None else argv)
    if "--motion" in args:
        args.remove("--motion")
        figure = None
        if "--figure" in args:
            i = args.index("--figure")
            if i + 1 >= len(args):
                print("targets: --figure: expected a PNG path", file=sys.stderr)
                return 2
            figure = args[i + 1]
            del args[i:i + 2]
        folder = Path(args[0] if args else "docs/sweeps")
        try:
            rows = read_sweep(folder / MOTION_SWEEP)
        except ValueError as exc:
            print(f"targets: {exc}", file=sys.stderr)
            return 2
        print(f"K = 3 moving targets ({folder / MOTION_SWEEP}):\n")
        print(motion_table(rows), end="")
        if figure:
            targets_motion_figure(figure, rows, title="K = 3 moving targets: a random walk or a constant heading "
                                  "(100 seeds per point; 95 % Wilson / order-statistic intervals)")
        return 0
    folder = Path(args[0] if args else "docs/sweeps")
    try:
        k_rows, v_rows = read_sweep(folder / K_SWEEP), read_sweep(folder / SPEED_SWEEP)
    except ValueError as exc:
        print(f"targets: {exc}", file=sys.stderr)
        return 2
    print(f"Several targets ({folder / K_SWEEP}):\n")
    print(k_table(k_rows))
    print(f"Moving targets ({folder / SPEED_SWEEP}):\n")
    print(speed_table(v_rows), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
