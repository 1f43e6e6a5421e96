"""``swarmnav sweep --executor dask``: the missions of a sweep as Dask tasks (``distributed``).

:class:`DaskRunner` starts a ``distributed.LocalCluster`` of ``jobs`` single-threaded worker processes, or
connects to the running scheduler ``scheduler`` (``tcp://host:8786``) and its workers on other machines.
Before any task it checks that the scheduler answers and that every worker runs this version of swarmnav
(a worker without it, or with another, is a one-line error, exit 2). A task runs a few missions in turn
(:func:`chunk_size`: a task's scheduling costs milliseconds, paid once for the chunk); each row reaches the
sweep's writer as its mission finishes, as an event of the sweep's topic (``Worker.log_event``), and again
in the task's result, so a lost event costs nothing. The LocalCluster's workers run without Dask's
statistical profiler, which samples the mission's stack on the worker's event loop 100 times a second.

A worker that dies mid-mission costs a retry, not a row: the scheduler gives its task to another worker
(up to ``distributed.scheduler.allowed-failures`` times), and the writer drops a row it has already
written (a retried chunk's first missions, or a row seen as an event and in a result). A stop (Ctrl-C, SIGTERM, a ``should_stop``) sets a Dask ``Event`` that every running mission polls
(so missions under way end within an epoch and write nothing), cancels the outstanding tasks, and waits
until the scheduler holds none of them.
"""

from __future__ import annotations

import queue
import secrets
import signal
import time
from typing import Any, Callable, Sequence

from swarmnav.cli_common import CliError

__all__ = ["DaskRunner", "MISSING", "chunk_size", "dask_setup"]

#: The one line when ``distributed`` is not installed.
MISSING = ("--executor dask: needs the 'distributed' package (pip install 'swarmnav[cluster]')")
#: How often a running mission asks the scheduler whether the sweep was stopped.
_POLL_S = 0.5
#: The most missions one task runs, and the fewest tasks per worker a sweep is cut into (the last chunks
#: finish close together, and a dead worker costs at most one chunk's missions).
_MAX_CHUNK, _TASKS_PER_WORKER = 8, 16
#: The LocalCluster's worker configuration: no statistical profiler (``distributed.worker.profile``), whose
#: 10 ms samples of a mission's stack take the worker's event loop and the GIL from the mission.
_LOCAL_CONFIG = {"distributed.worker.profile.enabled": False}


