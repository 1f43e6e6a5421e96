"""world_sim.ros.remote: the world's config and the reasons a hand-started worker is refused (pure)."""

import pytest

from msgs_json import decode, encode
from world_sim.ros.remote import config_payload, refusal, scenario_digest
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission


def _config(key="0123abcd", **changes):
    return config_payload(setup_mission(Scenario(**{"n_sensors": 30, **changes})).scenario.to_dict(), key)


def test_the_config_is_a_valid_message_and_agrees_with_itself():
    world = _config()
    assert decode("config", encode("config", world)) == {"schema": "config/1", **world}
    assert refusal(world, world, range(30)) is None
    assert world["d_bar"] == setup_mission(Scenario(n_sensors=30)).scenario.d_bar
    assert len(world["digest"]) == 64


def test_every_scenario_key_changes_the_digest():
    base = setup_mission(Scenario(n_sensors=30)).scenario.to_dict()
    for name, value in base.items():
        other = dict(base)
        other[name] = "changed" if not isinstance(value, str) else value + "x"
        assert scenario_digest(other) != scenario_digest(base), name


@pytest.mark.parametrize("mine, ids, match", [
    (dict(theta=0.03), range(30), r"^scenario [0-9a-f]{12} disagrees with the world's [0-9a-f]{12} \(give this "
                                  r"worker the same --scenario/--set or --params file as the launch\)$"),
    (dict(d_bar=3), range(30), r"^d_bar 3 disagrees with the world's 5 \(give this worker the world's "
                               r"scenario, or --set d_bar=5\)$"),
    (dict(seed=4), range(30), r"^seed 4 disagrees with the world's 0 \(--seed 0\)$"),
    (dict(n_sensors=31), range(30), r"^n_sensors 31 disagrees with the world's 30 \(--set n_sensors=30\)$"),
    ({}, range(25, 35), r"^sensor ids 30\.\.34 are beyond the world's 30 sensors \(ids 0-29\)$"),
])
def test_a_disagreeing_worker_is_refused_with_the_most_specific_reason(mine, ids, match):
    import re

    # d_bar fixed on both sides: an estimated one would follow the seed and the size.
    reason = refusal(_config(**{"d_bar": 5, **mine}), _config(d_bar=5), ids)
    assert reason is not None and re.match(match, reason), reason


@pytest.mark.parametrize("mine, world, match", [
    ("deadbeef", "0123abcd", r"^key deadbeef disagrees with the world's 0123abcd \(--key FILE: the launch's key file\)$"),
    (None, "0123abcd", r"^the world signs its messages and this worker has no key \(--key FILE"),
    ("0123abcd", None, r"^the world runs unsigned and this worker has a key \(--no-auth\)$"),
])
def test_a_worker_with_another_key_is_refused(mine, world, match):
    import re

    reason = refusal(_config(key=mine), _config(key=world), range(30))
    assert reason is not None and re.match(match, reason), reason


def test_an_unresolved_scenario_is_refused_up_front():
    with pytest.raises(ValueError, match=r"^scenario_dict: d_bar must be resolved \(an integer >= 1\), got 0$"):
        config_payload({**Scenario(n_sensors=30).to_dict(), "d_bar": 0}, None)
    with pytest.raises(ValueError, match=r"^scenario_dict: expected a mapping, got list$"):
        scenario_digest([1, 2])


def test_the_config_says_detect_in_rx_only_when_the_world_does_it():
    s = setup_mission(Scenario(n_sensors=30)).scenario.to_dict()
    plain, merged = config_payload(s, None), config_payload(s, None, detect_in_rx=True)
    assert "detect_in_rx" not in plain  # a world without it announces what it always did
    assert merged == {**plain, "detect_in_rx": True}
    assert decode("config", encode("config", merged))["detect_in_rx"] is True
    assert refusal(plain, merged, range(30)) is None  # the layout is the world's, not a disagreement
    with pytest.raises(ValueError, match=r"^detect_in_rx: expected a bool, got 1$"):
        config_payload(s, None, detect_in_rx=1)
