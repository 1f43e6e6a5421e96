"""Success of K = 3 target missions under careful insiders with ``robust``, from its sweep (with 95 % intervals).

    python docs/scripts/trust_targets_figure.py [docs/sweeps/trust_targets.csv] \
        [--figure docs/figures/trust_targets.png]

Prints the table of docs/RESULTS.md ("Do careful insiders lure the robot away from several targets?") and
draws the figure.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from swarmnav.figures.targets import group_stats  # noqa: E402


def main(argv: list[str]) -> int:
    from swarmnav.cli import OneLineParser

    p = OneLineParser(prog="trust_targets_figure", description=__doc__.split("\n", 1)[0])
    p.add_argument("sweep", nargs="?", type=Path, default=Path("docs/sweeps/trust_targets.csv"), help="the sweep")
    p.add_argument("--figure", metavar="PNG", help="draw the figure to this file")
    args = p.parse_args(argv)
    figure, path = args.figure, args.sweep
    rows = list(csv.DictReader(open(path, newline="")))
    groups: dict[tuple[str, str], list] = {}
    for r in rows:
        groups.setdefault((r["insider_mode"], r["insiders"]), []).append(r)
    print("| insider_mode | insiders | n | success [95 % CI] | median path / shortest tour [95 % CI] | median epochs |")
    print("|---|---|---|---|---|---|")
    stats = []
    for (mode, k), rs in sorted(groups.items()):
        st = group_stats(rs)
        lo, hi = st["success_ci"]
        med, plo, phi = st["path_ratio"]
        stats.append((f"{mode} × {k}", st))
        print(f"| {mode} | {k} | {st['n']} | {100 * st['success']:.0f} % [{100 * lo:.1f}, {100 * hi:.1f}] | "
              f"{med:.2f} [{plo:.2f}, {phi:.2f}] | {st['epochs'][0]:.0f} |")
    if figure:
        import numpy as np

        from swarmnav.figures.drawing import plt, save_figure

        fig, ax = plt.subplots(figsize=(6.5, 3.6))
        x = np.arange(len(stats))
        rate = np.array([100 * s["success"] for _, s in stats])
        lo = np.array([100 * s["success_ci"][0] for _, s in stats])
        hi = np.array([100 * s["success_ci"][1] for _, s in stats])
        ax.errorbar(x, rate, yerr=[rate - lo, hi - rate], fmt="o", capsize=4)
        ax.axhline(90, color="tab:red", ls="--", lw=1, label="goal 90 %")
        ax.set_xticks(x, labels=[name for name, _ in stats])
        ax.set_ylim(60, 102)
        ax.set_ylabel("every target visited (%)")
        ax.set_title("K = 3 targets, robust, careful insiders (100 seeds each; 95 % Wilson)", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        save_figure(fig, figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
