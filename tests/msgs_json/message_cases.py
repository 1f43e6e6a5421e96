"""Messages shared by the msgs_json tests: one valid payload per kind, hypothesis strategies of valid payloads
and of arbitrary JSON values, and decoding that must fail only with a one-line MessageError."""

from __future__ import annotations

from hypothesis import strategies as st

from msgs_json.schemas import KINDS, MessageError, decode

VALID = {
    "belief": {"sender": 3, "epoch": 7, "belief": 0.25},
    "rx": {"epoch": 7, "messages": [{"sender": 1, "belief": 0.5}, {"sender": 9, "belief": 1.0}]},
    "detect": {"epoch": 0, "detected": True},
    "neighbours": {"epoch": 2, "pose": [1.0, -2.0, 0.5],
                   "sensors": [{"rel": [3.0, 4.0], "belief": 0.0}]},
    "cmd": {"epoch": 4, "plan_id": 1, "controls": [[2.0, -0.1, 0.5], [10.0, 0.5, 0.0]]},
    "status": {"epoch": 5, "state": "navigating", "waypoint_belief": 0.8, "waypoint": [10.0, 20.0],
               "message": "leg 3"},
    "epoch": {"epoch": 600, "done": True, "reason": "max_epochs"},
    "config": {"digest": "ab" * 32, "n_sensors": 150, "d_bar": 9, "seed": 0, "key_fingerprint": "0123abcd"},
}


_prob = st.floats(0.0, 1.0, allow_nan=False)
_num = st.floats(-1e6, 1e6, allow_nan=False)
_nat = st.integers(0, 2**63 - 1)
_payloads = {
    "belief": st.fixed_dictionaries({"sender": _nat, "epoch": _nat, "belief": _prob}),
    "rx": st.fixed_dictionaries({"epoch": _nat, "messages": st.lists(
        st.fixed_dictionaries({"sender": _nat, "belief": _prob}), max_size=20)}),
    "detect": st.fixed_dictionaries({"epoch": _nat, "detected": st.booleans()}),
    "neighbours": st.fixed_dictionaries({"epoch": _nat, "pose": st.lists(_num, min_size=3, max_size=3),
                                         "sensors": st.lists(st.fixed_dictionaries(
                                             {"rel": st.lists(_num, min_size=2, max_size=2), "belief": _prob}),
                                             max_size=20)}),
    "cmd": st.fixed_dictionaries({"epoch": _nat, "plan_id": _nat, "controls": st.lists(
        st.tuples(_num, _num, st.floats(0.0, 1e3)).map(list), max_size=20)}),
    "status": st.fixed_dictionaries({"epoch": _nat, "state": st.sampled_from(
        ["waiting", "navigating", "reached", "failed"]), "waypoint_belief": st.floats(0.0, 1e6),
        "waypoint": st.none() | st.lists(_num, min_size=2, max_size=2), "message": st.text(max_size=1000)}),
    "epoch": st.fixed_dictionaries({"epoch": _nat, "done": st.booleans(), "reason": st.text(max_size=1000)}),
    "config": st.fixed_dictionaries({"digest": st.text("0123456789abcdef", max_size=64),
                                     "n_sensors": st.integers(1, 10**6), "d_bar": st.integers(1, 10**4),
                                     "seed": _nat, "key_fingerprint": st.none() | st.text("0123456789abcdef",
                                                                                          max_size=64)}),
}
_any_kind_payload = st.sampled_from(KINDS).flatmap(lambda k: st.tuples(st.just(k), _payloads[k]))

_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=10), inner, max_size=5),
    max_leaves=30,
)



def _decode_or_error(kind, text):
    try:
        return decode(kind, text)
    except MessageError as exc:
        assert "\n" not in str(exc) and str(exc)
        return None
