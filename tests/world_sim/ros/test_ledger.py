"""The world node's tx rules, without DDS."""

import json

import numpy as np
import pytest

from sensor_agent.gossip import Links
from world_sim.ros.ledger import TxLedger
from world_sim.sim.world import Epoch


def _epoch(k, rows, detected=None):
    n = len(rows)
    indptr = np.cumsum([0] + [len(r) for r in rows])
    links = Links(indptr, np.asarray([j for r in rows for j in r], dtype=np.int64))
    det = np.zeros(n, dtype=bool) if detected is None else np.asarray(detected)
    return Epoch(index=k, positions=np.zeros((n, 2)), detected=det, links=links, capped=0, dropped=0, lost=0)


def _started(n=3, **kw):
    led = TxLedger(n, **kw)
    for i in range(n):
        led.hello(i, 0.1 * i, discovering=True)
    led.start(now=0.0)
    return led


def test_the_last_live_answer_closes_the_epoch():
    led = _started()
    led.open(_epoch(1, [[1], [0], []]))
    assert [led.receive(i, 1, 0.5, world_epoch=1, dead=False, now=1.0) for i in range(3)] == [False, False, True]
    np.testing.assert_array_equal(led.close(), [0.5, 0.5, 0.5])
    assert led.missed_tx == 0 and led.fresh.all()


def test_repeats_futures_and_the_dead_are_ignored_and_counted():
    led = _started()
    led.open(_epoch(1, [[], [], []]))
    assert not led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    assert not led.receive(0, 1, 0.9, world_epoch=1, dead=False, now=1.0)  # a repeat
    assert not led.receive(1, 2, 0.9, world_epoch=1, dead=False, now=1.0)  # from the future
    assert not led.receive(2, 1, 0.9, world_epoch=1, dead=True, now=1.0)
    led.hello(1, 0.7, discovering=False)
    assert dict(led.ignored) == {"tx:repeat": 1, "tx:future": 1, "tx:dead": 1, "tx:hello": 1}
    assert led.known.tolist() == [0.5, 0.1, 0.2]


@pytest.mark.parametrize("missing_tx, delivered", [("drop", [0]), ("last", [0, 1])])
def test_a_late_tx_is_dropped_or_delivered_as_the_last_belief(missing_tx, delivered):
    led = _started(missing_tx=missing_tx)
    led.open(_epoch(1, [[], [], []]))
    led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    led.receive(2, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    led.close()  # sensor 1 missed epoch 1
    assert led.missed_tx == 1 and led.fresh.tolist() == [True, False, True]
    led.receive(1, 1, 0.8, world_epoch=1, dead=False, now=2.0)
    led.receive(1, 1, 0.8, world_epoch=1, dead=False, now=2.0)  # a repeat of the late one
    assert led.late_tx == 1
    rx, _ = led.open(_epoch(2, [[], [], [0, 1]]))[2]
    assert [m["sender"] for m in json.loads("{" + rx + "}")["messages"]] == delivered  # a body: no braces


def test_marking_the_awaited_dead_leaves_nobody_to_wait_for():
    led = _started()
    led.open(_epoch(1, [[], [], []]))
    led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    dead = np.array([False, True, True])
    assert led.unanswered(np.zeros(3, dtype=bool)).tolist() == [1, 2]
    assert led.silent(np.zeros(3, dtype=bool), now=11.0, longer_than=10.0).tolist() == [1, 2]
    assert led.mark_dead(np.array([1, 2]), dead) and led.n_live == 1


def _slow_epoch(n=4, sent_at=20.0):
    """Epoch 1 opened at 0 and published until ``sent_at`` (a slow transport); nobody has answered yet."""
    led = _started(n)
    led.open(_epoch(1, [[] for _ in range(n)]))
    led.sent(1, sent_at)
    return led


def test_in_lockstep_nobody_is_silent_while_answers_still_come_in():
    led, alive = _slow_epoch(), np.zeros(4, dtype=bool)
    # Publishing took 20 s: every sensor was last heard (its hello) 20 s ago, yet the epoch only just went out.
    assert led.silent(alive, now=25.0, longer_than=10.0, lockstep=True).size == 0
    assert led.silent(alive, now=25.0, longer_than=10.0).tolist() == [0, 1, 2, 3]  # the rule without lockstep
    for i, t in ((0, 28.0), (1, 36.0), (2, 45.0)):  # answers trickle in, each within 10 s of the one before
        led.receive(i, 1, 0.5, world_epoch=1, dead=False, now=t)
        assert led.silent(alive, now=t + 9.5, longer_than=10.0, lockstep=True).size == 0
    assert led.quiet(50.0) == 5.0
    # Then nothing comes for 10 s: the one still unanswered kept the world waiting with nothing else to do.
    assert led.silent(alive, now=55.5, longer_than=10.0, lockstep=True).tolist() == [3]


def test_in_lockstep_a_quiet_epoch_still_asks_each_sensor_for_its_own_silence():
    led, alive = _slow_epoch(3, sent_at=0.0), np.zeros(3, dtype=bool)
    led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    led.heard_at[2] = 30.0  # sensor 2 was heard lately (an earlier epoch's late tx, say)
    assert led.silent(alive, now=35.0, longer_than=10.0, lockstep=True).tolist() == [1]
    assert led.silent(alive | [False, True, False], now=50.0, longer_than=10.0, lockstep=True).tolist() == [2]


def test_only_the_open_epochs_publishing_and_answers_are_progress():
    led = _slow_epoch(3, sent_at=5.0)
    led.sent(0, 40.0)  # not the open epoch
    led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=6.0)
    led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=30.0)  # a repeat: no progress
    led.receive(1, 2, 0.5, world_epoch=1, dead=False, now=30.0)  # from the future: no progress
    led.receive(1, 1, 0.5, world_epoch=1, dead=True, now=30.0)  # from the dead: no progress
    assert led.progress_at == 6.0
    led.close()
    led.open(_epoch(2, [[], [], []]))
    led.receive(2, 1, 0.5, world_epoch=2, dead=False, now=31.0)  # late for epoch 1: no progress of epoch 2
    assert led.quiet(36.0) == 30.0  # still epoch 1's last answer, until epoch 2 is out
    led.sent(2, 33.0)
    assert led.quiet(36.0) == 3.0


