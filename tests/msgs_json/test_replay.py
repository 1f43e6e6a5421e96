"""Tests of msgs_json.replay: the one replay rule of the Verifier and the wire."""

from __future__ import annotations

import pytest

from msgs_json.replay import ReplayState


def test_replay_state_is_the_rule_of_verifier_and_wire():
    r = ReplayState(2)
    assert r.newest("a") is None and r.remembered("a") == 0
    assert r.admit("a", 5, "01") is None and r.newest("a") == 5
    assert r.admit("a", 5, "01") == "nonce"
    assert r.admit("a", 3, "02") is None  # within the window
    assert r.admit("a", 2, "03") == "epoch"
    assert r.admit("b", 2, "01") is None  # per sender
    assert r.remembered("a") == 2 and r.newest("a") == 5
    with pytest.raises(ValueError, match=r"^window: must be an integer >= 0, got True$"):
        ReplayState(True)
