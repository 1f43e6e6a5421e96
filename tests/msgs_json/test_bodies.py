"""msgs_json.bodies: the bodies formatted by hand are canonical JSON less its braces."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from msgs_json import canonical_json
from msgs_json.bodies import canonical_body, detect_body, rx_body, rx_item

SETTINGS = settings(max_examples=100, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck))
BELIEFS = st.floats(0, 1)


@given(st.lists(st.tuples(st.integers(0, 10**6), BELIEFS), max_size=12), st.integers(0, 2**63 - 1),
       st.sampled_from([None, False, True]))
@SETTINGS
def test_rx_and_detect_bodies_are_canonical(items, epoch, detected):
    messages = [{"sender": s, "belief": b} for s, b in items]
    rx = {"epoch": epoch, "messages": messages, "schema": "rx/1"} | ({} if detected is None else {"detected": detected})
    assert rx_body(epoch, [rx_item(s, b) for s, b in items], detected) == canonical_json(rx)[1:-1]
    det = {"epoch": epoch, "detected": bool(detected), "schema": "detect/1"}
    assert detect_body(epoch, bool(detected)) == canonical_json(det)[1:-1]


@pytest.mark.parametrize("payload", [
    {"schema": "cmd/1", "epoch": 3, "plan_id": 1, "controls": [], "waypoint": None, "waypoint_belief": 0.0,
     "plan_exact": True},
    {"schema": "belief/1", "sender": 2, "epoch": 1, "belief": 0.25, "d_bar": 5, "host": "h/1-ab"},
])
def test_canonical_body_of_kinds_with_and_without_a_formatter(payload):
    assert canonical_body(payload["schema"].split("/")[0], payload) == canonical_json(payload)[1:-1]
