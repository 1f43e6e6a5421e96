"""world_sim.ros.options: every launch option checked once, in one line naming the field (API) or the flag (CLI)."""

import argparse
import dataclasses

import pytest

from msgs_json import AuthError, write_key
from world_sim.cli import main
from world_sim.ros.launcher import launch
from world_sim.ros.options import LaunchOptionError, LaunchOptions, add_launch_arguments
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
    ({"missing_tx": "keep"}, "missing_tx: must be 'drop' or 'last', got 'keep'"),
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
    (["--key", "swarm.key", "--no-auth"], "--key: cannot be combined with --no-auth"),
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


def _parse(*argv):
    p = argparse.ArgumentParser()
    add_launch_arguments(p)
    return p.parse_args(list(argv))


def test_cli_defaults_are_the_options_defaults_but_lockstep():
    assert LaunchOptions.from_args(_parse()) == LaunchOptions(lockstep=False)
    got = LaunchOptions.from_args(_parse("--lockstep", "--epoch-rate", "4", "--processes", "3", "--domain-id", "7",
                                         "--discovery-timeout", "0", "--restart", "on-failure", "--missing-tx",
                                         "last", "--dds-profile", "default", "--no-auth", "--worker-loss",
                                         "continue", "--failures", "crash", "--dead-after", "0"))
    assert got == LaunchOptions(lockstep=True, epoch_rate_hz=4.0, processes=3, domain_id=7, discovery_timeout=0.0,
                                restart="on-failure", missing_tx="last", dds_profile="default", auth=False,
                                worker_loss="continue", failures="crash", dead_after=0.0)


def test_discovery_timeout_defaults_to_a_tenth_of_a_second_per_sensor_at_least_a_minute():
    assert LaunchOptions().discovery_timeout_for(150) == 60.0
    assert LaunchOptions().discovery_timeout_for(1000) == 100.0
    assert LaunchOptions(discovery_timeout=0).discovery_timeout_for(1000) == 0  # 0: forever


def test_options_are_frozen_and_launch_takes_only_them():
    with pytest.raises(dataclasses.FrozenInstanceError):
        LaunchOptions().processes = 4
    with pytest.raises(ValueError, match=r"^options: expected a LaunchOptions, got dict$"):
        launch(Scenario(), {"lockstep": True})
    with pytest.raises(ValueError, match=r"^scenario: expected a Scenario, got dict$"):
        launch({}, LaunchOptions())
