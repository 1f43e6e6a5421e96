"""Domain leases: no two holders at once, freed on release and on the holder's death (no rclpy)."""

import subprocess
import sys
from pathlib import Path

import pytest

from swarmnav.launch.domains import NoFreeDomain, lease_domain

ROOT = Path(__file__).resolve().parents[3]


def test_a_leased_id_is_not_leased_again_until_released(tmp_path):
    ids = range(100, 110)
    first = lease_domain(104, ids=ids, directory=tmp_path)
    second = lease_domain(104, ids=ids, directory=tmp_path)
    assert (first.id, second.id) == (104, 105)  # the next free one up
    first.release()
    assert not first.held
    first.release()  # idempotent
    with lease_domain(104, ids=ids, directory=tmp_path) as again:
        assert again.id == 104 and again.held
    assert not again.held
    second.release()


def test_the_search_wraps_round_the_range_and_reduces_the_start_into_it(tmp_path):
    ids = range(100, 103)
    held = [lease_domain(102, ids=ids, directory=tmp_path)]
    held.append(lease_domain(102, ids=ids, directory=tmp_path))
    assert [h.id for h in held] == [102, 100]
    assert lease_domain(100 + 3 * 7 + 1, ids=ids, directory=tmp_path).id == 101  # 122 -> 101


def test_a_full_range_is_one_line_naming_the_range_and_the_way_out(tmp_path):
    ids = range(150, 152)
    held = [lease_domain(150, ids=ids, directory=tmp_path) for _ in ids]
    with pytest.raises(NoFreeDomain, match=r"^no free ROS domain in 150-151: every one is leased \(.*\); "
                                           r"give one with --domain-id$"):
        lease_domain(150, ids=ids, directory=tmp_path)
    for h in held:
        h.release()


def test_another_process_holds_its_lease_and_its_death_frees_it(tmp_path):
    code = ("import sys; from swarmnav.launch.domains import lease_domain; "
            f"l = lease_domain(120, ids=range(120, 122), directory={str(tmp_path)!r}); "
            "print(l.id, flush=True); sys.stdin.read()")
    holder = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env={"PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline().split() == ["120"]
        mine = lease_domain(120, ids=range(120, 122), directory=tmp_path)
        assert mine.id == 121
        mine.release()
    finally:
        holder.kill()  # no release: the kernel drops the lock with the process
        holder.wait()
    with lease_domain(120, ids=range(120, 122), directory=tmp_path) as after:
        assert after.id == 120


@pytest.mark.parametrize("ids, message", [
    (range(5, 5), r"ids: expected a non-empty range of step 1, got range\(5, 5\)"),
    (range(0, 10, 2), r"ids: expected a non-empty range of step 1"),
    (range(200, 240), r"ids: domain ids must be in \[0, 232\], got range\(200, 240\)"),
])
def test_bad_ranges_are_refused_by_name(tmp_path, ids, message):
    with pytest.raises(ValueError, match=message):
        lease_domain(0, ids=ids, directory=tmp_path)


def test_the_lock_directory_is_shared_by_every_user(tmp_path):
    where = tmp_path / "locks"
    lease_domain(100, directory=where).release()
    assert where.stat().st_mode & 0o7777 == 0o1777
