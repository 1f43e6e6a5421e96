"""swarmnav worker against a world that sends each detection inside the rx: it learns so from the world's config,
its sensors make no detect readers (2 endpoints each), and the mission is still swarmnav run's."""

import pytest

from robot_navigator.navigator import Navigator, NavigatorConfig
from robot_navigator.node import RobotNavigatorNode
from tests.ros_support import ros, start_worker  # noqa: F401 (fixture)
from world_sim.mission.core import MissionCore
from world_sim.mission.runner import run_mission
from world_sim.node import WorldSimNode
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission


pytestmark = pytest.mark.ros

#: 30 sensors on 200 x 200: the robot decides twice before it reaches the target.
SCENARIO = {"n_sensors": 30, "d_bar": 5, "max_epochs": 60, "seed": 0, "area_width": 200.0, "area_height": 200.0,
            "target": [160.0, 80.0], "robot_range": 120.0, "plan_iterations": 1000}
SAME = ("success", "reason", "epochs", "waypoints", "waypoint_beliefs", "trajectory", "controls",
        "first_aware_epoch", "messages", "deliveries", "d_bar")


@pytest.mark.parametrize("merged", [True, False], ids=["detect-in-rx", "apart"])
def test_a_worker_takes_the_worlds_layout_and_the_mission_equals_run(ros, merged):
    scenario = Scenario(**SCENARIO)
    ref = run_mission(scenario)
    setup = setup_mission(scenario)
    s = setup.scenario
    core = MissionCore(scenario=s, world=setup.world, **setup.streams.core_streams(), d_bar_stats=setup.d_bar_stats,
                       count_implausible=False)
    world = ros.add(WorldSimNode(core=core, context=ros.context, parameter_services=False, key=None,
                                 discovery_timeout=0, lockstep=True, detect_in_rx=merged))
    ros.add(RobotNavigatorNode(navigator=Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed),
                               seed=s.seed, context=ros.context, key=None))
    sets = [a for k, v in SCENARIO.items() if k != "seed" for a in ("--set", f"{k}={v}")]
    sets += ["--seed", "0", "--wait", "60", "--no-auth", "--processes", "2"]
    proc = start_worker("0-29", ros.domain_id, *sets)
    readers: dict[str, int] = {}

    def done() -> bool:
        if world.phase != "discovery" and not readers:  # every sensor is up: count what they subscribe to
            readers.update({leaf: sum(world.count_subscribers(f"/sensors/s{i}/{leaf}") for i in range(30))
                            for leaf in ("rx", "detect")})
        return world.done.done()

    try:
        assert ros.spin_until(done, timeout=180)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert ("the detection inside the rx" in err) == merged, err
    assert readers == {"rx": 30, "detect": 0 if merged else 30}
    got = world.results
    assert ref["waypoints"], "the scenario must reach a decision for the comparison to mean something"
    for k in SAME:
        assert got[k] == ref[k], k
    # One rx per sensor and epoch with the detection in it, else an rx and a detect.
    accepted = int(err.split("accepted=")[1].split()[0])
    assert accepted == (1 if merged else 2) * 30 * got["epochs"]
