"""``swarmnav sweep``: Monte Carlo over a grid of scenario parameters.

Every scenario key can be a parameter (``--param theta=0.02,0.2,0.8``); the grid is their product and each
grid point runs ``--seeds`` seeds, in parallel over processes. Rows are appended to the CSV as missions
finish, one whole line per write, so a killed sweep run again keeps the rows already written (a torn last
line is dropped) and runs only the rest. ``disc_coverage`` is a parameter of the sweep, not of a scenario: each mission gets its own random obstacle
layout covering that fraction of the area (:mod:`swarmnav.tools.discs`, seeded by the mission's seed).
The summary per grid point — success rate with a 95 % Wilson
interval, median path ratio with a 95 % order-statistic interval, epochs to first awareness and to the goal, the
median time of a navigating decision — is printed and written beside the
CSV as ``<out>.summary.csv`` and ``<out>.summary.md``.

The missions run in a local process pool, or as Dask tasks (``--executor dask``,
:mod:`swarmnav.tools.sweep_dask`); in process (``swarmnav run``'s), or each as a ``swarmnav launch``
(``--transport ros``, :mod:`swarmnav.tools.sweep_ros`). The summary is :mod:`swarmnav.tools.sweep_summary`'s.

Ctrl-C or SIGTERM end a sweep cleanly: the missions under way are abandoned (their pool workers, which
ignore the terminal's SIGINT, are terminated), the rows already written stay, and ``swarmnav sweep`` says
how far it got and exits with status 130; the same command resumes it.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import functools
import io
import itertools
import multiprocessing
import os
import signal
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence, TextIO

import numpy as np

from swarmnav.cli_common import CliError, StopFlag, add_scenario_arguments, check_output_path, scenario_from_args
from world_sim.mission.results import atomic_write_text
from world_sim.sim.scenario import Scenario, ScenarioError, from_mapping, parse_overrides
# The summary lives in its own module; its functions stay importable from here (they were public here first).
from swarmnav.tools.sweep_rows import (MOTION_FIELDS, ROW_FIELDS, SWEEP_ONLY, mission_row, mission_scenario,
                                      motion_sweep)
from swarmnav.tools.sweep_summary import median_interval, summarise, summary_table, wilson_interval

__all__ = ["ROW_FIELDS", "parse_params", "grid_points", "sweep_grid", "summarise", "summary_table", "wilson_interval",
           "median_interval", "DecisionClock",
           "add_sweep_arguments", "run_sweep"]


def parse_params(items: Sequence[str]) -> dict[str, list[str]]:
    """``key=v1,v2,...`` strings to an ordered mapping of key to its values (still strings).

    A value containing brackets (e.g. obstacles) is split on ``;`` instead of ``,``. Keys joined by ``+``
    (``actuation_noise+odometry_noise=0,0.1``) are one axis of the grid: each value is given to all of them.
    """
    params: dict[str, list[str]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key or not values.strip():
            raise ScenarioError(f"--param {item!r}: expected key=value1,value2,...")
        for one in key.split("+"):
            if one.strip() not in SWEEP_ONLY:
                # An unknown key: the scenario's own one-line error.
                parse_overrides([f"{one.strip()}=0"], option="--param")
        if key in params:
            raise ScenarioError(f"--param {key}: given twice")
        sep_char = ";" if "[" in values else ","
        params[key] = [v.strip() for v in values.split(sep_char) if v.strip()]
    return params


def grid_points(base: Scenario, params: Mapping[str, Sequence[str]]) -> list[tuple[dict[str, str], Scenario]]:
    """Every grid point as (its parameter strings, the validated scenario without seed applied)."""
    keys = list(params)
    points = []
    for combo in itertools.product(*(params[k] for k in keys)):
        values = dict(zip(keys, combo))
        given = {one.strip(): v for k, v in values.items() for one in k.split("+")}
        try:
            for k in given:
                if k in SWEEP_ONLY:
                    SWEEP_ONLY[k][0](given[k])
            scenario = from_mapping({**base.to_dict(), **{k: v for k, v in given.items() if k not in SWEEP_ONLY}})
        except ScenarioError as exc:
            raise ScenarioError(f"--param {exc}") from None
        points.append((values, scenario))
    return points


def _worker_signals() -> None:
    """Pool worker initializer: the terminal's Ctrl-C reaches the whole process group, and the parent decides;
    SIGTERM ends the worker (a forked worker would otherwise inherit the parent's flag-setting handler)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _one(args: tuple[dict[str, str], dict[str, Any], int],
         should_stop: Callable[[], bool] | None = None) -> dict[str, Any] | None:
    """Run one mission (in a worker process) and return its CSV row; None if ``should_stop`` ended it."""
    values, scenario_dict, seed = args
    # Imported in the worker, for start-up speed of the cli (the runner pulls in scipy and OMPL).
    from world_sim.mission.runner import run_mission

    scenario = mission_scenario(values, scenario_dict, seed)
    clock = DecisionClock()
    r = run_mission(scenario, should_stop=should_stop, observers=[clock])
    if should_stop is not None and should_stop():
        return None  # cut short: not a row, or a resumed sweep would take it for done
    return mission_row(values, seed, r, clock.median(), scenario)


