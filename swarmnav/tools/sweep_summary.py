"""The summary of a sweep's rows per grid point: rates with Wilson intervals, medians with order-statistic
intervals, and its Markdown table (``<out>.summary.md``).

Rows are the CSV's (strings); a motion sweep's rows add the collision and tracking summary, a ``--transport
ros`` sweep's the transport's medians.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["summarise", "summary_table", "wilson_interval", "median_interval"]


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _motion_summary(rs: Sequence[Mapping[str, str]], ok: Sequence[Mapping[str, str]]) -> dict[str, Any]:
    """Collision rate (missions entering a disc at least once, Wilson interval) and median errors (intervals)."""
    hit = sum(int(r["collisions"]) > 0 for r in rs)
    lo, hi = wilson_interval(hit, len(rs))
    track = [float(r["tracking_error"]) for r in rs]
    ratio = [float(r["path_ratio"]) for r in ok if r["path_ratio"]]
    return {"collision_rate": hit / len(rs), "collision_ci_low": lo, "collision_ci_high": hi,
            "median_tracking_error": float(np.median(track)), "tracking_error_ci": _interval_or_none(track),
            "path_ratio_ci": _interval_or_none(ratio)}


def _interval_or_none(values: Sequence[float]) -> tuple[float, float] | None:
    lo, hi = median_interval(values)
    return None if lo is None else (lo, hi)


def summarise(rows: Sequence[Mapping[str, str]], keys: Sequence[str]) -> list[dict[str, Any]]:
    """One summary per grid point (in first-seen order)."""
    groups: dict[tuple, list[Mapping[str, str]]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)

    def median(values: list[float]) -> float | None:
        return float(np.median(values)) if values else None

    out = []
    for point, rs in groups.items():
        ok = [r for r in rs if r["success"] == "1"]
        lo, hi = wilson_interval(len(ok), len(rs))
        ratios = [float(r["path_ratio"]) for r in ok if r["path_ratio"]]
        ratio_lo, ratio_hi = median_interval(ratios)
        decision = [float(r["decision_s"]) for r in rs if r.get("decision_s")]
        out.append({**dict(zip(keys, point)), "n": len(rs), "success_rate": len(ok) / len(rs),
                    "ci_low": lo, "ci_high": hi,
                    "median_path_ratio": median(ratios), "path_ratio_ci_low": ratio_lo,
                    "path_ratio_ci_high": ratio_hi,
                    "median_decision_ms": None if not decision else 1000 * median(decision),
                    "median_first_aware": median([float(r["first_aware_epoch"]) for r in rs
                                                  if r["first_aware_epoch"]]),
                    "median_epochs_to_goal": median([float(r["epochs"]) for r in ok]),
                    "monotone_rate": (sum(r["monotone"] == "1" for r in ok) / len(ok)) if ok else None,
                    **(_motion_summary(rs, ok) if "collisions" in rs[0] else {}),
                    **(_transport_summary(rs) if "missed_tx_frac" in rs[0] else {})})
    return out


def _transport_summary(rs: Sequence[Mapping[str, str]]) -> dict[str, Any]:
    """Medians of the transport's columns (a ROS sweep), the missed and late tx with their 95 % intervals."""
    def column(key: str) -> list[float]:
        return [float(r[key]) for r in rs if r[key] != ""]

    out: dict[str, Any] = {}
    for key in ("missed_tx_frac", "late_tx_frac", "discovery_s", "epoch_ms_median", "epoch_ms_p90"):
        values = column(key)
        out[f"median_{key}"] = float(np.median(values)) if values else None
        if key in ("missed_tx_frac", "late_tx_frac"):
            out[f"{key}_ci"] = _interval_or_none(values)
    out["dead_missions"] = sum(int(r["dead"]) > 0 for r in rs)
    return out


