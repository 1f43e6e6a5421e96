"""swarmnav.bench.ros_epoch: argument checks (the measurement itself runs minutes; see docs for its numbers)."""

import pytest

from swarmnav.bench.ros_epoch import measure_ros_epoch


@pytest.mark.parametrize("kw, match", [
    ({"auth": "maybe"}, r"auth: must be 'on', 'off' or 'both', got 'maybe'"),
    ({"floor": "fast"}, r"floor: must be 'string', 'serialized' or 'both', got 'fast'"),
    ({"repeat": 0}, r"n_sensors, epochs, processes, repeat: must be >= 1"),
])
def test_bad_arguments_are_one_line_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        measure_ros_epoch(10, 5, 1, **kw)


@pytest.mark.ros
def test_a_small_measurement_reports_every_floor_and_ratio():
    r = measure_ros_epoch(8, 5, 1, auth="on", floor="string")
    for key in ("floor_string_epoch_ms", "floor_string_signed_epoch_ms", "mission_epoch_ms_auth_on"):
        assert r[key] > 0, key
    # 8 sensors rarely make the robot aware: without a leg there are no consecutive epochs to time.
    assert r["mission_cycle_ms_auth_on"] is None or r["mission_cycle_ms_auth_on"] > 0
    assert r["ratio_auth_on_to_string"] == r["mission_epoch_ms_auth_on"] / r["floor_string_epoch_ms"]
    assert r["ratio_auth_on_to_string_signed"] == r["mission_epoch_ms_auth_on"] / r["floor_string_signed_epoch_ms"]
    assert [run["kind"] for run in r["runs"]] == ["floor_string", "floor_string_signed", "auth_on"]
    assert all(run["probe_ms"] > 0 and run["load_1min"] >= 0 for run in r["runs"])
    # What ran: max_epochs is checked at decision points, so the mission may run past it.
    assert r["floor_epochs"] == 5 and r["mission_max_epochs"] == 5
    assert r["mission_epochs"] == [r["runs"][2]["epochs"]] and r["mission_epochs"][0] >= 1


@pytest.mark.ros
def test_a_floor_of_merged_messages_answers_the_rx_alone():
    from swarmnav.bench.ros_epoch import measure_floor

    r = measure_floor(6, 4, 1, merged=True)
    assert r["epochs"] == 4 and r["epoch_ms_median"] > 0 and r["discovery_s"] > 0


def test_detect_in_rx_both_is_for_the_scaling_table_only(capsys):
    from swarmnav.bench.ros_epoch import main

    with pytest.raises(SystemExit) as info:
        main(["--sensors", "150", "--detect-in-rx", "both"])
    assert info.value.code == 2
    assert "--detect-in-rx both: only with the scaling table (--sensors a list or --discovery)" in capsys.readouterr().err


def test_a_bad_sensor_list_is_a_usage_error(capsys):
    from swarmnav.bench.ros_epoch import main

    with pytest.raises(SystemExit) as info:
        main(["--sensors", "150,x"])
    assert info.value.code == 2
    assert "--sensors: expected positive integers separated by commas, got '150,x'" in capsys.readouterr().err


@pytest.mark.ros
def test_a_small_scaling_table_has_a_row_per_size_and_protocol():
    from swarmnav.bench.ros_scale import format_table, measure_scale

    rows = measure_scale([12], ["simple", "server"], epochs=15, processes=1, floor_epochs=3,
                         detect_in_rx=(False, True))
    assert [(r["n_sensors"], r["discovery"], r["detect_in_rx"]) for r in rows] == [
        (12, "simple", False), (12, "simple", True), (12, "server", False), (12, "server", True)]
    for r in rows:
        # A hosted sensor announces its tx writer and its rx and detect readers only (swarm_only).
        assert r["endpoints_per_sensor"] == (2 if r["detect_in_rx"] else 3)  # no detect reader with it
        assert r["mission_discovery_s"] > 0 and r["floor_discovery_s"] > 0 and r["mission_epoch_ms_median"] > 0
        assert r["mission_workers"] == 1 and r["mission_worker_mib"] > 10 and r["mission_epochs"] == 15
        assert r["mission_worker_threads"] > 1 and r["mission_dead_total"] == 0
        assert r["mission_max_epochs"] == 15 and 0 < r["mission_after_discovery_s"] < r["mission_wall_s"]
        assert len(r["loadavg_before"]) == 3 and r["probe_ms_before"] > 0
    table = format_table(rows).splitlines()
    assert all(line.endswith(f" | {r['probe_ms_before']:.1f} |") for line, r in zip(table[2:], rows))
    assert len(table) == 6 and [line.split(" | ")[:4] for line in table[2:]] == [
        ["| 12", "simple", "no", "3"], ["| 12", "simple", "yes", "2"], ["| 12", "server", "no", "3"],
        ["| 12", "server", "yes", "2"]]


def test_a_capped_mission_says_its_epochs_and_its_cap():
    """max_epochs is checked at decision points: a capped mission runs its leg out, past the cap."""
    from swarmnav.bench.ros_scale import _epochs

    capped = {"mission_epochs": 70, "mission_max_epochs": 60, "mission_reached": False,
              "mission_reason": "max_epochs (60) reached at distance 169.4"}
    assert _epochs(capped) == "70 (cap 60)"
    assert _epochs({**capped, "mission_epochs": 57, "mission_reached": True, "mission_reason": "reached"}) == "57"
    assert _epochs({"mission_epochs": 127, "mission_reached": True}) == "127"  # a row from before the cap was kept


def test_rows_into_a_missing_directory_is_a_usage_error(capsys, tmp_path):
    from swarmnav.bench.ros_epoch import main

    with pytest.raises(SystemExit) as info:
        main(["--sensors", "150", "--rows", str(tmp_path / "no" / "rows.jsonl")])
    assert info.value.code == 2
    assert f"--rows: the directory of {tmp_path / 'no' / 'rows.jsonl'} does not exist" in capsys.readouterr().err
