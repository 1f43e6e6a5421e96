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
