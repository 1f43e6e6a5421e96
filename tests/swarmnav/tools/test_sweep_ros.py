"""``swarmnav sweep --transport ros``: each mission a launch on a domain of its own; in lockstep its mission
columns are the in-process sweep's; a stopped sweep leaves no launch behind; DDS that cannot start is one
line before any row."""

import csv
import os
import signal
import subprocess
import sys
import time

import pytest

from tests.swarmnav.tools import dask_hosts
from tests.swarmnav.tools.dask_hosts import ROOT
from swarmnav.tools.sweep import ROW_FIELDS
from swarmnav.tools.sweep_ros import TRANSPORT_FIELDS

pytestmark = pytest.mark.ros

SMALL = ["--set", "n_sensors=30", "--set", "area_width=200", "--set", "area_height=200", "--set", "target=[150,150]",
         "--set", "max_epochs=60", "--set", "robot_range=100"]


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def _sweep(out, *extra, env=None, timeout=600):
    return subprocess.run([sys.executable, "-m", "swarmnav.cli", "sweep", "--no-progress", "--out", str(out), *extra],
                          cwd=ROOT, capture_output=True, text=True, env=env or dask_hosts.env(), timeout=timeout)


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_lockstep_launches_give_the_mission_columns_of_the_in_process_sweep(tmp_path, executor):
    if executor == "dask":
        pytest.importorskip("distributed", reason="the cluster extra (swarmnav[cluster]) is not installed")
    grid = ["--param", "kernel=imq,gaussian", "--seeds", "2", "--jobs", "2", *SMALL]
    ran = _sweep(tmp_path / "run.csv", *grid)
    assert ran.returncode == 0, ran.stderr
    ros = _sweep(tmp_path / "ros.csv", *grid, "--transport", "ros", "--lockstep", "--executor", executor)
    assert ros.returncode == 0, ros.stderr
    mission = [k for k in ("kernel", *ROW_FIELDS) if k not in ("wall_s", "decision_s")]
    key = lambda r: (r["kernel"], int(r["seed"]))  # noqa: E731
    a, b = sorted(_rows(tmp_path / "run.csv"), key=key), sorted(_rows(tmp_path / "ros.csv"), key=key)
    assert [{k: r[k] for k in mission} for r in a] == [{k: r[k] for k in mission} for r in b]
    assert list(b[0]) == ["kernel", *ROW_FIELDS, *TRANSPORT_FIELDS]
    for r in b:
        assert (r["lockstep"], r["missed_tx_frac"], r["late_tx_frac"], r["dead"], r["rejected"]) == \
            ("1", "0.00000", "0.00000", "0", "0")
        assert float(r["discovery_s"]) > 0 and float(r["epoch_ms_p90"]) >= float(r["epoch_ms_median"]) > 0


def test_dds_that_cannot_start_is_one_line_before_any_row(tmp_path):
    out = tmp_path / "s.csv"
    proc = _sweep(out, "--transport", "ros", "--seeds", "1", env=dict(dask_hosts.env(), RMW_IMPLEMENTATION="rmw_nope"))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("swarmnav: error: --transport ros: DDS cannot start here: ")
    assert "rmw_nope" in proc.stderr and proc.stderr.count("\n") == 1
    assert not out.exists()


def test_a_bad_launch_option_is_one_line(tmp_path):
    proc = _sweep(tmp_path / "s.csv", "--transport", "ros", "--epoch-rate", "0", "--seeds", "1")
    assert (proc.returncode, proc.stderr) == (2, "swarmnav: error: --epoch-rate: must be > 0, got 0.0\n")


def test_sigterm_ends_a_ros_sweep_and_every_launch_under_way(tmp_path):
    out = tmp_path / "s.csv"
    # Lockstep missions that would run for hours: 20 sensors never hear the far corner's target.
    proc = subprocess.Popen([sys.executable, "-m", "swarmnav.cli", "sweep", "--no-progress", "--out", str(out),
                             "--transport", "ros", "--lockstep", "--jobs", "2", "--seeds", "2", "--processes", "1",
                             "--set", "n_sensors=20", "--set", "target=[499,499]", "--set", "max_epochs=100000000"],
                            cwd=ROOT, env=dask_hosts.env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        launches: list[int] = []
        while time.monotonic() < deadline:
            tree = dask_hosts.descendants(proc.pid)
            launches = [p for p in tree if _cmdline(p).count("launch") and "swarmnav.cli" in _cmdline(p)]
            hosts = [p for p in tree if "sensor_agent.host" in _cmdline(p)]
            if len(launches) == 2 and len(hosts) == 2:
                break
            time.sleep(0.2)
        assert len(launches) == 2, "the launches did not start"
        time.sleep(3.0)  # under way
        tree = dask_hosts.descendants(proc.pid)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert "Traceback" not in err
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and any(_alive(p) for p in tree):
            time.sleep(0.2)
        assert not [(p, _cmdline(p)) for p in tree if _alive(p)]
        assert len(_rows(out)) == 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def _cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            return fh.read().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
