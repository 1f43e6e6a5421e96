"""What a hosted sensor announces on DDS: its tx, rx and detect, nothing else (a real worker process)."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from sensor_agent.agent import SensorBelief
from sensor_agent.node import SensorAgentNode
from tests.ros_support import ros  # noqa: F401 (fixture)

pytestmark = pytest.mark.ros

_ROOT = Path(__file__).resolve().parents[2]


def _raw_endpoints(node):
    """{raw DDS topic: (writers, readers)} as this participant discovers them."""
    return {t: (len(node.get_publishers_info_by_topic(t, no_mangle=True)),
                len(node.get_subscriptions_info_by_topic(t, no_mangle=True)))
            for t, _ in node.get_topic_names_and_types(no_demangle=True)}


def _by_node(node, name):
    """(publishers, subscriptions, services, clients) of node ``name``; None until it is discovered."""
    if name not in node.get_node_names():
        return None
    return (sorted(t for t, _ in node.get_publisher_names_and_types_by_node(name, "/")),
            sorted(t for t, _ in node.get_subscriber_names_and_types_by_node(name, "/")),
            sorted(t for t, _ in node.get_service_names_and_types_by_node(name, "/")),
            sorted(t for t, _ in node.get_client_names_and_types_by_node(name, "/")))


def _want(i):
    return ([f"/sensors/s{i}/tx"], [f"/sensors/s{i}/detect", f"/sensors/s{i}/rx"], [], [])


def test_a_hosted_sensor_announces_only_tx_rx_detect(ros):
    probe = ros.node("probe")
    ros.spin_for(0.5)
    own = _raw_endpoints(probe)  # the probe's own extras, and the participants' ros_discovery_info
    env = dict(os.environ, PYTHONPATH=str(_ROOT))
    worker = subprocess.Popen(
        [sys.executable, "-m", "sensor_agent.host", "--ids", "4-5", "--no-auth", "--domain-id", str(ros.domain_id),
         "--scenario-json", json.dumps({"theta": 0.02, "d_bar": 4}), "--parent-pid", str(os.getpid())],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        # The extras, if any, are created before tx in the node's constructor and announced first.
        assert ros.spin_until(lambda: all(_by_node(probe, f"sensor_{i}") == _want(i) for i in (4, 5)), timeout=30)
        ros.spin_for(1.0)
        for i in (4, 5):
            assert _by_node(probe, f"sensor_{i}") == _want(i)
        raw = _raw_endpoints(probe)
        added = {t: (raw[t][0] - own.get(t, (0, 0))[0], raw[t][1] - own.get(t, (0, 0))[1]) for t in raw}
        added = {t: c for t, c in added.items() if c != (0, 0)}
        assert added == {"ros_discovery_info": (1, 1),  # the worker's participant, once for all its sensors
                         **{f"rt/sensors/s{i}/{leaf}": (1, 0) if leaf == "tx" else (0, 1)
                            for i in (4, 5) for leaf in ("tx", "rx", "detect")}}
    finally:
        worker.send_signal(signal.SIGTERM)
        _, err = worker.communicate(timeout=20)
    assert worker.returncode == 0, err.decode()


def test_a_hosted_sensor_of_a_detect_in_rx_launch_announces_no_detect_reader(ros):
    probe = ros.node("probe")
    env = dict(os.environ, PYTHONPATH=str(_ROOT))
    worker = subprocess.Popen(
        [sys.executable, "-m", "sensor_agent.host", "--ids", "8", "--no-auth", "--domain-id", str(ros.domain_id),
         "--scenario-json", json.dumps({"theta": 0.02, "d_bar": 4}), "--parent-pid", str(os.getpid()),
         "--detect-in-rx"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        want = (["/sensors/s8/tx"], ["/sensors/s8/rx"], [], [])
        assert ros.spin_until(lambda: _by_node(probe, "sensor_8") == want, timeout=30)
        ros.spin_for(1.0)
        assert _by_node(probe, "sensor_8") == want
    finally:
        worker.send_signal(signal.SIGTERM)
        _, err = worker.communicate(timeout=20)
    assert worker.returncode == 0, err.decode()


def test_a_sensor_on_its_own_keeps_what_a_ros_user_expects(ros):
    probe = ros.node("probe")
    ros.add(SensorAgentNode(agent=SensorBelief(6, theta=0.02, d_bar=4), context=ros.context, key=None))
    services = [f"/sensor_6/{s}" for s in ("describe_parameters", "get_parameter_types", "get_parameters",
                                           "get_type_description", "list_parameters", "set_parameters",
                                           "set_parameters_atomically")]
    want = (["/parameter_events", "/rosout", "/sensors/s6/tx"], ["/sensors/s6/detect", "/sensors/s6/rx"],
            services, [])
    assert ros.spin_until(lambda: _by_node(probe, "sensor_6") == want)


def test_swarm_only_wins_over_parameter_services(ros):
    probe = ros.node("probe")
    node = ros.add(SensorAgentNode(agent=SensorBelief(7, theta=0.02, d_bar=4), context=ros.context, key=None,
                                   parameter_services=True, swarm_only=True))
    assert ros.spin_until(lambda: _by_node(probe, "sensor_7") == _want(7))
    # Parameters still work locally; their events go nowhere.
    assert node.get_parameter("start_type_description_service").value is False
    node.set_parameters([node.get_parameter("theta").__class__("theta", value=0.05)])
    assert node.get_parameter("theta").value == 0.05


# ----------------------------------------------------------------------------
# The hosted nodes' periodic work: one timer for the host (HostTicker), one tick per node.
def _hosted(ros, ids, period=0.2):
    from sensor_agent.host import HostTicker

    nodes = [ros.add(SensorAgentNode(agent=SensorBelief(i, theta=0.02, d_bar=4), context=ros.context, key=None,
                                     swarm_only=True, own_timer=False, discovery_period=period)) for i in ids]
    return nodes, HostTicker(nodes)


def _timers(nodes):
    return sum(len(list(n.timers)) for n in nodes)


def _hellos(tx):
    return sum(1 for t in tx.items if json.loads(t)["epoch"] == 0)


def _answer(ros, peer, i):
    from std_msgs.msg import String

    from msgs_json import encode
    from msgs_json.ros import SENSOR_QOS
    from msgs_json.topics import sensor_topic

    pub = peer.create_publisher(String, sensor_topic(i, "detect"), SENSOR_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1)
    pub.publish(String(data=encode("detect", {"epoch": 1, "detected": False})))


def test_a_host_of_many_sensors_ticks_them_from_one_timer_and_hellos_repeat_until_answered(ros):
    from msgs_json.ros import SENSOR_QOS
    from msgs_json.topics import sensor_topic
    from tests.ros_support import Inbox

    nodes, ticker = _hosted(ros, range(40))
    assert _timers(nodes) == 1 and ticker.timer is not None  # not one per node
    peer = ros.node("peer")
    tx = {i: Inbox(ros, peer, sensor_topic(i, "tx"), SENSOR_QOS) for i in (0, 1, 39)}
    assert ros.spin_until(lambda: all(_hellos(t) >= 3 for t in tx.values()))  # re-sent, not only the first
    _answer(ros, peer, 0)
    assert ros.spin_until(lambda: nodes[0].heard and nodes[0] not in ticker.ticking)
    ros.spin_for(0.3)
    heard_at, others = _hellos(tx[0]), {i: _hellos(tx[i]) for i in (1, 39)}
    ros.spin_for(1.0)  # five periods
    assert _hellos(tx[0]) == heard_at  # answered: no more hellos
    assert all(_hellos(tx[i]) >= others[i] + 3 for i in (1, 39))  # the others go on
    assert _timers(nodes) == 1
    for i in range(1, 40):
        _answer(ros, peer, i)
    assert ros.spin_until(lambda: all(n.heard for n in nodes) and ticker.timer is None)
    assert _timers(nodes) == 0 and ticker.ticking == []


def test_the_hosts_timer_moves_when_its_node_is_destroyed(ros):
    nodes, ticker = _hosted(ros, range(3))
    first = ticker.owner
    first.stop()
    ros.executor.remove_node(first)
    first.destroy_node()
    ticker.rehome()
    assert ticker.owner is not first and ticker.owner in nodes and _timers(nodes[1:]) == 1
    assert first not in ticker.ticking


def test_tick_sends_the_hello_each_period_on_the_creation_phase_and_stops_when_heard(ros):
    nodes, _ = _hosted(ros, [7], period=0.5)
    node = nodes[0]
    sent = []
    node._publish_tx = lambda: sent.append(1)  # count what tick sends, without DDS timing
    due = node.protocol.hello_due
    assert node.tick(due - 0.01) and sent == []
    assert node.tick(due) and len(sent) == 1
    assert node.tick(due + 0.49) and len(sent) == 1  # once per period
    assert node.tick(due + 2.2) and len(sent) == 2  # late: one hello, not a burst of the missed ones
    assert node.protocol.hello_due == pytest.approx(due + 2.5)  # and the creation phase kept
    node.protocol.heard = True
    assert not node.tick(due + 10.0) and len(sent) == 2
    other = _hosted(ros, [8], period=0.5)[0][0]
    other._publish_tx = lambda: sent.append(8)
    other.stop()
    assert not other.tick(other.protocol.hello_due + 1.0) and 8 not in sent


def test_a_sensor_on_its_own_drives_its_tick_from_its_own_timer(ros):
    from msgs_json.ros import SENSOR_QOS
    from msgs_json.topics import sensor_topic
    from tests.ros_support import Inbox

    node = ros.add(SensorAgentNode(agent=SensorBelief(9, theta=0.02, d_bar=4), context=ros.context, key=None,
                                   discovery_period=0.2))
    assert len(list(node.timers)) == 1
    peer = ros.node("peer")
    tx = Inbox(ros, peer, sensor_topic(9, "tx"), SENSOR_QOS)
    assert ros.spin_until(lambda: _hellos(tx) >= 3)
    _answer(ros, peer, 9)
    assert ros.spin_until(lambda: node.heard and not list(node.timers))


@pytest.mark.parametrize("level", ["debug", "warn"])
def test_a_host_shows_rcl_lines_from_its_log_level_on(ros, level):
    # rcl says a lot at debug while it starts a node; at warn (a quiet launch) a healthy host says nothing.
    env = dict(os.environ, PYTHONPATH=str(_ROOT))
    worker = subprocess.Popen(
        [sys.executable, "-m", "sensor_agent.host", "--ids", "2", "--no-auth", "--domain-id", str(ros.domain_id),
         "--scenario-json", json.dumps({"theta": 0.02, "d_bar": 4}), "--log-level", level],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    probe = ros.node("probe")
    try:
        assert ros.spin_until(lambda: "sensor_2" in probe.get_node_names(), timeout=30)
    finally:
        worker.send_signal(signal.SIGTERM)
        _, err = worker.communicate(timeout=20)
    assert worker.returncode == 0, err
    lines = err.splitlines()
    if level == "debug":
        assert any(line.startswith("[DEBUG]") for line in lines), lines[:5]
    else:
        assert lines == []


def test_a_hosts_log_level_is_checked():
    out = subprocess.run([sys.executable, "-m", "sensor_agent.host", "--ids", "2", "--domain-id", "0",
                          "--scenario-json", "{}", "--log-level", "loud"], capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(_ROOT)), timeout=60)
    assert out.returncode == 2 and out.stderr.splitlines()[-1] == (
        "python -m sensor_agent.host: error: argument --log-level: invalid choice: 'loud' (choose from "
        "'debug', 'info', 'warn', 'error', 'fatal')")
