"""A launch's or worker's folder outlives its owner only when the owner is killed outright; the next start
removes it, and never a live owner's."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from swarmnav.launch.rundirs import clean_dead, make_run_dir, start_time

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="no /proc here")
ROOT = Path(__file__).resolve().parents[3]


def _owner(tmp_path: Path, kind: str) -> tuple[subprocess.Popen, Path]:
    code = (f"import sys, time; from swarmnav.launch.rundirs import make_run_dir; "
            f"print(make_run_dir({kind!r}, {str(tmp_path)!r}), flush=True); time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    return proc, Path(proc.stdout.readline().strip())


def test_a_sigkilled_owners_folder_is_removed_and_a_live_ones_kept(tmp_path):
    victim, dead = _owner(tmp_path, "worker")
    alive, live = _owner(tmp_path, "run")
    try:
        assert dead.is_dir() and live.is_dir()
        assert dead.name.startswith(f"swarmnav-worker-{victim.pid}-{start_time(victim.pid)}-")
        (dead / "worker-0.json").write_text("{}")  # what a worker's processes leave in it
        assert clean_dead(str(tmp_path)) == [] and dead.is_dir()  # both owners are running
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=30)
        assert dead.is_dir(), "a SIGKILLed process removed its folder"
        assert clean_dead(str(tmp_path)) == [str(dead)]
        assert not dead.exists() and live.is_dir()
    finally:
        for p in (victim, alive):
            p.kill()
            p.wait(timeout=30)
            p.stdout.close()
    assert clean_dead(str(tmp_path)) == [str(live)]


def test_a_reused_pid_does_not_keep_a_dead_owners_folder_and_other_names_are_left_alone(tmp_path):
    me = os.getpid()
    mine = Path(make_run_dir("run", str(tmp_path)))
    # The same pid with another start time: an earlier process of that pid, now dead.
    earlier = tmp_path / f"swarmnav-worker-{me}-{start_time(me) - 1}-abc"
    # Names whose owner cannot be known (an older release's, or not ours) stay.
    others = [tmp_path / "swarmnav-worker-k2j4h1", tmp_path / "swarmnav-run-x", tmp_path / "swarmnav-other-1-2-x"]
    for d in [earlier, *others]:
        d.mkdir()
    (tmp_path / "swarmnav-run-999999999-1-file").write_text("not a folder")
    assert clean_dead(str(tmp_path)) == [str(earlier)]
    assert mine.is_dir() and all(d.is_dir() for d in others)
    assert (tmp_path / "swarmnav-run-999999999-1-file").is_file()


def test_a_run_dir_is_private_and_its_kind_checked(tmp_path):
    path = Path(make_run_dir("worker", str(tmp_path)))
    assert path.stat().st_mode & 0o777 == 0o700
    with pytest.raises(ValueError, match=r"^kind: must be one of run, worker, got 'sensor'$"):
        make_run_dir("sensor", str(tmp_path))


def test_the_dds_profile_of_a_sigkilled_process_is_removed_and_a_live_ones_kept(tmp_path):
    code = ("import time; from swarmnav.launch.launcher import use_tuned_dds_profile; "
            "print(use_tuned_dds_profile({}), flush=True); time.sleep(60)")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(tmp_path)}
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env)
             for _ in range(2)]
    try:
        victim, alive = procs
        dead, live = (Path(p.stdout.readline().strip()) for p in procs)
        assert dead.is_file() and dead.parent == tmp_path and dead.suffix == ".xml"
        assert dead.name.startswith(f"swarmnav-fastdds-{victim.pid}-{start_time(victim.pid)}-")
        (tmp_path / "swarmnav-fastdds-999999999-1-dir").mkdir()  # not a file: not one of ours
        assert clean_dead(str(tmp_path)) == []
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=30)
        assert clean_dead(str(tmp_path)) == [str(dead)]
        assert not dead.exists() and live.is_file() and (tmp_path / "swarmnav-fastdds-999999999-1-dir").is_dir()
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=30)
            p.stdout.close()
