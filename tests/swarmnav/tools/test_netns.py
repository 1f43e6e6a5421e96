"""Three hosts as network namespaces on one bridge: the swarm across them equals run; a host lost and found.

Skipped, with the reason, where namespaces cannot be made (not root); CI here runs as root.
"""

import json
import subprocess
import sys

import pytest

from world_sim.mission.results import read_trace
from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import Scenario
from swarmnav.tools.netns import NetnsHosts, namespaces_unavailable

# Real ROS systems in the namespaces (subprocesses).
pytestmark = pytest.mark.ros

_UNAVAILABLE = namespaces_unavailable()
needs_netns = pytest.mark.skipif(_UNAVAILABLE is not None, reason=f"no network namespaces: {_UNAVAILABLE}")


def _root_links() -> set[str]:
    out = json.loads(subprocess.run(["ip", "-j", "link", "show"], capture_output=True, text=True, check=True).stdout)
    return {link["ifname"] for link in out}


def _netns() -> set[str]:
    return set(subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout.split())


@needs_netns
def test_hosts_are_namespaces_of_their_own_and_leave_nothing_behind():
    links, spaces = _root_links(), _netns()
    with NetnsHosts(("world", "hosta")) as net:
        assert _root_links() == links  # nothing in the machine's own namespace: traffic stays on the hosts'
        world, a = net.hosts["world"], net.hosts["hosta"]
        assert world.address.rsplit(".", 1)[0] == a.address.rsplit(".", 1)[0] == net.subnet.rsplit(".", 1)[0]
        assert {world.netns, a.netns, net.switch} <= _netns()
        assert _reach(net, "hosta", world.address)
        # Shared memory cannot bridge them: each host has a /dev/shm of its own.
        marker = net.start("world", ["sh", "-c", "touch /dev/shm/swarmnav-marker && ls /dev/shm"],
                           stdout=subprocess.PIPE, text=True)
        assert "swarmnav-marker" in marker.communicate(timeout=30)[0]
        look = net.start("hosta", ["ls", "/dev/shm"], stdout=subprocess.PIPE, text=True)
        assert "swarmnav-marker" not in look.communicate(timeout=30)[0]
        net.link("hosta", up=False)
        assert not _reach(net, "hosta", world.address)
        net.link("hosta", up=True)
        assert _reach(net, "hosta", world.address)
    assert _netns() == spaces and _root_links() == links


def _reach(net, name, address) -> bool:
    """Whether host ``name`` reaches a UDP echo on ``address`` (on the host that owns it) within 3 s."""
    owner = next(h.name for h in net.hosts.values() if h.address == address)
    echo = net.start(owner, [sys.executable, "-c", "import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM);"
                             f" s.bind(('{address}', 40404)); s.settimeout(10); d, a = s.recvfrom(9); s.sendto(d, a)"],
                     stderr=subprocess.DEVNULL)
    probe = net.start(name, [sys.executable, "-c", "import socket, time; s = socket.socket(socket.AF_INET, "
                             "socket.SOCK_DGRAM); s.settimeout(0.2)\nfor _ in range(15):\n    try:\n"
                             f"        s.sendto(b'hi', ('{address}', 40404)); s.recvfrom(9); raise SystemExit(0)\n"
                             "    except OSError:\n        time.sleep(0.0)\nraise SystemExit(1)"],
                      stderr=subprocess.DEVNULL)
    ok = probe.wait(timeout=30) == 0
    echo.kill()
    echo.wait()
    return ok


def test_host_names_are_checked():
    with pytest.raises(ValueError, match=r"^names: expected distinct alphanumeric names of at most 8 characters, "
                                         r"got \['a', 'a'\]$"):
        NetnsHosts(("a", "a"))


@needs_netns
def test_a_lockstep_mission_on_three_hosts_equals_run(tmp_path):
    from swarmnav.tools.netns_demo import three_host_mission

    info = three_host_mission(["--seed", "0", "--set", "max_epochs=200"], n_sensors=150, split=75,
                              out_dir=tmp_path)
    assert info["exit"] == {"world": 0, "hosta": 0, "hostb": 0}, info["logs"]
    ref = run_mission(Scenario(n_sensors=150, seed=0, max_epochs=200), trace_path=str(tmp_path / "ref.jsonl"))
    got = info["results"]
    assert ref["success"] and ref["waypoints"]
    for k in ("success", "reason", "epochs", "waypoints", "trajectory", "controls", "messages", "deliveries",
              "path_length", "first_aware_epoch"):
        assert got[k] == json.loads(json.dumps(ref[k])), k
    assert read_trace(info["trace"]) == read_trace(tmp_path / "ref.jsonl")
    # The sensors' traffic crossed the links (UDP): every host's link carried megabytes.
    for name in ("world", "hosta", "hostb"):
        assert info["hosts"][name]["rx_bytes"] > 1_000_000 and info["hosts"][name]["tx_bytes"] > 1_000_000, name
    for name in ("hosta", "hostb"):
        assert "the world ended the mission (reached)" in info["logs"][name]


@needs_netns
def test_a_host_lost_mid_mission_is_dead_and_stays_dead_when_it_comes_back(tmp_path):
    from swarmnav.tools.netns_demo import three_host_mission

    # Each epoch's deliveries 50 ms late (latency, ROS only: lockstep results are unchanged by it), so the ~180
    # epochs after the deaths outlast the link's 8 s down however fast the machine: unpaced, a quiet machine ran
    # them in under 5 s and the mission ended before the link came back.
    info = three_host_mission(["--seed", "0", "--set", "max_epochs=600", "--set", "latency=0.05"], n_sensors=150,
                              split=75, out_dir=tmp_path, link_down=(10, 8.0), dead_after=3.0)
    assert info["exit"] == {"world": 0, "hosta": 0, "hostb": 0}, info["logs"]
    r, link = info["results"], info["link"]
    assert r["success"] and r["reason"] == "reached"
    t = r["transport"]
    # Every sensor of hostb, and only those, marked dead after 3 s of silence while the link was down (in one
    # batch or a few: their last answers came at slightly different times).
    assert t["dead_total"] == 75, t["dead"]
    assert sorted(i for d in t["dead"] for i in d["ids"]) == list(range(75, 150)), t["dead"]
    assert {d["reason"] for d in t["dead"]} == {"silent for 3 s"}
    assert not link["mission_over_before_up"]
    assert all(link["down_at_epoch"] <= d["epoch"] <= link["up_at_epoch"] for d in t["dead"]), (link, t["dead"])
    # Back on the network, they hear the epochs again and answer, and the world ignores them: death is final.
    assert t["ignored"].get("tx:dead", 0) > 0
    assert "the world ended the mission (reached)" in info["logs"]["hostb"]
