"""world_sim.live.foxglove: the live view over the Foxglove WebSocket protocol, watched by a real client."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tests.world_sim.live.foxglove_client import SUBPROTOCOL, FoxgloveClient
from world_sim.live.foxglove import POINT_FIELDS, TOPICS, FoxgloveView, ViewError, check_port
from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[3]
# A small mission that reaches its target in a few dozen epochs, with two waypoints.
SMALL = {"area_width": 200, "area_height": 200, "target": [150, 120], "n_sensors": 60, "max_epochs": 100,
         "robot_range": 120, "d_bar_epochs": 20}
SMALL_ARGS = [a for k, v in SMALL.items() for a in ("--set", f"{k}={v}".replace(" ", ""))]


def start_watched(argv: list[str]) -> tuple[subprocess.Popen, str]:
    """A ``swarmnav`` subprocess serving on a free port, and the URL it said it serves on."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "swarmnav.cli", *argv, "--foxglove", "0", "--quiet"], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()
    m = re.search(r"ws://127\.0\.0\.1:(\d+)", line)
    if m is None:
        proc.kill()
        raise AssertionError(f"no serving line: {line!r} {proc.communicate()}")
    return proc, m.group(0)


def watch(argv: list[str], topics: list[str]) -> tuple[FoxgloveClient, list, subprocess.CompletedProcess]:
    proc, url = start_watched(argv)
    try:
        with FoxgloveClient(url) as client:
            client.read_advertised(set(TOPICS))
            client.subscribe(topics)
            got = client.receive(timeout=120)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    return client, got, subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def test_a_run_watched_over_websocket():
    client, got, proc = watch(["run", *SMALL_ARGS, "--epoch-rate", "15"],
                              ["/world/swarm", "/world/robot_pose", "/robot/plan", "/tf", "/mission/status"])
    assert proc.returncode == 0, proc.stderr
    assert "success=True" in proc.stdout
    assert client.subprotocol == SUBPROTOCOL
    assert "time" in client.server_info["capabilities"]
    assert {t: c["schemaName"] for t, c in client.channels.items()} == TOPICS
    assert {c["encoding"] for c in client.channels.values()} == {"protobuf"}
    by_topic: dict[str, list] = {}
    for topic, log_time, msg in got:
        by_topic.setdefault(topic, []).append((log_time, msg))
    print({t: len(v) for t, v in by_topic.items()}, "time messages:", len(client.times))

    clouds = by_topic["/world/swarm"]
    assert len(clouds) >= 3
    for _, cloud in clouds:
        assert cloud["frame_id"] == "world"
        assert [f["name"] for f in cloud["fields"]] == list(POINT_FIELDS) == ["x", "y", "z", "belief"]
        assert cloud["point_stride"] == 16
        pts = np.frombuffer(cloud["data"], dtype="<f4").reshape(-1, 4)
        assert pts.shape[0] == SMALL["n_sensors"]
        assert np.all((pts[:, 0] >= 0) & (pts[:, 0] <= 200) & (pts[:, 1] >= 0) & (pts[:, 1] <= 200))
        assert np.all((pts[:, 3] >= 0) & (pts[:, 3] <= 1))
    assert pts[:, 3].max() > 0  # by the end, the swarm believes in the target somewhere

    poses = by_topic["/world/robot_pose"]
    assert {p["frame_id"] for _, p in poses} == {"world"}
    last = poses[-1][1]["pose"]["position"]
    assert np.hypot(last["x"] - 150, last["y"] - 120) <= 20  # the mission ended within epsilon
    stamps = [t for t, _ in poses]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)  # one pose per epoch, sim time

    plans = [p for _, p in by_topic["/robot/plan"] if p["poses"]]
    assert plans and {p["frame_id"] for p in plans} == {"odom"}

    tf = by_topic["/tf"][-1][1]["transforms"]
    world_odom = next(t for t in tf if t["parent_frame_id"] == "world")
    assert world_odom["child_frame_id"] == "odom"
    assert world_odom.get("translation", {}) == {} and world_odom["rotation"] == {"w": 1.0}

    status = [m["message"] for _, m in by_topic["/mission/status"]]
    assert status[-1].startswith("mission over after") and status[-1].endswith("reached")


def test_views_argument_checks_and_a_port_in_use():
    s = Scenario()
    with pytest.raises(ValueError, match=r"port: expected an integer in \[0, 65535\]"):
        FoxgloveView(port=70000, scenario=s)
    with pytest.raises(ValueError, match="scenario: expected a Scenario, got dict"):
        FoxgloveView(port=0, scenario={})
    with pytest.raises(ValueError, match="epoch_rate_hz: must be > 0"):
        FoxgloveView(port=0, scenario=s, epoch_rate_hz=0)
    with pytest.raises(ValueError, match="--foxglove: expected an integer"):
        check_port(True, "--foxglove")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(ViewError, match=f"cannot serve the live view on 127.0.0.1:{port}: .*in use"):
            FoxgloveView(port=port, scenario=s)


