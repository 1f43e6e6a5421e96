"""The density figure of ``rbf_smoothing`` (docs/RESULTS.md, "How dense may the swarm be, and which rbf_smoothing?"), from the sweeps' CSVs.

Denser swarms in the same area bend the interpolating surface's path; a fixed smoothing or the one chosen by
leave-one-out cross-validation (:mod:`robot_navigator.smoothing`) straightens it. The figure reads the rows
``swarmnav sweep`` wrote (:data:`SWEEP_FILES`, one CSV per density, in ``docs/sweeps`` by default) and
draws, per density and setting, the median path ratio with its 95 % order-statistic interval and the
median time of a navigating decision. It runs no mission: the N = 5000 sweep alone takes half an hour.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.ticker import NullFormatter, NullLocator, ScalarFormatter

from swarmnav.figures.drawing import plt, save_figure
from swarmnav.tools.sweep import summarise

__all__ = ["SWEEP_FILES", "SETTINGS", "GOAL", "density_summary", "smoothing_density_figure"]

#: Sensors N -> the sweep over ``rbf_smoothing`` at that density (500 x 500 area).
SWEEP_FILES = {150: "smoothing_auto.csv", 1000: "smoothing_density_1000.csv", 2000: "smoothing_density_2000.csv",
               5000: "smoothing_density_5000.csv"}
#: The settings compared, as the sweeps spell them.
SETTINGS = ("0", "0.01", "auto")
#: The issue's goal for the median path ratio at every density.
GOAL = 1.2


def density_summary(sweeps: str | Path) -> list[dict[str, Any]]:
    """Per density and setting, :func:`swarmnav.tools.sweep.summarise` of the rows, with ``n_sensors``.

    Raises
    ------
    ValueError
        A sweep file is missing, or lacks one of :data:`SETTINGS`.
    """
    out = []
    for n, name in SWEEP_FILES.items():
        path = Path(sweeps) / name
        try:
            with open(path, newline="") as fh:
                rows = list(csv.DictReader(fh))
        except OSError as exc:
            raise ValueError(f"{path}: cannot read the sweep ({exc.strerror})") from None
        by_setting = {s["rbf_smoothing"]: s for s in summarise(rows, ["rbf_smoothing"])}
        missing = [s for s in SETTINGS if s not in by_setting]
        if missing:
            raise ValueError(f"{path}: no rows for rbf_smoothing {', '.join(missing)}")
        out.extend({"n_sensors": n, **by_setting[s]} for s in SETTINGS)
    return out


def _series(summary: Sequence[dict[str, Any]], setting: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    rows = [s for s in summary if s["rbf_smoothing"] == setting]
    return (np.array([s["n_sensors"] for s in rows], dtype=float),
            np.array([np.nan if s[key] is None else s[key] for s in rows], dtype=float))


def smoothing_density_figure(path: str | Path, *, summary: Sequence[dict[str, Any]], title: str) -> None:
    """Median path ratio (95 % interval) and median decision time against N, one line per setting.

    ``summary``: the entries of :func:`density_summary`.
    """
    fig, (a, b) = plt.subplots(1, 2, figsize=(10.5, 4.0))
    shift = {"0": 0.94, "0.01": 1.0, "auto": 1.06}  # side by side on the log axis, so the bars do not hide
    for setting in SETTINGS:
        n, med = _series(summary, setting, "median_path_ratio")
        _, lo = _series(summary, setting, "path_ratio_ci_low")
        _, hi = _series(summary, setting, "path_ratio_ci_high")
        label = f"rbf_smoothing = {setting}"
        a.errorbar(n * shift[setting], med, yerr=[med - lo, hi - med], fmt="o-", capsize=3, label=label)
        _, ms = _series(summary, setting, "median_decision_ms")
        b.plot(n, ms, "o-", label=label)
    a.axhline(GOAL, color="grey", ls="--", lw=1, label=f"goal {GOAL}")
    a.set_ylabel("median path ratio (95 % interval)")
    a.set_yscale("log")
    a.set_yticks([1.0, GOAL, 1.5, 2.0, 3.0, 5.0, 8.0])
    b.set_ylabel("median decision time (ms)")
    b.set_yscale("log")
    for ax in (a, b):
        ax.set_xscale("log")
        ax.set_xticks(list(SWEEP_FILES))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.set_xlabel("sensors N in 500 × 500")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
