"""A sweep on a Dask cluster of other hosts: the scheduler and two workers each in a network namespace of its
own, the sweep run from a fourth; its rows are the local pool's, and a worker killed mid-mission costs a retry,
not a row. Skipped, with the reason, where namespaces cannot be made (not root)."""

import csv
import functools
import json
import subprocess
import sys
import time

import pytest

from tests.swarmnav.tools import dask_hosts
from tests.swarmnav.tools.dask_hosts import ROOT
from world_sim.sim.scenario import Scenario
from swarmnav.tools.netns import NetnsHosts, namespaces_unavailable
from swarmnav.tools.sweep import sweep_grid

pytest.importorskip("distributed", reason="the cluster extra (swarmnav[cluster]) is not installed")
_UNAVAILABLE = namespaces_unavailable()
pytestmark = pytest.mark.skipif(_UNAVAILABLE is not None, reason=f"no network namespaces: {_UNAVAILABLE}")

SEEDS = 6
#: Missions of about 2 s each here (the target is heard late or never), so that a kill lands mid-mission.
SLOW = Scenario(n_sensors=20, target=(499.0, 499.0), max_epochs=4000)
SLOW_SETS = ["--set", "n_sensors=20", "--set", "target=[499,499]", "--set", "max_epochs=4000"]
#: Run on the client host: the missions each worker is processing, as JSON.
_PROCESSING = ("import json, sys; from distributed import Client; c = Client(sys.argv[1], timeout='10s'); "
               "print(json.dumps({w: list(k) for w, k in c.processing().items()})); c.close()")


def _strip(rows):
    out = [{k: v for k, v in r.items() if k not in ("wall_s", "decision_s")} for r in rows]
    return sorted(out, key=lambda r: tuple(r.values()))


@pytest.fixture(scope="module")
def local_rows(tmp_path_factory):
    return sweep_grid(SLOW, {}, seeds=range(SEEDS), out=tmp_path_factory.mktemp("local") / "local.csv", jobs=2,
                      progress=False)


@pytest.fixture
def cluster(tmp_path):
    """Hosts sched (the scheduler), hosta and hostb (a worker each) and client, on one bridge."""
    with NetnsHosts(("sched", "hosta", "hostb", "client")) as net:
        start = {name: functools.partial(net.start, name, env=dask_hosts.env(), cwd=ROOT) for name in net.hosts}
        address = f"tcp://{net.hosts['sched'].address}:8786"
        log = tmp_path / "scheduler.log"
        sched = dask_hosts.start_logged(start["sched"], dask_hosts.scheduler_argv(net.hosts["sched"].address, 8786),
                                        log)
        dask_hosts.wait_for_line(log, "Scheduler at:", sched)
        workers = {}
        for name in ("hosta", "hostb"):
            wlog = tmp_path / f"{name}.log"
            workers[name] = dask_hosts.start_logged(start[name], dask_hosts.worker_argv(address,
                                                                                        net.hosts[name].address), wlog)
        for name, proc in workers.items():
            dask_hosts.wait_for_line(tmp_path / f"{name}.log", "Registered to:", proc)
        yield net, address, workers, start["client"]
    left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert f"swn{net.tag}" not in left  # every namespace made is removed


def _sweep(start_client, address, out, log):
    argv = [sys.executable, "-m", "swarmnav.cli", "sweep", "--no-progress", "--out", str(out),
            "--executor", "dask", "--scheduler", address, "--seeds", str(SEEDS), *SLOW_SETS]
    return dask_hosts.start_logged(start_client, argv, log)


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_a_sweep_on_two_worker_hosts_gives_the_rows_of_the_local_pool(tmp_path, cluster, local_rows):
    net, address, workers, start_client = cluster
    out = tmp_path / "dask.csv"
    sweep = _sweep(start_client, address, out, tmp_path / "sweep.log")
    assert sweep.wait(timeout=300) == 0, (tmp_path / "sweep.log").read_text()
    rows = _rows(out)
    assert _strip(rows) == _strip(local_rows)
    # The work went over the bridge to both worker hosts.
    traffic = {name: net.traffic(name)["tx_bytes"] for name in ("hosta", "hostb")}
    assert all(b > 10_000 for b in traffic.values())
    print(f"\nnamespace cluster ({address}, workers on {net.hosts['hosta'].address} and {net.hosts['hostb'].address}, "
          f"sweep from {net.hosts['client'].address}): {len(rows)} rows, {len({r['seed'] for r in rows})} seeds, "
          f"equal to the local pool's but for timings; worker hosts sent {traffic} bytes")


def test_a_worker_host_killed_mid_mission_costs_a_retry_not_a_row(tmp_path, cluster, local_rows):
    net, address, workers, start_client = cluster
    out = tmp_path / "dask.csv"
    sweep = _sweep(start_client, address, out, tmp_path / "sweep.log")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not out.exists():
        time.sleep(0.05)
    probe = start_client([sys.executable, "-c", _PROCESSING, address], stdout=subprocess.PIPE, text=True)
    processing = json.loads(probe.communicate(timeout=60)[0])
    doomed = next(w for w in processing if w.startswith(f"tcp://{net.hosts['hosta'].address}:"))
    assert processing[doomed], processing  # a mission under way on hosta: its kill costs a retry
    workers["hosta"].kill()
    assert workers["hosta"].wait(timeout=10) is not None
    assert sweep.wait(timeout=300) == 0, (tmp_path / "sweep.log").read_text()
    rows = _rows(out)
    assert sorted(int(r["seed"]) for r in rows) == list(range(SEEDS))  # every mission once, none twice
    assert _strip(rows) == _strip(local_rows)
    assert "remove worker" in (tmp_path / "scheduler.log").read_text().lower()
    print(f"\nworker on hosta killed while processing {processing[doomed]}: {len(rows)} rows for {SEEDS} missions, "
          f"{len(rows) - len({r['seed'] for r in rows})} duplicates, equal to the local pool's but for timings")
