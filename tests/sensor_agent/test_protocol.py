"""The sensor's epoch protocol (sensor_agent.protocol) without ROS: messages in, actions out."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensor_agent.agent import SensorBelief
from sensor_agent.insider import initial_claim, insider_claim
from sensor_agent.protocol import (MAX_PENDING, DropDiscoveryTimer, PublishTx, Reject, ResendTx, SensorProtocol,
                                   Stop)

SID = 3


def _protocol(**kw):
    agent = kw.pop("agent", None) or SensorBelief(SID, theta=0.1, d_bar=4, robust=kw.pop("robust", False))
    p = SensorProtocol(agent, host=kw.pop("host", "h/1-abcd"), **kw)
    assert p.start(0.0) == (PublishTx(p.tx),)
    return p


def _rx(epoch, received, more=None):
    msgs = [{"sender": s, "belief": b} for s, b in received.items()]
    if more is not None:
        for m, extra in zip(msgs, more):
            m["more_beliefs"] = extra
    return {"epoch": epoch, "messages": msgs}


def _det(epoch, detected, more=None):
    return {"epoch": epoch, "detected": detected, **({} if more is None else {"more_detected": more})}


# What the world sends each epoch: fixed per epoch, so a repeat carries what the first copy did.
_content = st.tuples(st.booleans(), st.dictionaries(st.integers(0, 9), st.floats(0.0, 1.0), max_size=5))
# A delivery: (kind, epoch); "both" is an rx that carries the detection (detect_in_rx).
_delivery = st.tuples(st.sampled_from(["rx", "detect", "both"]), st.integers(0, 9))


def _deliver(p, kind, epoch, table):
    detected, received = table[epoch]
    if kind == "detect":
        return p.receive_detect(epoch, _det(epoch, detected))
    if kind == "both":
        return p.receive_rx(epoch, _rx(epoch, received), _det(epoch, detected))
    return p.receive_rx(epoch, _rx(epoch, received))


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(table=st.lists(_content, min_size=10, max_size=10), deliveries=st.lists(_delivery, max_size=60))
def test_any_order_of_inputs_gives_one_tx_per_completed_epoch_in_increasing_order(table, deliveries):
    p = _protocol()
    twin = SensorBelief(SID, theta=0.1, d_bar=4)
    seen: dict[int, set] = {}  # the halves of each epoch delivered so far
    published, stored, drops = [], set(), 0
    for kind, epoch in deliveries:
        last, stale, dups, belief = p.last_epoch, p.stale, p.duplicates, p.agent.belief
        tx_before = p.tx
        halves = seen.setdefault(epoch, set())
        halves |= {"rx", "detect"} if kind == "both" else {kind}
        actions = _deliver(p, kind, epoch, table)
        drops += actions.count(DropDiscoveryTimer())
        if drops and actions and actions[0] == DropDiscoveryTimer():
            actions = actions[1:]
        if epoch <= last:  # stale or a repeat: nothing steps
            assert p.agent.belief == belief and p.last_epoch == last and p.agent.epoch == len(published)
            if epoch == last and epoch > 0:
                assert actions == (ResendTx(tx_before),) and actions[0].payload is tx_before
                assert (p.stale, p.duplicates) == (stale, dups + 1)
            else:
                assert actions == () and (p.stale, p.duplicates) == (stale + 1, dups)
            continue
        stored.add(epoch)
        if halves == {"rx", "detect"}:  # completed now: both halves arrived while the epoch was newer
            assert actions == (PublishTx(p.tx),) and p.tx["epoch"] == epoch
            detected, received = table[epoch]
            assert p.tx["belief"] == twin.step(detected, received)  # bit for bit
            published.append(epoch)
            for k in [k for k in seen if k <= epoch]:
                del seen[k]  # what came before is forgotten
        else:
            assert actions == () and p.last_epoch == last
    assert drops == (1 if deliveries else 0)  # the first message, whatever its epoch, ends discovery
    assert published == sorted(set(published)) and p.last_epoch == (published[-1] if published else 0)
    assert p.agent.epoch == len(published) and p.agent.belief == twin.belief
    # Every epoch that was ever pending was stepped, abandoned (skipped) or is still pending.
    assert len(stored) == len(published) + p.skipped + len(p.pending)
    assert all(k > p.last_epoch for k in p.pending)


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(table=st.lists(_content, min_size=10, max_size=10), deliveries=st.lists(_delivery, max_size=40),
       stop_epoch=st.integers(1, 9))
def test_stop_epoch_silences_for_good_at_the_first_message_of_that_epoch(table, deliveries, stop_epoch):
    p = _protocol(stop_epoch=stop_epoch)
    stopped_at = None
    for i, (kind, epoch) in enumerate(deliveries):
        heard, last = p.heard, p.last_epoch
        actions = _deliver(p, kind, epoch, table)
        if stopped_at is not None:
            assert actions == () and p.pending == {}
        elif epoch >= stop_epoch:
            assert actions == (Stop(),) and p.stopped and p.pending == {} and p.heard == heard
            assert p.last_epoch == last
            stopped_at = i
        else:
            assert Stop() not in actions
    assert p.last_epoch < stop_epoch
    if stopped_at is not None:
        assert p.tick(1e6) == () and not p.discovering
        assert p.receive_rx(stop_epoch - 1, _rx(stop_epoch - 1, {})) == ()


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(start=st.integers(0, 64), steps=st.lists(st.integers(0, 24), max_size=40))
def test_hellos_are_re_sent_once_per_period_on_the_phase_of_the_start_until_heard(start, steps):
    # Eighths of a second and a period of half a second: exact in binary, so the expected count is exact.
    period, t0 = 0.5, start / 8
    p = SensorProtocol(SensorBelief(SID, theta=0.1, d_bar=4), discovery_period=period)
    assert p.start(t0) == (PublishTx(p.tx),) and p.hello_due == t0 + period
    now = t0
    for step in steps:
        before = math.floor((now - t0) / period)
        now += step / 8
        actions = p.tick(now)
        crossed = math.floor((now - t0) / period) > before  # a multiple of the period since the last tick
        assert actions == ((ResendTx(p.tx),) if crossed else ())
        assert p.hello_due == t0 + period * (math.floor((now - t0) / period) + 1)  # missed times skipped
    assert p.receive_rx(1, _rx(1, {})) == (DropDiscoveryTimer(),)
    assert not p.discovering and p.tick(now + 10.0) == ()


def test_the_hello_names_d_bar_and_host_and_the_tx_after_a_step_does_not():
    p = _protocol(host="box/7-0a0b")
    assert p.tx == {"sender": SID, "epoch": 0, "belief": 0.0, "d_bar": 4, "host": "box/7-0a0b"}
    assert list(p.tx) == ["sender", "epoch", "belief", "d_bar", "host"]  # the order the JSON is written in
    assert p.receive_detect(1, _det(1, True)) == (DropDiscoveryTimer(),)
    (action,) = p.receive_rx(1, _rx(1, {1: 0.5}))
    assert action == PublishTx({"sender": SID, "epoch": 1, "belief": p.agent.belief}) and p.agent.belief > 0
    assert SensorProtocol(SensorBelief(SID, theta=0.1, d_bar=4)).tx == {"sender": SID, "epoch": 0, "belief": 0.0,
                                                                        "d_bar": 4}


def test_a_repeat_of_the_last_epoch_re_sends_its_tx_without_stepping():
    p = _protocol()
    p.receive_detect(2, _det(2, True))
    (tx,) = p.receive_rx(2, _rx(2, {1: 0.2}))
    belief, epoch = p.agent.belief, p.agent.epoch
    for _ in range(3):
        assert p.receive_rx(2, _rx(2, {1: 0.9})) == (ResendTx(tx.payload),)
        assert p.receive_detect(2, _det(2, False)) == (ResendTx(tx.payload),)
    assert (p.agent.belief, p.agent.epoch, p.duplicates, p.stale) == (belief, epoch, 6, 0)
    assert p.receive_rx(1, _rx(1, {})) == () and p.stale == 1


def test_epoch_zero_is_stale_and_still_ends_discovery():
    p = _protocol()
    assert p.receive_rx(0, _rx(0, {})) == (DropDiscoveryTimer(),)
    assert p.stale == 1 and p.duplicates == 0 and p.heard
    assert p.receive_detect(0, _det(0, True)) == () and p.stale == 2


def test_pending_epochs_are_capped_the_oldest_abandoned_first():
    p = _protocol(max_pending=3)
    for k in range(1, 6):
        p.receive_rx(k, _rx(k, {}))
    assert sorted(p.pending) == [3, 4, 5] and p.skipped == 2
    assert p.receive_detect(4, _det(4, True)) == (PublishTx(p.tx),) and p.tx["epoch"] == 4
    assert sorted(p.pending) == [5] and p.skipped == 3  # epoch 3, older than the one that completed
    assert SensorProtocol(SensorBelief(SID, theta=0.1, d_bar=4)).max_pending == MAX_PENDING == 16


@pytest.mark.parametrize("mode", ["constant", "ramp", "collude"])
def test_an_insider_steps_as_an_honest_sensor_then_claims_from_its_previous_claim_and_what_it_heard(mode):
    p = _protocol(insider_belief=0.8, insider_mode=mode, robust=True)
    twin = SensorBelief(SID, theta=0.1, d_bar=4, robust=True)
    twin.belief = initial_claim(mode, 0.8)
    assert p.agent.belief == twin.belief and p.tx["belief"] == twin.belief  # nu_0 is the claim
    heard = [{1: 0.3, SID: 0.99}, {1: 0.5, 2: 0.05}, {}, {2: 0.7, 5: 0.2}, {1: 0.9}]
    for k, received in enumerate(heard, start=1):
        previous = p.agent.belief
        p.receive_detect(k, _det(k, k % 2 == 0))
        (action,) = p.receive_rx(k, _rx(k, received))
        twin.step(k % 2 == 0, received)  # the honest step comes first: the robust bookkeeping is the same
        want = insider_claim(mode, epoch=k, previous=previous,
                             heard_max=max([v for s, v in received.items() if s != SID], default=0.0),
                             claim=0.8, theta=0.1, d_bar=4)
        twin.belief = want
        assert action == PublishTx({"sender": SID, "epoch": k, "belief": want}) and p.agent.belief == want
        assert p.agent.rejected_implausible == twin.rejected_implausible and p.agent.epoch == twin.epoch == k


def test_several_targets_step_one_belief_each_and_send_them_all():
    p = _protocol(channels=3)
    twins = [SensorBelief(SID, theta=0.1, d_bar=4) for _ in range(3)]
    assert p.tx["more_beliefs"] == [0.0, 0.0] and len(p.agents) == 3 and p.agents[0] is p.agent
    p.receive_detect(1, _det(1, True, [False, True]))
    (action,) = p.receive_rx(1, _rx(1, {1: 0.4, 2: 0.1}, more=[[0.2, 0.6], [0.0, 0.9]]))
    want = [twins[0].step(True, {1: 0.4, 2: 0.1}), twins[1].step(False, {1: 0.2, 2: 0.0}),
            twins[2].step(True, {1: 0.6, 2: 0.9})]
    assert action == PublishTx({"sender": SID, "epoch": 1, "belief": want[0], "more_beliefs": want[1:]})


def test_a_message_without_every_target_is_rejected_and_its_epoch_forgotten():
    p = _protocol(channels=2)
    p.receive_rx(1, _rx(1, {1: 0.4}, more=[[0.2]]))
    assert p.receive_detect(1, _det(1, True)) == (
        Reject("detect", "detect/1: more_detected: expected 1 values", "detect:channels"),)
    assert 1 not in p.pending and p.last_epoch == 0 and p.agent.epoch == 0
    p.receive_detect(2, _det(2, True, [True]))
    assert p.receive_rx(2, _rx(2, {1: 0.4})) == (
        Reject("rx", "rx/1: more_beliefs: expected 1 values per sender", "rx:channels"),)
    assert p.pending == {} and p.last_epoch == 0


def test_a_belief_the_agent_refuses_is_rejected_and_nothing_steps():
    p = _protocol()
    p.receive_detect(1, _det(1, True))
    assert p.receive_rx(1, _rx(1, {1: 1.5})) == (
        Reject("rx", "received: belief of sender 1 must be in [0, 1], got 1.5", "rx:agent"),)
    assert p.pending == {} and p.last_epoch == 0 and p.agent.belief == 0.0


def test_stop_clears_what_is_pending_and_ignores_everything_after():
    p = _protocol()
    p.receive_rx(1, _rx(1, {}))
    assert p.stop() == (Stop(),) and p.pending == {} and p.stopped and not p.discovering
    assert p.receive_detect(1, _det(1, True)) == () and p.last_epoch == 0 and p.stale == 0


@pytest.mark.parametrize("kwargs, message", [
    ({"agent": "s3"}, "agent: expected a SensorBelief, got str"),
    ({"channels": 0}, "channels: must be an integer >= 1, got 0"),
    ({"channels": 1.0}, "channels: must be an integer >= 1, got 1.0"),
    ({"stop_epoch": -1}, r"stop_epoch: must be an integer >= 0 \(0 = never\), got -1"),
    ({"insider_belief": 1.5}, r"insider_belief: must be in \[0, 1\] or None \(honest\), got 1.5"),
    ({"insider_belief": -1.0}, r"insider_belief: must be in \[0, 1\] or None \(honest\), got -1.0"),
    ({"insider_mode": "loud"}, "insider_mode: must be one of constant, ramp, collude, got 'loud'"),
    ({"discovery_period": 0}, "discovery_period: must be > 0, got 0"),
    ({"discovery_period": math.inf}, "discovery_period: must be > 0, got inf"),
    ({"host": 7}, "host: expected a str or None, got int"),
    ({"max_pending": 0}, "max_pending: must be an integer >= 1, got 0"),
])
def test_bad_arguments_are_refused_naming_the_argument(kwargs, message):
    agent = kwargs.pop("agent", SensorBelief(SID, theta=0.1, d_bar=4))
    with pytest.raises(ValueError, match=f"^{message}$"):
        SensorProtocol(agent, **kwargs)


def test_bad_events_are_refused_naming_the_argument():
    p = SensorProtocol(SensorBelief(SID, theta=0.1, d_bar=4))
    with pytest.raises(RuntimeError, match="^tick: call start first$"):
        p.tick(1.0)
    with pytest.raises(ValueError, match="^now: must be a finite number of seconds, got nan$"):
        p.start(math.nan)
    p.start(0.0)
    with pytest.raises(RuntimeError, match="^start: the protocol has started already$"):
        p.start(1.0)
    for bad in (-1, 1.0, True, "2"):
        with pytest.raises(ValueError, match="^epoch: must be an integer >= 0, got "):
            p.receive_rx(bad, _rx(1, {}))
    with pytest.raises(ValueError, match=r"^payload: expected a decoded message body \(a mapping\), got str$"):
        p.receive_detect(1, '{"detected": true}')
    with pytest.raises(ValueError, match=r"^detect: expected a decoded message body \(a mapping\), got list$"):
        p.receive_rx(1, _rx(1, {}), [True])
    assert p.pending == {} and not p.heard  # a refused event changes nothing


def test_the_protocol_never_imports_rclpy():
    import subprocess
    import sys
    from pathlib import Path

    out = subprocess.run([sys.executable, "-c", "import sys, sensor_agent.protocol; print('rclpy' in sys.modules)"],
                         cwd=Path(__file__).resolve().parents[2], capture_output=True, text=True, timeout=60,
                         check=True)
    assert out.stdout.strip() == "False"
