"""The rbf_smoothing density figure: the sweeps' summaries per density, drawn."""

import csv

import numpy as np
import pytest

from swarmnav.figures.smoothing import SETTINGS, SWEEP_FILES, density_summary, smoothing_density_figure
from swarmnav.tools.sweep import ROW_FIELDS, summarise

PNG = b"\x89PNG\r\n\x1a\n"


def _write_sweeps(tmp_path, settings=SETTINGS):
    rng = np.random.default_rng(0)
    written = {}
    for n, name in SWEEP_FILES.items():
        rows = []
        for setting in settings:
            for seed in range(8):
                row = dict.fromkeys(ROW_FIELDS, "")
                row.update(rbf_smoothing=setting, seed=str(seed), success=str(int(seed != 3)), epochs="50",
                           first_aware_epoch="7", path_ratio=f"{1 + rng.random():.4f}", monotone="1",
                           decision_s=f"{rng.random():.4f}")
                rows.append(row)
        with open(tmp_path / name, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=["rbf_smoothing", *ROW_FIELDS])
            w.writeheader()
            w.writerows(rows)
        written[n] = rows
    return written


def test_the_summary_is_the_sweeps_per_density_and_setting(tmp_path):
    written = _write_sweeps(tmp_path)
    got = density_summary(tmp_path)
    assert [(s["n_sensors"], s["rbf_smoothing"]) for s in got] == [(n, s) for n in SWEEP_FILES for s in SETTINGS]
    for entry in got:
        want = {s["rbf_smoothing"]: s for s in summarise(written[entry["n_sensors"]], ["rbf_smoothing"])}
        assert entry == {"n_sensors": entry["n_sensors"], **want[entry["rbf_smoothing"]]}
        assert entry["success_rate"] == 7 / 8 and entry["path_ratio_ci_low"] <= entry["median_path_ratio"]


def test_a_missing_sweep_or_setting_is_named(tmp_path):
    with pytest.raises(ValueError, match=r"smoothing_auto.csv: cannot read the sweep"):
        density_summary(tmp_path)
    _write_sweeps(tmp_path, settings=("0", "auto"))
    with pytest.raises(ValueError, match=r"smoothing_auto.csv: no rows for rbf_smoothing 0.01$"):
        density_summary(tmp_path)


def test_the_figure_is_drawn(tmp_path):
    _write_sweeps(tmp_path)
    smoothing_density_figure(tmp_path / "f.png", summary=density_summary(tmp_path), title="t")
    blob = (tmp_path / "f.png").read_bytes()
    assert blob[:8] == PNG and len(blob) > 20_000
