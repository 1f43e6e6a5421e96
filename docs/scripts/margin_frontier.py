"""Closed loop under drift: success against collisions as the margin's multiple k (``margin_sigmas``) falls.

    python docs/scripts/margin_frontier.py [--figure docs/figures/margin_frontier.png]

Reads the sweep of ``margin_sigmas`` (docs/sweeps/margin_frontier.csv), the closed-loop rows at k = 3 with the
escape that points away (docs/sweeps/tracking.csv) and with the tangent escape (docs/sweeps/escape_turn.csv),
and the open-loop rows (docs/sweeps/tracking.csv). Prints the table of docs/RESULTS.md ("Where is the frontier
of success against collisions under drift?") with 95 % Wilson intervals, and draws success against collisions
per σ, one line per escape from k = 3 down, the open loop a point of its own.
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from swarmnav.cli import OneLineParser  # noqa: E402
from swarmnav.tools.sweep_summary import summarise  # noqa: E402

AXIS = "actuation_noise+odometry_noise"
SIGMAS = ("0.1", "0.2")
SWEEPS = Path("docs/sweeps")


def _read(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def groups(frontier: Path, tracking: Path, tangent: Path) -> dict[tuple[str, str, str], list[dict]]:
    """Rows keyed (σ, escape, k), k "open" for the open loop; only σ in SIGMAS."""
    out: dict[tuple[str, str, str], list[dict]] = defaultdict(list)
    for r in _read(tracking):
        closed = r.get("tracking") == "closed_loop"
        out[(r[AXIS], "away" if closed else "-", "3" if closed else "open")].append(r)
    for r in _read(tangent):
        out[(r[AXIS], "tangent", "3")].append(r)
    for r in _read(frontier):
        out[(r[AXIS], r["escape_turn"], f"{float(r['margin_sigmas']):g}")].append(r)
    kept: dict[tuple[str, str, str], list[dict]] = {}
    for key, rs in out.items():
        if key[0] in SIGMAS:
            by_seed = {}
            for r in rs:
                by_seed.setdefault(int(r["seed"]), r)  # a seed in two sweeps counts once (the first)
            kept[key] = [by_seed[seed] for seed in sorted(by_seed)]
    return kept


def _order(key: tuple[str, str, str]) -> tuple:
    sigma, escape, k = key
    return (sigma, escape != "-", escape, -(float(k) if k != "open" else 0.0))


def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(prog="margin_frontier", description=__doc__.split("\n", 1)[0])
    p.add_argument("--figure", metavar="PNG", help="draw the frontier to this PNG")
    p.add_argument("--sweeps", type=Path, default=SWEEPS, metavar="DIR", help="where the three sweeps are")
    args = p.parse_args(argv)
    paths = [args.sweeps / n for n in ("margin_frontier.csv", "tracking.csv", "escape_turn.csv")]
    for path in paths:
        if not path.is_file():
            p.error(f"{path}: no such sweep (its command is in docs/RESULTS.md)")
    rows = groups(*paths)
    print("| σ | tracking | escape_turn | k | seeds | success [95 % CI] | collisions [95 % CI] | at max_epochs |")
    print("|---|---|---|---|---|---|---|---|")
    points: dict[tuple[str, str], list[tuple[str, float, float]]] = defaultdict(list)
    for key in sorted(rows, key=_order):
        sigma, escape, k = key
        rs = rows[key]
        (st,) = summarise(rs, [])
        ok, hit = st["success_rate"], st["collision_rate"]
        (slo, shi), (clo, chi) = (st["ci_low"], st["ci_high"]), (st["collision_ci_low"], st["collision_ci_high"])
        stuck = sum(r["reason"].startswith("max_epochs") for r in rs)
        loop = "open" if k == "open" else "closed"
        seeds = f"{rs[0]['seed']}–{rs[-1]['seed']}" if len(rs) == int(rs[-1]["seed"]) - int(rs[0]["seed"]) + 1 \
            else f"{len(rs)} seeds"
        print(f"| {sigma} | {loop} | {escape} | {'' if k == 'open' else k} | {seeds} | {100 * ok:.1f} % "
              f"[{100 * slo:.1f}, {100 * shi:.1f}] | {100 * hit:.1f} % [{100 * clo:.1f}, {100 * chi:.1f}] | "
              f"{stuck} |")
        points[(sigma, escape)].append((k, 100 * hit, 100 * ok))
    if args.figure:
        from swarmnav.figures.drawing import plt, save_figure

        fig, axes = plt.subplots(1, len(SIGMAS), figsize=(9.0, 3.8))
        styles = {"away": ("tab:blue", "o"), "tangent": ("tab:orange", "s"), "-": ("tab:red", "X")}
        for ax, sigma in zip(axes, SIGMAS):
            for escape in ("away", "tangent", "-"):
                pts = points.get((sigma, escape), [])
                if not pts:
                    continue
                colour, marker = styles[escape]
                xs, ys = [q[1] for q in pts], [q[2] for q in pts]
                label = "open loop" if escape == "-" else f"closed loop, escape {escape}"
                ax.plot(xs, ys, marker=marker, color=colour, lw=1.2, label=label)
                for k, x, y in pts:
                    if k != "open":
                        ax.annotate(f"k={k}", (x, y), textcoords="offset points", xytext=(4, -10), fontsize=7,
                                    color=colour)
            goal = (0.0, 98.0) if sigma == "0.1" else (1.0, 90.0)
            ax.axvspan(-2, goal[0] + 0.001, ymin=0, ymax=1, color="tab:green", alpha=0.06)
            ax.axhline(goal[1], color="tab:green", lw=0.8, ls="--")
            ax.set_xscale("symlog", linthresh=1.0)
            ax.set_xlim(-0.5, 100)
            ax.set_ylim(*((88, 101) if sigma == "0.1" else (0, 105)))  # σ = 0.1 lies within a few points
            ax.set_xlabel("missions with a collision, %")
            ax.set_title(f"both noises at σ = {sigma}", fontsize=9)
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("success, %")
        handles, labels = axes[-1].get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=3)
        fig.suptitle("Closed loop under drift: success against collisions as the margin k σ shrinks "
                     "(100 or 200 seeds a point; the goal dashed)", fontsize=9)
        fig.tight_layout(rect=(0, 0.06, 1, 1))
        save_figure(fig, args.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
