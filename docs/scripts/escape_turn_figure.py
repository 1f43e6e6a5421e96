"""Closed-loop success and collisions with the escape that points away and the tangent escape, both noises at σ.

    python docs/scripts/escape_turn_figure.py [docs/sweeps/tracking.csv] [docs/sweeps/escape_turn.csv] \
        [--figure docs/figures/escape_turn.png]

Prints the table of docs/RESULTS.md ("Does a tangent escape let the closed loop arrive under drift?") from the
two sweeps (the first: ``escape_turn`` away, its default; the second: tangent) and draws the figure: success
and collisions per σ with 95 % Wilson intervals.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from swarmnav.tools.sweep_summary import summarise  # noqa: E402

AXIS = "actuation_noise+odometry_noise"
SIGMAS = ("0.1", "0.2")


def rows_of(path: Path, escape: str) -> dict[str, list[dict]]:
    """The closed-loop rows of a sweep at each σ of SIGMAS."""
    out: dict[str, list[dict]] = {s: [] for s in SIGMAS}
    for r in csv.DictReader(open(path, newline="")):
        if r.get("tracking", "closed_loop") == "closed_loop" and r[AXIS] in out:
            out[r[AXIS]].append(r)
    return out


def main(argv: list[str]) -> int:
    from swarmnav.cli import OneLineParser

    p = OneLineParser(prog="escape_turn_figure", description=__doc__.split("\n", 1)[0])
    p.add_argument("sweeps", nargs="*", type=Path, help="the escape-away sweep, then the tangent one "
                   "(default: docs/sweeps/tracking.csv docs/sweeps/escape_turn.csv)")
    p.add_argument("--figure", metavar="PNG", help="draw the figure to this file")
    args = p.parse_args(argv)
    figure = args.figure
    paths = args.sweeps or [Path("docs/sweeps/tracking.csv"), Path("docs/sweeps/escape_turn.csv")]
    print("| σ | escape_turn | n | success [95 % CI] | collisions [95 % CI] | failures at max_epochs |")
    print("|---|---|---|---|---|---|")
    drawn = []
    for path, escape in zip(paths, ("away", "tangent")):
        for sigma, rs in rows_of(path, escape).items():
            (st,) = summarise(rs, [])
            n, ok, hit = st["n"], st["success_rate"], st["collision_rate"]
            (slo, shi), (clo, chi) = (st["ci_low"], st["ci_high"]), (st["collision_ci_low"], st["collision_ci_high"])
            stuck = sum(r["reason"].startswith("max_epochs") for r in rs)
            print(f"| {sigma} | {escape} | {n} | {100 * ok:.0f} % [{100 * slo:.1f}, {100 * shi:.1f}] | "
                  f"{100 * hit:.0f} % [{100 * clo:.1f}, {100 * chi:.1f}] | {stuck} |")
            drawn.append((f"σ = {sigma}\n{escape}", ok, slo, shi, hit, clo, chi))
    if figure:
        from swarmnav.figures.drawing import plt, save_figure

        fig, ax = plt.subplots(figsize=(7.5, 3.6))
        x = range(len(drawn))
        for k, (label, colour, off) in enumerate((("success", "tab:green", -0.18), ("collisions", "tab:red", 0.18))):
            mid = [d[1 + 3 * k] * 100 for d in drawn]
            err = [[max(0.0, m - d[2 + 3 * k] * 100) for m, d in zip(mid, drawn)],
                   [max(0.0, d[3 + 3 * k] * 100 - m) for m, d in zip(mid, drawn)]]
            ax.bar([i + off for i in x], mid, width=0.34, color=colour, alpha=0.8, label=label, yerr=err, capsize=3)
        ax.set_xticks(list(x), labels=[d[0] for d in drawn])
        ax.axhline(98, color="tab:green", lw=0.8, ls=":")
        ax.axhline(90, color="tab:green", lw=0.8, ls="--")
        ax.set_ylabel("missions, % (95 % Wilson)")
        ax.set_ylim(0, 105)
        ax.set_title("Closed loop, both noises at σ: the escape that points away against the tangent escape "
                     "(100 seeds each)", fontsize=9)
        ax.legend(fontsize=8, loc="upper right")
        ax.grid(alpha=0.3, axis="y")
        fig.tight_layout()
        save_figure(fig, figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
