"""The world_sim node over real DDS, all nodes in one process: lockstep, wall-clock epochs, robustness."""

import numpy as np
import pytest
from std_msgs.msg import String

from msgs_json import decode, encode
from robot_navigator.navigator import Navigator, NavigatorConfig
from robot_navigator.node import RobotNavigatorNode
from sensor_agent.agent import SensorBelief
from msgs_json.ros import LATCHED_QOS, SENSOR_QOS
from msgs_json.topics import sensor_topic
from sensor_agent.node import SensorAgentNode
from tests.ros_support import QUICK, Inbox, ros  # noqa: F401 (fixture)
from world_sim.mission.runner import run_mission
from world_sim.sim.setup import setup_mission
from world_sim.mission.core import MissionCore
from world_sim.node import WorldSimNode
from world_sim.ros.params import declare_scenario_parameters, scenario_from_parameters
from world_sim.mission.results import TraceWriter, read_trace
from world_sim.sim.scenario import Scenario

pytestmark = pytest.mark.ros



def _system(ros, scenario, *, sensors=None, trace=None, key=None, **kw):
    setup = setup_mission(scenario)
    s = setup.scenario
    core = MissionCore(scenario=s, world=setup.world, **setup.streams.core_streams(),
                       d_bar_stats=setup.d_bar_stats, count_implausible=False)
    node = ros.add(WorldSimNode(core=core, trace=trace, context=ros.context, parameter_services=False, key=key,
                                **kw))
    ros.add(RobotNavigatorNode(navigator=Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed),
                               context=ros.context, parameter_services=False, key=key))
    for i in (range(s.n_sensors) if sensors is None else sensors):
        ros.add(SensorAgentNode(agent=SensorBelief(i, theta=s.theta, d_bar=s.d_bar, gossip=s.gossip,
                                                   weighting=s.weighting, robust=s.robust),
                                context=ros.context, parameter_services=False, key=key))
    return node


