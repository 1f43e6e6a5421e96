"""A Dask scheduler and workers started by hand for the sweep tests, as a user starts them on a cluster."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

ROOT = Path(__file__).resolve().parents[3]  # the repository: the workers import this tree


def scheduler_argv(host: str, port: int) -> list[str]:
    return [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", host, "--port", str(port),
            "--no-dashboard"]


def worker_argv(scheduler: str, host: str) -> list[str]:
    # No nanny: a killed worker stays dead, so the sweep has to finish on the others.
    return [sys.executable, "-m", "distributed.cli.dask_worker", scheduler, "--host", host, "--nthreads", "1",
            "--no-nanny", "--no-dashboard", "--death-timeout", "60"]


def env(extra_path: Sequence[str] = ()) -> dict[str, str]:
    """This tree first on the path (then ``extra_path`` before it), as every subprocess of the suite."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join([*extra_path, str(ROOT)]))


def wait_for_line(log: Path, text: str, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until ``text`` is in the log file ``log`` of ``proc`` (which must not exit meanwhile)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text():
            return
        if proc.poll() is not None:
            raise AssertionError(f"{proc.args[2]} exited {proc.returncode}: {log.read_text()[-2000:]}")
        time.sleep(0.1)
    raise AssertionError(f"no {text!r} in {log} after {timeout} s: {log.read_text()[-2000:]}")


def start_logged(start: Callable[..., subprocess.Popen], argv: list[str], log: Path, **kw) -> subprocess.Popen:
    """``start(argv, stdout=..., stderr=...)`` with both streams in ``log``."""
    fh = open(log, "w")
    try:
        return start(argv, stdout=fh, stderr=subprocess.STDOUT, **kw)
    finally:
        fh.close()


def local_start(argv: list[str], **kw) -> subprocess.Popen:
    return subprocess.Popen(argv, cwd=kw.pop("cwd", ROOT), env=kw.pop("env", env()), start_new_session=True, **kw)


def stop(procs: Sequence[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


def descendants(pid: int) -> list[int]:
    """Live (not zombie) descendants of ``pid``, from /proc."""
    kids: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                kids.setdefault(int(fields[1]), []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        for k in kids.get(todo.pop(), []):
            out.append(k)
            todo.append(k)
    return out
