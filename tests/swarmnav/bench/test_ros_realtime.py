"""swarmnav.bench.ros_realtime: the epoch clock's arithmetic, CPU per process, small real-time runs and floors."""

import os
import time

import numpy as np
import pytest

from world_sim.mission.core import NextEpoch
from swarmnav.bench.ros_realtime import (EpochClock, ProcessCpu, measure_realtime_floor, realtime_table,
                                         summarise_intervals)


def test_intervals_on_the_clock_have_the_rate_and_no_jitter():
    s = summarise_intervals(np.full(20, 0.1), 10.0)
    assert s["epoch_rate_hz"] == pytest.approx(10.0)
    assert s["epoch_interval_ms_median"] == pytest.approx(100.0)
    assert s["epoch_jitter_ms_std"] == pytest.approx(0.0, abs=1e-9)
    assert s["epoch_jitter_ms_max"] == pytest.approx(0.0, abs=1e-9)


def test_jitter_is_the_deviation_from_the_period():
    s = summarise_intervals(np.array([0.1, 0.13, 0.1, 0.07]), 10.0)
    assert s["epoch_rate_hz"] == pytest.approx(10.0)  # the mean interval is the period
    assert s["epoch_jitter_ms_max"] == pytest.approx(30.0)
    assert s["epoch_jitter_ms_std"] == pytest.approx(1000 * np.std([0.1, 0.13, 0.1, 0.07]))
    slow = summarise_intervals(np.array([0.2, 0.2]), 10.0)
    assert slow["epoch_rate_hz"] == pytest.approx(5.0) and slow["epoch_jitter_ms_p90"] == pytest.approx(100.0)


def test_no_interval_gives_no_figures_and_a_bad_rate_is_refused():
    assert set(summarise_intervals(np.empty(0), 10.0).values()) == {None}
    with pytest.raises(ValueError, match=r"rate_hz: must be > 0, got 0"):
        summarise_intervals(np.ones(3), 0)


def test_the_clock_times_epochs_within_legs_only():
    clock = EpochClock()
    for first in (True, False, False, True, False):
        clock.see(NextEpoch(first=first))
        clock.see(object())  # any other action is not an epoch
        time.sleep(0.01)
    clock.close(None)
    gaps = clock.intervals()
    assert gaps.shape == (3,)  # two in the first leg, one in the second: not the gap across the decision
    assert (gaps > 0.005).all()


def test_cpu_of_this_process_is_counted():
    cpu = ProcessCpu()
    cpu.start()
    end = time.process_time() + 0.2
    while time.process_time() < end:
        pass
    cpu.stop()
    rows = cpu.report()
    mine = [r for r in rows if r["process"].startswith("launcher")]
    assert len(mine) == 1 and mine[0]["cpu_s"] >= 0.1 and 0 < mine[0]["cores"] <= 1.5
    assert mine[0]["rss_mib"] > 10  # this interpreter with numpy loaded
    assert os.getpid() > 0


def test_realtime_flags_are_checked(capsys):
    from swarmnav.bench.ros_epoch import main

    for argv, text in ((["--realtime", "--rate", "0"], "--rate: must be > 0, got 0.0"),
                       (["--realtime", "--max-missed", "2"], "--max-missed: must be in [0, 1], got 2.0"),
                       (["--realtime", "--set", "rbf_smoothing=x"],
                        "--set: rbf_smoothing: expected a number >= 0 or auto, got 'x'"),
                       (["--realtime", "--detect-in-rx", "both"], "--detect-in-rx both: not with --realtime"),
                       (["--floor-only"], "--floor-only: only with --realtime")):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        assert text in capsys.readouterr().err


@pytest.mark.ros
def test_a_small_real_time_mission_reports_what_kept_up_beside_its_floor():
    report = realtime_table([60], floor=("serialized",), rate_hz=10.0, epochs=15, processes=1, detect_in_rx=True,
                            overrides={"rbf_smoothing": "auto"})
    row = report["rows"][0]
    assert row["n_sensors"] == 60 and row["epochs"] >= 15
    assert 0 <= row["missed_tx_fraction"] <= 1 and 0 <= row["late_tx_fraction"] <= row["missed_tx_fraction"] + 1e-12
    assert row["missed_tx"] == round(row["missed_tx_fraction"] * 60 * row["epochs"])
    names = [r["process"] for r in row["cpu"]]
    assert names[0].startswith("launcher") and "worker 0-59" in names
    assert row["probe_ms"] > 0 and row["floors"][0]["probe_ms"] > 0
    if row["epoch_rate_hz"] is not None:  # a leg ran: its epochs are on the 10 Hz clock
        assert 5.0 < row["epoch_rate_hz"] < 11.0
    assert isinstance(row["keeps_up"], bool)
    (floor,) = row["floors"]
    assert floor["kind"] == "serialized" and floor["n_sensors"] == 60 and floor["epochs"] == 15
    assert floor["signed_sizes"] and floor["detect_in_rx"]
    assert _floor_processes(floor["cpu"]) == ["floor world", "floor worker 0-59"]
    assert report["largest_n_floor_keeping_up"] == (60 if floor["keeps_up"] else None)


def _floor_processes(rows):
    # The floor's own rows: other children of the test process (multiprocessing's resource tracker, left by an
    # earlier test) are reported too, by their command line.
    return [r["process"] for r in rows if r["process"].startswith("floor ")]


@pytest.mark.ros
@pytest.mark.parametrize("serialized,detect_in_rx", [(True, True), (False, False)])
def test_the_real_time_floor_counts_the_tx_of_each_epoch(serialized, detect_in_rx):
    r = measure_realtime_floor(10, rate_hz=10.0, epochs=12, processes=2, serialized=serialized,
                               detect_in_rx=detect_in_rx)
    assert r["epochs"] == 12 and r["missed_tx"] == round(r["missed_tx_fraction"] * 120)
    # Ten nodes at 10 Hz answer within the period: a tx counted against the wrong epoch would miss them all.
    assert r["missed_tx_fraction"] < 0.5 and r["late_tx"] <= r["missed_tx"]
    assert 8.0 < r["epoch_rate_hz"] < 11.0
    assert _floor_processes(r["cpu"]) == ["floor world", "floor worker 0-4", "floor worker 5-9"]


@pytest.mark.ros
def test_a_real_time_floor_past_what_the_machine_does_misses_and_says_so():
    # 2 kHz: one period (0.5 ms) is shorter than publishing 50 rx and hearing 50 tx back.
    r = measure_realtime_floor(50, rate_hz=2000.0, epochs=40, processes=1)
    assert r["missed_tx_fraction"] > 0.5 and not r["keeps_up"]


def test_a_real_time_floor_refuses_bad_sizes():
    with pytest.raises(ValueError, match=r"n_sensors, epochs, processes: must be >= 1, got 0, 5, 1"):
        measure_realtime_floor(0, epochs=5, processes=1)
    with pytest.raises(ValueError, match=r"rate_hz: must be > 0, got -1"):
        measure_realtime_floor(5, rate_hz=-1)
