"""swarmnav launch: a real multi-process ROS 2 system on loopback, in its own domain per test."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from msgs_json import decode, load_key
from sensor_agent.host import parse_ids
from msgs_json.ros import SENSOR_QOS
from msgs_json.topics import sensor_topic
from tests.ros_support import Inbox, fresh_domain_id, ros  # noqa: F401 (fixture)
from world_sim.cli import main
import world_sim.ros.launcher as launcher_module
from world_sim.ros.domains import lease_domain
from world_sim.ros.launcher import LaunchOptions, crash_ids, launch, pick_domain_id
from world_sim.mission.runner import run_mission
from world_sim.mission.results import read_trace
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission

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


def test_lockstep_launch_equals_run_mission_at_150_sensors(tmp_path):
    scenario = Scenario(n_sensors=150, max_epochs=60, seed=0)
    ref = run_mission(scenario, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(scenario, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    assert ref["waypoints"], "the scenario must reach a decision for the comparison to mean something"
    on_disk = json.loads((tmp_path / "results.json").read_text())
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target",
                "trajectory", "controls", "first_aware_epoch", "messages", "deliveries", "path_length", "d_bar"):
        assert got[key] == ref[key], key
        assert on_disk[key] == json.loads(json.dumps(ref[key])), key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["launch"]["processes"] == 2 and got["launch"]["failures"] == []
    assert [w["sensors"] for w in got["launch"]["workers"]] == ["0-74", "75-149"]
    # With authentication on (the default): every message signed, verified, none rejected.
    sec = got["security"]
    assert sec["auth"] and sec["key"]["source"] == "generated" and sec["sensors"]["reported_by"] == "2 of 2 workers"
    assert sec["sensors"]["accepted"] == 2 * 150 * got["epochs"]
    assert sec["sensors"]["strict_path"] == sec["world"]["strict_path"] == 0  # all canonical: the fast path
    assert sum(v for k, v in sec["total"].items() if k.startswith("rejected_")) == 0


def test_lockstep_launch_with_closed_loop_tracking_equals_run_mission(tmp_path):
    s = Scenario(n_sensors=150, max_epochs=60, seed=0, actuation_noise=0.1, odometry_noise=0.1,
                 tracking="closed_loop", obstacles=((200.0, 130.0, 35.0), (120.0, 60.0, 20.0)))
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    assert ref["waypoints"] and ref["odometry_error"]["max"] > 0
    for key in ("success", "reason", "epochs", "waypoints", "trajectory", "odometry", "tracking_error",
                "odometry_error", "collisions", "controls", "path_length", "scenario"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")


def _start_launcher(tmp_path, *extra, env=None, domain_flag=True):
    """A launch in a subprocess on a fresh domain given with --domain-id (``domain_flag=False``: none given, so
    it must come from ``env``); never the ROS_DOMAIN_ID of whoever runs the tests."""
    cmd = [sys.executable, "-m", "world_sim.cli", "launch", "--set", "n_sensors=20", "--set", "max_epochs=100000",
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
            seen = subprocess.run([sys.executable, "-m", "world_sim.cli", "inspect", "--wait", "3"], cwd=ROOT,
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
    cmd = [sys.executable, "-m", "world_sim.cli", "launch", "--lockstep", "--set", "n_sensors=20", "--set",
           "max_epochs=40", "--set", "target=[499,499]", "--processes", "2", "--restart", "on-failure", "--out",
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
    assert results["epochs"] == 40 and results["reason"].startswith("max_epochs (40)")
    assert results["launch"]["workers"][1] == {"sensors": "10-19", "exit_codes": [-9], "restarts": 1}
    # The restarted sensors' hellos (epoch 0 again, from new signers) are not taken for replays.
    assert results["security"]["world"]["rejected_replayed"] == 0, results["security"]["world"]["reasons"]
    _, lines = read_trace(trace)
    assert [ln["epoch"] for ln in lines] == list(range(1, 41))


# ---------------------------------------------------------------------------- intruders and faults
QUICK = Scenario(n_sensors=40, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=120,
                 plan_iterations=500, d_bar=6, robot_range=100.0, seed=3)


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
        got = launch(QUICK, LaunchOptions(lockstep=True, processes=2, domain_id=domain),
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
    key_file = tmp_path / "swarm.key"
    assert main(["keygen", "--out", str(key_file)]) == 0
    cmd = [sys.executable, "-m", "world_sim.cli", "launch", "--lockstep", "--set", "n_sensors=20", "--set",
           "max_epochs=40", "--set", "target=[499,499]", "--set", "failure_fraction=0.3", "--set",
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
    assert r["epochs"] == 40 and r["reason"].startswith("max_epochs (40)")
    crashed = parse_ids(r["launch"]["crashed"])
    assert len(crashed) == 6 and crashed == crash_ids(Scenario(n_sensors=20, seed=0, failure_fraction=0.3))
    dead = {d["reason"]: d["ids"] for d in r["transport"]["dead"]}
    assert sorted(dead["silent for 1 s"]) == crashed
    assert sorted(crashed + dead["worker 1 (sensors 10-19) exited with code -9"]) == sorted(set(crashed) | set(range(10, 20)))
    assert r["transport"]["dead_total"] == len(set(crashed) | set(range(10, 20)))
    assert r["security"]["key"] == {"source": "file", "fingerprint": load_key(key_file).fingerprint}
    assert r["security"]["sensors"]["reported_by"] == "1 of 2 workers"  # the killed one could not report
    _, lines = read_trace(trace)
    assert [ln["epoch"] for ln in lines] == list(range(1, 41))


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


def test_robust_lockstep_launch_reports_the_implausible_rejections_of_run_mission(tmp_path):
    """With ``robust`` each sensor drops the claims its neighbourhood cannot explain; the launcher sums the
    sensors' counts into results.json exactly as ``run_mission`` counts the links ``plausible_links`` drops,
    insiders' own counts included (an insider's belief is its claim, as in ``run_mission``)."""
    s = QUICK.replace(robust=True, insiders=2, max_epochs=30)
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    assert ref["implausible_rejected"] > 0 and ref["waypoints"], "the comparison must mean something"
    on_disk = json.loads((tmp_path / "results.json").read_text())
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "messages",
                "deliveries", "implausible_rejected"):
        assert got[key] == ref[key], key
        assert on_disk[key] == json.loads(json.dumps(ref[key])), key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["security"]["sensors"]["implausible_rejected"] == ref["implausible_rejected"]
    assert got["security"]["sensors"]["reported_by"] == "2 of 2 workers"


def test_lockstep_launch_with_auto_smoothing_equals_run_mission(tmp_path):
    """rbf_smoothing auto: the navigator node chooses at each decision as the in-process navigator does, and
    the choice reaches results.json through cmd/1."""
    s = QUICK.replace(rbf_smoothing="auto")
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    assert ref["waypoints"] and len(ref["rbf_smoothing_chosen"]) == len(ref["waypoints"]), "must decide"
    on_disk = json.loads((tmp_path / "results.json").read_text())
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "controls",
                "messages", "deliveries", "rbf_smoothing_chosen"):
        assert got[key] == ref[key], key
        assert on_disk[key] == json.loads(json.dumps(ref[key])), key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")


def test_shadows_lockstep_launch_equals_run_mission(tmp_path):
    """``obstacles_block_radio``: the world node delivers rx, detect and the robot's neighbours from the same
    World and MissionCore as ``run_mission``, so links, detections and ranging are shadowed alike."""
    s = QUICK.replace(obstacles=((80.0, 80.0, 20.0), (150.0, 125.0, 8.0), (125.0, 155.0, 8.0), (60.0, 140.0, 15.0)),
                      obstacles_block_radio=True)
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    shadows = ref["shadows"]
    assert shadows["blocked_pairs"] > 0 and shadows["blocked_detections"] > 0 and ref["success"], \
        "the shadows must bite for the comparison to mean something"
    on_disk = json.loads((tmp_path / "results.json").read_text())
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "controls",
                "first_aware_epoch", "messages", "deliveries", "d_bar", "shadows"):
        assert got[key] == ref[key], key
        assert on_disk[key] == json.loads(json.dumps(ref[key])), key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")


def test_lockstep_launch_equals_run_mission_with_three_moving_targets(tmp_path):
    """Several targets through every message (K beliefs per tx, rx item, detect and heard sensor, the
    unvisited channels to the navigator, its channel back), moving, with robust sensors and an insider."""
    s = Scenario(n_sensors=60, area_width=250.0, area_height=250.0, robot_range=120.0, max_epochs=300, seed=0,
                 targets=((200.0, 100.0), (60.0, 200.0), (200.0, 220.0)), target_speed=2.0, robust=True,
                 insiders=1, packet_loss=0.1, plan_iterations=1000)
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    assert ref["success"] and ref["targets_visited"] == 3, "the comparison must cover every target"
    on_disk = json.loads((tmp_path / "results.json").read_text())
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory",
                "controls", "messages", "deliveries", "implausible_rejected", "targets", "shortest_tour",
                "path_ratio"):
        assert got[key] == ref[key], key
        assert on_disk[key] == json.loads(json.dumps(ref[key])), key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    sec = got["security"]
    assert sec["sensors"]["strict_path"] == sec["world"]["strict_path"] == 0  # K beliefs stay on the fast path
    assert sum(v for k, v in sec["total"].items() if k.startswith("rejected_")) == 0


def test_lockstep_launch_equals_run_mission_with_every_key_of_the_world_in_the_way(tmp_path):
    """Issue 11's keys at once: discs that block radio and sensing, noisy motion tracked in closed loop from
    odometry, and the smoothing chosen by leave-one-out at each decision."""
    s = QUICK.replace(obstacles=((80.0, 80.0, 20.0), (150.0, 125.0, 8.0), (60.0, 140.0, 15.0)),
                      obstacles_block_radio=True, actuation_noise=0.1, odometry_noise=0.1, tracking="closed_loop",
                      rbf_smoothing="auto")
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    assert ref["waypoints"] and ref["shadows"]["blocked_pairs"] > 0 and ref["odometry_error"]["max"] > 0
    assert len(ref["rbf_smoothing_chosen"]) == len(ref["waypoints"]), "every key must bite"
    on_disk = json.loads((tmp_path / "results.json").read_text())
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "controls",
                "odometry", "tracking_error", "odometry_error", "collisions", "shadows", "rbf_smoothing_chosen",
                "first_aware_epoch", "messages", "deliveries", "scenario"):
        assert got[key] == ref[key], key
        assert on_disk[key] == json.loads(json.dumps(ref[key])), key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")


def test_ramping_insiders_under_the_strengthened_robust_lockstep_launch_equals_run_mission(tmp_path):
    """``insider_mode=ramp`` with ``robust``: the insider nodes compute their claims with the same
    ``insider_claim`` from their rx as ``InProcessSwarm`` does from the links, and every sensor node the
    same second-source and rate rules, so the launch is ``run_mission``'s mission, drops included."""
    s = QUICK.replace(robust=True, insiders=3, insider_mode="ramp", max_epochs=40)
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    liars = setup_mission(s).world.insider_ids
    claims = np.array([np.asarray(line["belief"])[liars] for line in read_trace(tmp_path / "ref.jsonl")[1]])
    # The insiders' claims move (not a constant claim), and the rules drop some of what the sensors hear.
    assert np.unique(claims).size > 10 and 0 < claims.max() < s.insider_belief, "must mean something"
    assert ref["implausible_rejected"] > 0 and ref["waypoints"], "the comparison must mean something"
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "messages",
                "deliveries", "implausible_rejected"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")


