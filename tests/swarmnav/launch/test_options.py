"""swarmnav.launch.options: every launch option checked once, in one line naming the field (API) or the flag (CLI)."""

import argparse
import dataclasses

import pytest

from msgs_json import AuthError, write_key
from swarmnav.cli import main
from swarmnav.launch.launcher import launch
from swarmnav.cli_common import CliError
from swarmnav.launch.options import LaunchOptionError, LaunchOptions, RosDiscovery, add_launch_arguments, domain_from_env
from world_sim.sim.scenario import Scenario


@pytest.mark.parametrize("changes, message", [
    ({"processes": 0}, "processes: must be an integer >= 1, got 0"),
    ({"processes": 2.0}, "processes: must be an integer >= 1, got 2.0"),
    ({"epoch_rate_hz": 0.0}, "epoch_rate_hz: must be > 0, got 0.0"),
    ({"epoch_rate_hz": float("nan")}, "epoch_rate_hz: must be > 0, got nan"),
    ({"restart": "always"}, "restart: must be 'never' or 'on-failure', got 'always'"),
    ({"domain_id": 233}, "domain_id: must be an integer in [0, 232], got 233"),
    ({"domain_id": True}, "domain_id: must be an integer in [0, 232], got True"),
    ({"dds_profile": "fast"}, "dds_profile: must be 'tuned' or 'default', got 'fast'"),
    ({"worker_loss": "ignore"}, "worker_loss: must be 'fail' or 'continue', got 'ignore'"),
    ({"failures": "both"}, "failures: must be 'radio' or 'crash', got 'both'"),
    ({"auth": False, "key_file": "swarm.key"}, "key_file: given with auth=False"),
    ({"dead_after": -1.0}, "dead_after: must be >= 0 (0 = never), got -1.0"),
    ({"discovery_timeout": -1.0}, "discovery_timeout: must be >= 0 (0 = forever), got -1.0"),
    ({"missing_tx": "keep"}, "missing_tx: must be 'drop' or 'last', got 'keep'"),
    ({"workers": "cloud"}, "workers: must be 'local' or 'remote', got 'cloud'"),
    ({"workers": "remote"}, "workers: 'remote' needs key_file or auth=False (the workers must hold the key)"),
    ({"discovery": "static"}, "discovery: must be 'simple' or 'server', got 'static'"),
    ({"relays": -1}, "relays: must be an integer >= 0 (0 = none), got -1"),
    ({"relays": 1.5}, "relays: must be an integer >= 0 (0 = none), got 1.5"),
    ({"discovery_server": "127.0.0.1:11811"}, "discovery_server: given without discovery='server'"),
    ({"discovery": "server", "discovery_server": "localhost:11811"},
     "discovery_server: expected IPV4_ADDRESS:PORT, e.g. 127.0.0.1:11811, got 'localhost:11811'"),
    ({"discovery": "server", "discovery_server": "127.0.0.1:0"},
     "discovery_server: expected IPV4_ADDRESS:PORT, e.g. 127.0.0.1:11811, got '127.0.0.1:0'"),
])
def test_a_bad_option_is_one_line_naming_the_field(changes, message):
    with pytest.raises(LaunchOptionError) as info:
        LaunchOptions(**changes)
    assert str(info.value) == message
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("argv, message", [
    (["--processes", "0"], "--processes: must be >= 1, got 0"),
    (["--epoch-rate", "0"], "--epoch-rate: must be > 0, got 0.0"),
    (["--domain-id", "300"], "--domain-id: must be in [0, 232], got 300"),
    (["--dead-after", "-1"], "--dead-after: must be >= 0, got -1.0"),
    (["--discovery-timeout", "-5"], "--discovery-timeout: must be >= 0, got -5.0"),
    (["--key", "swarm.key", "--no-auth"], "--key: cannot be combined with --no-auth"),
    (["--workers", "remote"], "--workers remote: give --key FILE (the key file the workers get too) or --no-auth"),
    (["--discovery-server", "1.2.3.4:5"], "--discovery-server: give it with --discovery server"),
    (["--relays", "-2"], "--relays: must be >= 0, got -2"),
])
def test_the_cli_names_the_flag(argv, message, capsys):
    assert main(["launch", *argv]) == 2
    assert capsys.readouterr().err == f"swarmnav: error: {message}\n"