def test_hellos_of_one_id_from_two_processes_in_turn_mean_it_is_hosted_twice():
    led = TxLedger(3)
    for host in ("a/1-00aa", "a/1-00aa", "b/2-00bb", "b/2-00bb", "c/3-00cc"):  # restarted twice: no complaint
        led.hello(0, 0.0, discovering=True, host=host)
    led.hello(1, 0.0, discovering=True, host="a/1-00aa")  # another id from the same process: fine
    led.hello(2, 0.0, discovering=True)  # a hello that names no process is not tracked
    assert led.hosted_twice is None
    led.hello(0, 0.0, discovering=False, host="b/2-00bb")  # back to the one it left: both are alive
    assert led.hosted_twice == ("sensor 0 is hosted twice: its hellos come in turn from b/2-00bb and c/3-00cc "
                                "(start each sensor id on one worker only)")
    led.hello(1, 0.0, discovering=True, host="z/9-0000")
    led.hello(1, 0.0, discovering=True, host="a/1-00aa")
    assert led.hosted_twice.startswith("sensor 0 ")  # the first one found stays the reason


def test_an_id_answering_an_epoch_twice_unasked_after_its_hellos_moved_is_hosted_twice():
    led = TxLedger(3)
    for i in range(3):
        led.hello(i, 0.0, discovering=True, host="a/1-00aa")
    led.hello(1, 0.0, discovering=True, host="b/2-00bb")  # 1 moved: a restart, or a second process
    led.start(now=0.0)
    led.open(_epoch(1, [[], [], []]))
    for i in range(3):
        led.receive(i, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=1.0)  # 0 never moved: a repeat, nothing more
    led.resent(np.array([1]), 1)
    led.receive(1, 1, 0.5, world_epoch=1, dead=False, now=1.5)  # asked again: answering again is right
    assert led.hosted_twice is None and led.ignored["tx:repeat"] == 2
    led.close()
    led.open(_epoch(2, [[], [], []]))
    led.receive(1, 2, 0.6, world_epoch=2, dead=False, now=2.0)
    led.receive(1, 2, 0.7, world_epoch=2, dead=False, now=2.0)  # unasked
    assert led.hosted_twice == ("sensor 1 is hosted twice: it answered epoch 2 twice, unasked, after its hellos "
                                "moved from a/1-00aa to b/2-00bb (start each sensor id on one worker only)")


