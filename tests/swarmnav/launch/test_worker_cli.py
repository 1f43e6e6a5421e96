"""swarmnav worker and launch --workers remote: sensors started by hand, checked against the world's config."""

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from msgs_json import write_key
from tests.ros_support import fresh_domain_id, ros, start_worker  # noqa: F401 (fixture)
from swarmnav.cli import main
from world_sim.mission.core import MissionCore
from world_sim.mission.results import read_trace
from world_sim.mission.runner import run_mission
from world_sim.node import WorldSimNode
from swarmnav.launch.launcher import LaunchOptions, launch
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission

ROOT = Path(__file__).resolve().parents[3]  # the repository: subprocesses import this tree

pytestmark = pytest.mark.ros

#: The keys a mission's results must share with run_mission's (as the local lockstep test).
SAME = ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory",
        "controls", "first_aware_epoch", "messages", "deliveries", "path_length", "d_bar")


def test_lockstep_launch_with_remote_workers_equals_run_mission(tmp_path):
    key = tmp_path / "swarm.key"
    write_key(key)
    scenario = Scenario(n_sensors=150, max_epochs=60, seed=0)
    ref = run_mission(scenario, trace_path=str(tmp_path / "ref.jsonl"))
    domain = fresh_domain_id()
    from msgs_json.keys import keys_for, load_swarm_key, write_topic_keys

    # The second host holds only its own sensors' topic keys (swarmnav keygen --for sensor:75-149).
    write_topic_keys(tmp_path / "hostb.key", keys_for(load_swarm_key(key), "sensor:75-149"))
    sets = ["--set", "n_sensors=150", "--set", "max_epochs=60", "--seed", "0"]
    # Started before the world: they wait for its config.
    workers = [start_worker("0-74", domain, *sets, "--key", str(key)),
               start_worker("75-149", domain, *sets, "--key", str(tmp_path / "hostb.key"), "--processes", "2")]
    try:
        got = launch(scenario, LaunchOptions(lockstep=True, workers="remote", key_file=str(key), domain_id=domain),
                     trace=str(tmp_path / "ros.jsonl"))
        outs = [w.communicate(timeout=60) for w in workers]
    finally:
        for w in workers:
            w.kill()
    assert ref["waypoints"], "the scenario must reach a decision for the comparison to mean something"
    for k in SAME:
        assert got[k] == ref[k], k
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["launch"]["processes"] == 0 and got["launch"]["sensor_hosts"] == "remote"
    assert got["security"]["key"]["source"] == "file" and got["implausible_rejected"] is None
    assert sum(v for k, v in got["security"]["total"].items() if k.startswith("rejected_")) == 0
    for w, (_, err) in zip(workers, outs):
        assert w.returncode == 0, err
        assert "the world ended the mission" in err and "rejected=0" in err, err
    # Every rx of every epoch reached the hand-started sensors, the detection inside: 1 per sensor and epoch.
    accepted = [int(err.split("accepted=")[1].split()[0]) for _, err in outs]
    assert accepted == [75 * got["epochs"], 75 * got["epochs"]]


def _world(ros, key, **changes):
    setup = setup_mission(Scenario(**{"n_sensors": 30, "d_bar": 5, **changes}))
    core = MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging,
                       d_bar_stats=setup.d_bar_stats, count_implausible=False)
    return ros.add(WorldSimNode(core=core, context=ros.context, parameter_services=False, key=key,
                                discovery_timeout=0))


def test_a_worker_that_disagrees_with_the_world_is_refused_in_one_line(ros, tmp_path):
    from msgs_json import load_key

    right, wrong = tmp_path / "right.key", tmp_path / "wrong.key"
    write_key(right)
    write_key(wrong)
    _world(ros, load_key(right))
    base = ["--set", "n_sensors=30", "--set", "d_bar=5", "--wait", "60"]
    cases = {
        "d_bar": (["--set", "n_sensors=30", "--set", "d_bar=4", "--wait", "60", "--key", str(right)],
                  "d_bar 4 disagrees with the world's 5 (give this worker the world's scenario, or --set d_bar=5)"),
        "key": ([*base, "--key", str(wrong)], f"key {load_key(wrong).fingerprint} disagrees with the world's "
                                              f"{load_key(right).fingerprint} (--key FILE: the launch's key file)"),
        "unsigned": ([*base, "--no-auth"], "the world signs its messages and this worker has no key (--key FILE: "
                                           "the launch's key file)"),
        "scenario": ([*base, "--set", "theta=0.05", "--key", str(right)], "scenario "),
        "ids": (["--key", str(right), *base], "sensor ids 30..31 are beyond the world's 30 sensors (ids 0-29)"),
    }
    procs = {name: start_worker("28-31" if name == "ids" else "0-9", ros.domain_id, *argv)
             for name, (argv, _) in cases.items()}
    assert ros.spin_until(lambda: all(p.poll() is not None for p in procs.values()), timeout=120)
    for name, proc in procs.items():
        _, err = proc.communicate()
        assert proc.returncode == 2, (name, err)
        assert err.startswith(f"swarmnav worker: refused: {cases[name][1]}") and err.count("\n") == 1, (name, err)