@pytest.mark.parametrize("latency", [0.0, 0.02])
def test_lockstep_equals_run_mission(ros, tmp_path, latency):
    ref = run_mission(QUICK, trace_path=str(tmp_path / "ref.jsonl"))
    trace = TraceWriter(tmp_path / "ros.jsonl", QUICK.to_dict())
    node = _system(ros, QUICK, trace=trace, latency=latency)
    assert ros.spin_until(node.done.done, timeout=60)
    got = node.results
    assert ref["success"] and got["success"] and got["reason"] == "reached"
    for key in ("waypoints", "waypoint_beliefs", "distance_to_target", "trajectory", "controls", "epochs",
                "first_aware_epoch", "messages", "deliveries", "waiting_epochs", "path_length", "plan_exact",
                "d_bar", "scenario"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")
    assert got["transport"]["missed_tx"] == 0 and got["transport"]["rejected"] == {}
    if latency:  # every epoch waited for its delayed delivery
        assert got["transport"]["epoch_ms_median"] >= 1000 * latency


def test_lockstep_with_noisy_motion_and_closed_loop_tracking_equals_run_mission(ros, tmp_path):
    # The odometry pose and its sigma travel in robot/neighbours, the plan back in robot/cmd; the world
    # drives it with the tracker and the noise streams as run_mission does.
    s = QUICK.replace(actuation_noise=0.1, odometry_noise=0.1, tracking="closed_loop",
                      obstacles=((80.0, 80.0, 15.0),))
    ref = run_mission(s, trace_path=str(tmp_path / "ref.jsonl"))
    node = _system(ros, s, trace=TraceWriter(tmp_path / "ros.jsonl", s.to_dict()))
    assert ros.spin_until(node.done.done, timeout=60)
    got = node.results
    assert len(ref["waypoints"]) >= 2 and ref["odometry_error"]["final"] > 0
    for key in ("success", "reason", "waypoints", "trajectory", "odometry", "tracking_error", "odometry_error",
                "collisions", "controls", "epochs", "path_length", "scenario"):
        assert got[key] == ref[key], key
    assert read_trace(tmp_path / "ros.jsonl") == read_trace(tmp_path / "ref.jsonl")


def test_discovery_timeout_names_the_missing_sensors(ros):
    node = _system(ros, QUICK.replace(n_sensors=3), sensors=[1], discovery_timeout=0.5)
    assert ros.spin_until(node.done.done, timeout=10)
    assert node.results["success"] is False
    assert node.results["reason"].startswith("discovery timeout: 2 of 3 sensors not heard after 0.5 s (ids 0, 2)")


def test_an_auto_discovery_gives_up_once_no_sensor_appeared_for_its_patience(ros, monkeypatch):
    import world_sim.ros.timeouts as timeouts

    monkeypatch.setattr(timeouts, "DISCOVERY_FLOOR", 0.5)  # max(0.5, N / 10): 0.5 s for 3 sensors
    node = _system(ros, QUICK.replace(n_sensors=3), sensors=[1])  # discovery_timeout: auto, the default
    assert node.options.discovery_timeout == -1.0
    assert ros.spin_until(node.done.done, timeout=10)
    reason = node.results["reason"]
    assert reason.startswith("discovery timeout: 2 of 3 sensors not heard after ") and reason.endswith(
        " s (ids 0, 2); none new for 0.5 s"), reason


def test_a_sensor_with_another_d_bar_is_refused_with_the_value_to_use(ros):
    node = _system(ros, QUICK.replace(n_sensors=2), sensors=[0], discovery_timeout=1.0)
    ros.add(SensorAgentNode(agent=SensorBelief(1, theta=QUICK.theta, d_bar=9), context=ros.context,
                            parameter_services=False, key=None))
    assert ros.spin_until(node.done.done, timeout=10)
    assert node.results["success"] is False
    assert node.results["reason"] == ("discovery timeout: 1 of 2 sensors not heard after 1 s (ids 1); sensor 1: "
                                      "d_bar 9 disagrees with the world's 6 (run it with -p d_bar:=6)")
    assert node.results["transport"]["ignored"]["tx:d_bar"] >= 1


def test_wall_clock_epochs_drop_a_silent_sensor(ros):
    tiny = Scenario(n_sensors=3, area_width=60.0, area_height=60.0, target=(30.0, 30.0), robot_start=(1.0, 1.0),
                    d_bar=2, max_epochs=8, plan_iterations=200, v_min=0.5, v_max=1.0, seed=1)
    node = _system(ros, tiny, sensors=[0, 1], lockstep=False, epoch_rate_hz=40.0)
    peer = ros.node("silent")
    # Sensor 2 announces itself and then never answers.
    tx2 = peer.create_publisher(String, sensor_topic(2, "tx"), SENSOR_QOS)
    rx0 = Inbox(ros, peer, sensor_topic(0, "rx"), SENSOR_QOS)
    heard2 = Inbox(ros, peer, sensor_topic(2, "rx"), SENSOR_QOS)  # its detection goes inside (the default)
    hello = String(data=encode("belief", {"sender": 2, "epoch": 0, "belief": 0.0}))
    assert ros.spin_until(lambda: tx2.publish(hello) or node.phase != "discovery", timeout=10)
    assert ros.spin_until(node.done.done, timeout=20)
    r = node.results
    assert r["epochs"] >= tiny.max_epochs
    assert r["transport"]["missed_tx"] >= r["epochs"]  # sensor 2, every epoch
    assert len(heard2.items) >= r["epochs"] - 1  # it was asked every epoch
    senders = [{m["sender"] for m in decode("rx", t)["messages"]} for t in rx0.items]
    assert len(senders) >= r["epochs"] - 1
    assert all(2 not in s for s in senders[1:])  # dropped once its first tx was missing


def test_bad_tx_is_counted_and_interrupt_ends_with_a_valid_trace(ros, tmp_path):
    trace = TraceWriter(tmp_path / "t.jsonl", QUICK.to_dict())
    node = _system(ros, QUICK.replace(max_epochs=100000, target=(199.0, 199.0)), trace=trace)
    peer = ros.node("liar")
    pub = peer.create_publisher(String, sensor_topic(0, "tx"), SENSOR_QOS)
    assert ros.spin_until(lambda: node.world.epoch >= 4, timeout=30)
    pub.publish(String(data="]"))
    pub.publish(String(data=encode("belief", {"sender": 5, "epoch": 1, "belief": 0.5})))
    assert ros.spin_until(lambda: sum(node.rejected.values()) == 2, timeout=10)
    assert dict(node.rejected) == {"tx:message": 1, "tx:sender": 1}
    node.interrupt()
    assert node.done.done() and node.results["reason"] == "interrupted" and node.results["success"] is False
    header, lines = read_trace(tmp_path / "t.jsonl")
    assert [ln["epoch"] for ln in lines] == list(range(1, len(lines) + 1)) and len(lines) >= 3


def test_scenario_parameters_round_trip(ros):
    s = Scenario(obstacles=((100.0, 100.0, 20.0), (300.0, 50.0, 5.0)), d_bar=None, target=(10.0, 20.0),
                 robust=True)
    node = ros.node("params")
    values = declare_scenario_parameters(node, s)
    assert list(node.get_parameter("obstacles").value) == [100.0, 100.0, 20.0, 300.0, 50.0, 5.0]
    assert node.get_parameter("d_bar").value == 0
    assert scenario_from_parameters(values) == s


def test_rbf_smoothing_auto_is_the_double_parameter_minus_one(ros):
    s = Scenario(rbf_smoothing="auto")
    node = ros.node("params_auto")
    values = declare_scenario_parameters(node, s)
    assert node.get_parameter("rbf_smoothing").value == -1.0
    assert scenario_from_parameters(values) == s
    with pytest.raises(ValueError, match=r"^rbf_smoothing: must be >= 0 or auto \(-1 as a ROS parameter\), got -0.5$"):
        scenario_from_parameters({**values, "rbf_smoothing": -0.5})


def test_needs_a_core_not_started(ros):
    setup = setup_mission(Scenario(n_sensors=5, d_bar=3))
    with pytest.raises(ValueError, match=r"core: expected a MissionCore, got World"):
        WorldSimNode(core=setup.world, context=ros.context)
    core = MissionCore(scenario=setup.scenario, world=setup.world, **setup.streams.core_streams())
    core.start(np.zeros(5))
    with pytest.raises(ValueError, match=r"core: expected a mission not started, got one deciding"):
        WorldSimNode(core=core, context=ros.context)


# ---------------------------------------------------------------------------- authentication, faults, fuzzing
import json  # noqa: E402
import time  # noqa: E402

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from msgs_json import SwarmKey  # noqa: E402
from msgs_json.wire import topic_key  # noqa: E402
from tests.ros_support import FUZZ, feed, garbage  # noqa: E402

KEY = SwarmKey(bytes(range(32)))
_SAME = ("success", "reason", "waypoints", "waypoint_beliefs", "distance_to_target", "trajectory", "controls",
         "epochs", "first_aware_epoch", "messages", "deliveries", "waiting_epochs", "path_length", "plan_exact")


def _same_as_reference(got, ref, got_trace=None, ref_trace=None):
    for key in _SAME:
        assert got[key] == ref[key], key
    if got_trace is not None:
        assert read_trace(got_trace) == read_trace(ref_trace)


def test_signed_lockstep_with_packet_loss_equals_run_mission(ros, tmp_path):
    lossy = QUICK.replace(packet_loss=0.3)
    ref = run_mission(lossy, trace_path=str(tmp_path / "ref.jsonl"))
    node = _system(ros, lossy, trace=TraceWriter(tmp_path / "ros.jsonl", lossy.to_dict()), key=KEY)
    assert ros.spin_until(node.done.done, timeout=60)
    _same_as_reference(node.results, ref, tmp_path / "ros.jsonl", tmp_path / "ref.jsonl")
    assert node.world.lost_total > 0
    sec = node.results["security"]["world"]
    assert sec["auth"] and sec["accepted"] >= QUICK.n_sensors * ref["epochs"]
    assert all(sec[k] == 0 for k in ("rejected_unsigned", "rejected_forged", "rejected_replayed", "rejected_invalid"))
    assert sec["strict_path"] == 0  # every genuine message took the fast path


def _tx_capture(ros, peer, sensor_id):
    return Inbox(ros, peer, sensor_topic(sensor_id, "tx"), SENSOR_QOS)


def test_replayed_and_forged_messages_are_all_rejected(ros):
    """A listener without the key captures genuine signed messages and sends them again, as they are
    (replays) or with the belief raised to 1.0 (forgeries): every one is rejected, the mission is unchanged."""
    ref = run_mission(QUICK)
    node = _system(ros, QUICK, key=KEY, resend_period=30.0)
    peer = ros.node("eavesdropper")
    tx0, rx3 = _tx_capture(ros, peer, 0), Inbox(ros, peer, sensor_topic(3, "rx"), SENSOR_QOS)
    to_world = peer.create_publisher(String, sensor_topic(0, "tx"), SENSOR_QOS)
    to_s3 = peer.create_publisher(String, sensor_topic(3, "rx"), SENSOR_QOS)
    to_s5 = peer.create_publisher(String, sensor_topic(5, "rx"), SENSOR_QOS)
    assert ros.spin_until(lambda: node.world.epoch >= 6 and len(tx0.items) >= 5, timeout=30)
    sensors = {n.sensor_id: n for n in ros.nodes if isinstance(n, SensorAgentNode)}
    sent = {"replayed": 0, "forged": 0}
    for text in tx0.items[-4:] + rx3.items[-4:]:
        forged = json.loads(text)
        if "belief" in forged:
            forged["belief"] = 1.0
        else:
            forged["messages"] = [{"sender": m["sender"], "belief": 1.0} for m in forged["messages"]] or \
                [{"sender": 1, "belief": 1.0}]
        forged = json.dumps(forged, sort_keys=True, separators=(",", ":"))
        pub = to_world if "belief" in json.loads(text) else to_s3
        pub.publish(String(data=text))
        pub.publish(String(data=forged))
        sent["replayed"] += 1
        sent["forged"] += 1
        if pub is to_s3:
            to_s5.publish(String(data=text))  # sensor 3's rx on sensor 5's topic: a forgery there
            sent["forged"] += 1
    rejected = lambda: (node.wire.counters["rejected_replayed"] + sensors[3].wire.counters["rejected_replayed"],  # noqa: E731
                        node.wire.counters["rejected_forged"] + sensors[3].wire.counters["rejected_forged"]
                        + sensors[5].wire.counters["rejected_forged"])
    assert ros.spin_until(lambda: rejected() == (sent["replayed"], sent["forged"]), timeout=20), (rejected(), sent)
    assert ros.spin_until(node.done.done, timeout=60)
    _same_as_reference(node.results, ref)
    assert node.results["security"]["world"]["reasons"] == {"tx:forged": 4, "tx:replayed": 4}


def test_restarted_navigator_resumes_and_the_mission_completes(ros):
    node = _system(ros, QUICK, key=KEY, resend_period=0.5)
    (nav,) = [n for n in ros.nodes if isinstance(n, RobotNavigatorNode)]
    assert ros.spin_until(lambda: len(node.out["waypoints"]) >= 1 and node.phase == "advancing", timeout=30)
    decided = node.out["waypoints"][:]
    ros.executor.remove_node(nav)
    ros.nodes.remove(nav)
    nav.destroy_node()  # its state is gone: a crash
    ros.spin_for(0.3)
    s = node.scenario
    fresh = ros.add(RobotNavigatorNode(navigator=Navigator(config=NavigatorConfig.from_scenario(s), seed=s.seed + 1),
                                       context=ros.context, parameter_services=False, key=KEY))
    assert ros.spin_until(node.done.done, timeout=60)
    r = node.results
    assert r["success"] and r["reason"] == "reached", r["reason"]
    assert r["waypoints"][:len(decided)] == decided and fresh.navigator.decisions >= 1
    assert r["security"]["world"]["rejected_replayed"] == 0


def test_destroyed_sensors_are_marked_dead_and_the_mission_completes(ros):
    """30 % of the sensors vanish mid-mission (their nodes destroyed); lockstep stops waiting for them."""
    node = _system(ros, QUICK, key=KEY, dead_after=0.5, resend_period=0.2)
    assert ros.spin_until(lambda: node.world.epoch >= 5, timeout=30)
    sensors = [n for n in ros.nodes if isinstance(n, SensorAgentNode)]
    victims = sensors[::3][:12]
    for n in victims:
        ros.executor.remove_node(n)
        ros.nodes.remove(n)
        n.destroy_node()
    assert ros.spin_until(node.done.done, timeout=60)
    r = node.results
    ids = sorted(n.sensor_id for n in victims)
    assert r["transport"]["dead_total"] == 12 and sorted(i for d in r["transport"]["dead"] for i in d["ids"]) == ids
    assert all(d["reason"] == "silent for 0.5 s" for d in r["transport"]["dead"])
    assert r["reason"] == "reached" or r["reason"].startswith("max_epochs"), r["reason"]
    assert r["epochs"] > 6 and not node.world.alive[ids].any()


def _world_state(node):
    led = node.ledger
    return (led.known.tobytes(), led.known_epoch.tobytes(), led.replied.tobytes(), led.n_replied, node.phase,
            node.world.epoch, node.navigator.cmd_epoch, len(node.out["waypoints"]), node.dead.tobytes(), led.late_tx)


def _world_handled(node):
    return sum(node.rejected.values()) + sum(node.ignored.values())


@pytest.mark.parametrize("auth", [False, True], ids=["plain", "signed"])
def test_fuzzed_tx_and_cmd_never_crash_nor_change_the_world(ros, tmp_path, auth, capfd):
    key = KEY if auth else None
    ref = run_mission(QUICK, trace_path=str(tmp_path / "ref.jsonl"))
    node = _system(ros, QUICK, key=key, trace=TraceWriter(tmp_path / "ros.jsonl", QUICK.to_dict()))
    assert ros.spin_until(lambda: node.world.epoch >= 4, timeout=30)
    state = _world_state(node)
    cbs = {s.topic_name: s.callback for s in node.subscriptions}
    k = node.world.epoch
    before_cases, before_crashes = FUZZ["cases"], FUZZ["crashes"]
    t0 = time.monotonic()

    def fuzz(topic, kind, base, sender):
        @settings(max_examples=150, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(garbage(kind, base, key=topic_key(KEY, topic) if auth else None, sender=sender))
        def run(case):
            label, msg = case
            handled = _world_handled(node)
            assert not feed(cbs["/" + topic], msg), label
            assert _world_handled(node) == handled + 1, (label, msg)
            assert _world_state(node) == state, label

        run()

    for i in (0, 17):
        # Epochs the world must ignore: repeats of what it has, or epochs it never sent.
        old = int(node.ledger.known_epoch[i])
        epochs = st.integers(1, old) | st.integers(k + 1, k + 5)
        fuzz(sensor_topic(i, "tx"), "belief", lambda draw, i=i, epochs=epochs: {
            "schema": "belief/1", "sender": i, "epoch": draw(epochs), "belief": draw(st.floats(0, 1))}, f"sensor_{i}")
    cmd_epochs = st.integers(0, max(0, node.navigator.cmd_epoch - 1)) | st.integers(k + 1, k + 5)
    fuzz("robot/cmd", "cmd", lambda draw: {
        "schema": "cmd/1", "epoch": draw(cmd_epochs), "plan_id": draw(st.integers(0, 9)),
        "controls": draw(st.lists(st.lists(st.floats(0, 10), min_size=3, max_size=3), max_size=3))}, "robot_navigator")
    elapsed = time.monotonic() - t0
    cases = FUZZ["cases"] - before_cases
    assert node.wire.warnings <= 2 * (1 + elapsed / node.wire.warn_period)
    assert FUZZ["crashes"] == before_crashes == 0
    # Still alive, and none of it changed the mission.
    assert ros.spin_until(node.done.done, timeout=60)
    _same_as_reference(node.results, ref, tmp_path / "ros.jsonl", tmp_path / "ref.jsonl")
    with capfd.disabled():
        print(f"\nfuzz world_sim ({'signed' if auth else 'plain'}): {cases} cases, "
              f"{FUZZ['crashes'] - before_crashes} crashes, {node.wire.warnings} warnings logged, "
              f"rejected {sum(node.rejected.values())}, ignored {dict(node.ignored)}")


def test_garbage_tx_over_dds_is_counted(ros):
    node = _system(ros, QUICK.replace(n_sensors=3), sensors=[], key=KEY, discovery_timeout=0)
    peer = ros.node("noise")
    pub = peer.create_publisher(String, sensor_topic(1, "tx"), SENSOR_QOS)
    cmd = peer.create_publisher(String, "robot/cmd", LATCHED_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() and cmd.get_subscription_count())
    batch = ["", "]", "{}", json.dumps({"schema": "belief/1", "sender": 1, "epoch": 0, "belief": 1.0}),
             json.dumps({"schema": "belief/1", "sender": 1, "epoch": 0, "belief": 1.0,
                         "auth": {"sender": "sensor_1", "epoch": 0, "nonce": "00", "mac": "0" * 64}})]
    for text in batch:
        pub.publish(String(data=text))
    pub.publish(b"\x00\x01\x00\x00\x02\x00\x00\x00{")  # not a String sample at all
    cmd.publish(String(data=json.dumps({"schema": "cmd/1", "epoch": 0, "plan_id": 1, "controls": [[9.0, 0.0, 5.0]]})))
    assert ros.spin_until(lambda: sum(node.rejected.values()) == len(batch) + 2, timeout=10), dict(node.rejected)
    assert dict(node.rejected) == {"tx:message": 3, "tx:unsigned": 2, "tx:forged": 1, "cmd:unsigned": 1}
    assert not node.ledger.seen0.any() and node.phase == "discovery"


def test_a_restarted_sensor_is_heard_and_replays_of_its_old_messages_are_not(ros):
    """Sensor 3's node is destroyed mid-mission and a fresh one takes its place (a restarted worker): its
    hellos (epoch 0, signed afresh) are accepted and ignored as hellos, not counted as replays, although
    the world heard sensor 3 at later epochs; verbatim copies of the old node's hello and tx, sent again
    after the restart, are still rejected as replays; and the lockstep mission goes on."""
    peer = ros.node("eavesdropper")
    tx3 = _tx_capture(ros, peer, 3)  # before the sensors exist: it hears their hellos too
    node = _system(ros, QUICK, key=KEY, resend_period=3.0)
    to_world = peer.create_publisher(String, sensor_topic(3, "tx"), SENSOR_QOS)
    assert ros.spin_until(lambda: node.world.epoch >= 6 and node.ledger.known_epoch[3] >= 5, timeout=30)
    old = next(n for n in ros.nodes if isinstance(n, SensorAgentNode) and n.sensor_id == 3)
    ros.executor.remove_node(old)
    ros.nodes.remove(old)
    old.destroy_node()  # a crash: its state is gone
    captured = list(tx3.items)
    old_hello = next(t for t in captured if json.loads(t)["epoch"] == 0)
    old_tx = [t for t in captured if json.loads(t)["epoch"] > 0][-3:]
    hellos_before = node.ignored["tx:hello"]
    s = node.scenario
    fresh = ros.add(SensorAgentNode(agent=SensorBelief(3, theta=s.theta, d_bar=s.d_bar), context=ros.context,
                                    parameter_services=False, key=KEY))
    # The world re-sends the open epoch to it after resend_period; until then it keeps saying hello.
    assert ros.spin_until(lambda: fresh.last_epoch > 0, timeout=20)
    assert node.ignored["tx:hello"] > hellos_before  # its hello was accepted (and is of no use after discovery)
    for text in [old_hello] + old_tx:
        to_world.publish(String(data=text))
    assert ros.spin_until(lambda: node.wire.rejected["tx:replayed"] >= 1 + len(old_tx), timeout=10)
    assert ros.spin_until(node.done.done, timeout=60)
    r = node.results
    assert r["reason"] == "reached" or r["reason"].startswith("max_epochs"), r["reason"]
    assert r["security"]["world"]["reasons"] == {"tx:replayed": 1 + len(old_tx)}
    assert r["security"]["world"]["rejected_replayed"] == 1 + len(old_tx)
