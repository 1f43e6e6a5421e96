"""The real-time table and figure, from a --transport ros sweep's rows."""

import csv

import pytest

from swarmnav.figures.realtime import load_rows, main, realtime_table, table_markdown
from swarmnav.tools.sweep import ROW_FIELDS, summarise, summary_table, wilson_interval
from swarmnav.tools.sweep_ros import TRANSPORT_FIELDS


def _write(path, rows):
    header = ["n_sensors", *ROW_FIELDS, *TRANSPORT_FIELDS]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=header)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in header})


def _row(n, seed, success, missed):
    return {"n_sensors": n, "seed": seed, "success": success, "missed_tx_frac": f"{missed:.5f}",
            "late_tx_frac": f"{missed / 2:.5f}", "epoch_ms_p90": "110.0", "epoch_ms_median": "100.0",
            "discovery_s": "3.00", "epoch_rate_hz": "10", "first_aware_epoch": "5", "epochs": "50",
            "path_ratio": "1.1" if success else "", "monotone": "1", "dead": "0", "lockstep": "0"}


def test_the_table_per_n_counts_successes_and_missed_tx(tmp_path):
    rows = [_row(150, s, 1, 0.0) for s in range(10)] + [_row(500, s, int(s < 7), s / 100) for s in range(10)]
    _write(tmp_path / "rt.csv", rows)
    t150, t500 = realtime_table(load_rows(tmp_path / "rt.csv"))
    assert (t150["n_sensors"], t150["missions"], t150["success_rate"], t150["missed_mean"]) == (150, 10, 1.0, 0.0)
    assert t500["success_rate"] == 0.7 and t500["success_ci"] == wilson_interval(7, 10)
    assert t500["missed_median"] == pytest.approx(0.045) and t500["missed_mean"] == pytest.approx(0.045)
    assert t500["missed_median_ci"] == (0.01, 0.08)  # [x_(2), x_(9)] of 10
    md = table_markdown([t150, t500])
    assert "| 500 | 10 | 70 % [40, 89] | 4.50 % | 4.50 % [1.00, 8.00] | 2.25 % | 110 | 3.0 | – |" in md
    assert main(["--rows", str(tmp_path / "rt.csv"), "--out", str(tmp_path / "rt.png")]) == 0
    assert (tmp_path / "rt.png").stat().st_size > 10_000
    # The sweep's own summary carries the transport's medians too.
    (s,) = summarise([{k: str(v) for k, v in r.items()} for r in rows if r["n_sensors"] == 500], ["n_sensors"])
    assert s["median_missed_tx_frac"] == pytest.approx(0.045) and s["dead_missions"] == 0
    assert "| 4.50 % [1.00, 8.00] | 2.25 % [0.50, 4.00] | 3.000 | 100.000 | 110.000 | 0 |" in summary_table([s],
                                                                                                   ["n_sensors"])


def test_a_file_that_is_no_ros_sweep_is_one_line(tmp_path, capsys):
    (tmp_path / "x.csv").write_text("theta,seed,success\n0.2,0,1\n")
    assert main(["--rows", str(tmp_path / "x.csv"), "--out", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err == (f"realtime: {tmp_path / 'x.csv'}: not a --transport ros sweep over n_sensors "
                                       "(no n_sensors, missed_tx_frac, late_tx_frac, epoch_ms_p90, discovery_s, "
                                       "epoch_rate_hz)\n")
