"""What the ``swarmnav`` subcommands share: the user error, the scenario arguments, the check of an output
path, the signal flag and the progress line.

``swarmnav.cli`` (the parser table and ``main``) and the subcommand modules (``swarmnav.launch.launcher``,
``swarmnav.inspector``, ``swarmnav.tools.sweep``, ...) import this module; it imports none of them, so
there is no import cycle between the command line and its subcommands.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, TextIO

from world_sim.scenarios import scenario_path

if TYPE_CHECKING:
    from world_sim.sim.scenario import Scenario

__all__ = ["PROG", "CliError", "add_scenario_arguments", "nonneg_int", "scenario_from_args", "StopFlag",
           "progress_printer", "check_output_path", "check_mission_outputs", "add_bag_argument",
           "check_bag_argument", "add_mission_output_arguments"]

PROG = "swarmnav"


class CliError(Exception):
    """A one-line user error; exit status 2."""


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """--scenario, --set and --seed, shared by every subcommand that runs missions."""
    p.add_argument("--scenario", metavar="FILE", help="YAML scenario file (flat keys, or ROS params layout), or "
                   "a named one: paper (the paper's own settings, rbf_smoothing 0)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario key (repeatable)")
    p.add_argument("--seed", type=nonneg_int, default=None, help="random seed (overrides the scenario's)")


def nonneg_int(text: str) -> int:
    """An argparse ``type``: a non-negative integer, else a usage error naming the text."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario that --scenario, --set and --seed describe."""
    # Imported here for start-up speed: the scenario's checks pull in numpy and scipy, --help needs neither.
    from world_sim.sim.scenario import load_scenario, parse_overrides

    return load_scenario(scenario_path(args.scenario), parse_overrides(args.overrides), seed=args.seed)


def check_output_path(path: str | os.PathLike | None, option: str, *, directory: bool = False,
                      figure: bool = False) -> None:
    """Check, before any work, that ``path`` can be written; create nothing.

    Parameters
    ----------
    path : str or path-like, optional
        The output (None: not asked for, nothing to check).
    option : str
        The flag that named it (``--out``), for the message.
    directory : bool
        ``path`` is an output directory (created if missing): it must not be a file. Otherwise ``path`` is
        a file: it must not be a directory.
    figure : bool
        A figure file: its suffix must be a format matplotlib writes.

    Raises
    ------
    CliError
        One line naming ``option``: the parent directory is missing (or not a directory, or not writable),
        the path is a directory (a file, with ``directory``), or the figure format is unknown.
    """
    if path is None:
        return
    p = Path(path)
    if directory:
        if p.exists() and not p.is_dir():
            raise CliError(f"{option}: {path} is not a directory")
    elif p.is_dir():
        raise CliError(f"{option}: {path} is a directory")
    parent = p.parent
    if not parent.is_dir():
        what = "is not a directory" if parent.exists() else "does not exist"
        raise CliError(f"{option}: {path}: directory {parent} {what}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise CliError(f"{option}: {path}: directory {parent} is not writable")
    if figure:
        # Imported here for start-up speed (matplotlib), and only when a figure is asked for.
        from world_sim.record.figure import figure_format

        try:
            figure_format(p)
        except ValueError as exc:
            raise CliError(f"{option}: {exc}") from None


def check_mission_outputs(args: argparse.Namespace) -> None:
    """``--out``, ``--trace`` and ``--figure`` of ``run`` and ``launch``, checked before the mission starts."""
    check_output_path(args.out, "--out")
    check_output_path(args.trace, "--trace")
    check_output_path(args.figure, "--figure", figure=True)
    check_bag_argument(args)


def add_mission_output_arguments(p: argparse.ArgumentParser) -> None:
    """--out, --trace, --figure, --bag, --quiet and --foxglove: what run and launch write and show."""
    p.add_argument("--out", metavar="results.json", help="write the results here (atomically)")
    p.add_argument("--trace", metavar="trace.jsonl", help="write the per-epoch trace here")
    p.add_argument("--figure", metavar="mission.png", help="draw the mission (Fig. 4/6 view)")
    add_bag_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress line (launch: of rcl's log lines, only "
                   "warnings and errors)")
    p.add_argument("--foxglove", type=int, metavar="PORT", default=None,
                   help="serve the mission live on ws://127.0.0.1:PORT (Foxglove WebSocket; 0 = any free port)")


def add_bag_argument(p: argparse.ArgumentParser) -> None:
    """--bag DIR, shared by run and launch."""
    p.add_argument("--bag", metavar="DIR", help="record the mission as a rosbag2 directory (MCAP, sim time); "
                                                "must not exist")


def check_bag_argument(args: argparse.Namespace) -> None:
    """--bag names a directory yet to be made (else a one-line error before any work)."""
    from world_sim.record import check_new_bag  # standard library only

    if getattr(args, "bag", None):
        try:
            check_new_bag(args.bag)
        except ValueError as exc:
            raise CliError(f"--bag: {exc}") from None


class StopFlag:
    """SIGINT/SIGTERM set a flag that the mission loop polls, so results are still written."""

    def __init__(self) -> None:
        self.signalled: int | None = None
        self._previous: dict[int, Any] = {}

    def __call__(self) -> bool:
        return self.signalled is not None

    def install(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)

    def restore(self) -> None:
        """Put back the handlers :meth:`install` replaced (a launch inside a longer-lived process)."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def _handle(self, signum, frame) -> None:  # noqa: ARG002
        self.signalled = signum


def progress_printer(stream: TextIO = sys.stderr, every: int = 25) -> Callable[[dict], None]:
    """The live progress line: rewritten in place on a terminal, one line every ``every`` epochs otherwise."""
    tty = stream.isatty()

    def show(p: dict) -> None:
        line = (f"epoch {p['epoch']:4d}  robot {p['state']:<10s}  nu_W {p['waypoint_belief']:.3g}  "
                f"distance {p['distance']:7.1f}")
        if tty:
            stream.write("\r" + line)
            stream.flush()
        elif p["epoch"] % every == 0:
            stream.write(line + "\n")
            stream.flush()

    return show
