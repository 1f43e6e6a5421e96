"""``swarmnav``: the command line.

    swarmnav run      the mission in one process (the reference implementation)
    swarmnav launch   the mission as a ROS 2 system (world_sim, robot_navigator, N sensor_agent nodes)
    swarmnav worker   sensor nodes A..B on this host, for a launch with --workers remote
    swarmnav inspect  the live ROS graph, and a decoded echo of a topic
    swarmnav figures  regenerate the paper's figures
    swarmnav sweep    Monte Carlo over a parameter grid
    swarmnav bench    benchmarks, each beside its floor
    swarmnav keygen   make a swarm key, or a node's topic keys, for message authentication

Bad input (an unknown scenario key, a value of the wrong type or out of range, an unreadable file) is a
one-line error and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import NoReturn, Sequence

from swarmnav.cli_common import (PROG, CliError, StopFlag, add_mission_output_arguments,
                                  add_scenario_arguments, check_mission_outputs, check_output_path,
                                  progress_printer, scenario_from_args)
from world_sim.errors import InputError

__all__ = ["main", "build_parser", "version", "SUBCOMMANDS"]


def _summary_line(r: dict) -> str:
    ratio = r.get("path_ratio")
    ratio_s = f"{ratio:.3f}" if ratio is not None else "n/a"
    return (f"success={r['success']} reason={r['reason']} epochs={r['epochs']} "
            f"first_aware={r['first_aware_epoch']} waypoints={len(r['waypoints'])} "
            f"path_ratio={ratio_s} final_distance={r['final_distance']:.1f} wall_s={r['wall_s']:.2f}")


def cmd_run(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    check_mission_outputs(args)
    if args.epoch_rate is not None and (args.foxglove is None or args.epoch_rate <= 0):
        raise CliError(f"--epoch-rate: must be > 0, got {args.epoch_rate:g}" if args.foxglove is not None
                       else "--epoch-rate: paces a watched run; give it with --foxglove PORT")
    # Imported here, after the checks, for start-up speed: the mission pulls in scipy and OMPL, the figure
    # matplotlib, and neither --help nor a bad argument needs them.
    from world_sim.mission.runner import run_mission
    from world_sim.mission.results import write_results

    observers = []
    if args.foxglove is not None:
        from world_sim.live.foxglove import open_view

        rate = 10.0 if args.epoch_rate is None else args.epoch_rate
        observers.append(open_view(args.foxglove, scenario, epoch_rate_hz=rate))
    stop = StopFlag()
    stop.install()
    progress = None if args.quiet else progress_printer()
    results = run_mission(scenario, trace_path=args.trace, bag_path=args.bag, progress=progress, should_stop=stop,
                          keep_decisions=bool(args.figure), observers=observers)
    if progress is not None and sys.stderr.isatty():
        sys.stderr.write("\n")
    extras = {k: results.pop(k) for k in ("_decisions", "_beliefs") if k in results}
    if args.out:
        write_results(args.out, results)
    if args.figure:
        from world_sim.record.figure import mission_figure

        decisions = extras.get("_decisions") or []
        beliefs = extras.get("_beliefs") or []
        mission_figure(results, args.figure, decisions=decisions,
                       final_beliefs=beliefs[-1] if beliefs else None)
    print(_summary_line(results))
    return 0 if results["reason"] != "interrupted" else 130


def cmd_keygen(args: argparse.Namespace) -> int:
    """A new swarm key, or (``--for``) the topic keys of one node derived from the swarm key ``--master``."""
    # Here for start-up speed: the msgs_json package loads the ROS message classes (~0.15 s).
    from msgs_json.keys import AuthError, keys_for, load_swarm_key, write_key, write_topic_keys

    check_output_path(args.out, "--out")
    if (args.role is None) != (args.master is None):
        raise CliError("--for and --master: give both (a node's topic keys derive from the swarm key) or neither")
    keys = None
    if args.role is not None:
        try:
            keys = keys_for(load_swarm_key(args.master), args.role)
        except AuthError as exc:
            raise CliError(f"--master: {exc}") from None
        except ValueError as exc:
            raise CliError(f"--{exc}") from None
    try:
        if keys is None:
            write_key(args.out, overwrite=args.force)
        else:
            write_topic_keys(args.out, keys, overwrite=args.force)
    except FileExistsError:
        raise CliError(f"--out: {args.out} exists (pass --force to replace it)") from None
    if keys is None:
        print(f"wrote a swarm key to {args.out}")
    else:
        print(f"wrote the topic keys of {keys.label} ({len(keys.topics)} topics, swarm key "
              f"{keys.master_fingerprint}) to {args.out}")
    return 0


def _delegate(args_module: str, run_module: str, adder: str, runner: str):
    """Subcommands that live in their own modules, imported only when used."""

    def add(p: argparse.ArgumentParser) -> None:
        getattr(importlib.import_module(args_module), adder)(p)

    def run(args: argparse.Namespace) -> int:
        return int(getattr(importlib.import_module(run_module), runner)(args))

    return add, run


_DESCRIPTION = """\
GPS-denied path planning by a mobile sensor network (Jha et al. 2016), on ROS 2.

