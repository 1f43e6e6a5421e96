"""Scenario: defaults of §5, YAML and --set, one-line errors naming the key."""

import pytest

from world_sim.sim.scenario import Scenario, ScenarioError, load_scenario, parse_overrides


def test_defaults_are_the_papers():
    s = Scenario()
    assert (s.area_width, s.area_height, s.n_sensors, s.sensor_range) == (500, 500, 150, 50)
    assert s.target == (400, 200) and s.robot_start == (1, 1)
    assert (s.p_d_max, s.r_hs, s.robot_range, s.epsilon, s.theta) == (0.9, 20, 150, 20, 0.02)
    assert s.kernel == "imq" and s.gossip == "biased" and s.weighting == "beta"
    assert s.p_d_zero_radius == pytest.approx(45.0)


def test_yaml_then_overrides_then_seed(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("theta: 0.2\nkernel: gaussian\nobstacles: [[200, 150, 30]]\nseed: 4\n")
    s = load_scenario(f, parse_overrides(["theta=0.8", "d_bar=12"]), seed=9)
    assert (s.theta, s.kernel, s.d_bar, s.seed) == (0.8, "gaussian", 12, 9)
    assert s.obstacles == ((200.0, 150.0, 30.0),)


def test_ros_parameter_layout_is_accepted(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("world_sim:\n  ros__parameters:\n    n_sensors: 40\n")
    assert load_scenario(f).n_sensors == 40


def test_round_trip_through_dict():
    s = Scenario(obstacles=((100.0, 200.0, 30.0),), d_bar=7)
    assert load_scenario(overrides=s.to_dict()) == s


@pytest.mark.parametrize("item, match", [
    ("thetaa=0.1", r"^thetaa: unknown scenario key"),
    ("theta=1.5", r"^theta: must be in \(0, 1\), got 1.5$"),
    ("theta=abc", r"^theta: expected a number, got 'abc'$"),
    ("theta=nan", r"^theta: must be finite"),
    ("n_sensors=2.5", r"^n_sensors: expected an integer, got '2.5'$"),
    ("kernel=cubic", r"^kernel: must be one of imq, gaussian, tps, got 'cubic'$"),
    ("gossip=random", r"^gossip: must be one of biased, unbiased"),
    ("weighting=x", r"^weighting: must be one of beta, degree"),
    ("d_bar=0", r"^d_bar: must be >= 1 or auto"),
    ("target=600,10", r"^target: must lie inside the area"),
    ("obstacles=[[1,2]]", r"^obstacles: each obstacle is \[x, y, r\]"),
    ("obstacles=[[1,1,5]]", r"^obstacles: robot_start lies inside an obstacle"),
    ("seed=-1", r"^seed: must be >= 0"),
    ("v_min=20", r"^v_min: must be in \[0, v_max\]"),
    ("packet_loss=2", r"^packet_loss: must be in \[0, 1\]"),
    ("rbf_smoothing=-0.1", r"^rbf_smoothing: must be >= 0 or auto \(-1 as a ROS parameter\), got -0.1$"),
    ("rbf_smoothing=loo", r"^rbf_smoothing: expected a number >= 0 or auto, got 'loo'$"),
    ("tracking=pid", r"^tracking: must be one of open_loop, closed_loop, got 'pid'$"),
    ("actuation_noise=-0.1", r"^actuation_noise: must be >= 0, got -0.1$"),
    ("odometry_noise=x", r"^odometry_noise: expected a number, got 'x'$"),
    ("landmark_range=-5", r"^landmark_range: must be >= 0, got -5.0$"),
    ("landmark_noise=0", r"^landmark_noise: must be > 0, got 0.0$"),
])
def test_bad_values_name_the_key(item, match):
    with pytest.raises(ScenarioError, match=match) as info:
        load_scenario(overrides=parse_overrides([item]))
    assert "\n" not in str(info.value)


def test_set_without_equals():
    with pytest.raises(ScenarioError, match=r"--set 'theta': expected key=value"):
        parse_overrides(["theta"])


def test_file_errors(tmp_path):
    with pytest.raises(ScenarioError, match=r"--scenario .*missing.yaml: cannot read"):
        load_scenario(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("theta: [1,\n")
    with pytest.raises(ScenarioError, match=r"not valid YAML at line"):
        load_scenario(bad)
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        load_scenario(lst)
    typed = tmp_path / "typed.yaml"
    typed.write_text("n_sensors: true\n")
    with pytest.raises(ScenarioError, match="n_sensors: expected an integer, got True"):
        load_scenario(typed)


# ---------------------------------------------------------------------------- the parameter table
import dataclasses  # noqa: E402
import re  # noqa: E402
from pathlib import Path  # noqa: E402

from world_sim.sim.scenario import parameter_table  # noqa: E402


def test_the_readme_table_is_the_scenario_definition():
    readme = (Path(__file__).resolve().parents[3] / "README.md").read_text()
    block = re.search(r"<!-- scenario-parameters:begin -->\n(.*?)<!-- scenario-parameters:end -->", readme, re.S)
    assert block, "README.md lost its scenario-parameters block"
    assert block.group(1) == parameter_table(), "stale README table: paste python -m world_sim.sim.scenario"


def test_every_key_says_what_it_means_once():
    names = [row.split("|")[1].strip(" `") for row in parameter_table().splitlines()[2:]]
    assert names == [f.name for f in dataclasses.fields(Scenario)]
    assert all(f.metadata["doc"] for f in dataclasses.fields(Scenario))


@pytest.mark.parametrize("key, inside, outside", [
    ("theta", [1e-9, 0.5, 1 - 1e-9], [0.0, 1.0]), ("p_d_max", [0.5 + 1e-9, 1.0], [0.5, 1.01]),
    ("packet_loss", [0.0, 1.0], [-1e-9, 1 + 1e-9]), ("n_sensors", [1], [0]), ("area_width", [1000.0], [0.0]),
    ("latency", [0.0], [-1e-9]), ("kernel", ["tps"], ["cubic"]), ("d_bar", [None, 1], [0]),
    ("rbf_smoothing", [0.0, 0.01, "auto"], [-1e-9, -1.0, "loo", True]),
])
def test_the_documented_range_is_what_validation_takes(key, inside, outside):
    """The table's "allowed" column comes from the same rule object that validates."""
    for value in inside:
        Scenario(**{key: value})
    for value in outside:
        with pytest.raises(ScenarioError, match=rf"^{key}: must be"):
            Scenario(**{key: value})


def test_a_params_file_of_several_nodes_gives_the_worlds_sections(tmp_path):
    f = tmp_path / "swarm.yaml"
    f.write_text("""
/**:
  ros__parameters: {theta: 0.05, d_bar: 7, sensor_id: 3, bounds: [0.0, 0.0, 9.0, 9.0]}
world_sim:
  ros__parameters: {n_sensors: 40, d_bar: 9, lockstep: false, out: r.json, key_file: k}
robot_navigator:
  ros__parameters: {seed: 5, kernel: tps}
sensor_agent:
  ros__parameters: {gossip: unbiased}
/**/world_sim:
  ros__parameters: {theta: 0.1}
""")
    s = load_scenario(f)  # later sections win, as rcl has it; other nodes' keys and the node's own are skipped
    assert (s.n_sensors, s.d_bar, s.theta, s.kernel, s.gossip, s.seed) == (40, 9, 0.1, "imq", "biased", 0)


def test_a_params_file_without_the_worlds_section_or_with_a_typo_in_it_is_refused(tmp_path):
    none = tmp_path / "none.yaml"
    none.write_text("robot_navigator:\n  ros__parameters: {seed: 1}\nsensor_agent:\n  ros__parameters: {d_bar: 3}\n")
    with pytest.raises(ScenarioError, match=r"^--scenario .*none.yaml: no world_sim or /\*\* section "
                                            r"\(sections: robot_navigator, sensor_agent\)$"):
        load_scenario(none)
    typo = tmp_path / "typo.yaml"
    typo.write_text("world_sim:\n  ros__parameters: {n_sensor: 3}\n/**:\n  ros__parameters: {d_bar: 3}\n")
    with pytest.raises(ScenarioError, match=r"^n_sensor: unknown scenario key"):
        load_scenario(typo)
    shaped = tmp_path / "shaped.yaml"
    shaped.write_text("world_sim:\n  ros__parameters: [1]\n/**:\n  ros__parameters: {d_bar: 3}\n")
    with pytest.raises(ScenarioError, match=r"section world_sim: expected \{ros__parameters: \{\.\.\.\}\}$"):
        load_scenario(shaped)


def test_rbf_smoothing_takes_a_number_or_auto_in_any_case():
    for given, taken in (("auto", "auto"), (" Auto ", "auto"), ("0.01", 0.01), (0, 0.0), ("0", 0.0)):
        s = load_scenario(overrides={"rbf_smoothing": given})
        assert s.rbf_smoothing == taken and type(s.rbf_smoothing) is type(taken)
    assert Scenario(rbf_smoothing="auto").to_dict()["rbf_smoothing"] == "auto"


# ---------------------------------------------------------------------------- several and moving targets
def test_targets_parse_from_text_and_yaml_and_replace_target():
    s = load_scenario(overrides={"targets": "[[400, 200], [100, 400.5]]", "target_speed": "1.5"})
    assert s.targets == ((400.0, 200.0), (100.0, 400.5)) and s.channels == 2 and s.target_speed == 1.5
    assert s.target_points == s.targets
    assert Scenario().target_points == ((400.0, 200.0),) and Scenario().channels == 1
    assert load_scenario(overrides={"targets": [[1, 2]]}).targets == ((1.0, 2.0),)
    # targets replaces target: the latter need not fit a small area then.
    assert Scenario(area_width=100.0, area_height=100.0, targets=((50.0, 50.0),)).channels == 1


def test_new_keys_at_their_defaults_leave_the_scenario_dict_as_it_was():
    d = Scenario().to_dict()
    assert "targets" not in d and "target_speed" not in d and "trust" not in d
    assert Scenario(trust="heard").to_dict()["trust"] == "heard"
    with pytest.raises(ScenarioError, match="trust: must be one of second_source, heard, capped, got 'strict'"):
        load_scenario(overrides={"trust": "strict"})
    d = Scenario(targets=((1.0, 2.0),), target_speed=0.5).to_dict()
    assert d["targets"] == [[1.0, 2.0]] and d["target_speed"] == 0.5
    assert Scenario.replace(Scenario(targets=((1.0, 2.0),)), seed=3).targets == ((1.0, 2.0),)


@pytest.mark.parametrize("overrides, match", [
    ({"targets": "[[600, 200]]"}, r"targets: each target must lie inside the area, got \[\[600.0, 200.0\]\]"),
    ({"targets": "[[1, 2, 3]]"}, r"targets: each target is \[x, y\], got \[1, 2, 3\]"),
    ({"targets": "[[1, a]]"}, r"targets: expected a number, got 'a'"),
    ({"targets": "{x"}, r"targets: expected \[\[x, y\], ...\]"),
    ({"target_speed": "-1"}, r"target_speed: must be >= 0, got -1.0"),
    ({"targets": "[[200, 130]]", "obstacles": "[[200, 130, 35]]"},
     r"targets: a target lies inside an obstacle, got \[200.0, 130.0\]"),
    ({"target_speed": "1", "target": "[200, 130]", "obstacles": "[[200, 130, 35]]"},
     r"target: a target lies inside an obstacle, got \[200.0, 130.0\]"),
])
def test_bad_targets_are_named(overrides, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(overrides=overrides)