def test_launch_key_options_are_checked(tmp_path, capsys):
    bad = tmp_path / "bad.key"
    bad.write_text("not hex\n")
    assert main(["launch", "--key", str(bad)]) == 2
    assert f"key file {bad}: expected hex digits" in capsys.readouterr().err
    assert main(["launch", "--key", str(tmp_path / "missing.key")]) == 2
    assert capsys.readouterr().err.strip().endswith("missing.key: cannot read: No such file or directory")
    # The API gets the key's own error, before anything starts.
    with pytest.raises(AuthError, match=r"expected hex digits"):
        LaunchOptions(key_file=str(bad))
    good = tmp_path / "swarm.key"
    write_key(good)
    assert LaunchOptions(key_file=str(good)).key_file == str(good)
    # The launch is the world: it needs the swarm key, not a node's topic keys.
    from msgs_json.keys import keys_for, load_key, write_topic_keys

    nav = tmp_path / "nav.key"
    write_topic_keys(nav, keys_for(load_key(good), "navigator"))
    assert main(["launch", "--key", str(nav)]) == 2
    assert capsys.readouterr().err == f"swarmnav: error: key file {nav}: holds the topic keys of navigator, not the swarm key\n"


def _parse(*argv):
    p = argparse.ArgumentParser()
    add_launch_arguments(p)
    return p.parse_args(list(argv))


def test_cli_defaults_are_the_options_defaults_but_lockstep():
    assert LaunchOptions.from_args(_parse(), env={}) == LaunchOptions(lockstep=False)
    got = LaunchOptions.from_args(_parse("--lockstep", "--epoch-rate", "4", "--processes", "3", "--domain-id", "7",
                                         "--discovery-timeout", "0", "--restart", "on-failure", "--missing-tx",
                                         "last", "--dds-profile", "default", "--no-auth", "--worker-loss",
                                         "continue", "--failures", "crash", "--dead-after", "0"),
                                  env={"ROS_DOMAIN_ID": "143"})
    assert got == LaunchOptions(lockstep=True, epoch_rate_hz=4.0, processes=3, domain_id=7, discovery_timeout=0.0,
                                restart="on-failure", missing_tx="last", dds_profile="default", auth=False,
                                worker_loss="continue", failures="crash", dead_after=0.0)


def test_the_timeouts_are_auto_unless_given_and_the_world_gets_minus_one_for_auto():
    o = LaunchOptions()
    assert (o.discovery_timeout, o.dead_after) == (None, None)
    assert o.discovery_timeout_for(150) == o.discovery_timeout_for(5000) == -1.0 == o.dead_after_parameter
    assert LaunchOptions(discovery_timeout=0).discovery_timeout_for(1000) == 0  # 0: forever
    assert LaunchOptions(discovery_timeout=30).discovery_timeout_for(1000) == 30.0
    assert LaunchOptions(dead_after=10).dead_after_parameter == 10.0


def test_the_detection_goes_inside_the_rx_by_default_and_the_two_message_transport_is_a_flag():
    assert LaunchOptions().detect_in_rx is True
    assert LaunchOptions.from_args(_parse(), env={}).detect_in_rx is True
    assert LaunchOptions.from_args(_parse("--detect-in-rx"), env={}).detect_in_rx is True  # still accepted
    assert LaunchOptions.from_args(_parse("--no-detect-in-rx"), env={}).detect_in_rx is False


def test_options_are_frozen_and_launch_takes_only_them():
    with pytest.raises(dataclasses.FrozenInstanceError):
        LaunchOptions().processes = 4
    with pytest.raises(ValueError, match=r"^options: expected a LaunchOptions, got dict$"):
        launch(Scenario(), {"lockstep": True})
    with pytest.raises(ValueError, match=r"^scenario: expected a Scenario, got dict$"):
        launch({}, LaunchOptions())


# ---------------------------------------------------------------------------- the user's domain and discovery
def test_domain_is_the_flag_else_ros_domain_id_else_picked():
    assert LaunchOptions.from_args(_parse("--domain-id", "7"), env={"ROS_DOMAIN_ID": "143"}).domain_id == 7
    got = LaunchOptions.from_args(_parse(), env={"ROS_DOMAIN_ID": "143"})
    assert (got.domain_id, got.domain_source, got.resolved_domain_source) == (143, "ROS_DOMAIN_ID", "ROS_DOMAIN_ID")
    flag = LaunchOptions.from_args(_parse("--domain-id", "0"), env={})
    assert (flag.domain_id, flag.resolved_domain_source) == (0, "option")
    for env in ({}, {"ROS_DOMAIN_ID": ""}, {"ROS_DOMAIN_ID": "  "}):  # rcl too takes empty for unset
        got = LaunchOptions.from_args(_parse(), env=env)
        assert (got.domain_id, got.resolved_domain_source) == (None, "picked")
    assert domain_from_env({"ROS_DOMAIN_ID": "232"}) == 232 and domain_from_env({"ROS_DOMAIN_ID": " 0 "}) == 0


