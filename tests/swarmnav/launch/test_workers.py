"""swarmnav.launch.workers: shares of sensors, crash picks, summed reports, and what happens when a worker exits."""

import io
import os
import json
import sys

import pytest

from swarmnav.launch.workers import (Worker, WorkerPool, crash_ids, drop_key_files, make_workers, split_ids,
                                   sum_worker_stats, worker_env)
from world_sim.sim.scenario import Scenario


@pytest.mark.parametrize("n, processes", [(5, 2), (2, 4), (1, 1), (150, 2), (1000, 7)])
def test_split_ids_are_contiguous_nearly_equal_and_never_empty(n, processes):
    shares = split_ids(n, processes)
    assert [i for share in shares for i in share] == list(range(n))
    assert len(shares) == min(n, processes)
    sizes = [len(s) for s in shares]
    assert min(sizes) >= 1 and max(sizes) - min(sizes) <= 1


@pytest.mark.parametrize("n, processes, match", [(0, 2, r"^n: must be >= 1, got 0$"),
                                                 (5, 0, r"^processes: must be >= 1, got 0$")])
def test_split_ids_checks_its_arguments(n, processes, match):
    with pytest.raises(ValueError, match=match):
        split_ids(n, processes)


def test_crash_ids_are_round_f_n_distinct_seeded_sensors():
    s = Scenario(n_sensors=20, seed=0, failure_fraction=0.3)
    ids = crash_ids(s)
    assert len(ids) == 6 and ids == sorted(set(ids)) and all(0 <= i < 20 for i in ids)
    assert crash_ids(s) == ids
    assert crash_ids(s.replace(seed=1)) != ids
    assert crash_ids(s.replace(failure_fraction=0.0)) == []


def test_sum_worker_stats_adds_what_the_workers_reported(tmp_path):
    a, b, missing, broken = (tmp_path / n for n in ("a.json", "b.json", "missing.json", "broken.json"))
    a.write_text(json.dumps({"accepted": 5, "rejected_forged": 1, "reasons": {"x": 1, "b": 2}, "stale": 2}))
    b.write_text(json.dumps({"accepted": 7, "reasons": {"x": 3}, "implausible_rejected": 4}))
    broken.write_text("{not json")
    got = sum_worker_stats([str(a), str(b), str(missing), str(broken)])
    assert (got["accepted"], got["rejected_forged"], got["stale"], got["implausible_rejected"]) == (12, 1, 2, 4)
    assert got["reasons"] == {"b": 2, "x": 4} and list(got["reasons"]) == ["b", "x"]
    assert got["reported_by"] == "2 of 4 workers" and got["complete"] is False
    assert sum_worker_stats([str(a)])["complete"] is True


class _World:
    """What WorkerPool.supervise uses of the world node."""

    def __init__(self):
        self.results = None
        self.interrupted, self.dead = [], []

    def interrupt(self, reason):
        self.interrupted.append(reason)

    def mark_dead(self, ids, reason):
        self.dead.append((list(ids), reason))


def _exiting(ids, index=0, code=3):
    return Worker(index=index, ids=ids, argv=[sys.executable, "-c", f"raise SystemExit({code})"], env={},
                  stats_file="unused.json")


def _exit(pool):
    for w in pool.workers:
        if w.proc is not None:
            w.proc.wait(timeout=30)


def test_a_worker_is_restarted_up_to_max_restarts_then_ends_the_mission():
    out = io.StringIO()
    pool = WorkerPool([_exiting([0, 1, 2, 5])], restart="on-failure", max_restarts=1, worker_loss="fail", stream=out)
    world = _World()
    pool.start()
    _exit(pool)
    pool.supervise(world)
    w = pool.workers[0]
    assert (w.restarts, w.exits, world.interrupted, pool.failed) == (1, [3], [], [])
    assert out.getvalue() == ("worker 0 (sensors 0-2, 5) exited with code 3; restarting it (1/1), its sensors "
                              "resume from belief 0\n")
    assert pool.restarted
    _exit(pool)  # the restarted one exits too: no restart left
    pool.supervise(world)
    assert w.exits == [3, 3] and world.interrupted == ["worker failed"] and world.dead == []
    assert pool.failed == ["worker 0 (sensors 0-2, 5) exited with code 3"]
    assert out.getvalue().endswith("\nworker 0 (sensors 0-2, 5) exited with code 3\n")
    assert pool.report() == [{"sensors": "0-2,5", "exit_codes": [3, 3], "restarts": 1}]