@pytest.mark.parametrize("argv, message", [
    (["--foxglove", "65536"], r"--foxglove: expected an integer in \[0, 65535\]"),
    (["--epoch-rate", "5"], "--epoch-rate: paces a watched run; give it with --foxglove PORT"),
    (["--foxglove", "0", "--epoch-rate", "0"], "--epoch-rate: must be > 0, got 0"),
])
def test_cli_refuses_bad_live_options_before_any_work(argv, message, tmp_path):
    out = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, "-m", "swarmnav.cli", "run", "--quiet", "--out", str(out), *argv],
                          cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert re.search(message, proc.stderr) and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_port_in_use_is_one_line_before_any_work(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = subprocess.run([sys.executable, "-m", "swarmnav.cli", "run", "--quiet", "--out",
                               str(tmp_path / "r.json"), "--foxglove", str(port)], cwd=ROOT,
                              env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"swarmnav: error: --foxglove: cannot serve the live view on 127.0.0.1:{port}")
    assert len(proc.stderr.strip().splitlines()) == 1 and not (tmp_path / "r.json").exists()


class _Clock:
    """A fake clock that advances only when slept (pacing without timing the machine)."""

    def __init__(self) -> None:
        self.now, self.slept = 0.0, []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept.append(seconds)
        self.now += seconds


def test_view_paces_each_epoch_and_leaves_the_mission_unchanged():
    s = Scenario(**SMALL)
    clock = _Clock()
    view = FoxgloveView(port=0, scenario=s, epoch_rate_hz=20.0, linger_s=0.25, sleep=clock.sleep, clock=clock)
    watched = run_mission(s, observers=[view])
    plain = run_mission(s)
    assert view.closed
    for key in ("epochs", "waypoints", "trajectory", "controls", "success", "reason"):
        assert watched[key] == plain[key], key
    # The first epoch starts the schedule; every later one waits a full period; close lingers once.
    assert_allclose(clock.slept[:-1], [0.05] * (watched["epochs"] - 1))
    assert_allclose(clock.slept[-1], 0.25)
    view.close(watched)  # a second close is a no-op
    assert clock.slept[-1] == 0.25 and len(clock.slept) == watched["epochs"]


class _Recorder:
    def __init__(self) -> None:
        self.actions, self.closed_with = [], []

    def see(self, action) -> None:
        self.actions.append(type(action).__name__)

    def close(self, results) -> None:
        self.closed_with.append(results)


def test_run_mission_gives_observers_every_action_then_the_results():
    rec = _Recorder()
    out = run_mission(Scenario(**SMALL), observers=[rec])
    assert rec.closed_with == [out]
    assert rec.actions[0] == "AskNavigator" and rec.actions[-1] == "Finish"
    assert rec.actions.count("EpochRecord") == out["epochs"]
    assert rec.actions.count("Decided") == out["waiting_epochs"] + len(out["waypoints"])


def test_server_speaks_foxglove_sdk_v1_only():
    # What the README says of the viewers: one that offers only the old name is refused at the handshake.
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    view = FoxgloveView(port=0, scenario=Scenario(), linger_s=0)
    try:
        with pytest.raises(InvalidStatus, match="HTTP 400"):
            with connect(view.url, subprotocols=["foxglove.websocket.v1"], open_timeout=10):
                pass
        with connect(view.url, subprotocols=["foxglove.websocket.v1", SUBPROTOCOL], open_timeout=10) as ws:
            assert ws.subprotocol == SUBPROTOCOL
    finally:
        view.close()


def test_the_end_is_announced_before_the_server_closes():
    view = FoxgloveView(port=0, scenario=Scenario(), linger_s=0.2)
    with FoxgloveClient(view.url) as client:
        client.read_advertised(set(TOPICS))
        view.close({"epochs": 7, "success": True, "reason": "reached"})
        client.receive(timeout=5)
        close = client.ws.protocol.close_rcvd
    assert [(m["level"], m["message"]) for m in client.statuses] == [
        (0, "swarmnav: the mission is over after 7 epochs; the live view stops serving")]
    # A closing handshake, not a dropped connection; but without a status code (1005, what README says): the
    # SDK's server has no way to send 1000 (its poller sends Close(None) when the server stops).
    assert close is not None and (close.code, close.reason) == (1005, "")


def test_moving_targets_are_drawn_where_they_are_each_epoch():
    # Two targets driving at constant heading: the scene's ``target`` entity follows them, red until visited.
    sets = [*SMALL_ARGS, "--set", "targets=[[150,120],[60,160]]", "--set", "target_speed=2",
            "--set", "target_motion=heading", "--set", "max_epochs=60"]
    client, got, proc = watch(["run", *sets, "--epoch-rate", "30"], ["/world/scene"])
    assert proc.returncode in (0, 1), proc.stderr
    drawn = []
    for topic, _, msg in got:
        entity = next(e for e in msg["entities"] if e["id"] == "target")
        spheres = entity["spheres"]
        assert len(spheres) == 2 and len(entity["lines"]) == 2  # every target, each with its ε circle
        drawn.append([(s["pose"]["position"]["x"], s["pose"]["position"]["y"], s["color"].get("g", 0.0))
                      for s in spheres])
    assert len(drawn) >= 10
    xy = np.asarray(drawn)[:, :, :2]
    step = np.hypot(*np.diff(xy, axis=0).transpose(2, 0, 1))
    assert step.max() > 0 and step.max() <= 2.0 + 1e-9  # they move, at most target_speed x dt an epoch
    colour = np.asarray(drawn)[:, :, 2]
    assert colour[0].max() < 0.5  # red at first
    assert colour[-1, 1] > 0.5 and colour[-1, 0] < 0.5  # this seed visits the second (epoch 18), not the first