class DecisionClock:
    """A mission observer timing each navigating decision: from ``AskNavigator`` to its ``Decided``.

    What it measures is the navigator's whole decision (the fit, the waypoint, the plan) plus the core's
    bookkeeping of it; waiting decisions (no positive belief heard, no fit) are not counted.
    """

    def __init__(self) -> None:
        self.seconds: list[float] = []
        self._asked: float | None = None

    def see(self, action: Any) -> None:
        from world_sim.mission.core import AskNavigator, Decided

        if isinstance(action, AskNavigator):
            self._asked = time.perf_counter()
        elif isinstance(action, Decided) and self._asked is not None:
            if action.waypoint is not None:
                self.seconds.append(time.perf_counter() - self._asked)
            self._asked = None

    def close(self, results: Any) -> None:
        pass

    def median(self) -> float | None:
        """Median seconds per navigating decision; None if there was none."""
        return float(np.median(self.seconds)) if self.seconds else None


def _read_done(path: Path, header: list[str]) -> list[dict[str, str]]:
    """Rows already in ``path``; a torn last line is dropped and the file rewritten without it."""
    if not path.exists() or path.stat().st_size == 0:
        return []
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    if not lines:
        return []
    found = next(csv.reader([lines[0]]))
    if found != header:
        raise ScenarioError(f"--out {path}: holds a sweep over other columns ({', '.join(found)}); "
                            f"choose another file")
    rows = []
    good = [lines[0]]
    for line in lines[1:]:
        if not line.endswith("\n"):
            break  # torn by a kill mid-write
        cells = next(csv.reader([line]))
        if len(cells) != len(header):
            break
        rows.append(dict(zip(header, cells)))
        good.append(line)
    if len(good) != len(lines):
        atomic_write_text(path, "".join(good))
    return rows


