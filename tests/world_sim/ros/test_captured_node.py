"""Least privilege in a real launch: a rogue node with a captured sensor's topic keys changes nothing but that sensor.

The rogue (``tests.captured_rogue``) holds sensor 5's key file (``swarmnav keygen --for sensor:5``) and signs with
it a tx as sensor 7, an rx and a detect to sensor 7, a ``robot/neighbours`` and a ``robot/cmd``; sensor 5 is the
scenario's insider (the captured node lying as itself, all its keys allow).
"""

import pytest

from tests.captured_rogue import KINDS, experiment, table
from tests.support import fresh_domain_id

pytestmark = pytest.mark.ros


def test_a_rogue_with_sensor_5s_keys_can_sign_for_nobody_else(tmp_path, capfd):
    result = experiment(tmp_path, domain=fresh_domain_id())
    assert result["insider"] == [5]  # the scenario's seed makes the captured sensor the insider
    assert result["equal"] == dict.fromkeys(result["equal"], True) and result["trace_equal"]
    assert result["key_source"] == "file"
    for kind, c in result["kinds"].items():
        # Every kind reached its receiver and was refused under its own reason; none was accepted (the mission
        # is run_mission's). A latched topic keeps one sample, so a forged cmd or neighbours can be replaced by
        # the next genuine one before it is read: rejected <= sent.
        assert 0 < c["rejected"] <= c["sent"], (kind, c)
    assert set(KINDS) == set(result["kinds"])
    # Nothing the rogue sent got past its MAC to be dropped later for another reason (stale, future, ...).
    for who, reasons in result["reasons"].items():
        assert set(reasons) <= {reason for receiver, reason in KINDS.values() if receiver == who}, (who, reasons)
    with capfd.disabled():
        print("\n" + table(result))