def median_interval(values: Sequence[float]) -> tuple[float | None, float | None]:
    """95 % distribution-free interval of the median: order statistics (``scipy.stats.quantile_test``).

    For n = 10 it is [x_(2), x_(9)], for n = 100 [x_(40), x_(61)]; (None, None) for n < 6, where no pair of
    order statistics covers the median with 95 %.
    """
    if len(values) < 6:
        return None, None
    from scipy.stats import quantile_test

    x = np.asarray(values, dtype=float)
    ci = quantile_test(x, q=float(np.median(x)), p=0.5).confidence_interval(0.95)
    return float(ci.low), float(ci.high)


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def _fmt_epochs(v: float | None) -> str:
    """A median of epochs: an integer as one (18), a midpoint with its half (18.5)."""
    return "–" if v is None else f"{v:g}"


def summary_table(summary: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> str:
    """A Markdown table of the summary."""
    cols = list(keys) + ["n", "success", "95% CI", "median path ratio", "95% CI of median",
                         "median first aware", "median epochs to goal", "ν_W monotone", "decision ms"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for s in summary:
        cells = [str(s[k]) for k in keys] + [str(s["n"]), f"{100 * s['success_rate']:.1f} %",
                                             f"[{100 * s['ci_low']:.1f}, {100 * s['ci_high']:.1f}] %",
                                             _fmt(s["median_path_ratio"]),
                                             _fmt(None if s["path_ratio_ci_low"] is None else
                                                  f"[{s['path_ratio_ci_low']:.3f}, {s['path_ratio_ci_high']:.3f}]"),
                                             _fmt_epochs(s["median_first_aware"]),
                                             _fmt_epochs(s["median_epochs_to_goal"]),
                                             _fmt(None if s["monotone_rate"] is None else
                                                  f"{100 * s['monotone_rate']:.0f} %"),
                                             _fmt(None if s["median_decision_ms"] is None else
                                                  f"{s['median_decision_ms']:.1f}")]
        if "collision_rate" in s:
            cells += _motion_cells_md(s)
        lines.append("| " + " | ".join(cells) + " |")
    if summary and "collision_rate" in summary[0]:
        extra = ["path ratio 95% CI", "median tracking error [95% CI]", "collisions", "collision 95% CI"]
        lines[0] = lines[0] + " " + " | ".join(extra) + " |"
        lines[1] = lines[1] + "---|" * len(extra)
    if summary and "median_missed_tx_frac" in summary[0]:
        extra = ["missed tx [95% CI]", "late tx [95% CI]", "discovery s", "epoch ms", "epoch p90 ms",
                 "missions with dead"]
        lines[0] = lines[0] + " " + " | ".join(extra) + " |"
        lines[1] = lines[1] + "---|" * len(extra)
        for i, s in enumerate(summary):
            lines[2 + i] += " " + " | ".join(_transport_cells_md(s)) + " |"
    return "\n".join(lines) + "\n"


def _transport_cells_md(s: Mapping[str, Any]) -> list[str]:
    def pct(key: str) -> str:
        v, ci = s[f"median_{key}"], s[f"{key}_ci"]
        if v is None:
            return "–"
        return f"{100 * v:.2f} %" + ("" if ci is None else f" [{100 * ci[0]:.2f}, {100 * ci[1]:.2f}]")

    return [pct("missed_tx_frac"), pct("late_tx_frac"), _fmt(s["median_discovery_s"]),
            _fmt(s["median_epoch_ms_median"]), _fmt(s["median_epoch_ms_p90"]), str(s["dead_missions"])]


def _motion_cells_md(s: Mapping[str, Any]) -> list[str]:
    def interval(ci: tuple[float, float] | None) -> str:
        return "–" if ci is None else f"[{ci[0]:.3f}, {ci[1]:.3f}]"

    return [interval(s["path_ratio_ci"]), f"{s['median_tracking_error']:.2f} {interval(s['tracking_error_ci'])}",
            f"{100 * s['collision_rate']:.1f} %",
            f"[{100 * s['collision_ci_low']:.1f}, {100 * s['collision_ci_high']:.1f}] %"]

