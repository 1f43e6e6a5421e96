"""``swarmnav sweep --executor dask``: the rows of the local pool, stops that leave nothing running, a worker
killed mid-mission, and the one-line errors of a cluster that cannot run the sweep."""

import csv
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from tests.swarmnav.tools import dask_hosts
from tests.swarmnav.tools.dask_hosts import ROOT
from world_sim.sim.scenario import Scenario
from swarmnav.tools.sweep import sweep_grid

distributed = pytest.importorskip("distributed", reason="the cluster extra (swarmnav[cluster]) is not installed")

SMALL = Scenario(n_sensors=30, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=60,
                 robot_range=100.0)
#: Missions of about 2 s each here: 20 sensors that hear the far corner's target late or never.
SLOW = ["--set", "n_sensors=20", "--set", "target=[499,499]", "--set", "max_epochs=2500"]


def _strip(rows):
    """Rows without their timings, in a canonical order."""
    out = [{k: v for k, v in r.items() if k not in ("wall_s", "decision_s")} for r in rows]
    return sorted(out, key=lambda r: tuple(r.values()))


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def _sweep_cmd(out, *extra):
    return [sys.executable, "-m", "swarmnav.cli", "sweep", "--no-progress", "--out", str(out), *extra]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_local_cluster_gives_the_rows_of_the_local_pool(tmp_path):
    params = {"theta": ["0.2", "0.8"]}
    local = sweep_grid(SMALL, params, seeds=range(3), out=tmp_path / "local.csv", jobs=2, progress=False)
    dask = sweep_grid(SMALL, params, seeds=range(3), out=tmp_path / "dask.csv", jobs=2, progress=False,
                      executor="dask")
    assert len(dask) == 6 and _strip(dask) == _strip(local)
    # Resumed with nothing left to do: no cluster, no new row.
    again = sweep_grid(SMALL, params, seeds=range(3), out=tmp_path / "dask.csv", jobs=2, progress=False,
                       executor="dask")
    assert again == dask


@pytest.mark.parametrize("sig, group", [(signal.SIGINT, True), (signal.SIGTERM, False)],
                         ids=["ctrl-c-to-the-group", "sigterm"])
