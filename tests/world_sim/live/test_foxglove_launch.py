"""swarmnav launch --foxglove: the ROS system's mission watched by the same WebSocket client as run's."""

from __future__ import annotations

import numpy as np
import pytest

from tests.support import fresh_domain_id
from tests.world_sim.live.test_foxglove import SMALL, SMALL_ARGS, watch
from world_sim.live.foxglove import TOPICS

pytestmark = pytest.mark.ros


def test_a_launch_watched_over_websocket():
    client, got, proc = watch(["launch", *SMALL_ARGS, "--lockstep", "--domain-id", str(fresh_domain_id())],
                              ["/world/swarm", "/world/robot_pose", "/mission/status"])
    assert proc.returncode == 0, proc.stderr
    assert "success=True" in proc.stdout
    assert {t: c["schemaName"] for t, c in client.channels.items()} == TOPICS
    clouds = [m for topic, _, m in got if topic == "/world/swarm"]
    assert clouds and all(np.frombuffer(c["data"], dtype="<f4").reshape(-1, 4).shape[0] == SMALL["n_sensors"]
                          for c in clouds)
    poses = [m for topic, _, m in got if topic == "/world/robot_pose"]
    assert len(poses) == len(clouds) and {p["frame_id"] for p in poses} == {"world"}
    status = [m["message"] for topic, _, m in got if topic == "/mission/status"]
    assert status[-1].startswith("mission over after") and status[-1].endswith("reached")