def test_two_workers_hosting_one_id_end_the_mission_saying_which(ros):
    """Workers of ids 0-9 and 8-14 (started by hand, overlapping) against a world of 15: both re-send the
    hellos of 8 and 9 until the world answers, so the world hears those ids from two processes in turn."""
    world = _world(ros, None, n_sensors=15)
    sets = ["--set", "n_sensors=15", "--set", "d_bar=5", "--wait", "60", "--no-auth", "--world-gone", "5"]
    procs = [start_worker("0-9", ros.domain_id, *sets), start_worker("8-14", ros.domain_id, *sets)]
    try:
        assert ros.spin_until(world.done.done, timeout=120)
        outs = [p.communicate(timeout=60) for p in procs]
    finally:
        for p in procs:
            p.kill()
    reason = world.results["reason"]
    assert re.fullmatch(r"sensor [89] is hosted twice: its hellos come in turn from (\S+/\d+-[0-9a-f]{4}) and "
                        r"(?!\1)(\S+/\d+-[0-9a-f]{4}) \(start each sensor id on one worker only\)", reason), reason
    assert not world.results["success"] and world.results["epochs"] == 0
    for p, (_, err) in zip(procs, outs):
        assert "the world ended the mission" in err, err


def test_a_second_worker_started_mid_mission_for_ids_already_hosted_ends_it_saying_which():
    """A worker of 10-12 joins a running mission of 15 (0-14 on another worker): the newcomers' hellos move
    those ids to its process, then both processes answer the next epoch, and the world hears it twice."""
    domain = fresh_domain_id()
    scenario = Scenario(n_sensors=15, latency=0.2, max_epochs=600, seed=0)
    sets = ["--set", "n_sensors=15", "--set", "latency=0.2", "--set", "max_epochs=600", "--seed", "0",
            "--no-auth", "--world-gone", "5"]
    procs = [start_worker("0-14", domain, *sets)]

    def join(p: dict) -> None:
        if p["epoch"] == 3:
            procs.append(start_worker("10-12", domain, *sets))

    try:
        got = launch(scenario, LaunchOptions(lockstep=True, workers="remote", auth=False, domain_id=domain),
                     progress=join)
        for p in procs:
            p.communicate(timeout=60)
    finally:
        for p in procs:
            p.kill()
    assert len(procs) == 2
    # Which of the two it says depends on whether the newcomer's hello got through before its first answer.
    assert re.fullmatch(r"sensor 1[0-2] is hosted twice: it answered epoch \d+ twice, unasked, (after its hellos "
                        r"moved from (\S+/\d+-[0-9a-f]{4}) to (?!\2)(\S+/\d+-[0-9a-f]{4})|and 2 publishers are "
                        r"on its tx topic) \(start each sensor id on one worker only\)", got["reason"]), (got["reason"], got["transport"]["ignored"], [p.returncode for p in procs])
    assert not got["success"] and 3 < got["epochs"] < 600


def test_a_worker_with_no_world_says_so_and_its_flags_are_checked(capfd, tmp_path, monkeypatch):
    import tempfile

    from swarmnav.launch.rundirs import start_time

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    # A folder of a worker killed outright (this pid at another start time: an earlier, dead process).
    left = tmp_path / f"swarmnav-worker-{os.getpid()}-{start_time(os.getpid()) - 1}-x"
    left.mkdir()
    domain = fresh_domain_id()
    t0 = time.monotonic()
    assert main(["worker", "--ids", "0-4", "--domain-id", str(domain), "--no-auth", "--wait", "1",
                 "--set", "n_sensors=5"]) == 1
    assert capfd.readouterr().err == f"swarmnav worker: no world on domain {domain} after 1 s\n"
    assert not list(tmp_path.glob("swarmnav-worker-*")), "a worker's folder was left behind"
    assert time.monotonic() - t0 < 60
    for argv, message in (
            (["--ids", "0-4", "--domain-id", "1"], "--key FILE or --no-auth: say which key the launch uses (its "
                                                   "--key), or that it runs unsigned"),
            (["--ids", "4-0", "--domain-id", "1", "--no-auth"], "--ids: ids: bad range '4-0' in '4-0'"),
            (["--ids", "0-4", "--domain-id", "1", "--no-auth", "--processes", "0"], "--processes: must be >= 1, got 0"),
            (["--ids", "0-4", "--domain-id", "1", "--no-auth", "--params", "a.yaml", "--scenario", "b.yaml"],
             "--params: give either --params or --scenario, not both"),
            (["--ids", "0-4", "--domain-id", "1", "--no-auth", "--discovery-server", "1.2.3.4:5"],
             "--discovery-server: give it with --discovery server")):
        assert main(["worker", *argv]) == 2
        assert capfd.readouterr().err == f"swarmnav: error: {message}\n"


def test_a_worker_whose_topic_keys_miss_one_of_its_sensors_is_refused_in_one_line(tmp_path):
    """Least privilege and remote workers together: keygen --for sensor:0-4 does not make a worker of 0-5."""
    from msgs_json.keys import keys_for, write_key, write_topic_keys

    master = write_key(tmp_path / "swarm.key")
    write_topic_keys(tmp_path / "w.key", keys_for(master, "sensor:0-4"))
    proc = subprocess.run([sys.executable, "-m", "swarmnav.cli", "worker", "--ids", "0-5", "--domain-id", "7",
                           "--key", str(tmp_path / "w.key")], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("swarmnav: error: --key: key file ") and "holds no key for topic sensors/s5/" in \
        proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