def test_with_worker_loss_continue_a_lost_worker_has_its_sensors_marked_dead():
    out = io.StringIO()
    pool = WorkerPool([_exiting([0, 1]), _exiting([2, 3], index=1, code=0)], restart="never", max_restarts=3,
                      worker_loss="continue", stream=out)
    world = _World()
    pool.start()
    _exit(pool)
    pool.supervise(world)
    assert world.interrupted == []
    assert world.dead == [([0, 1], "worker 0 (sensors 0-1) exited with code 3"),
                          ([2, 3], "worker 1 (sensors 2-3) exited with code 0")]
    assert all(w.proc is None for w in pool.workers) and not pool.restarted
    assert "worker 0 (sensors 0-1) exited with code 3; the mission goes on without its sensors\n" in out.getvalue()
    pool.supervise(world)  # gone for good: not reported twice
    assert len(world.dead) == 2 and len(pool.failed) == 2


def test_exits_after_the_mission_ended_are_ignored_and_kill_ends_a_running_worker():
    pool = WorkerPool([_exiting([0])], restart="never", max_restarts=3, worker_loss="fail", stream=io.StringIO())
    world = _World()
    world.results = {"reason": "reached"}
    pool.start()
    _exit(pool)
    pool.supervise(world)
    assert (pool.workers[0].exits, world.interrupted, pool.failed) == ([], [], [])
    sleeper = Worker(index=0, ids=[0], argv=[sys.executable, "-c", "import time; time.sleep(60)"], env={},
                     stats_file="unused.json")
    sleeper.start()
    sleeper.kill(grace=5.0)
    assert sleeper.proc.poll() is not None


def test_worker_env_sets_the_domain_and_passes_the_users_discovery_settings_through():
    base = {"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": "10.0.0.2;h.lan",
            "ROS_LOCALHOST_ONLY": "0", "FASTRTPS_DEFAULT_PROFILES_FILE": "/tmp/p.xml", "SWARMNAV_KEY": "ab" * 16,
            "PYTHONPATH": "/elsewhere"}
    env = worker_env(143, base)
    assert env["ROS_DOMAIN_ID"] == "143"
    for name in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY",
                 "FASTRTPS_DEFAULT_PROFILES_FILE"):
        assert env[name] == base[name], name
    assert "SWARMNAV_KEY" not in env  # the workers get this run's key explicitly
    assert env["PYTHONPATH"].endswith(":/elsewhere") and base["ROS_DOMAIN_ID"] == "7"  # base left alone


def test_each_worker_gets_a_0600_key_file_with_its_own_sensors_topic_keys_only(tmp_path):
    from msgs_json import SwarmKey
    from msgs_json.keys import TopicKeys, keys_for, load_key

    swarm = SwarmKey(bytes(range(32)))
    workers = make_workers(Scenario(n_sensors=10), processes=3, domain=150, run_dir=str(tmp_path), key=swarm,
                           insiders=set(), crashing=[], env={})
    for w, label in zip(workers, ("sensor:0-3", "sensor:4-6", "sensor:7-9")):
        assert w.argv[w.argv.index("--key-file") + 1] == w.key_file
        assert oct(os.stat(w.key_file).st_mode & 0o777) == "0o600"
        got = load_key(w.key_file)
        assert isinstance(got, TopicKeys) and got == keys_for(swarm, label)
        assert bytes(range(32)).hex() not in open(w.key_file).read()  # never the swarm key itself
    drop_key_files(workers)
    assert sorted(os.listdir(tmp_path)) == []
    plain = make_workers(Scenario(n_sensors=4), processes=2, domain=150, run_dir=str(tmp_path), key=None,
                         insiders=set(), crashing=[], env={})
    assert all("--no-auth" in w.argv and w.key_file is None for w in plain) and os.listdir(tmp_path) == []


def test_the_workers_are_started_at_the_launchers_console_level(tmp_path):
    def flags(**kw):
        (w,) = make_workers(Scenario(n_sensors=2), processes=1, domain=150, run_dir=str(tmp_path), key=None,
                            insiders=set(), crashing=[], env={}, **kw)
        return w.argv[w.argv.index("--log-level") + 1:][:1] if "--log-level" in w.argv else []

    assert flags() == [] and flags(log_level="warn") == ["warn"]
    # What the launcher passes: its own level, "warn" once `launch --quiet` lowered it.
    code = ("from swarmnav.launch.launcher import console_level, quiet_ros_logs; a = console_level(); "
            "quiet_ros_logs(True); print(a, console_level())")
    import subprocess

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         cwd=os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(__file__)))))
    assert (out.returncode, out.stdout) == (0, "info warn\n"), out.stderr
