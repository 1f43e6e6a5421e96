"""The world node's options: one validated object, and the node parameters that override it."""

import json
import sys
import tomllib
from pathlib import Path

import pytest

from robot_navigator.navigator import NavigatorConfig
from robot_navigator.node import RobotNavigatorNode
from sensor_agent.node import node_from_parameters as sensor_node_from_parameters
from tests.ros_support import Ros, fresh_domain_id, ros  # noqa: F401 (fixture)
from world_sim.mission.core import MissionCore
from world_sim.node import WorldSimNode
from world_sim.ros.params import (WorldNodeOptions, declare_scenario_parameters, declare_world_parameters,
                                  scenario_from_parameters)
from world_sim.sim.scenario import KINDS, NODE_PARAMETERS, Scenario, load_scenario
from world_sim.sim.setup import setup_mission

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("kw, message", [
    ({"dead_after": -2.0}, r"^dead_after: must be >= 0 \(0 = never\) or -1 \(auto\), got -2\.0$"),
    ({"epoch_rate_hz": 0.0}, r"^epoch_rate_hz: must be > 0, got 0\.0$"),
    ({"latency": -0.5}, r"^latency: must be >= 0, got -0\.5$"),
    ({"resend_period": 0.0}, r"^resend_period: must be > 0, got 0\.0$"),
    ({"missing_tx": "keep"}, r"^missing_tx: must be 'drop' or 'last', got 'keep'$"),
    ({"discovery_timeout": -0.5}, r"^discovery_timeout: must be >= 0 \(0 = never\) or -1 \(auto\), got -0\.5$"),
    ({"marker_every": -1}, r"^marker_every: must be >= 0 \(0 = never\), got -1$"),
])
def test_bad_options_are_named(kw, message):
    with pytest.raises(ValueError, match=message):
        WorldNodeOptions(**kw)


def test_the_node_defaults_are_the_best_configuration():
    o = WorldNodeOptions()
    assert o.detect_in_rx is True and o.dead_after == -1.0 and o.discovery_timeout == -1.0  # -1: auto


def test_parameters_take_the_options_and_the_scenario_latency(ros):
    node = ros.node("world_params")
    got = declare_world_parameters(node, Scenario(latency=0.25), WorldNodeOptions(lockstep=False, marker_every=3))
    assert got == WorldNodeOptions(lockstep=False, marker_every=3, latency=0.25)
    assert node.get_parameter("lockstep").value is False and node.get_parameter("marker_every").value == 3
    node2 = ros.node("world_params2")
    got2 = declare_world_parameters(node2, Scenario(latency=0.25), WorldNodeOptions(latency=0.0))
    assert got2.latency == 0.0 and node2.get_parameter("latency").value == 0.0


ROOT = Path(__file__).resolve().parents[3]
SWARM = ROOT / "resource" / "world_sim" / "config" / "swarm.yaml"


def _world_node(context, scenario):
    setup = setup_mission(scenario)
    core = MissionCore(scenario=setup.scenario, world=setup.world, ranging_rng=setup.streams.ranging,
                       d_bar_stats=setup.d_bar_stats, count_implausible=False)
    return WorldSimNode(core=core, context=context, parameter_services=False, key=None)


def test_the_node_parameters_a_params_file_may_give_are_the_world_nodes_own(ros):
    node = ros.add(_world_node(ros.context, Scenario(n_sensors=3, d_bar=2)))
    declared = set(node.get_parameters_by_prefix("")) | {"out", "trace"}  # main declares out and trace
    assert NODE_PARAMETERS == declared - set(KINDS)


def test_the_example_params_file_is_installed():
    data_files = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["data-files"]
    assert "resource/world_sim/config/swarm.yaml" in data_files["share/world_sim/config"]
    installed = Path(sys.prefix) / "share" / "world_sim" / "config" / "swarm.yaml"  # make test installs first
    assert installed.read_text() == SWARM.read_text()


def test_every_node_reads_its_own_section_of_the_example_params_file():
    expected = load_scenario(SWARM)  # what swarmnav run --scenario reads of it
    r = Ros(fresh_domain_id(), args=["--ros-args", "--params-file", str(SWARM), "-p", "sensor_id:=3"])
    try:
        loader = r.node("world_sim")
        assert scenario_from_parameters(declare_scenario_parameters(loader)) == expected
        world = r.add(_world_node(r.context, expected))
        o = world.options  # the file says the defaults: -1 is auto
        assert (o.lockstep, o.discovery_timeout, o.dead_after, o.detect_in_rx) == (True, -1.0, -1.0, True)
        assert world.get_parameter("n_sensors").value == 12
        navigator = r.add(RobotNavigatorNode(context=r.context, parameter_services=False, key=None))
        # The robot is told what the world's scenario gives it, no more.
        assert navigator.navigator.config == NavigatorConfig.from_scenario(expected)
        assert navigator.get_parameter("seed").value == expected.seed
        sensor = r.add(sensor_node_from_parameters(r.context))
        a = sensor.agent
        assert sensor.get_name() == "sensor_3"
        assert (a.theta, a.d_bar, a.gossip, a.weighting, a.robust, a.trust_rule.name) == (
            expected.theta, expected.d_bar, expected.gossip, expected.weighting, expected.robust, expected.trust)
    finally:
        r.close()


def test_swarmnav_run_takes_the_example_params_file(tmp_path, capsys):
    from swarmnav.cli import main

    out = tmp_path / "r.json"
    try:
        main(["run", "--scenario", str(SWARM), "--out", str(out), "--quiet"])
    except SystemExit as exc:
        assert exc.code in (0, None)
    results = json.loads(out.read_text())
    assert results["success"] and results["d_bar"] == 6 and results["scenario"]["n_sensors"] == 12


def test_targets_travel_as_a_flat_parameter_and_come_back(ros):
    s = Scenario(targets=((400.0, 200.0), (100.0, 400.5)), target_speed=1.5)
    values = declare_scenario_parameters(ros.node("world_targets"), s)
    assert values["targets"] == [400.0, 200.0, 100.0, 400.5]
    assert scenario_from_parameters(values) == s
    empty = declare_scenario_parameters(ros.node("world_no_targets"))
    assert scenario_from_parameters(empty).targets == ()
    with pytest.raises(ValueError, match=r"^targets: expected a flat list \[x, y, \.\.\.\], got 3 numbers$"):
        scenario_from_parameters({**values, "targets": [1.0, 2.0, 3.0]})


@pytest.mark.parametrize("relays, message", [
    (-1, "relays: must be an integer >= 0 (0 = none), got -1"),
    (True, "relays: must be an integer >= 0 (0 = none), got True"),
])
def test_a_bad_relays_option_is_one_line(relays, message):
    with pytest.raises(ValueError) as exc:
        WorldNodeOptions(relays=relays)
    assert str(exc.value) == message