def _csv_line(row: Mapping[str, Any], header: Sequence[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([row.get(k, "") for k in header])
    return buf.getvalue()


class _Progress:
    """A progress bar (tqdm) on a terminal; else a plain line every 5 % of the missions."""

    def __init__(self, done: int, total: int, stream: TextIO = sys.stderr) -> None:
        self.done, self.total, self.stream = done, total, stream
        self.started = time.perf_counter()
        self.bar = None
        if stream.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="mission", file=stream, dynamic_ncols=True)

    def step(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.done == self.total or self.done % max(1, self.total // 20) == 0:
            elapsed = time.perf_counter() - self.started
            self.stream.write(f"{self.done}/{self.total} missions  {elapsed:.0f} s\n")
            self.stream.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def sweep_grid(base: Scenario, params: Mapping[str, Sequence[str]], *, seeds: Iterable[int], out: str | Path,
               jobs: int = 1, progress: bool = True, should_stop: Callable[[], bool] | None = None,
               executor: str = "local", scheduler: str | None = None,
               launch_flags: Sequence[str] | None = None, dask_chunk: int | None = None) -> list[dict[str, str]]:
    """Run (or resume) a sweep and return every row of the CSV.

    ``should_stop`` (polled; e.g. a :class:`~swarmnav.cli_common.StopFlag`) ends it early: missions under
    way are abandoned (pool workers terminated, Dask tasks cancelled) and only finished rows are in the CSV.

    Parameters
    ----------
    executor : {"local", "dask"}
        A local process pool of ``jobs`` processes, or Dask (:mod:`swarmnav.tools.sweep_dask`): a
        ``LocalCluster`` of ``jobs`` workers, or the running scheduler at ``scheduler``.
    launch_flags : sequence of str, optional
        Run each mission as ``swarmnav launch`` with these flags (:mod:`swarmnav.tools.sweep_ros`); the
        rows then carry the transport's columns. Default: in-process missions (``swarmnav run``).
    dask_chunk : int, optional
        With ``executor="dask"``: missions per Dask task (each row is still written as its mission ends).
        Default :func:`~swarmnav.tools.sweep_dask.chunk_size` of the sweep for in-process missions, 1 for
        launches (seconds each, where a task's milliseconds do not count).
    """
    if executor not in ("local", "dask"):
        raise ValueError(f"executor: must be 'local' or 'dask', got {executor!r}")
    points = grid_points(base, params)
    seeds = list(seeds)
    out = Path(out)
    header = list(params) + list(ROW_FIELDS) + (list(MOTION_FIELDS) if motion_sweep(params) else [])
    fn: Callable[..., dict[str, Any] | None] = _one
    if launch_flags is not None:
        from swarmnav.tools.sweep_ros import TRANSPORT_FIELDS, launch_row

        header += list(TRANSPORT_FIELDS)
        fn = functools.partial(launch_row, launch_flags=tuple(launch_flags))
    done_rows = _read_done(out, header)
    done = {tuple(r[k] for k in list(params) + ["seed"]) for r in done_rows}
    todo = [(values, scenario.to_dict(), seed) for values, scenario in points for seed in seeds
            if tuple(values[k] for k in params) + (str(seed),) not in done]
    total = len(points) * len(seeds)
    stopped = should_stop if should_stop is not None else (lambda: False)
    with contextlib.ExitStack() as stack:
        if executor == "dask" and todo:
            from swarmnav.tools.sweep_dask import DaskRunner

            # Connected and checked before the CSV is touched: a bad scheduler writes nothing.
            runner = stack.enter_context(DaskRunner(jobs=jobs, scheduler=scheduler))
        if not out.exists() or out.stat().st_size == 0:
            atomic_write_text(out, _csv_line(dict(zip(header, header)), header))
        bar = _Progress(total - len(todo), total) if progress else None
        if bar is not None:
            stack.callback(bar.close)
        fh = stack.enter_context(open(out, "a"))

        def write(row: dict | None) -> None:
            if row is None:
                return  # a mission a signal cut short
            key = tuple(str(row[k]) for k in list(params) + ["seed"])
            if key in done:
                return  # a retried task finished twice: the row is there already
            _check_still_open(out, fh)
            done.add(key)
            fh.write(_csv_line(row, header))  # one write per whole line
            fh.flush()
            if bar is not None:
                bar.step()

        if executor == "dask" and todo:
            runner.run(todo, fn, write, stopped, chunk=1 if launch_flags is not None and dask_chunk is None
                       else dask_chunk)
        elif jobs <= 1:
            for task in todo:
                row = fn(task, should_stop)
                if row is None or stopped():
                    break
                write(row)
        else:
            _run_pool(todo, jobs, write, stopped, fn)
    return _read_done(out, header)


def _check_still_open(out: Path, fh: TextIO) -> None:
    """Raise CliError when ``out`` is no longer the file ``fh`` appends to (replaced or removed meanwhile)."""
    # A row written to a file that is no longer at --out would be lost without a word.
    try:
        same = os.path.samestat(os.fstat(fh.fileno()), os.stat(out))
    except FileNotFoundError:
        same = False
    if not same:
        raise CliError(f"--out {out}: the file was replaced or removed while the sweep ran (its rows since then "
                       f"are not in it); run the same command again to resume")


def _run_pool(todo: list, jobs: int, write: Callable[[dict | None], None], stopped: Callable[[], bool],
              fn: Callable[..., dict[str, Any] | None] = _one) -> None:
    """The missions of ``todo`` over ``jobs`` processes, each row to ``write`` as it finishes, until ``stopped``."""
    others = set(multiprocessing.active_children())  # children that are not this pool's
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_signals)
    abandon = True  # on any way out but a normal end (an exception, KeyboardInterrupt, the stop flag)
    try:
        pending = set()
        queue = iter(todo)
        for task in itertools.islice(queue, jobs * 2):
            pending.add(pool.submit(fn, task))
        while pending and not stopped():
            # A timeout, so that a signal's flag is seen while every worker is busy.
            finished, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for f in finished:
                write(f.result())
            for task in itertools.islice(queue, len(finished)):
                pending.add(pool.submit(fn, task))
        abandon = stopped()
    finally:
        if abandon:
            pool.shutdown(wait=False, cancel_futures=True)
            # The executor has no public way to end running tasks; its workers are multiprocessing children
            # of this process, ended here so that none outlives the sweep.
            mine = [c for c in multiprocessing.active_children() if c not in others]
            for child in mine:
                child.terminate()
            for child in mine:
                child.join(timeout=5)
                if child.is_alive():
                    child.kill()
                    child.join(timeout=5)
        manager = getattr(pool, "_executor_manager_thread", None)
        pool.shutdown(wait=True)
        if abandon and manager is not None:
            # CPython's exit hook wakes every executor it still knows; one whose workers were ended here can
            # have closed its wake-up pipe already (an OSError traceback at exit): forget it once it is done.
            from concurrent.futures import process

            getattr(process, "_threads_wakeups", {}).pop(manager, None)


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario_arguments(p)
    p.add_argument("--param", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a scenario key and its values (repeatable; the grid is their product)")
    p.add_argument("--seeds", type=int, default=100, help="seeds per grid point (default 100)")
    p.add_argument("--seed-start", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    p.add_argument("--out", required=True, metavar="sweep.csv", help="CSV of one row per mission (resumable)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local: a process pool of --jobs processes (default); dask: Dask tasks, on a LocalCluster "
                        "of --jobs workers or on the running --scheduler (needs swarmnav[cluster])")
    p.add_argument("--scheduler", metavar="ADDR", default=None,
                   help="with --executor dask: a running Dask scheduler (tcp://host:8786) whose workers run "
                        "this version of swarmnav")
    p.add_argument("--transport", choices=("inprocess", "ros"), default="inprocess",
                   help="inprocess: each mission as `swarmnav run` (default); ros: as `swarmnav launch`, each on "
                        "a ROS domain of its own, with the transport's figures as columns")
    from swarmnav.tools.sweep_ros import add_ros_sweep_arguments

    add_ros_sweep_arguments(p)


def run_sweep(args: argparse.Namespace) -> int:
    """``swarmnav sweep``."""
    if args.seeds < 1:
        raise ScenarioError(f"--seeds: must be >= 1, got {args.seeds}")
    if args.jobs < 1:
        raise ScenarioError(f"--jobs: must be >= 1, got {args.jobs}")
    if args.scheduler is not None and args.executor != "dask":
        raise CliError("--scheduler: give it with --executor dask")
    if args.executor == "dask":
        from swarmnav.tools.sweep_dask import _distributed

        _distributed()  # not installed: one line now
    base = scenario_from_args(args)
    params = parse_params(args.param)
    out = Path(args.out)
    summary_md, summary_csv = (out.with_suffix(out.suffix + ext) for ext in (".summary.md", ".summary.csv"))
    for path in (out, summary_md, summary_csv):
        check_output_path(path, "--out")
    launch_flags = None
    if args.transport == "ros":
        from swarmnav.tools.sweep_ros import check_dds, launch_argv

        launch_flags = launch_argv(args)
        why = check_dds()
        if why is not None:
            raise CliError(f"--transport ros: DDS cannot start here: {why}")
    stop = StopFlag()
    stop.install()
    try:
        rows = sweep_grid(base, params, seeds=range(args.seed_start, args.seed_start + args.seeds), out=out,
                          jobs=args.jobs, progress=not args.no_progress, should_stop=stop,
                          executor=args.executor, scheduler=args.scheduler, launch_flags=launch_flags)
    finally:
        stop.restore()
    if stop():
        total = len(grid_points(base, params)) * args.seeds
        sys.stderr.write(f"{'' if not sys.stderr.isatty() else chr(10)}sweep: interrupted; {len(rows)} of {total} "
                         f"missions in {out} (run the same command again to resume)\n")
        return 130
    keys = list(params)
    summary = summarise(rows, keys)
    table = summary_table(summary, keys)
    atomic_write_text(summary_md, table)
    buf = io.StringIO()
    if summary:
        w = csv.DictWriter(buf, fieldnames=list(summary[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(summary)
    atomic_write_text(summary_csv, buf.getvalue())
    print(table, end="")
    return 0

