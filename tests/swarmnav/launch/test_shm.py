"""A process killed outright leaves Fast DDS shared memory behind; the next start removes it, and only it."""

import fcntl
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support import fresh_domain_id
from swarmnav.launch.shm import TOOL, clean_zombies

pytestmark = [pytest.mark.ros, pytest.mark.skipif(not TOOL.is_file() or not Path("/dev/shm").is_dir(),
                                                  reason="no Fast DDS shm tool or no /dev/shm here")]
SHM = Path("/dev/shm")


def _locked(path: Path) -> bool:
    """Fast DDS's rule: a lock file a live owner holds cannot be locked by another."""
    try:
        with open(path, "rb") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(fh, fcntl.LOCK_UN)
        return False
    except OSError:
        return True


def test_segments_of_a_sigkilled_node_are_removed_at_the_next_start_and_live_ones_kept():
    before = set(os.listdir(SHM))
    code = ("import time, rclpy; from rclpy.context import Context; c = Context(); "
            f"rclpy.init(context=c, domain_id={fresh_domain_id()}); "
            "n = rclpy.create_node('shm_victim', context=c); print('up', flush=True); time.sleep(60)")
    victim = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert victim.stdout.readline().strip() == "up"
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not {f for f in set(os.listdir(SHM)) - before
                                                   if f.startswith("fastrtps_") and f.endswith("_el")}:
            time.sleep(0.1)
        mine = sorted(f for f in set(os.listdir(SHM)) - before if f.startswith("fastrtps_") and f.endswith("_el"))
        assert mine, "the node made no shared-memory segment"
        assert clean_zombies() >= 0 and all((SHM / f).exists() for f in mine), "a live node's files were removed"
    finally:
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=30)
    zombies = [f for f in mine if (SHM / f).exists() and not _locked(SHM / f)]
    assert zombies, "SIGKILL left nothing behind to clean"
    assert clean_zombies() >= len(zombies) // 2
    assert not [f for f in zombies if (SHM / f).exists() or (SHM / f[:-3]).exists()]


def test_an_empty_port_left_by_a_creator_killed_before_sizing_it_is_removed_once_a_minute_old(tmp_path):
    """Such a file has no lock file, so Fast DDS's rule keeps it, and every participant that opens that port
    waits for it for ever; a port being created right now is empty for microseconds only."""
    from swarmnav.launch.shm import clean_unfinished

    files = {"fastrtps_port7007": b"", "fastrtps_port7008": b"x" * 52, "fastrtps_3fa1_el": b"",
             "fastrtps_port7009": b"", "other_file": b"", "fastrtps_segment": b""}
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    now = time.time()
    for name in ("fastrtps_port7007", "fastrtps_3fa1_el", "other_file", "fastrtps_segment"):
        os.utime(tmp_path / name, (now - 120, now - 120))
    assert clean_unfinished(tmp_path, now=now) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fastrtps_3fa1_el", "fastrtps_port7008",
                                                           "fastrtps_port7009", "other_file"]
    assert clean_unfinished(tmp_path / "missing", now=now) == 0