def chunk_size(missions: int, workers: int) -> int:
    """Missions per task for a sweep of ``missions`` on ``workers`` workers: at most 8, and at least 16 tasks a
    worker (so a small sweep is one mission a task)."""
    return max(1, min(_MAX_CHUNK, missions // (_TASKS_PER_WORKER * max(1, workers))))


def dask_setup(worker: Any) -> None:  # noqa: ARG001 - the preload hook's signature
    """Preload hook of the LocalCluster's workers: the terminal's SIGINT is the sweep's to handle."""
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _distributed():
    try:
        import distributed
    except ImportError:
        raise CliError(MISSING) from None
    return distributed


def _worker_version() -> str:
    """On a worker: the swarmnav version it would run (pickled by value, so it needs no swarmnav to load)."""
    import importlib
    import importlib.metadata

    try:
        importlib.import_module("swarmnav.tools.sweep")
    except Exception as exc:  # noqa: BLE001 - any failure to import is the answer
        return f"cannot import world_sim ({type(exc).__name__}: {exc})"
    try:
        return importlib.metadata.version("swarmnav")
    except importlib.metadata.PackageNotFoundError:
        return "swarmnav is not installed"


def _missions(tasks: Sequence[Any], fn: Callable[..., Any], event: str, topic: str | None) -> list[Any]:
    """On a worker: the missions ``tasks`` in turn, each row sent as an event of ``topic`` (if given) as it
    finishes and all of them returned; ended early (the rows so far) once the sweep's stop ``event`` is set."""
    from distributed import Event, get_worker

    stop = Event(event)
    last = [time.monotonic(), False]

    def should_stop() -> bool:
        now = time.monotonic()
        if not last[1] and now - last[0] >= _POLL_S:
            last[0], last[1] = now, stop.is_set()
        return bool(last[1])

    rows = []
    for task in tasks:
        row = fn(task, should_stop)
        if row is None or should_stop():
            break
        rows.append(row)
        if topic is not None:
            get_worker().log_event(topic, _plain(row))
    return rows


def _plain(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` with every cell an event can carry (msgpack): a cell of another type as the CSV writes it."""
    return {k: v if v is None or type(v) in (str, int, float, bool) else str(v) for k, v in row.items()}


class DaskRunner:
    """A Dask cluster for one sweep: opened (started or connected, and checked) by ``with``, closed after.

    Parameters
    ----------
    jobs : int
        Workers of the LocalCluster (one thread each); unused with ``scheduler``.
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); default a LocalCluster on this machine.
    timeout : float
        Seconds to wait for the scheduler to answer and for a first worker.
    """

    def __init__(self, *, jobs: int, scheduler: str | None = None, timeout: float = 10.0) -> None:
        self.jobs, self.scheduler, self.timeout = jobs, scheduler, timeout
        self.cluster: Any = None
        self.client: Any = None
        self.tag = f"swarmnav-sweep-{secrets.token_hex(4)}"

    def __enter__(self) -> DaskRunner:
        distributed = _distributed()
        import logging

        try:
            if self.scheduler is None:
                # A terminal's Ctrl-C reaches the whole process group, and the sweep decides: the workers
                # ignore it (dask_setup below, run in each worker process as it starts).
                import dask

                with dask.config.set(_LOCAL_CONFIG):  # each worker's nanny passes it on as the worker starts
                    self.cluster = distributed.LocalCluster(n_workers=self.jobs, threads_per_worker=1,
                                                            processes=True, dashboard_address=None,
                                                            silence_logs=logging.ERROR, preload=[__name__])
                self.client = distributed.Client(self.cluster, set_as_default=False)
            else:
                self._connect(distributed)
            self._check_workers()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _connect(self, distributed: Any) -> None:
        where = f"--scheduler {self.scheduler}"
        try:
            self.client = distributed.Client(self.scheduler, timeout=f"{self.timeout}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise CliError(f"{where}: no scheduler answers ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
        except ValueError as exc:
            raise CliError(f"{where}: {exc}") from None
        try:
            self.client.wait_for_workers(1, timeout=self.timeout)
        except (TimeoutError, OSError):
            raise CliError(f"{where}: no worker joined the scheduler within {self.timeout:g} s") from None

    def _check_workers(self) -> None:
        from importlib.metadata import PackageNotFoundError, version

        try:
            mine = version("swarmnav")
        except PackageNotFoundError:
            mine = "not installed"
        found = self.client.run(_by_value(_worker_version))
        wrong = {w: v for w, v in found.items() if v != mine}
        if wrong:
            w, v = sorted(wrong.items())[0]
            raise CliError(f"--scheduler {self.scheduler or 'LocalCluster'}: worker {w} cannot run this sweep: "
                           f"{v if not v[:1].isdigit() else f'swarmnav {v}, this is {mine}'}"
                           f"{f' (and {len(wrong) - 1} more)' if len(wrong) > 1 else ''}")

    def run(self, todo: Sequence[Any], fn: Callable[..., Any], write: Callable[[Any], None],
            stopped: Callable[[], bool], chunk: int | None = None) -> None:
        """Each task of ``todo`` as ``fn(task, should_stop)`` on the cluster, each result to ``write`` as it
        finishes; ``chunk`` missions a Dask task (default :func:`chunk_size`)."""
        from distributed import Event, as_completed

        if chunk is None:
            chunk = chunk_size(len(todo), len(self.client.scheduler_info(n_workers=-1)["workers"]))
        event = Event(self.tag, client=self.client)
        chunks = [list(todo[i:i + chunk]) for i in range(0, len(todo), chunk)]
        keys = [f"{self.tag}-{i}" for i in range(len(chunks))]
        topic = f"{self.tag}-rows" if chunk > 1 else None
        rows: queue.SimpleQueue = queue.SimpleQueue()
        if topic is not None:
            # Called on the client's event loop: the rows wait for this thread, the one writer.
            self.client.subscribe_topic(topic, lambda ev: rows.put(ev[1]))
        futures = self.client.map(_missions, chunks, fn=fn, event=self.tag, topic=topic, key=keys, pure=False)
        finished = False
        try:
            ac = as_completed(futures, loop=self.client.loop)
            while not ac.is_empty() and not stopped():
                streamed = 0
                while not rows.empty() and not stopped():
                    write(rows.get())
                    streamed += 1
                batch = ac.next_batch(block=False)
                if not batch and not streamed:
                    time.sleep(0.02)
                    continue
                for f in batch:
                    for row in f.result():
                        if stopped():
                            break
                        write(row)
            finished = not stopped()
        finally:
            if topic is not None:
                self.client.unsubscribe_topic(topic)
            if not finished:
                event.set()
                self.client.cancel(futures, force=True)
                self._wait_released(set(keys))
            for f in futures:
                f.release()

    def _wait_released(self, keys: set[str], timeout: float = 30.0) -> None:
        """Until the scheduler runs none of ``keys`` (the running missions saw the stop and returned)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            busy = {k for tasks in self.client.processing().values() for k in tasks}
            if not busy & keys:
                return
            time.sleep(0.1)

    def __exit__(self, *exc: object) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None


def _by_value(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` as a function that cloudpickle sends by value: a worker without swarmnav can still run it."""
    import types

    return types.FunctionType(fn.__code__, {"__builtins__": __builtins__}, fn.__name__, fn.__defaults__)
