"""Closed loop under drift with the landmark sensor: success and collisions as ``landmark_range`` grows.

    python docs/scripts/landmark_figure.py [--figure docs/figures/landmarks.png]

Reads the sweeps of ``landmark_range`` (docs/sweeps/landmarks.csv, docs/sweeps/landmarks_noise5.csv) and, for
the robot without the sensor, the closed-loop rows of docs/sweeps/margin_frontier.csv at today's defaults
(``escape_turn: tangent``, ``margin_sigmas: 2.5``). Prints the table of docs/RESULTS.md ("Does seeing the
mapped discs let the closed loop arrive under drift?") with 95 % Wilson intervals, and draws success and
collisions against the range, per σ and landmark noise.
"""

from __future__ import annotations

import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from swarmnav.cli import OneLineParser  # noqa: E402
from swarmnav.tools.sweep_summary import summarise  # noqa: E402

AXIS = "actuation_noise+odometry_noise"
SIGMAS = ("0.1", "0.2")
SWEEPS = Path("docs/sweeps")
#: The landmark noise of docs/sweeps/landmarks.csv (the key's default) and of landmarks_noise5.csv.
NOISES = {"landmarks.csv": "1", "landmarks_noise5.csv": "5"}


def _read(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def groups(sweeps: Path) -> dict[tuple[str, str, str], list[dict]]:
    """Rows keyed (σ, landmark_range, landmark_noise), range "0" (noise "-") for the robot without the sensor."""
    out: dict[tuple[str, str, str], list[dict]] = defaultdict(list)
    for r in _read(sweeps / "margin_frontier.csv"):
        if r["escape_turn"] == "tangent" and float(r["margin_sigmas"]) == 2.5:
            out[(r[AXIS], "0", "-")].append(r)
    for name, noise in NOISES.items():
        for r in _read(sweeps / name):
            out[(r[AXIS], f"{float(r['landmark_range']):g}", noise)].append(r)
    return {key: sorted(rs, key=lambda r: int(r["seed"])) for key, rs in out.items() if key[0] in SIGMAS}


def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(prog="landmark_figure", description=__doc__.split("\n", 1)[0])
    p.add_argument("--figure", metavar="PNG", help="draw success and collisions against the range to this PNG")
    p.add_argument("--sweeps", type=Path, default=SWEEPS, metavar="DIR", help="where the sweeps are")
    args = p.parse_args(argv)
    for name in ("margin_frontier.csv", *NOISES):
        if not (args.sweeps / name).is_file():
            p.error(f"{args.sweeps / name}: no such sweep (its command is in docs/RESULTS.md)")
    rows = groups(args.sweeps)
    print("| σ | landmark_range | landmark_noise | seeds | success [95 % CI] | collisions [95 % CI] | "
          "median path ratio | median final odometry error |")
    print("|---|---|---|---|---|---|---|---|")
    points: dict[tuple[str, str], list[tuple[float, float, float]]] = defaultdict(list)
    for key in sorted(rows, key=lambda k: (k[0], k[2] != "-", k[2], float(k[1]))):
        sigma, reach, noise = key
        rs = rows[key]
        (st,) = summarise(rs, [])
        ok, hit = st["success_rate"], st["collision_rate"]
        (slo, shi), (clo, chi) = (st["ci_low"], st["ci_high"]), (st["collision_ci_low"], st["collision_ci_high"])
        ratio = st["median_path_ratio"]
        odo = statistics.median(float(r["odometry_error"]) for r in rs)
        print(f"| {sigma} | {reach if reach != '0' else '0 (no sensor)'} | {noise} | {rs[0]['seed']}–{rs[-1]['seed']} "
              f"| {100 * ok:.1f} % [{100 * slo:.1f}, {100 * shi:.1f}] | {100 * hit:.1f} % [{100 * clo:.1f}, "
              f"{100 * chi:.1f}] | {ratio:.3f} | {odo:.1f} |")
        for n in ((noise,) if noise != "-" else NOISES.values()):  # the robot without the sensor starts each line
            points[(sigma, n)].append((float(reach), 100 * ok, 100 * hit))
    if args.figure:
        from swarmnav.figures.drawing import plt, save_figure

        fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.6))
        styles = {("0.1", "1"): ("tab:blue", "o", "-"), ("0.2", "1"): ("tab:red", "o", "-"),
                  ("0.1", "5"): ("tab:blue", "s", "--"), ("0.2", "5"): ("tab:red", "s", "--")}
        for (sigma, noise), pts in sorted(points.items()):
            pts.sort()
            colour, marker, ls = styles[(sigma, noise)]
            label = f"σ = {sigma}, landmark noise {noise}"
            axes[0].plot([q[0] for q in pts], [q[1] for q in pts], marker=marker, ls=ls, color=colour, label=label)
            axes[1].plot([q[0] for q in pts], [q[2] for q in pts], marker=marker, ls=ls, color=colour, label=label)
        axes[0].axhline(90, color="tab:green", lw=0.8, ls=":")
        axes[0].axhline(98, color="tab:green", lw=0.8, ls="--")
        axes[1].axhline(1, color="tab:green", lw=0.8, ls=":")
        axes[0].set_ylabel("success, %")
        axes[1].set_ylabel("missions with a collision, %")
        for ax in axes:
            ax.set_xlabel("landmark_range (0: no sensor)")
            ax.grid(alpha=0.3)
        axes[0].set_ylim(0, 102)
        axes[1].set_ylim(-0.5, 10)
        axes[0].legend(fontsize=7, loc="lower right")
        fig.suptitle("Closed loop under drift, seeing the mapped discs (tangent escape, 2.5σ margin; goals dotted "
                     "and dashed)", fontsize=9)
        fig.tight_layout()
        save_figure(fig, args.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
