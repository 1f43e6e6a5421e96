"""The world node's options: one validated object, and the node parameters that override it."""

import pytest

from tests.ros_support import ros  # noqa: F401 (fixture)
from world_sim.ros.params import WorldNodeOptions, declare_world_parameters
from world_sim.sim.scenario import Scenario

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("kw, message", [
    ({"dead_after": -1.0}, r"^dead_after: must be >= 0 \(0 = never\), got -1\.0$"),
    ({"epoch_rate_hz": 0.0}, r"^epoch_rate_hz: must be > 0, got 0\.0$"),
    ({"latency": -0.5}, r"^latency: must be >= 0, got -0\.5$"),
    ({"resend_period": 0.0}, r"^resend_period: must be > 0, got 0\.0$"),
    ({"missing_tx": "keep"}, r"^missing_tx: must be 'drop' or 'last', got 'keep'$"),
])
def test_bad_options_are_named(kw, message):
    with pytest.raises(ValueError, match=message):
        WorldNodeOptions(**kw)


def test_parameters_take_the_options_and_the_scenario_latency(ros):
    node = ros.node("world_params")
    got = declare_world_parameters(node, Scenario(latency=0.25), WorldNodeOptions(lockstep=False, marker_every=3))
    assert got == WorldNodeOptions(lockstep=False, marker_every=3, latency=0.25)
    assert node.get_parameter("lockstep").value is False and node.get_parameter("marker_every").value == 3
    node2 = ros.node("world_params2")
    got2 = declare_world_parameters(node2, Scenario(latency=0.25), WorldNodeOptions(latency=0.0))
    assert got2.latency == 0.0 and node2.get_parameter("latency").value == 0.0
