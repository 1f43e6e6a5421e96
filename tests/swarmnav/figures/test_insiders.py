"""The careful-insiders table and figure, from sweep CSVs written here."""

import csv

import numpy as np
import pytest
from scipy.stats import binom

from swarmnav.figures.insiders import (BEFORE_SOURCES, PREVIOUS_SOURCES, SOURCES, insider_summary, insider_table, insiders_figure, load_rows,
                                              main, median_interval)
from swarmnav.tools.sweep import ROW_FIELDS


def test_the_median_interval_covers_the_median_with_its_level():
    rng = np.random.default_rng(1)
    x = rng.normal(size=101)
    lo, hi = median_interval(x)
    assert lo <= np.median(x) <= hi
    # Its coverage: the chance that lo and hi straddle the true median, by the binomial.
    below_lo = int(np.sum(np.sort(x) < lo))
    below_hi = int(np.sum(np.sort(x) <= hi))
    assert binom.cdf(below_hi - 1, 101, 0.5) - binom.cdf(below_lo, 101, 0.5) >= 0.95
    assert np.isnan(median_interval([])).all()


def _write(path, keys, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(keys) + list(ROW_FIELDS))
        w.writeheader()
        for r in rows:
            w.writerow({f: r.get(f, "") for f in w.fieldnames})


def _row(seed, ok, **keys):
    return {**keys, "seed": seed, "success": "1" if ok else "0", "epochs": 50 + seed,
            "path_ratio": f"{1 + seed / 100:.3f}" if ok else ""}


def test_summary_reads_every_source_and_keeps_only_what_each_stands_for(tmp_path):
    # The honest file of the first rule holds both robust values: today's table takes only its robust=false.
    _write(tmp_path / "careful_insiders_honest.csv", ["insiders", "robust"],
           [_row(s, s > 0, insiders=0, robust=r) for s in range(4) for r in ("false", "true")])
    # Today's files were swept with --set insiders=0 / --set robust=true: no such columns, the source implies them.
    _write(tmp_path / "trust_honest.csv", [], [_row(s, True) for s in range(4)])
    # The insiders sweep's file also holds robust=true rows of the old rule and honest ones: neither may be read.
    _write(tmp_path / "insiders.csv", ["insiders", "robust"],
           [_row(s, s % 2 == 0, insiders=n, robust=r) for s in range(4) for n in (0, 1) for r in ("false", "true")])
    _write(tmp_path / "careful_insiders.csv", ["insider_mode", "insiders", "robust"],
           [_row(s, s < 3, insider_mode="ramp", insiders=3, robust=r) for s in range(4) for r in ("false", "true")])
    # The same missions again in another file are taken once.
    _write(tmp_path / "careful_insiders_robust3.csv", ["insider_mode", "insiders", "robust"],
           [_row(s, True, insider_mode="ramp", insiders=3, robust="true") for s in range(4)])
    _write(tmp_path / "careful_insiders_robust1.csv", ["insider_mode", "insiders", "robust"],
           [_row(s, True, insider_mode="constant", insiders=1, robust="true") for s in range(4)])
    _write(tmp_path / "trust_robust.csv", ["insider_mode", "insiders"],
           [_row(s, s < 2, insider_mode="ramp", insiders=3) for s in range(4)])
    summary = insider_summary(load_rows(tmp_path))
    keys = [(s["insider_mode"], s["insiders"], s["robust"], s["n"], s["success"]) for s in summary]
    assert keys == [("none", 0, "false", 4, 0.75), ("none", 0, "true", 4, 1.0), ("constant", 1, "false", 4, 0.5),
                    ("ramp", 3, "false", 4, 0.75), ("ramp", 3, "true", 4, 0.5)]
    assert summary[-1]["median_path_ratio"] == pytest.approx(1.005)
    table = insider_table(summary)
    assert table.count("\n") == 2 + len(summary) and "| ramp | 3 | true | 4 | 50 % |" in table
    insiders_figure(summary, tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    before = insider_summary(load_rows(tmp_path, BEFORE_SOURCES))
    keys = [(s["insider_mode"], s["insiders"], s["robust"], s["n"], s["success"]) for s in before]
    assert keys == [("none", 0, "false", 4, 0.75), ("none", 0, "true", 4, 0.75), ("constant", 1, "false", 4, 0.5),
                    ("constant", 1, "true", 4, 1.0), ("ramp", 3, "false", 4, 0.75), ("ramp", 3, "true", 4, 0.75)]
    assert main(["--sweeps", str(tmp_path), "--before"]) == 0
    # The second rule's files (trust2_*) stand for its robust=true rows only, as today's do for today's.
    _write(tmp_path / "trust2_honest.csv", [], [_row(s, s < 2) for s in range(4)])
    _write(tmp_path / "trust2_robust.csv", ["insider_mode", "insiders"],
           [_row(s, s < 1, insider_mode="ramp", insiders=3) for s in range(4)])
    previous = insider_summary(load_rows(tmp_path, PREVIOUS_SOURCES))
    keys = [(s["insider_mode"], s["insiders"], s["robust"], s["n"], s["success"]) for s in previous]
    assert keys == [("none", 0, "false", 4, 0.75), ("none", 0, "true", 4, 0.5), ("constant", 1, "false", 4, 0.5),
                    ("ramp", 3, "false", 4, 0.75), ("ramp", 3, "true", 4, 0.25)]
    assert main(["--sweeps", str(tmp_path), "--previous"]) == 0


def test_a_missing_sweep_is_a_one_line_error(tmp_path, capsys):
    assert [s[0] for s in SOURCES][0] == "careful_insiders_honest.csv"
    assert main(["--sweeps", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == (f"insiders: {tmp_path}/careful_insiders_honest.csv: missing (see "
                                               "docs/RESULTS.md, careful insiders, for the sweep commands)")


def test_a_sweep_without_the_columns_its_source_cannot_imply_is_a_one_line_error(tmp_path, capsys):
    for name, *_ in SOURCES:
        _write(tmp_path / name, ["insiders", "robust"], [_row(0, True, insiders=0, robust="false")])
    _write(tmp_path / "careful_insiders.csv", ["insider_mode"], [_row(0, True, insider_mode="ramp")])
    assert main(["--sweeps", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == (f"insiders: {tmp_path}/careful_insiders.csv: needs an insiders and a "
                                               "robust column (sweep them with --param)")