@pytest.mark.parametrize("value", ["abc", "233", "-1", "1.5", "0x10"])
def test_a_bad_ros_domain_id_is_one_line_naming_it(value):
    message = f"ROS_DOMAIN_ID: must be an integer in [0, 232], got {value!r}"
    with pytest.raises(LaunchOptionError, match=rf"^{_re(message)}$"):
        domain_from_env({"ROS_DOMAIN_ID": value})
    with pytest.raises(CliError, match=rf"^{_re(message)}$"):
        LaunchOptions.from_args(_parse(), env={"ROS_DOMAIN_ID": value})
    # Not read at all when --domain-id is given: rcl does not see it either (the domain is passed explicitly).
    assert LaunchOptions.from_args(_parse("--domain-id", "5"), env={"ROS_DOMAIN_ID": value}).domain_id == 5


def _re(text: str) -> str:
    import re

    return re.escape(text)


def test_the_cli_names_a_bad_ros_domain_id(monkeypatch, capsys):
    monkeypatch.setenv("ROS_DOMAIN_ID", "300")
    assert main(["launch"]) == 2
    assert capsys.readouterr().err == "swarmnav: error: ROS_DOMAIN_ID: must be an integer in [0, 232], got '300'\n"


def test_domain_source_is_checked():
    with pytest.raises(LaunchOptionError, match=r"^domain_source: must be 'option' or 'ROS_DOMAIN_ID', got 'env'$"):
        LaunchOptions(domain_id=3, domain_source="env")
    assert LaunchOptions().resolved_domain_source == "picked"
    assert LaunchOptions(domain_id=3).resolved_domain_source == "option"


def test_discovery_variables_are_read_as_rcl_reads_them():
    assert RosDiscovery.from_env({}) == RosDiscovery()
    got = RosDiscovery.from_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                                 "ROS_STATIC_PEERS": "192.168.0.1;remote.example;", "ROS_LOCALHOST_ONLY": "0"})
    assert got == RosDiscovery(range="LOCALHOST", static_peers=("192.168.0.1", "remote.example"), localhost_only=False)
    assert got.describe() == "discovery range LOCALHOST, static peers 192.168.0.1;remote.example"
    assert got.to_dict() == {"range": "LOCALHOST", "static_peers": ["192.168.0.1", "remote.example"],
                             "localhost_only": False, "effective_range": "LOCALHOST"}
    assert RosDiscovery().describe() == "discovery range SUBNET (default)"
    assert RosDiscovery().effective_range == "SUBNET"
    off = RosDiscovery.from_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF", "ROS_STATIC_PEERS": "10.0.0.2"})
    assert off.describe() == "discovery range OFF, static peers 10.0.0.2 (ignored with range OFF)"
    # ROS_LOCALHOST_ONLY=1 wins over the other two in Jazzy's rcl (with a deprecation warning).
    only = RosDiscovery.from_env({"ROS_LOCALHOST_ONLY": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert only.effective_range == "LOCALHOST"
    assert only.describe() == ("discovery localhost only (ROS_LOCALHOST_ONLY=1, deprecated; "
                               "ROS_AUTOMATIC_DISCOVERY_RANGE ignored)")
    assert RosDiscovery(localhost_only=True).describe() == "discovery localhost only (ROS_LOCALHOST_ONLY=1, deprecated)"


@pytest.mark.parametrize("env, message", [
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "localhost"},
     "ROS_AUTOMATIC_DISCOVERY_RANGE: must be SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT, got 'localhost'"),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET "},
     "ROS_AUTOMATIC_DISCOVERY_RANGE: must be SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT, got 'SUBNET '"),
    ({"ROS_STATIC_PEERS": "10.0.0.1;host a"},
     "ROS_STATIC_PEERS: expected host names or addresses (at most 255 characters, no spaces) separated by ';', "
     "got 'host a'"),
    ({"ROS_STATIC_PEERS": "a" * 256},
     f"ROS_STATIC_PEERS: expected host names or addresses (at most 255 characters, no spaces) separated by ';', "
     f"got '{'a' * 256}'"),
    ({"ROS_LOCALHOST_ONLY": "true"}, "ROS_LOCALHOST_ONLY: must be 0 or 1, got 'true'"),
])
def test_a_bad_discovery_variable_is_one_line_naming_it(env, message, monkeypatch, capsys):
    with pytest.raises(LaunchOptionError, match=rf"^{_re(message)}$"):
        RosDiscovery.from_env(env)
    with pytest.raises(CliError, match=rf"^{_re(message)}$"):
        LaunchOptions.from_args(_parse("--domain-id", "5"), env=env)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    assert main(["launch", "--domain-id", "5"]) == 2
    assert capsys.readouterr().err == f"swarmnav: error: {message}\n"
    # The API checks them too, before anything starts.
    with pytest.raises(LaunchOptionError, match=rf"^{_re(message)}$"):
        launch(Scenario(), LaunchOptions(domain_id=5))
