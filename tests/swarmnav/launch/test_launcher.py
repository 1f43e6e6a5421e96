"""swarmnav launch: a real multi-process ROS 2 system on loopback, in its own domain per test: its processes,
signals, domains, restarts and faults (that its lockstep mission is run's, key by key: test_lockstep_equals_run)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from msgs_json import decode, load_key
from msgs_json.ids import parse_ids
from msgs_json.ros import SENSOR_QOS
from msgs_json.topics import sensor_topic
from tests.ros_support import QUICK, Inbox, fresh_domain_id, ros  # noqa: F401 (fixture)
from swarmnav.cli import main
import swarmnav.launch.launcher as launcher_module
from swarmnav.launch.domains import lease_domain
from swarmnav.launch.launcher import LaunchOptions, launch, pick_domain_id
from swarmnav.launch.workers import crash_ids
from world_sim.mission.runner import run_mission
from world_sim.mission.results import read_trace
from world_sim.sim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[3]  # the repository: subprocesses import this tree

# Real multi-process ROS systems throughout (the options and the worker rules: test_options, test_workers).
pytestmark = pytest.mark.ros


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


def _start_launcher(tmp_path, *extra, env=None, domain_flag=True):
    """A launch in a subprocess on a fresh domain given with --domain-id (``domain_flag=False``: none given, so
    it must come from ``env``); never the ROS_DOMAIN_ID of whoever runs the tests."""
    cmd = [sys.executable, "-m", "swarmnav.cli", "launch", "--set", "n_sensors=20", "--set", "max_epochs=100000",
           "--set", "target=[499,499]", "--epoch-rate", "20", "--processes", "2", "--out",
           str(tmp_path / "results.json"), "--trace", str(tmp_path / "trace.jsonl"),
           *(["--domain-id", str(fresh_domain_id())] if domain_flag else []), *extra]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})})
    trace = tmp_path / "trace.jsonl"
    # The header plus three whole epochs: the signal test asks for at least three epoch lines.
    started = _wait(lambda: trace.exists() and len(trace.read_text().splitlines()) >= 4, 60)
    return proc, started


def test_killed_worker_ends_the_mission_and_leaves_no_process(tmp_path):
    proc, started = _start_launcher(tmp_path, "--no-auth")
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
    assert err.startswith("launch: ROS domain ") and "(watch with: swarmnav inspect --domain " in err.splitlines()[0]
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["success"] is False and results["reason"] == "worker failed"
    assert results["launch"]["failures"] == ["worker 1 (sensors 10-19) exited with code -9"]
    assert results["security"]["auth"] is False and results["security"]["world"]["rejected_unsigned"] == 0
    assert not any(_alive(p) for p in workers)
    read_trace(tmp_path / "trace.jsonl")  # whole lines only


def test_a_killed_radio_relay_ends_the_mission_and_leaves_no_process(tmp_path):
    proc, started = _start_launcher(tmp_path, "--relays", "2")
    try:
        assert started, proc.stderr.read() if proc.poll() is not None else "mission did not start"
        relays = [p for p in _children(proc.pid) if "world_sim.relay" in _cmdline(p)]
        assert len(relays) == 2 and len(_children(proc.pid)) == 4
        os.kill([p for p in relays if "--shard 0" in _cmdline(p)][0], signal.SIGKILL)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1
    assert "radio relay 0 (sensors 0-9) exited with code -9" in err
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["success"] is False and results["reason"] == "radio relay failed"
    assert results["launch"]["failures"] == ["radio relay 0 (sensors 0-9) exited with code -9"]
    assert results["launch"]["relays"] == 2
    assert not any(_alive(p) for p in relays)
    read_trace(tmp_path / "trace.jsonl")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_interrupts_and_writes_results(tmp_path, sig):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc, started = _start_launcher(tmp_path, env={"TMPDIR": str(tmp)})
    try:
        assert started, proc.stderr.read() if proc.poll() is not None else "mission did not start"
        workers = _children(proc.pid)
        grandchildren = [c for w in workers for c in _children(w)]
        proc.send_signal(sig)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["success"] is False and results["reason"] == "interrupted"
    assert results["security"]["auth"] and results["security"]["key"]["source"] == "generated"
    assert results["security"]["sensors"]["reported_by"] == "2 of 2 workers"
    header, lines = read_trace(tmp_path / "trace.jsonl")  # whole lines only, or this raises
    assert len(lines) >= 3 and [ln["epoch"] for ln in lines] == list(range(1, len(lines) + 1))
    assert len(workers) == 2 and not any(_alive(p) for p in workers + grandchildren)
    assert list(tmp.iterdir()) == []  # the run's key and the DDS profile are gone


def test_workers_die_with_a_killed_launcher(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc, started = _start_launcher(tmp_path, env={"TMPDIR": str(tmp)})
    try:
        assert started
        workers = _children(proc.pid)
        assert len(workers) == 2
        proc.kill()  # no cleanup code runs: PR_SET_PDEATHSIG has to do it
        proc.wait(timeout=10)
        assert _wait(lambda: not any(_alive(p) for p in workers), 10)
        # The workers' key files were deleted once each had read its own; only their reports stay behind.
        assert not list(tmp.glob("swarmnav-run-*/*.key"))
    finally:
        if proc.poll() is None:
            proc.kill()


def _environ(pid: int) -> dict[str, str]:
    raw = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return dict(item.decode().partition("=")[::2] for item in raw if b"=" in item)


def test_launch_runs_on_the_users_ros_domain_id_with_their_discovery_settings(tmp_path):
    """Regression: with ROS_DOMAIN_ID=143 set, launch ran on a domain of its own, so the user's tools (and
    ``swarmnav inspect``, which reads ROS_DOMAIN_ID) saw nothing."""
    domain = fresh_domain_id()
    env = {"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "ROS_STATIC_PEERS": "127.0.0.1", "ROS_LOCALHOST_ONLY": "0"}
    proc, started = _start_launcher(tmp_path, "--no-auth", env=env, domain_flag=False)
    try:
        assert started, proc.stderr.read() if proc.poll() is not None else "mission did not start"
        workers = _children(proc.pid)
        assert len(workers) == 2
        for pid in workers:  # what rcl reads in each worker
            got = _environ(pid)
            assert {k: got.get(k) for k in env} == env
        # `swarmnav inspect` without --domain in the user's shell (the same variables): it sees the swarm.
        # Node names are discovered after endpoints: on a loaded machine a short --wait lists topics only.
        for _ in range(4):
            seen = subprocess.run([sys.executable, "-m", "swarmnav.cli", "inspect", "--wait", "3"], cwd=ROOT,
                                  capture_output=True, text=True, timeout=60, env={**os.environ, **env})
            if "/world_sim" in seen.stdout and "/robot_navigator" in seen.stdout:
                break
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert err.splitlines()[0] == (f"launch: ROS domain {domain} (from ROS_DOMAIN_ID), discovery range LOCALHOST, "
                                   f"static peers 127.0.0.1; 20 sensors in 2 worker processes (watch with: "
                                   f"swarmnav inspect --domain {domain})")
    graph = seen.stdout
    assert seen.returncode == 0, seen.stderr
    assert f"domain {domain}" in graph and "/world_sim" in graph and "/robot_navigator" in graph, graph
    r = json.loads((tmp_path / "results.json").read_text())
    assert (r["launch"]["domain_id"], r["launch"]["domain_source"]) == (domain, "ROS_DOMAIN_ID")
    assert r["launch"]["discovery"] == {"range": "LOCALHOST", "static_peers": ["127.0.0.1"], "localhost_only": False,
                                        "effective_range": "LOCALHOST"}


def test_the_domain_flag_wins_over_ros_domain_id_and_without_either_one_is_picked(tmp_path):
    other = fresh_domain_id()
    r = launch(QUICK.replace(max_epochs=3), LaunchOptions(lockstep=True, processes=1, auth=False))
    assert r["launch"]["domain_source"] == "picked" and 100 <= r["launch"]["domain_id"] <= 199
    assert r["launch"]["discovery"]["effective_range"] in ("SUBNET", "LOCALHOST")  # whatever this shell has
    proc, started = _start_launcher(tmp_path, "--no-auth", env={"ROS_DOMAIN_ID": str(other)})
    try:
        assert started, proc.stderr.read() if proc.poll() is not None else "mission did not start"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["launch"]["domain_source"] == "option" and r["launch"]["domain_id"] != other
    assert f"launch: ROS domain {r['launch']['domain_id']} (from --domain-id), " in err.splitlines()[0]


@pytest.mark.parametrize("package", ["sensor_agent", "robot_navigator", "world_sim"])
def test_ament_index_finds_the_executables(monkeypatch, package):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    prefix = get_package_prefix(package)
    exe = Path(prefix) / "lib" / package / package
    assert exe.is_file() and os.access(exe, os.X_OK)
    assert (Path(get_package_share_directory(package)) / "package.xml").is_file()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_ros2_run_style_sensor_agent_publishes_and_exits_cleanly(ros, sig):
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
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def test_domain_ids_stay_in_100_199_and_differ_between_consecutive_launches():
    ids = [pick_domain_id(7, pid=12345, serial=k) for k in range(3)]
    assert all(100 <= d <= 199 for d in ids) and len(set(ids)) == 3
    assert pick_domain_id(7, pid=12345, serial=0) == ids[0]  # the same seed, pid and serial: the same domain


def test_restart_on_failure_keeps_the_lockstep_mission_going(tmp_path):
    # 200 epochs, with the robot never aware: the kill must land before the mission's last epoch.
    cmd = [sys.executable, "-m", "swarmnav.cli", "launch", "--lockstep", "--set", "n_sensors=20", "--set",
           "max_epochs=200", "--set", "target=[499,499]", "--processes", "2", "--restart", "on-failure", "--out",
           str(tmp_path / "results.json"), "--trace", str(tmp_path / "trace.jsonl"),
           "--domain-id", str(fresh_domain_id()), "--quiet"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    trace = tmp_path / "trace.jsonl"
    try:
        # Header + 5 epochs: the world has heard the victims beyond the replay window (2 epochs) past 0, so
        # their successors' epoch-0 hellos would look like replays under the same signer name.
        assert _wait(lambda: trace.exists() and len(trace.read_text().splitlines()) >= 6, 60)
        victim = [p for p in _children(proc.pid) if "--ids 10-19" in _cmdline(p)][0]
        os.kill(victim, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "worker 1 (sensors 10-19) exited with code -9; restarting it (1/3)" in err
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["epochs"] == 200 and results["reason"].startswith("max_epochs (200)")
    assert results["launch"]["workers"][1] == {"sensors": "10-19", "exit_codes": [-9], "restarts": 1}
    # The restarted sensors' hellos (epoch 0 again, from new signers) are not taken for replays.
    assert results["security"]["world"]["rejected_replayed"] == 0, results["security"]["world"]["reasons"]
    _, lines = read_trace(trace)
    assert [ln["epoch"] for ln in lines] == list(range(1, 201))


# ---------------------------------------------------------------------------- intruders and faults


def test_a_rogue_without_the_key_changes_nothing(tmp_path, monkeypatch, capfd):
    """An outsider floods every tx, rx and detect topic with belief 1.0 / detected (unsigned and with made-up
    MACs), sends fake cmd and neighbours, and replays every genuine message it overhears: the mission is
    bit for bit that of ``swarmnav run``, and everything it sent was rejected."""
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))  # where the run's key goes
    ref = run_mission(QUICK, trace_path=str(tmp_path / "ref.jsonl"))
    domain = fresh_domain_id()
    rogue = subprocess.Popen([sys.executable, "-m", "tests.ros_support", "--domain", str(domain), "--sensors",
                              str(QUICK.n_sensors)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    def hold_until_matched(p):
        # At the first epoch, wait (the world stalls, lockstep does not mind) until DDS has matched the rogue
        # with every real subscriber, so the attack reaches them all however fast the mission is.
        if p["epoch"] == 1:
            assert rogue.stdout.readline().strip() == "matched"
            time.sleep(0.5)

    try:
        assert rogue.stdout.readline().strip() == "ready"
        # The two-message transport: the rogue floods the detect topics too, which need their readers.
        got = launch(QUICK, LaunchOptions(lockstep=True, processes=2, domain_id=domain, detect_in_rx=False),
                     trace=str(tmp_path / "ros.jsonl"), progress=hold_until_matched)
        out, err = rogue.communicate(timeout=20)  # it stops when the world announces the end
    finally:
        if rogue.poll() is None:
            rogue.kill()
    sent = json.loads(out.strip().splitlines()[-1])
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory",
                "controls", "first_aware_epoch", "messages", "deliveries", "path_length"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    sec = got["security"]
    for part in ("world", "navigator", "sensors"):
        assert sec[part]["rejected_unsigned"] > 0 and sec[part]["rejected_forged"] > 0, part
    # Whether a replay reaches a receiver before the short mission ends depends on DDS timing; that replays
    # are rejected is pinned deterministically in tests/msgs_json/test_auth.py and tests/sensor_agent/.
    forged = sum(v for k, v in sent.items() if k.startswith("forged_"))
    replays = sum(v for k, v in sent.items() if k.startswith("replayed_"))
    during = {w: sum(v for k, v in sent.items() if k.startswith(f"mission_{w}_")) for w in ("unsigned", "forged",
                                                                                         "replayed")}
    assert forged > 100 and replays > 0
    # Each message it sent has one receiver; none was accepted (the mission is unchanged), a few may have been
    # lost in the flood (KEEP_LAST queues) or arrived after the end.
    assert sec["total"]["rejected_forged"] <= forged and sec["total"]["rejected_replayed"] <= replays
    assert list(tmp_path.glob("swarmnav-run-*")) == []
    with capfd.disabled():
        print(f"\nrogue: sent {sum(v for k, v in sent.items() if k.startswith('unsigned_'))} unsigned, {forged} "
              f"forged, {replays} replayed ({during} of them during the mission's epochs, the rest during "
              f"discovery or while the system shut down); rejected {sec['total']['rejected_unsigned']} unsigned, "
              f"{sec['total']['rejected_forged']} forged, {sec['total']['rejected_replayed']} replayed, accepted "
              f"none (results and trace equal the reference)")


def test_crashed_sensors_and_a_lost_worker_do_not_stop_the_mission(tmp_path):
    """30 % of the sensors crash at epoch 5 (their nodes destroyed, the world not told), then a whole worker
    is killed: the world marks them dead and the mission runs to its end."""
    # 200 epochs, with the robot never aware: the launcher polls its workers every 0.1 s, and the last of 40
    # fast epochs could close before the kill was seen.
    key_file = tmp_path / "swarm.key"
    assert main(["keygen", "--out", str(key_file)]) == 0
    cmd = [sys.executable, "-m", "swarmnav.cli", "launch", "--lockstep", "--set", "n_sensors=20", "--set",
           "max_epochs=200", "--set", "target=[499,499]", "--set", "failure_fraction=0.3", "--set",
           "failure_epoch=5", "--failures", "crash", "--dead-after", "1", "--worker-loss", "continue",
           "--key", str(key_file), "--processes", "2", "--out", str(tmp_path / "results.json"), "--trace",
           str(tmp_path / "trace.jsonl"), "--domain-id", str(fresh_domain_id()), "--quiet"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    trace = tmp_path / "trace.jsonl"
    try:
        assert _wait(lambda: trace.exists() and len(trace.read_text().splitlines()) >= 12, 90)
        victim = [p for p in _children(proc.pid) if "--ids 10-19" in _cmdline(p)][0]
        os.kill(victim, signal.SIGKILL)
        out, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "worker 1 (sensors 10-19) exited with code -9; the mission goes on without its sensors" in err
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["epochs"] == 200 and r["reason"].startswith("max_epochs (200)")
    crashed = parse_ids(r["launch"]["crashed"])
    assert len(crashed) == 6 and crashed == crash_ids(Scenario(n_sensors=20, seed=0, failure_fraction=0.3))
    dead = {d["reason"]: d["ids"] for d in r["transport"]["dead"]}
    assert sorted(dead["silent for 1 s"]) == crashed
    assert sorted(crashed + dead["worker 1 (sensors 10-19) exited with code -9"]) == sorted(set(crashed) | set(range(10, 20)))
    assert r["transport"]["dead_total"] == len(set(crashed) | set(range(10, 20)))
    assert r["security"]["key"] == {"source": "file", "fingerprint": load_key(key_file).fingerprint}
    assert r["security"]["sensors"]["reported_by"] == "1 of 2 workers"  # the killed one could not report
    _, lines = read_trace(trace)
    assert [ln["epoch"] for ln in lines] == list(range(1, 201))


def test_consecutive_unsigned_launches_in_one_process_do_not_hear_each_other():
    """Regression: a second launch on the same domain used to get the first one's latched neighbours (epoch
    40), decide on them, and then take the new mission's epoch-0 neighbours for stale: the world waited
    forever. Each launch now destroys its nodes and takes a domain of its own."""
    import threading

    s = QUICK.replace(max_epochs=40)
    ref = run_mission(s)
    # A hang shows as "interrupted" within a minute, not as the suite's timeout.
    watchdog = threading.Timer(60.0, os.kill, (os.getpid(), signal.SIGINT))
    watchdog.start()
    # Another process's launch holds the domain this one would pick first: the launch takes the next free.
    taken = lease_domain(pick_domain_id(s.seed, serial=launcher_module._launches))
    try:
        options = LaunchOptions(lockstep=True, processes=1, auth=False, discovery_timeout=60)
        first = launch(s, options)
        second = launch(s, options)
    finally:
        watchdog.cancel()
        taken.release()
    assert first["launch"]["domain_id"] != second["launch"]["domain_id"]
    assert taken.id not in (first["launch"]["domain_id"], second["launch"]["domain_id"])
    for r in (first, second):  # each launch released its domain when it ended
        d = r["launch"]["domain_id"]
        with lease_domain(d, ids=range(d, d + 1)) as again:
            assert again.id == d
    for r in (first, second):
        assert r["epochs"] == ref["epochs"] and r["waypoints"] == ref["waypoints"], r["reason"]


@pytest.mark.parametrize("quiet", [True, False])
def test_rcl_lines_are_readable_and_quiet_keeps_only_warnings(tmp_path, quiet):
    import re

    root = Path(__file__).resolve().parents[3]
    env = {k: v for k, v in os.environ.items() if k != "RCUTILS_CONSOLE_OUTPUT_FORMAT"}
    env["PYTHONPATH"] = str(root)
    proc = subprocess.run([sys.executable, "-m", "swarmnav.cli", "launch", "--lockstep", "--set", "n_sensors=20",
                           "--set", "max_epochs=5", "--domain-id", str(fresh_domain_id()), "--out",
                           str(tmp_path / "r.json"), *(["--quiet"] if quiet else [])],
                          cwd=root, env=env, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    rcl = [line for line in proc.stderr.splitlines() if line.startswith("[")]
    assert rcl and all(re.match(r"^\[(INFO|WARN|ERROR)\] \[\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d{3}\] \[", line)
                       for line in rcl), rcl
    assert any(line.startswith("[INFO]") for line in rcl) is not quiet
