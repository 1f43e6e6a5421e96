"""swarmnav launch: a real multi-process ROS 2 system on loopback, in its own domain per test."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from msgs_json import decode
from sensor_agent.node import SENSOR_QOS, sensor_topic
from tests.ros_support import Inbox, fresh_domain_id, ros  # noqa: F401 (fixture)
from world_sim.launcher import launch, pick_domain_id, split_ids
from world_sim.mission import run_mission
from world_sim.results import read_trace
from world_sim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[2]


def _children(pid: int) -> list[int]:
    """Live child pids of ``pid`` (from /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(entry))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _cmdline(pid: int) -> str:
    return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()


def _wait(predicate, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            return False
        time.sleep(0.05)
    return True


def test_lockstep_launch_equals_run_mission_at_150_sensors(tmp_path):
    scenario = Scenario(n_sensors=150, max_epochs=60, seed=0)
    ref = run_mission(scenario, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(scenario, lockstep=True, processes=2, out=str(tmp_path / "results.json"),
                 trace=str(tmp_path / "ros.jsonl"), domain_id=fresh_domain_id())
    assert ref["waypoints"], "the scenario must reach a decision for the comparison to mean something"
    on_disk = json.loads((tmp_path / "results.json").read_text())
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target",
                "trajectory", "controls", "first_aware_epoch", "messages", "deliveries", "path_length", "d_bar"):
        assert got[key] == ref[key], key
        assert on_disk[key] == json.loads(json.dumps(ref[key])), key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["launch"]["processes"] == 2 and got["launch"]["failures"] == []
    assert [w["sensors"] for w in got["launch"]["workers"]] == ["0-74", "75-149"]


def _start_launcher(tmp_path, *extra):
    cmd = [sys.executable, "-m", "world_sim.cli", "launch", "--set", "n_sensors=20", "--set", "max_epochs=100000",
           "--set", "target=[499,499]", "--epoch-rate", "20", "--processes", "2", "--out",
           str(tmp_path / "results.json"), "--trace", str(tmp_path / "trace.jsonl"),
           "--domain-id", str(fresh_domain_id()), *extra]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    trace = tmp_path / "trace.jsonl"
    started = _wait(lambda: trace.exists() and len(trace.read_text().splitlines()) >= 3, 60)
    return proc, started


def test_killed_worker_ends_the_mission_and_leaves_no_process(tmp_path):
    proc, started = _start_launcher(tmp_path)
    try:
        assert started, proc.stderr.read() if proc.poll() is not None else "mission did not start"
        workers = _children(proc.pid)
        assert len(workers) == 2
        victim = [p for p in workers if "--ids 10-19" in _cmdline(p)][0]
        os.kill(victim, signal.SIGKILL)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1
    assert "worker 1 (sensors 10-19) exited with code -9" in err
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["success"] is False and results["reason"] == "worker failed"
    assert results["launch"]["failures"] == ["worker 1 (sensors 10-19) exited with code -9"]
    assert not any(_alive(p) for p in workers)
    read_trace(tmp_path / "trace.jsonl")  # whole lines only


def test_sigterm_interrupts_and_writes_results(tmp_path):
    proc, started = _start_launcher(tmp_path)
    try:
        assert started, proc.stderr.read() if proc.poll() is not None else "mission did not start"
        workers = _children(proc.pid)
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["success"] is False and results["reason"] == "interrupted"
    _, lines = read_trace(tmp_path / "trace.jsonl")
    assert len(lines) >= 3
    assert workers and not any(_alive(p) for p in workers)


def test_workers_die_with_a_killed_launcher(tmp_path):
    proc, started = _start_launcher(tmp_path)
    try:
        assert started
        workers = _children(proc.pid)
        assert len(workers) == 2
        proc.kill()  # no cleanup code runs: PR_SET_PDEATHSIG has to do it
        proc.wait(timeout=10)
        assert _wait(lambda: not any(_alive(p) for p in workers), 10)
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize("package", ["sensor_agent", "robot_navigator", "world_sim"])
def test_ament_index_finds_the_executables(monkeypatch, package):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    prefix = get_package_prefix(package)
    exe = Path(prefix) / "lib" / package / package
    assert exe.is_file() and os.access(exe, os.X_OK)
    assert (Path(get_package_share_directory(package)) / "package.xml").is_file()


def test_ros2_run_style_sensor_agent_publishes_and_exits_cleanly(ros):
    exe = Path(sys.prefix) / "lib" / "sensor_agent" / "sensor_agent"
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros.domain_id)}
    peer = ros.node("listener")
    tx = Inbox(ros, peer, sensor_topic(0, "tx"), SENSOR_QOS)
    proc = subprocess.Popen([str(exe), "--ros-args", "-p", "sensor_id:=0", "-p", "d_bar:=10"], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert ros.spin_until(lambda: tx.items, timeout=20)
        msg = decode("belief", tx.items[0])
        assert (msg["sender"], msg["epoch"], msg["belief"]) == (0, 0, 0.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err


def test_split_and_domain():
    assert split_ids(5, 2) == [[0, 1, 2], [3, 4]]
    assert split_ids(2, 4) == [[0], [1]]
    assert 100 <= pick_domain_id(7, pid=12345) <= 199
    with pytest.raises(ValueError, match=r"processes: must be >= 1"):
        split_ids(5, 0)


def test_restart_on_failure_keeps_the_lockstep_mission_going(tmp_path):
    cmd = [sys.executable, "-m", "world_sim.cli", "launch", "--lockstep", "--set", "n_sensors=20", "--set",
           "max_epochs=40", "--set", "target=[499,499]", "--processes", "2", "--restart", "on-failure", "--out",
           str(tmp_path / "results.json"), "--trace", str(tmp_path / "trace.jsonl"),
           "--domain-id", str(fresh_domain_id()), "--quiet"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    trace = tmp_path / "trace.jsonl"
    try:
        assert _wait(lambda: trace.exists() and len(trace.read_text().splitlines()) >= 3, 60)
        victim = [p for p in _children(proc.pid) if "--ids 10-19" in _cmdline(p)][0]
        os.kill(victim, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "worker 1 (sensors 10-19) exited with code -9; restarting it (1/3)" in err
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["epochs"] == 40 and results["reason"].startswith("max_epochs (40)")
    assert results["launch"]["workers"][1] == {"sensors": "10-19", "exit_codes": [-9], "restarts": 1}
    _, lines = read_trace(trace)
    assert [ln["epoch"] for ln in lines] == list(range(1, 41))
