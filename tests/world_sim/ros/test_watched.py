"""The world node's watched topics over real DDS: what world/markers draws."""

import numpy as np
import pytest

from msgs_json import topics
from msgs_json.ros import LATCHED_QOS
from tests.ros_support import Inbox, ros  # noqa: F401 (fixture)
from world_sim.mission.core import MissionCore
from world_sim.node import WorldSimNode
from world_sim.ros.watched import stamp
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission
from world_sim.sim.shadows import as_discs, segments_blocked
from world_sim.sim.world import blocked_links

pytestmark = pytest.mark.ros

DISCS = ((250.0, 250.0, 60.0), (120.0, 300.0, 40.0))


def _markers(ros, scenario):
    from visualization_msgs.msg import MarkerArray

    setup = setup_mission(scenario)
    core = MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging,
                       d_bar_stats=setup.d_bar_stats, count_implausible=False)
    world = ros.add(WorldSimNode(core=core, context=ros.context, parameter_services=False, key=None))
    inbox = Inbox(ros, ros.node("viewer"), topics.MARKERS, LATCHED_QOS, MarkerArray)
    for _ in range(100):  # until the viewer is matched: the node builds no marker nobody hears
        if world.watched._marker_pub.get_subscription_count():
            break
        ros.spin_for(0.05)
    world.watched.markers(stamp(0.0))
    for _ in range(100):
        if inbox.items:
            break
        ros.spin_for(0.05)
    return core, {mk.ns: mk for mk in inbox.items[-1].markers}


def test_with_shadows_the_markers_draw_exactly_the_links_the_discs_block(ros):
    core, layers = _markers(ros, Scenario(n_sensors=600, seed=3, obstacles=DISCS, obstacles_block_radio=True))
    pts = np.array([[p.x, p.y] for p in layers["blocked"].points]).reshape(-1, 2, 2)
    want = blocked_links(core.world.positions, core.scenario)
    assert len(want) and pts.shape == want.shape
    np.testing.assert_allclose(pts, want)
    assert segments_blocked(pts[:, 0], pts[:, 1], as_discs(DISCS)).all()


def test_without_shadows_there_is_no_blocked_layer(ros):
    _, layers = _markers(ros, Scenario(n_sensors=50, seed=3, obstacles=DISCS))
    assert "blocked" not in layers and "obstacles" in layers