Bad input (an unknown scenario key, a value of the wrong type or out of range, an unreadable file, an
output path that cannot be written) is a one-line error and exit status 2.
"""


def version() -> str:
    """The installed distribution's version, else the source tree's ``pyproject.toml`` (not installed)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("swarmnav")
    except PackageNotFoundError:
        import tomllib
        from pathlib import Path

        pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
        try:
            return tomllib.loads(pyproject.read_text())["project"]["version"]
        except (OSError, KeyError, ValueError):
            return "unknown"


#: The subcommands that live in their own modules: (name, module of its arguments, module that runs it, help).
#: A module is imported only when its subcommand is the one given (start-up speed: ``swarmnav --help`` imports
#: none of them, ``swarmnav launch --help`` only the launch's options).
SUBCOMMANDS: tuple[tuple[str, str, str, str], ...] = (
    ("launch", "swarmnav.launch.options", "swarmnav.launch.launcher", "run the mission as a ROS 2 system"),
    ("worker", "swarmnav.launch.worker_cli", "swarmnav.launch.worker_cli",
     "host sensor nodes A..B here for a launch --workers remote"),
    ("inspect", "swarmnav.inspector", "swarmnav.inspector", "list the live ROS graph; echo a topic decoded"),
    ("figures", "swarmnav.figures.cli", "swarmnav.figures.cli", "regenerate the paper's figures"),
    ("sweep", "swarmnav.tools.sweep", "swarmnav.tools.sweep", "Monte Carlo over a parameter grid"),
    ("bench", "swarmnav.bench.suite", "swarmnav.bench.suite", "benchmarks against their floors"),
    ("replay", "swarmnav.replay", "swarmnav.replay", "results and the mission figure from a bag alone"),
)


def _chosen(argv: Sequence[str], names: set[str]) -> str | None:
    """The subcommand ``argv`` names: its first word that is not an option (``--version`` and ``--help`` take
    no value), if it is one of ``names``."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in names else None
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; only the subcommand that ``argv`` names (every one when ``argv`` is None) gets its
    arguments, so that the modules of the others are not imported."""
    # The module docstring is markup for the API docs; --help gets plain text with its line breaks kept.
    parser = OneLineParser(prog=PROG, description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"{PROG} {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("run", help="run the mission in one process")
    add_scenario_arguments(p)
    add_mission_output_arguments(p)
    p.add_argument("--epoch-rate", type=float, metavar="HZ", default=None,
                   help="with --foxglove: epochs per second, so that a person can watch (default 10)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("keygen", help="make a swarm key file, or a node's topic keys, for message authentication")
    p.add_argument("--out", default="swarm.key", metavar="FILE", help="key file to write (mode 0600)")
    p.add_argument("--for", dest="role", default=None, metavar="NODE",
                   help="only the topic keys of NODE: sensor:7, sensor:0-49 (a worker's sensors) or navigator; "
                        "needs --master")
    p.add_argument("--master", default=None, metavar="FILE", help="with --for: the swarm key file they derive from")
    p.add_argument("--force", action="store_true", help="replace an existing key file")
    p.set_defaults(func=cmd_keygen)

    chosen = None if argv is None else _chosen(argv, {name for name, *_ in SUBCOMMANDS})
    for name, args_module, run_module, help_text in SUBCOMMANDS:
        p = sub.add_parser(name, help=help_text)
        if argv is not None and name != chosen:
            continue  # listed in --help; its arguments only when it is the subcommand given
        try:
            add, run = _delegate(args_module, run_module, f"add_{name}_arguments", f"run_{name}")
            add(p)
        except (ImportError, AttributeError) as exc:
            # A subcommand whose module failed to import still shows in --help and says why when run.
            reason = f"{name}: unavailable ({exc})"

            def run(args, reason=reason):  # noqa: ARG001
                raise CliError(reason)
        if name in ("launch", "sweep", "figures") and not any(a.dest == "scenario" for a in p._actions):
            add_scenario_arguments(p)
        p.set_defaults(func=run)
    return parser


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line (what is wrong, and where the help is), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # inside the try: a reader gone away is met here, not at interpreter exit
        return status
    except BrokenPipeError:
        # `swarmnav inspect --echo T --count 0 | head`: the reader took what it wanted. Point stdout at
        # /dev/null so the interpreter's own last flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (InputError, CliError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        target = exc.filename or ""
        print(f"{PROG}: error: {target}{': ' if target else ''}{exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
