"""``python -m swarmnav.tools.fuzz``: fuzz every subscriber of the swarm at volume, in process.

Real node objects on a private rclpy Context (an isolated ROS domain) are handed fuzz cases straight in
their subscription callbacks, the way the fuzz tests do, for each subscriber kind:

* ``rx``, ``detect``: a sensor_agent node (sensor 3) that has stepped 3 epochs;
* ``neighbours``: a robot_navigator node that has decided once (epoch 7);
* ``tx`` (sensor 0's topic, :class:`~world_sim.ros.sensor_io.SensorChannels`) and ``cmd``
  (:class:`~world_sim.ros.navigator_io.NavigatorLink`): a world_sim node four epochs into a mission
  with its sensors and navigator in the same process (not spun while fuzzing).

and each path: ``plain`` (unsigned nodes, :func:`~swarmnav.tools.fuzz_cases.garbage`), ``signed``
(keyed nodes, the same random garbage signed, unsigned, forged or under a wrong key) and ``structured``
(keyed nodes, :func:`~swarmnav.tools.fuzz_cases.signed_mutant`: valid MACs over mutated payloads and
texts, and mutated texts with their MAC kept). The valid payloads the cases start from have epochs the
node must ignore (stale, repeated or future), as in the tests.

Per case it records: a *crash* (an exception escaped the callback); whether the node's Wire accepted it
(the payload :meth:`Wire.decode <msgs_json.wire.Wire.decode>` returned); whether the node's state
changed. An *accepted forgery* is a case not :func:`~swarmnav.tools.fuzz_cases.genuinely_signed` by
the topic key that was accepted or changed state (signed paths); on the plain path nothing is
authenticated, and since every valid case is of an epoch to ignore, a state change counts there. An
*accepted invalid* is an accepted case whose decoded payload :func:`msgs_json.schemas.validate` refuses,
and *fast_not_unchanged* one the fast path accepted whose payload validate does not return unchanged
(:func:`schema_verdict`); the strict path may accept a text validate normalises (``accepted_normalised``),
and the signed fast path a genuinely signed text with duplicate keys (``accepted_nonstrict``: only the
key holder can make one, and its payload is one he could sign canonically).
These are measurements: the command prints them, and exits 1 if crashes, forgeries, invalid or
fast-path-normalised acceptances are not all 0.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

from hypothesis import HealthCheck, Phase, given, seed as hseed, settings
from hypothesis import strategies as st

from msgs_json import SwarmKey, canonical_json
from msgs_json.schemas import validate
from msgs_json.cdr import from_cdr, to_cdr
from msgs_json.jsontext import MessageError
from msgs_json.topics import sensor_topic
from msgs_json.wire import Wire, topic_key
from swarmnav.tools.fuzz_cases import garbage, genuinely_signed, signed_mutant

if TYPE_CHECKING:
    from msgs_json.ros import PrivateRos

__all__ = ["KINDS", "PATHS", "FUZZ_KEY", "schema_verdict", "run_fuzz", "main"]

#: Subscriber kinds, in the order they run.
KINDS = ("rx", "detect", "tx", "neighbours", "cmd")
PATHS = ("plain", "signed", "structured")
#: The swarm key of the keyed nodes: fixed, so that a run repeats.
FUZZ_KEY = SwarmKey(bytes(range(32)))
_SCHEMA_KIND = {"rx": "rx", "detect": "detect", "tx": "belief", "neighbours": "neighbours", "cmd": "cmd"}


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise ValueError("duplicate key")
    return out


def schema_verdict(kind: str, text: Any) -> str:
    """What :func:`msgs_json.schemas.validate` makes of ``text`` as a ``kind`` message (``auth`` left out).

    ``"unchanged"``: it returns the parsed message as it is; ``"normalised"``: it accepts it but changes it
    (an int where the schema has a float: ``2`` for ``2.0``; the strict path accepts that, the fast path
    must not); ``"invalid"``: it refuses it, or the text does not parse (duplicate keys count as not
    parsing, as for the strict parser). "Unchanged" compares canonical JSON, so NaN and infinity (no
    canonical form) are invalid.
    """
    if type(text) is not str:
        return "invalid"
    try:
        obj = json.loads(text, object_pairs_hook=_no_duplicates)
        if type(obj) is not dict:
            return "invalid"
        obj.pop("auth", None)
        checked = canonical_json(validate(kind, obj))
    except (MessageError, ValueError, TypeError, RecursionError):
        return "invalid"
    try:
        return "unchanged" if checked == canonical_json(obj) else "normalised"
    except (MessageError, ValueError, TypeError):
        return "normalised"


def _canonical(obj: Any) -> bool:
    try:
        canonical_json(obj)
    except (MessageError, ValueError, TypeError):
        return False
    return True


def _text_of(msg: Any) -> Any:
    if type(msg) is bytes:
        try:
            return from_cdr(msg)
        except MessageError:
            return None
    return msg.data


# ----------------------------------------------------------------------------
@dataclass
class _Target:
    """One subscriber under fuzz: its callback and how to read its node."""

    kind: str
    topic: str
    sender: str
    callback: Callable[[Any], None]
    base: Callable[[Any], dict]
    state: Callable[[], Any]
    node: Any
    ignored: Callable[[], dict[str, int]]
    decoded: list = field(default_factory=list)


def _spy(wire: Wire, out: list) -> None:
    """Record what ``wire.decode`` returns (the callbacks look it up on the instance)."""
    decode = wire.decode

    def spied(*args: Any, **kwargs: Any) -> Any:
        got = decode(*args, **kwargs)
        out.append(got)
        return got

    wire.decode = spied  # type: ignore[method-assign]


def _callbacks(node: Any) -> dict[str, Callable[[Any], None]]:
    return {s.topic_name.lstrip("/"): s.callback for s in node.subscriptions}


def _sensor_targets(rig: PrivateRos, key: SwarmKey | None) -> list[_Target]:
    from sensor_agent.agent import SensorBelief
    from sensor_agent.node import SensorAgentNode

    node = rig.add(SensorAgentNode(agent=SensorBelief(3, theta=0.1, d_bar=4), context=rig.context,
                                   parameter_services=False, key=key))
    world = Wire(key=key, sender="world_sim")
    cbs = _callbacks(node)
    rx, det = sensor_topic(3, "rx"), sensor_topic(3, "detect")
    for k in (1, 2, 3):
        cbs[det](to_cdr(world.encode(world.topic(det), "detect", {"epoch": k, "detected": k % 2 == 1})))
        cbs[rx](to_cdr(world.encode(world.topic(rx), "rx", {"epoch": k, "messages": [{"sender": 1, "belief": 0.1 * k}]})))
    if node.last_epoch != 3 or node.rejected:
        raise RuntimeError(f"sensor set-up: epoch {node.last_epoch}, rejected {dict(node.rejected)}")

    def state() -> Any:
        return (node.agent.belief, node.agent.epoch, node.last_epoch, node.stopped, repr(sorted(node.protocol.pending.items())))

    def ignored() -> dict[str, int]:
        return {"stale": node.stale, "duplicates": node.duplicates}

    def rx_base(draw: Any) -> dict:
        msgs = draw(st.lists(st.fixed_dictionaries({"sender": st.integers(0, 50), "belief": st.floats(0, 1)}),
                             max_size=6))
        return {"schema": "rx/1", "epoch": draw(st.integers(1, 3)), "messages": msgs}

    def detect_base(draw: Any) -> dict:
        return {"schema": "detect/1", "epoch": draw(st.integers(1, 3)), "detected": draw(st.booleans())}

    decoded: list = []
    _spy(node.wire, decoded)
    return [_Target("rx", rx, "world_sim", cbs[rx], rx_base, state, node, ignored, decoded),
            _Target("detect", det, "world_sim", cbs[det], detect_base, state, node, ignored, decoded)]


def _navigator_targets(rig: PrivateRos, key: SwarmKey | None) -> list[_Target]:
    from robot_navigator.navigator import Navigator, NavigatorConfig
    from robot_navigator.node import RobotNavigatorNode

    node = rig.add(RobotNavigatorNode(navigator=Navigator(config=NavigatorConfig(bounds=(0.0, 0.0, 500.0, 500.0),
                                                                               plan_iterations=500), seed=4),
                                      context=rig.context, parameter_services=False, key=key))
    world = Wire(key=key, sender="world_sim")
    topic = "robot/neighbours"
    cb = _callbacks(node)[topic]
    cb(to_cdr(world.encode(world.topic(topic), "neighbours", {
        "epoch": 7, "pose": [100.0, 120.0, 0.3],
        "sensors": [{"rel": [10.0, 0.0], "belief": 0.01}, {"rel": [40.0, 20.0], "belief": 0.05},
                    {"rel": [60.0, -30.0], "belief": 0.02}, {"rel": [80.0, 10.0], "belief": 0.08}]})))
    if node.navigator.decisions != 1 or node.last_epoch != 7:
        raise RuntimeError(f"navigator set-up: {node.navigator.decisions} decisions, rejected {dict(node.rejected)}")

    def state() -> Any:
        return node.navigator.decisions, node.last_epoch, id(node.last_decision)

    def base(draw: Any) -> dict:
        sensors = draw(st.lists(st.fixed_dictionaries({
            "rel": st.lists(st.floats(-150, 150), min_size=2, max_size=2), "belief": st.floats(0, 1)}), max_size=6))
        return {"schema": "neighbours/1", "epoch": draw(st.integers(0, 7)), "pose": [1.0, 2.0, 0.5], "sensors": sensors}

    decoded: list = []
    _spy(node.wire, decoded)
    return [_Target("neighbours", topic, "world_sim", cb, base, state, node,
                    lambda: {"stale": node.stale, "repeats": node.repeats}, decoded)]


def _world_targets(rig: PrivateRos, key: SwarmKey | None) -> list[_Target]:
    from robot_navigator.navigator import Navigator, NavigatorConfig
    from robot_navigator.node import RobotNavigatorNode
    from sensor_agent.agent import SensorBelief
    from sensor_agent.node import SensorAgentNode
    from world_sim.mission.core import MissionCore
    from world_sim.node import WorldSimNode
    from world_sim.sim.scenario import Scenario
    from world_sim.sim.setup import setup_mission

    scenario = Scenario(n_sensors=40, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=120,
                        plan_iterations=500, d_bar=6, robot_range=100.0, seed=3)
    setup = setup_mission(scenario)
    s = setup.scenario
    core = MissionCore.from_setup(setup, count_implausible=False)
    node = rig.add(WorldSimNode(core=core, context=rig.context, parameter_services=False, key=key))
    rig.add(RobotNavigatorNode(navigator=Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed),
                               context=rig.context, parameter_services=False, key=key))
    for i in range(s.n_sensors):
        rig.add(SensorAgentNode(agent=SensorBelief(i, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip,
                                                   weighting=s.weighting, robust=s.robust),
                                context=rig.context, parameter_services=False, key=key))
    if not rig.spin_until(lambda: node.world.epoch >= 4, timeout=60):
        raise RuntimeError(f"world set-up: epoch {node.world.epoch} after 60 s")
    cbs = _callbacks(node)
    k = node.world.epoch
    led = node.ledger

    def state() -> Any:
        return (led.known.tobytes(), led.known_epoch.tobytes(), led.replied.tobytes(), led.n_replied, node.phase,
                node.world.epoch, node.navigator.cmd_epoch, len(node.out["waypoints"]), node.dead.tobytes(),
                led.late_tx)

    def ignored() -> dict[str, int]:
        return dict(node.ignored)

    old = int(led.known_epoch[0])
    tx_epochs = st.integers(1, max(1, old)) | st.integers(k + 1, k + 5)
    cmd_epochs = st.integers(0, max(0, node.navigator.cmd_epoch - 1)) | st.integers(k + 1, k + 5)

    def tx_base(draw: Any) -> dict:
        return {"schema": "belief/1", "sender": 0, "epoch": draw(tx_epochs), "belief": draw(st.floats(0, 1))}

    def cmd_base(draw: Any) -> dict:
        return {"schema": "cmd/1", "epoch": draw(cmd_epochs), "plan_id": draw(st.integers(0, 9)),
                "controls": draw(st.lists(st.lists(st.floats(0, 10), min_size=3, max_size=3), max_size=3))}

    decoded: list = []
    _spy(node.wire, decoded)
    tx = sensor_topic(0, "tx")
    return [_Target("tx", tx, "sensor_0", cbs[tx], tx_base, state, node, ignored, decoded),
            _Target("cmd", "robot/cmd", "robot_navigator", cbs["robot/cmd"], cmd_base, state, node, ignored, decoded)]


# ----------------------------------------------------------------------------
def _fuzz_target(t: _Target, path: str, cases: int, seed: int) -> dict[str, Any]:
    """Run ``cases`` cases of ``path`` into ``t``; the figures of that run."""
    tk = None if path == "plain" else topic_key(FUZZ_KEY, t.topic)
    schema_kind = _SCHEMA_KIND[t.kind]
    strategy = (signed_mutant(schema_kind, t.base, key=tk, sender=t.sender) if path == "structured"
                else garbage(schema_kind, t.base, key=tk, sender=t.sender))
    wire = t.node.wire
    out: dict[str, Any] = {"cases": 0, "crashes": 0, "accepted_forgeries": 0, "accepted_invalid": 0,
                           "fast_not_unchanged": 0, "state_changes": 0, "accepted": 0, "accepted_fast": 0,
                           "accepted_normalised": 0, "accepted_nonstrict": 0, "genuine": 0, "by_label": {}, "examples": []}
    rejected0, ignored0 = Counter(wire.rejected), Counter(t.ignored())

    def example(what: str, label: str, text: Any) -> None:
        if len(out["examples"]) < 5:
            out["examples"].append({"what": what, "label": label, "text": repr(text)[:400]})

    @hseed(seed)
    @settings(max_examples=cases, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(strategy)
    def run(case: tuple[str, Any]) -> None:
        label, msg = case
        out["cases"] += 1
        before, fast = t.state(), wire.fast
        t.decoded.clear()
        try:
            t.callback(msg)
        except Exception as exc:  # noqa: BLE001 - a crash is what we count
            out["crashes"] += 1
            example(f"crash: {type(exc).__name__}: {exc}", label, msg)
        accepted = any(d is not None for d in t.decoded)
        changed = t.state() != before
        text = _text_of(msg)
        genuine = tk is not None and genuinely_signed(tk, text)
        tally = out["by_label"].setdefault(label,
                                           {"cases": 0, "accepted": 0, "genuine": 0})
        tally["cases"] += 1
        tally["accepted"] += accepted
        tally["genuine"] += genuine
        out["accepted"] += accepted
        out["genuine"] += genuine
        out["state_changes"] += changed
        if (accepted or changed) and not genuine and (tk is not None or changed):
            out["accepted_forgeries"] += 1
            example("accepted forgery" if tk is not None else "state changed", label, text)
        if accepted:
            # The payload the node was handed is what must validate unchanged (on the fast path) or at all.
            got = next(d for d in t.decoded if d is not None)
            verdict = schema_verdict(schema_kind, canonical_json(got) if _canonical(got) else "")
            on_fast = wire.fast > fast
            out["accepted_fast"] += on_fast
            out["accepted_normalised"] += schema_verdict(schema_kind, text) == "normalised"
            # A text the strict parser refuses (duplicate keys) whose MAC the key holder made over those
            # very bytes: the fast path reads it as orjson does (the last value wins); counted, not a fault.
            out["accepted_nonstrict"] += schema_verdict(schema_kind, text) == "invalid" and verdict == "unchanged"
            if verdict == "invalid":
                out["accepted_invalid"] += 1
                example("accepted invalid", label, text)
            elif on_fast and verdict != "unchanged":
                out["fast_not_unchanged"] += 1
                example("fast path accepted what validate changes", label, text)

    t0 = time.perf_counter()
    run()
    out["seconds"] = round(time.perf_counter() - t0, 2)
    out["rejected"] = dict(sorted((Counter(wire.rejected) - rejected0).items()))
    out["ignored"] = dict(sorted((Counter(t.ignored()) - ignored0).items()))
    out["by_label"] = dict(sorted(out["by_label"].items()))
    return out


def run_fuzz(*, cases: int, kinds: Sequence[str] = KINDS, paths: Sequence[str] = PATHS, seed: int = 0,
             domain_id: int | None = None, check_only: bool = False) -> dict[str, dict[str, dict[str, Any]]]:
    """Fuzz ``kinds`` on ``paths``, ``cases`` cases each; ``{kind: {path: figures}}``.

    Figures: ``cases``, ``crashes``, ``accepted_forgeries``, ``accepted_invalid``, ``fast_not_unchanged``,
    ``state_changes``, ``accepted`` (by the Wire; ``accepted_fast`` of them on the fast path,
    ``accepted_normalised`` what validate changes), ``genuine`` (cases genuinely signed by the topic key), ``rejected`` (the
    node's reject reasons), ``ignored`` (authentic but stale, repeated, ...), ``by_label`` (cases by
    how they were made: cases, accepted, genuine; on the structured path ``text:kept-mac`` accepted
only if genuine, i.e. the mutation re-formatted the text and nothing else), ``seconds``, ``examples`` (up to 5 offending cases, if any).
    """
    if isinstance(cases, bool) or not isinstance(cases, int) or cases < 1:
        raise ValueError(f"cases: expected an integer >= 1, got {cases!r}")
    # check_only: validate the arguments and return {} (the command tells usage errors from failures so).
    if not kinds or any(k not in KINDS for k in kinds):
        raise ValueError(f"kinds: expected some of {', '.join(KINDS)}, got {list(kinds)!r}")
    if not paths or any(p not in PATHS for p in paths):
        raise ValueError(f"paths: expected some of {', '.join(PATHS)}, got {list(paths)!r}")
    if check_only:  # the arguments only: a failure of the run itself is not a usage error
        return {}
    domain_id = 100 + os.getpid() % 100 if domain_id is None else domain_id
    results: dict[str, dict[str, dict[str, Any]]] = {k: {} for k in kinds}
    for keyed in (False, True):
        wanted = [p for p in paths if (p != "plain") == keyed]
        if not wanted:
            continue
        key = FUZZ_KEY if keyed else None
        from msgs_json.ros import PrivateRos  # here, not at the top: rclpy loads DDS

        makers = [(("rx", "detect"), _sensor_targets), (("neighbours",), _navigator_targets),
                  (("tx", "cmd"), _world_targets)]
        for which, make in makers:
            if not set(which) & set(kinds):
                continue
            # A fresh rig per node and path: one path's accepted cases do not move the next one's state.
            for path in wanted:
                rig = PrivateRos(domain_id)
                try:
                    for t in make(rig, key):
                        if t.kind in kinds:
                            results[t.kind][path] = _fuzz_target(t, path, cases, seed)
                finally:
                    rig.close()
    return {k: {p: results[k][p] for p in paths if p in results[k]} for k in kinds}


def _table(results: dict[str, dict[str, dict[str, Any]]]) -> str:
    lines = [f"{'kind':<11}{'path':<11}{'cases':>7}{'crashes':>9}{'forgeries':>11}{'invalid':>9}{'fast!=':>8}"
             f"{'accepted':>10}{'fast':>6}{'genuine':>9}{'s':>7}  rejected by reason; ignored (authentic, not acted on)"]
    for kind, paths in results.items():
        for path, r in paths.items():
            rej = ", ".join(f"{k} {v}" for k, v in r["rejected"].items())
            ign = ", ".join(f"{k} {v}" for k, v in r["ignored"].items() if v)
            lines.append(f"{kind:<11}{path:<11}{r['cases']:>7}{r['crashes']:>9}{r['accepted_forgeries']:>11}"
                         f"{r['accepted_invalid']:>9}{r['fast_not_unchanged']:>8}{r['accepted']:>10}"
                         f"{r['accepted_fast']:>6}{r['genuine']:>9}{r['seconds']:>7}  "
                         f"{rej}; {ign or '-'}")
            for e in r["examples"]:
                lines.append(f"    {e['what']} ({e['label']}): {e['text']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav.tools.fuzz", description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=10_000, help="cases per kind and path (default 10000)")
    p.add_argument("--kinds", default=",".join(KINDS), help=f"comma-separated, of {','.join(KINDS)}")
    p.add_argument("--signed", choices=["no", "yes", "both"], default="both",
                   help="plain path only (no), the signed paths only (yes: random and structured), or all")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--domain", type=int, default=None, help="ROS domain id (default 100 + pid %% 100)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = p.parse_args(argv)
    paths = {"no": ("plain",), "yes": ("signed", "structured"), "both": PATHS}[args.signed]
    kinds = [k for k in args.kinds.split(",") if k]
    try:
        run_fuzz(cases=args.cases, kinds=kinds, paths=paths, seed=args.seed, domain_id=args.domain, check_only=True)
    except ValueError as exc:
        print(f"fuzz: {exc}", file=sys.stderr)
        return 2
    results = run_fuzz(cases=args.cases, kinds=kinds, paths=paths, seed=args.seed, domain_id=args.domain)
    print(json.dumps(results, indent=1) if args.json else _table(results))
    bad = sum(r["crashes"] + r["accepted_forgeries"] + r["accepted_invalid"] + r["fast_not_unchanged"]
              for paths_ in results.values() for r in paths_.values())
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