def test_sparse_listeners_under_robust_lockstep_launch_equal_run_mission(tmp_path, monkeypatch):
    """A sparse swarm (about 1.5 neighbours heard per sensor) with ramping insiders and ``robust``: each sensor
    node counts what it hears and exempts itself from the second-source rule as ``InProcessSwarm`` does."""
    import sensor_agent.trust as trust

    s = Scenario(n_sensors=24, area_width=300.0, area_height=300.0, target=(230.0, 230.0), max_epochs=60,
                 plan_iterations=500, d_bar=6, robot_range=120.0, seed=1, robust=True, insiders=2,
                 insider_mode="ramp")
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    with monkeypatch.context() as m:  # the exemption acts here: without it the sensors drop other claims
        m.setattr(trust, "SPARSE_HEARING", 0.0)
        strict = run_mission(s)
    assert strict["implausible_rejected"] != ref["implausible_rejected"], "the comparison must mean something"
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "messages",
                "deliveries", "implausible_rejected"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")


def test_ramping_insiders_on_two_targets_lockstep_launch_equals_run_mission(tmp_path):
    """K = 2 with ``insider_mode=ramp`` and ``robust``: each insider node claims per channel from that
    channel's rx, and every sensor node applies the second-source and rate rules per channel, as
    ``InProcessSwarm`` does column by column."""
    s = Scenario(n_sensors=50, area_width=220.0, area_height=220.0, robot_range=110.0, max_epochs=200, seed=0,
                 targets=((170.0, 90.0), (60.0, 170.0)), robust=True, insiders=2, insider_mode="ramp",
                 plan_iterations=800, d_bar=6)
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    got = launch(s, LaunchOptions(lockstep=True, processes=2, domain_id=fresh_domain_id()),
                 out=str(tmp_path / "results.json"), trace=str(tmp_path / "ros.jsonl"))
    liars = setup_mission(s).world.insider_ids
    claims = np.array([np.asarray(line["belief"])[liars] for line in read_trace(tmp_path / "ref.jsonl")[1]])
    # Claims that ramp, and differ between the channels (one claim per target, not one for all).
    assert claims.shape[2] == 2 and np.unique(claims).size > 10 and 0 < claims.max() < s.insider_belief
    assert (claims[:, :, 0] != claims[:, :, 1]).any(), "the channels' claims must differ"
    assert ref["implausible_rejected"] > 0 and ref["targets_visited"] == 2, "the comparison must mean something"
    for key in ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "controls",
                "messages", "deliveries", "implausible_rejected", "targets"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
