"""``swarmnav figures``: the arguments of the subcommand and its run function (swarmnav.cli's table calls
them by name)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

from swarmnav.cli_common import CliError, check_output_path, scenario_from_args
from world_sim.mission.results import write_results
from swarmnav.figures import FIGURES

__all__ = ["add_figures_arguments", "run_figures"]


def add_figures_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``swarmnav figures`` (the scenario arguments are added by swarmnav.cli)."""
    p.add_argument("--out", default="figures", metavar="DIR", help="directory of the PNGs (default: ./figures; "
                   "the repository's own are regenerated with --out docs/figures)")
    p.add_argument("--quick", action="store_true",
                   help="less work (fewer gossip epochs for Fig. 2, one ML seed with 60 samples, coarser "
                        "contours) for tests and previews")
    p.add_argument("--only", action="extend", nargs="+", default=[], metavar="NAME", choices=FIGURES,
                   help="draw only these figures (one or more names; repeatable)")
    p.add_argument("--data", metavar="FILE.json", help="also write the numbers behind the figures here")
    p.add_argument("--sweeps", default="docs/sweeps", metavar="DIR",
                   help="the sweeps behind targets_k and targets_speed (default: docs/sweeps)")


def _check_sweeps(args: argparse.Namespace) -> None:
    """The sweeps the targets figures draw must exist before any figure is drawn."""
    from pathlib import Path

    from swarmnav.figures import targets as several

    from swarmnav.figures.ratio import ROWS_FILE as RATIO_ROWS
    from swarmnav.figures.scaling import ROWS_FILE

    for name, csv_name in (("targets_k", several.K_SWEEP), ("targets_speed", several.SPEED_SWEEP),
                           ("ros_scaling", ROWS_FILE), ("ros_ratio", RATIO_ROWS)):
        path = Path(args.sweeps) / csv_name
        if (not args.only or name in args.only) and not path.is_file():
            raise CliError(f"--sweeps: {path} is missing ({name} is drawn from it; docs/RESULTS.md gives its "
                           f"sweep command, or choose the figures with --only)")


def run_figures(args: argparse.Namespace) -> int:
    """``swarmnav figures``: draw the figures; 0 on success."""
    # Imported here for start-up speed: the analyses pull in matplotlib and scipy, --help and a bad
    # argument need neither.
    from swarmnav.figures.analyses import FigureSettings, make_figures

    base = scenario_from_args(args)
    check_output_path(args.out, "--out", directory=True)  # created if missing; its parent must exist
    check_output_path(args.data, "--data")
    _check_sweeps(args)
    settings = FigureSettings.quick() if args.quick else FigureSettings()
    settings = dataclasses.replace(settings, sweeps=args.sweeps)
    t0 = time.perf_counter()
    data = make_figures(base, args.out, settings=settings, only=args.only or None,
                        log=lambda line: print(line, file=sys.stderr))
    data["timings"]["total"] = round(time.perf_counter() - t0, 3)
    if args.data:
        write_results(args.data, data)
    n = len([f for f in FIGURES if not args.only or f in args.only])
    print(f"wrote {n} figure{'' if n == 1 else 's'} to {args.out} in {data['timings']['total']:.1f} s")
    return 0
