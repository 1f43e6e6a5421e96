"""$ROS_DOMAIN_ID as rcl reads it: unset or empty is none, else an integer in [0, 232] or one line."""

import pytest

from msgs_json.domain import domain_from_env


def test_unset_or_empty_is_no_domain_and_integers_are_read():
    assert domain_from_env({}) is None
    assert domain_from_env({"ROS_DOMAIN_ID": "  "}) is None
    assert domain_from_env({"ROS_DOMAIN_ID": " 7 "}) == 7
    assert domain_from_env({"ROS_DOMAIN_ID": "232"}) == 232


@pytest.mark.parametrize("value", ["abc", "233", "-1", "1.5", "0x10"])
def test_a_bad_value_is_one_line_naming_the_variable(value):
    with pytest.raises(ValueError) as exc:
        domain_from_env({"ROS_DOMAIN_ID": value})
    assert str(exc.value) == f"ROS_DOMAIN_ID: must be an integer in [0, 232], got {value!r}"