def test_an_unasked_repeat_from_an_id_that_never_moved_asks_how_many_publish_its_tx():
    led = _started()
    led.open(_epoch(1, [[], [], []]))
    led.receive(2, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    assert led.repeated is None
    led.receive(2, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    assert led.repeated == 2
    led.two_publishers(2, 1)  # one publisher: a duplicate of some other kind, nothing to say
    led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    assert led.repeated is None and led.hosted_twice is None
    led.resent(np.array([0]), 1)
    led.receive(0, 1, 0.5, world_epoch=1, dead=False, now=1.0)  # asked again
    assert led.repeated is None
    led.receive(2, 1, 0.5, world_epoch=1, dead=False, now=1.0)
    led.two_publishers(2, 2)
    assert led.hosted_twice == ("sensor 2 is hosted twice: it answered epoch 1 twice, unasked, and 2 publishers are "
                                "on its tx topic (start each sensor id on one worker only)")


@pytest.mark.parametrize("channels", [1, 3])
def test_detect_in_rx_puts_each_detection_into_its_rx_and_changes_nothing_else(channels):
    rows = [[1, 2], [0], [], [0, 1]]
    rng = np.random.default_rng(channels)
    detected = rng.random((4, channels) if channels > 1 else 4) < 0.5
    apart, merged = (_started(4, channels=channels, detect_in_rx=m) for m in (False, True))
    for led in (apart, merged):
        led.known[:] = rng.random(led.known.shape) if led is apart else apart.known
    e = _epoch(1, rows, detected)
    for (rx, det), (both, none) in zip(apart.open(e), merged.open(e)):
        assert none == ""
        assert json.loads("{" + both + "}") == {**json.loads("{" + rx + "}"),
                                                **{k: v for k, v in json.loads("{" + det + "}").items()
                                                   if k != "schema"}}
    assert merged.open_k == apart.open_k == 1


def test_bad_missing_tx_is_named():
    with pytest.raises(ValueError, match=r"missing_tx: must be 'drop' or 'last', got 'keep'"):
        TxLedger(3, missing_tx="keep")


def test_a_hello_with_another_d_bar_is_refused_logged_once_and_cleared_by_a_right_one():
    led = TxLedger(3)
    logged = []
    for _ in range(3):  # hellos repeat every half second
        led.hello(1, 0.0, discovering=True, d_bar=10, world_d_bar=7, log=logged.append)
    led.hello(0, 0.0, discovering=True, d_bar=7, world_d_bar=7, log=logged.append)
    led.hello(2, 0.0, discovering=True, log=logged.append)  # a hello that says no d_bar is taken as before
    assert logged == ["sensor 1: d_bar 10 disagrees with the world's 7 (run it with -p d_bar:=7)"]
    assert led.seen0.tolist() == [True, False, True] and led.ignored["tx:d_bar"] == 3
    assert led.discovery_timeout(np.array([1]), 5.0) == (
        "discovery timeout: 1 of 3 sensors not heard after 5 s (ids 1); "
        "sensor 1: d_bar 10 disagrees with the world's 7 (run it with -p d_bar:=7)")
    led.hello(1, 0.0, discovering=True, d_bar=7, world_d_bar=7, log=logged.append)  # started again, right
    assert led.seen0.all() and led.refused == {} and len(logged) == 1


def test_the_discovery_timeout_lists_ten_ids_and_three_refusals():
    led = TxLedger(12)
    for i in range(5):
        led.hello(i, 0.0, discovering=True, d_bar=3, world_d_bar=6)
    reason = led.discovery_timeout(np.arange(12), 60.0)
    assert reason.startswith("discovery timeout: 12 of 12 sensors not heard after 60 s (ids 0, 1, 2, 3, 4, 5, 6, "
                             "7, 8, 9, ...); sensor 0: d_bar 3 disagrees")
    assert reason.endswith("sensor 2: d_bar 3 disagrees with the world's 6 (run it with -p d_bar:=6) "
                           "(and 2 more refused)")


def test_several_targets_rx_and_detect_carry_every_channel():
    led = TxLedger(3, channels=3)
    for i in range(3):
        led.hello(i, [0.1 * i, 0.2, 0.3 + 0.1 * i], discovering=True)
    led.start(now=0.0)
    assert led.known.shape == (3, 3)
    det = np.array([[True, False, True], [False, False, False], [False, True, False]])
    bodies = led.open(_epoch(1, [[1, 2], [0], []], detected=det))
    rx0 = json.loads("{" + bodies[0][0] + "}")
    assert rx0["messages"] == [{"sender": 1, "belief": 0.1, "more_beliefs": [0.2, 0.4]},
                               {"sender": 2, "belief": 0.2, "more_beliefs": [0.2, 0.5]}]
    for i in range(3):
        d = json.loads("{" + bodies[i][1] + "}")
        assert [d["detected"], *d["more_detected"]] == det[i].tolist()
    for i in range(3):
        led.receive(i, 1, [0.5, 0.6, 0.7], world_epoch=1, dead=False, now=1.0)
    np.testing.assert_array_equal(led.close(), np.tile([0.5, 0.6, 0.7], (3, 1)))
