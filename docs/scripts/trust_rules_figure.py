"""The trust rules side by side, from their sweeps (95 % intervals): the tables of docs/RESULTS.md and a figure.

    python docs/scripts/trust_rules_figure.py [--figure docs/figures/trust_rules.png]

Reads, from docs/sweeps/: trust_sparse.csv, insiders.csv, trust_honest.csv, trust_robust.csv and
trust_targets.csv (``trust=second_source`` and plain), trust_heard_*.csv (``heard``), trust_capped_*.csv
(``capped``, the robot's dead ends off), trust_dead_ends_*.csv (``capped`` with the dead ends, the defaults) and
trust_pack.csv (the commands are in docs/RESULTS.md, "Can trust follow what a sensor can know?", "Can a lone
claim be heard, but only as a whisper?" and "Can the robot leave a pair of liars behind?"). Seeds 0-99 in every row, so rows are paired;
the honest cost of each rule (its path ratio minus plain's, median over the seeds both complete, with a
seeded bootstrap interval) is printed after the table.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from swarmnav.figures.targets import group_stats  # noqa: E402
from swarmnav.tools.sweep_summary import wilson_interval  # noqa: E402

SWEEPS = ROOT / "docs" / "sweeps"
RULES = ("plain", "second_source", "heard", "capped", "capped_dead_ends")


def _rows(name: str, **where: str) -> list[dict]:
    path = SWEEPS / name
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return [r for r in csv.DictReader(fh) if all(r.get(k) == v for k, v in where.items())]


def settings() -> list[tuple[str, dict[str, list[dict]]]]:
    """(setting, {rule: rows}) in the order of the table; a rule with no rows is left out."""
    out = [("N = 60, no insiders", {"plain": _rows("trust_sparse.csv", robust="false"),
                                    "second_source": _rows("trust_sparse.csv", robust="true"),
                                    "heard": _rows("trust_heard_sparse.csv"),
                                    "capped": _rows("trust_capped_sparse.csv"),
                                    "capped_dead_ends": _rows("trust_dead_ends_sparse.csv")}),
           ("N = 150, no insiders", {"plain": _rows("insiders.csv", insiders="0", robust="false"),
                                     "second_source": _rows("trust_honest.csv"),
                                     "heard": _rows("trust_heard_honest.csv"),
                                     "capped": _rows("trust_capped_honest.csv"),
                                     "capped_dead_ends": _rows("trust_dead_ends_honest.csv")}),
           ("K = 3, no insiders", {"capped": _rows("trust_dead_ends_targets_honest.csv", dead_end_decisions="0"),
                                   "capped_dead_ends": _rows("trust_dead_ends_targets_honest.csv",
                                                             dead_end_decisions="12")})]
    # (label, insider modes, the sweep of each rule)
    attacked = (("N = 150", ("ramp", "collude", "constant"),
                 {"second_source": "trust_robust.csv", "heard": "trust_heard_insiders.csv",
                  "capped": "trust_capped_insiders.csv", "capped_dead_ends": "trust_dead_ends_insiders.csv"}),
                ("K = 3", ("ramp", "collude"),
                 {"second_source": "trust_targets.csv", "heard": "trust_heard_targets.csv",
                  "capped": "trust_capped_targets.csv", "capped_dead_ends": "trust_dead_ends_targets.csv"}))
    for label, modes, files in attacked:
        for mode in modes:
            for k in ("1", "3"):
                out.append((f"{label}, {mode} × {k}", {rule: _rows(name, insider_mode=mode, insiders=k)
                                                       for rule, name in files.items()}))
    for mode in ("collude", "ramp"):
        out.append((f"pack of 3, {mode}", {r: _rows("trust_pack.csv", insider_mode=mode, rule=r)
                                          for r in RULES}))
    return [(name, {r: rs for r, rs in rules.items() if rs}) for name, rules in out]


def _pack_stats(rows: list[dict]) -> dict:
    """:func:`group_stats` of a sweep that records no epochs (docs/scripts/insider_pack.py)."""
    from swarmnav.figures.targets import median_interval

    ok = [r for r in rows if r["success"] == "1"]
    return {"n": len(rows), "success": len(ok) / len(rows), "success_ci": wilson_interval(len(ok), len(rows)),
            "epochs": (None, None, None),
            "path_ratio": median_interval([float(r["path_ratio"]) for r in ok if r["path_ratio"]])}


def honest_cost(rule_rows: list[dict], plain_rows: list[dict], *, draws: int = 10_000, seed: int = 0
                ) -> tuple[float, float, float, int]:
    """Median over the seeds both complete of (rule's path ratio - plain's), its 95 % bootstrap interval
    (seeded, resampling the seeds), and how many seeds that is."""
    import numpy as np

    def done(rows: list[dict]) -> dict[str, float]:
        return {r["seed"]: float(r["path_ratio"]) for r in rows if r["success"] == "1" and r["path_ratio"]}

    a, b = done(rule_rows), done(plain_rows)
    seeds = sorted(set(a) & set(b), key=int)
    d = np.array([a[s] - b[s] for s in seeds])
    boot = np.median(d[np.random.default_rng(seed).integers(0, d.size, (draws, d.size))], axis=1)
    return float(np.median(d)), float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975)), d.size


def main(argv: list[str]) -> int:
    from swarmnav.cli import OneLineParser

    p = OneLineParser(prog="trust_rules_figure", description=__doc__.split("\n", 1)[0])
    p.add_argument("--figure", metavar="PNG", help="draw the figure to this file")
    figure = p.parse_args(argv).figure
    table = settings()
    print("| setting | rule | n | success [95 % CI] | median path ratio [95 % CI] | median epochs |")
    print("|---|---|---|---|---|---|")
    drawn = []
    for name, rules in table:
        for rule, rows in rules.items():
            st = group_stats(rows) if "epochs" in rows[0] else _pack_stats(rows)
            lo, hi = st["success_ci"]
            med, plo, phi = st["path_ratio"]
            ratio = "–" if med is None else f"{med:.3f} [{plo:.3f}, {phi:.3f}]"
            epochs = "–" if st["epochs"][0] is None else f"{st['epochs'][0]:.0f}"
            print(f"| {name} | {rule} | {st['n']} | {100 * st['success']:.0f} % [{100 * lo:.1f}, {100 * hi:.1f}] | "
                  f"{ratio} | {epochs} |")
            drawn.append((name, rule, st))
    honest = dict(table)["N = 150, no insiders"]
    print()
    print("| rule | honest cost at N = 150 (median over paired seeds) [95 % bootstrap] | seeds |")
    print("|---|---|---|")
    for rule in RULES[1:]:
        if rule in honest:
            med, lo, hi, n = honest_cost(honest[rule], honest["plain"])
            print(f"| {rule} | {med:+.3f} [{lo:+.3f}, {hi:+.3f}] | {n} |")
    if figure:
        import numpy as np

        from swarmnav.figures.drawing import plt, save_figure

        names = [name for name, _ in table]
        colours = {"plain": "tab:gray", "second_source": "tab:blue", "heard": "tab:orange", "capped": "tab:green",
                   "capped_dead_ends": "tab:red"}
        offsets = {"plain": -0.32, "second_source": -0.16, "heard": 0.0, "capped": 0.16, "capped_dead_ends": 0.32}
        fig, ax = plt.subplots(figsize=(10.0, 4.2))
        for rule in colours:
            pts = [(names.index(n), st) for n, r, st in drawn if r == rule]
            if not pts:
                continue
            x = np.array([i for i, _ in pts]) + offsets[rule]
            rate = np.array([100 * st["success"] for _, st in pts])
            lo = np.array([100 * st["success_ci"][0] for _, st in pts])
            hi = np.array([100 * st["success_ci"][1] for _, st in pts])
            ax.errorbar(x, rate, yerr=[rate - lo, hi - rate], fmt="o", capsize=3, color=colours[rule], label=rule)
        ax.set_xticks(np.arange(len(names)), labels=names, rotation=35, ha="right", fontsize=8)
        ax.set_ylabel("success (%)")
        ax.set_ylim(0, 102)
        ax.set_title("robust: trust=second_source, heard, capped (dead ends off) and capped with the robot's dead ends "
                     "(100 seeds each; 95 % Wilson)", fontsize=9)
        ax.legend(fontsize=8, loc="lower left")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        save_figure(fig, figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
