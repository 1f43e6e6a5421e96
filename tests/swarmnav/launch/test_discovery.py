"""--discovery server: a Fast DDS Discovery Server started and stopped by the launch; the mission equals run."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.ros_support import fresh_domain_id
from world_sim.mission.results import read_trace
from world_sim.mission.runner import run_mission
from swarmnav.launch import launcher
from swarmnav.launch.discovery import DiscoveryServer, DiscoveryServerError, parse_server, server_command
from swarmnav.launch.launcher import LaunchError, LaunchOptions, launch
from world_sim.sim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[3]

pytestmark = pytest.mark.ros


def _servers() -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if b"fast-discovery-server" in Path(f"/proc/{entry}/cmdline").read_bytes():
                    out.append(int(entry))
            except OSError:
                continue
    return out


def test_a_launch_under_a_discovery_server_equals_run_and_stops_its_server(tmp_path):
    before = set(_servers())
    ref = run_mission(Scenario(n_sensors=60, max_epochs=40, seed=2), trace_path=str(tmp_path / "ref.jsonl"))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("ROS_DISCOVERY_SERVER", None)
    # A process of its own: Fast DDS reads ROS_DISCOVERY_SERVER once per process, at its first participant.
    proc = subprocess.run([sys.executable, "-m", "swarmnav.cli", "launch", "--lockstep", "--discovery", "server",
                           "--set", "n_sensors=60", "--set", "max_epochs=40", "--seed", "2", "--domain-id",
                           str(fresh_domain_id()), "--out", str(tmp_path / "r.json"), "--trace",
                           str(tmp_path / "ros.jsonl")], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode in (0, 1), proc.stderr
    got = json.loads((tmp_path / "r.json").read_text())
    for k in ("success", "reason", "epochs", "waypoints", "trajectory", "messages", "deliveries"):
        assert got[k] == json.loads(json.dumps(ref[k])), k
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    address = got["launch"]["discovery_server"]
    assert parse_server(address)[0] == "127.0.0.1"
    assert f"discovery server {address}" in proc.stderr
    assert set(_servers()) <= before  # stopped with the launch


def test_clients_of_a_server_are_seen_by_a_super_client_only(tmp_path):
    """What the server changes: a participant of simple discovery no longer sees the swarm; a super client does."""
    probe = ("import rclpy, sys, time\nfrom rclpy.context import Context\nc = Context()\n"
             "rclpy.init(context=c, domain_id=int(sys.argv[1]))\nn = rclpy.create_node('probe', context=c)\n"
             "time.sleep(4)\nprint(len([t for t, _ in n.get_topic_names_and_types() if t.startswith('/sensors')]))")
    # Above the 100-199 that every launch and test here picks from: a simple probe hears every swarm on its domain.
    domain = 200 + (os.getpid() + int(time.time())) % 33
    with DiscoveryServer() as server:
        env = {**os.environ, "PYTHONPATH": str(ROOT), "ROS_DISCOVERY_SERVER": server.address}
        host = subprocess.Popen([sys.executable, "-m", "sensor_agent.host", "--ids", "0-9", "--scenario-json",
                                 '{"theta": 0.02, "d_bar": 5}', "--domain-id", str(domain), "--no-auth"], env=env)
        try:
            time.sleep(2)
            seen = {}
            for label, extra in (("simple", {}), ("super", {"ROS_DISCOVERY_SERVER": server.address,
                                                            "ROS_SUPER_CLIENT": "TRUE"})):
                penv = {k: v for k, v in os.environ.items() if k != "ROS_DISCOVERY_SERVER"}
                out = subprocess.run([sys.executable, "-c", probe, str(domain)], env={**penv, **extra},
                                     capture_output=True, text=True, timeout=60)
                seen[label] = int(out.stdout.split()[-1])
        finally:
            host.terminate()
            host.wait(timeout=10)
    assert seen == {"simple": 0, "super": 30}  # 10 sensors x tx, rx, detect


def test_a_second_protocol_in_one_process_is_refused(monkeypatch):
    monkeypatch.setattr(launcher, "_process_discovery", "simple")
    with pytest.raises(LaunchError, match=r"^discovery: 'server' after a 'simple' launch in this process: Fast DDS "
                                          r"reads ROS_DISCOVERY_SERVER once per process; launch it from a new process$"):
        launch(Scenario(n_sensors=5), LaunchOptions(discovery="server"))


def test_the_server_binary_is_the_wheels_and_a_bad_address_is_one_line(monkeypatch):
    argv, env = server_command("127.0.0.1", 11811, {"FASTRTPS_DEFAULT_PROFILES_FILE": "x.xml"})
    assert Path(argv[0]).name == "fast-discovery-server" and argv[1:] == ["-i", "0", "-l", "127.0.0.1", "-p", "11811"]
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in env and "ros_fastrtps.libs" in env["LD_LIBRARY_PATH"]
    with pytest.raises(ValueError, match=r"^expected IPV4_ADDRESS:PORT, e\.g\. 127\.0\.0\.1:11811, got 'x:1'$"):
        parse_server("x:1")
    from swarmnav.launch import discovery

    monkeypatch.setattr(discovery, "server_binary", lambda: Path("/bin/false"))  # a server that exits at once
    with pytest.raises(DiscoveryServerError, match=r"^fast-discovery-server on 127\.0\.0\.1:11811 did not start: "
                                                   r"no output$"):
        DiscoveryServer("127.0.0.1:11811").start(timeout=10)