def test_a_signal_ends_a_dask_sweep_leaving_no_process_and_its_rows(tmp_path, sig, group):
    out = tmp_path / "s.csv"
    # Three quick missions, then three that would run for hours (the target is never heard).
    cmd = _sweep_cmd(out, "--executor", "dask", "--jobs", "2", "--set", "n_sensors=20", "--set", "target=[499,499]",
                     "--param", "max_epochs=5,100000000", "--seeds", "3")
    proc = subprocess.Popen(cmd, cwd=ROOT, env=dask_hosts.env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (not out.exists() or len(out.read_text().splitlines()) < 4):
            time.sleep(0.1)
        assert len(out.read_text().splitlines()) == 4, "the quick missions did not finish"
        time.sleep(1.0)  # the long missions under way on both workers
        cluster = dask_hosts.descendants(proc.pid)
        assert len(cluster) >= 2  # the LocalCluster's worker processes
        if group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.endswith(f"sweep: interrupted; 3 of 6 missions in {out} (run the same "
                                                   "command again to resume)\n"), err
    deadline = time.monotonic() + 15  # the cluster's processes end as it closes; under load that takes a moment
    while time.monotonic() < deadline and any(_alive(p) for p in cluster):
        time.sleep(0.1)
    assert not any(_alive(p) for p in cluster)
    assert sorted((r["max_epochs"], r["seed"], r["epochs"]) for r in _rows(out)) == [("5", str(s), "5")
                                                                                    for s in range(3)]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_without_distributed_the_dask_executor_is_one_line(tmp_path):
    shadow = tmp_path / "shadow" / "distributed"
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text("raise ImportError(\"No module named 'distributed'\")\n")
    out = tmp_path / "s.csv"
    proc = subprocess.run(_sweep_cmd(out, "--executor", "dask", "--seeds", "1"), cwd=ROOT, capture_output=True,
                          text=True, env=dask_hosts.env([str(shadow.parent)]), timeout=120)
    assert (proc.returncode, proc.stderr) == (2, "swarmnav: error: --executor dask: needs the 'distributed' package "
                                                 "(pip install 'swarmnav[cluster]')\n")
    assert not out.exists()


def test_an_unreachable_scheduler_is_one_line_before_any_row(tmp_path):
    out = tmp_path / "s.csv"
    address = f"tcp://127.0.0.1:{_free_port()}"
    proc = subprocess.run(_sweep_cmd(out, "--executor", "dask", "--scheduler", address, "--seeds", "1"), cwd=ROOT,
                          capture_output=True, text=True, env=dask_hosts.env(), timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(f"swarmnav: error: --scheduler {address}: no scheduler answers (")
    assert proc.stderr.count("\n") == 1 and not out.exists()


def test_scheduler_without_executor_dask_is_one_line(tmp_path):
    proc = subprocess.run(_sweep_cmd(tmp_path / "s.csv", "--scheduler", "tcp://127.0.0.1:1", "--seeds", "1"),
                          cwd=ROOT, capture_output=True, text=True, env=dask_hosts.env(), timeout=120)
    assert (proc.returncode, proc.stderr) == (2, "swarmnav: error: --scheduler: give it with --executor dask\n")


@pytest.fixture
def loopback_cluster(tmp_path):
    """A scheduler on loopback and a ``start_worker(extra_path=())`` that joins a worker to it."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = []
    log = tmp_path / "scheduler.log"
    procs.append(dask_hosts.start_logged(dask_hosts.local_start, dask_hosts.scheduler_argv("127.0.0.1", port), log))
    dask_hosts.wait_for_line(log, "Scheduler at:", procs[0])

    def start_worker(extra_path=()):
        wlog = tmp_path / f"worker{len(procs)}.log"
        # Not started in the tree (its metadata would come first on the path), so that extra_path can shadow.
        p = dask_hosts.start_logged(dask_hosts.local_start, dask_hosts.worker_argv(address, "127.0.0.1"), wlog,
                                    env=dask_hosts.env(extra_path), cwd=tmp_path)
        procs.append(p)
        dask_hosts.wait_for_line(wlog, "Registered to:", p)
        return p

    try:
        yield address, start_worker
    finally:
        dask_hosts.stop(procs)


@pytest.mark.parametrize("fake", ["version", "missing"])
def test_workers_that_cannot_run_this_swarmnav_are_one_line_before_any_row(tmp_path, loopback_cluster, fake):
    address, start_worker = loopback_cluster
    shadow = tmp_path / "shadow"
    if fake == "version":
        (shadow / "swarmnav-9.9.dist-info").mkdir(parents=True)
        (shadow / "swarmnav-9.9.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: swarmnav\n"
                                                                    "Version: 9.9\n")
    else:
        (shadow / "world_sim").mkdir(parents=True)
        (shadow / "world_sim" / "__init__.py").write_text("raise ImportError('not this project')\n")
    start_worker([str(shadow)])
    out = tmp_path / "s.csv"
    proc = subprocess.run(_sweep_cmd(out, "--executor", "dask", "--scheduler", address, "--seeds", "1"), cwd=ROOT,
                          capture_output=True, text=True, env=dask_hosts.env(), timeout=120)
    from importlib.metadata import version

    what = (f"swarmnav 9.9, this is {version('swarmnav')}" if fake == "version" else
            "cannot import world_sim (ImportError: not this project)")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(f"swarmnav: error: --scheduler {address}: worker tcp://127.0.0.1:")
    assert proc.stderr.endswith(f" cannot run this sweep: {what}\n") and proc.stderr.count("\n") == 1
    assert not out.exists()


def test_a_worker_killed_mid_mission_costs_a_retry_not_a_row(tmp_path, loopback_cluster):
    address, start_worker = loopback_cluster
    doomed, _ = start_worker(), start_worker()
    out = tmp_path / "dask.csv"
    sweep = subprocess.Popen(_sweep_cmd(out, "--executor", "dask", "--scheduler", address, "--seeds", "6", *SLOW),
                             cwd=ROOT, env=dask_hosts.env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    client = distributed.Client(address, timeout="10s")
    try:
        deadline = time.monotonic() + 60
        busy = {}
        while time.monotonic() < deadline and len(busy) < 2:
            busy = {w: k for w, k in client.processing().items() if k}
            time.sleep(0.05)
        assert len(busy) == 2  # a mission under way on each worker: the kill costs a retry
        doomed.kill()
        _, err = sweep.communicate(timeout=300)
    finally:
        client.close()
        if sweep.poll() is None:
            sweep.kill()
    assert sweep.returncode == 0, err
    rows = _rows(out)
    assert sorted(r["seed"] for r in rows) == [str(s) for s in range(6)]  # every mission once, none twice
    local = sweep_grid(Scenario(n_sensors=20, target=(499.0, 499.0), max_epochs=2500), {}, seeds=range(6),
                       out=tmp_path / "local.csv", jobs=2, progress=False)
    assert _strip(rows) == _strip(local)


def test_a_stopped_sweep_leaves_no_task_on_a_running_cluster(tmp_path, loopback_cluster):
    address, start_worker = loopback_cluster
    start_worker(), start_worker()
    out = tmp_path / "s.csv"
    sweep = subprocess.Popen(_sweep_cmd(out, "--executor", "dask", "--scheduler", address, "--seeds", "4",
                                        "--set", "n_sensors=20", "--set", "target=[499,499]",
                                        "--set", "max_epochs=100000000"),
                             cwd=ROOT, env=dask_hosts.env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    client = distributed.Client(address, timeout="10s")
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and sum(map(len, client.processing().values())) < 2:
            time.sleep(0.1)
        assert sum(map(len, client.processing().values())) >= 2  # a mission under way on each worker
        sweep.send_signal(signal.SIGINT)
        _, err = sweep.communicate(timeout=60)
        assert sweep.returncode == 130, err
        # Nothing left on the cluster: no task processing or held, and the workers are free (not killed).
        assert client.processing() and all(not tasks for tasks in client.processing().values())
        assert not [k for keys in client.has_what().values() for k in keys if str(k).startswith("swarmnav-sweep-")]
        assert len(client.scheduler_info()["workers"]) == 2
        assert client.submit(sum, [1, 2]).result(timeout=10) == 3
    finally:
        client.close()
        if sweep.poll() is None:
            sweep.kill()


def test_a_chunked_sweep_writes_each_row_as_its_mission_ends_and_survives_a_killed_worker(tmp_path, loopback_cluster):
    import threading

    address, start_worker = loopback_cluster
    doomed, _ = start_worker(), start_worker()
    scenario = Scenario(n_sensors=20, target=(499.0, 499.0), max_epochs=2500)
    out = tmp_path / "dask.csv"
    done = {}
    # Two tasks of three missions of about 2 s each, one on each worker.
    sweep = threading.Thread(target=lambda: done.setdefault("rows", sweep_grid(
        scenario, {}, seeds=range(6), out=out, jobs=2, progress=False, executor="dask", scheduler=address,
        dask_chunk=3)))
    sweep.start()
    client = distributed.Client(address, timeout="10s")
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (not out.exists() or len(out.read_text().splitlines()) < 2):
            time.sleep(0.05)
        busy = {w: k for w, k in client.processing().items() if k}
        # A row is in the CSV while both of its tasks still run: it was written as its mission ended.
        assert len(out.read_text().splitlines()) >= 2 and len(busy) == 2
        doomed.kill()
        sweep.join(timeout=300)
    finally:
        client.close()
    assert not sweep.is_alive() and len(done["rows"]) == 6
    rows = _rows(out)
    assert sorted(r["seed"] for r in rows) == [str(s) for s in range(6)]  # every mission once, none twice
    local = sweep_grid(scenario, {}, seeds=range(6), out=tmp_path / "local.csv", jobs=2, progress=False)
    assert _strip(rows) == _strip(local)


def test_chunk_size_is_one_for_small_sweeps_and_at_most_eight():
    from swarmnav.tools.sweep_dask import chunk_size

    assert [chunk_size(n, 2) for n in (1, 6, 31, 32, 64, 100, 1000, 10**6)] == [1, 1, 1, 1, 2, 3, 8, 8]
    assert chunk_size(1000, 0) == 8 and chunk_size(1000, 100) == 1
