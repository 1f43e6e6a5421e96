"""What a scenario key may hold: one rule object per key, which both validates and documents it.

A :class:`Rule` says in words what values are allowed (``text``, for the parameter table) and checks a
value against the whole scenario (some keys are bounded by others, e.g. ``v_min <= v_max``); a failed
check is the one-line message ``"<key>: <message>, got <value>"``.

Nothing here imports rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["Rule", "key", "positive", "non_negative", "at_least", "interval", "one_of"]


@dataclass(frozen=True)
class Rule:
    """Allowed values of one key.

    Attributes
    ----------
    text : str
        The allowed values in the parameter table (``> 0``, ``(0, 1)``, ``imq | gaussian | tps``).
    message : str
        What a refused value is told (``must be > 0``).
    test : callable
        ``test(value, scenario) -> bool``.
    """

    text: str
    message: str
    test: Callable[[Any, Any], bool]


def key(default: Any, doc: str, rule: Rule | None = None, *, beyond_paper: bool = False) -> Any:
    """A scenario field: its default, its meaning (one sentence, for the table) and its rule.

    ``beyond_paper``: a key the paper does not have. ``Scenario.to_dict`` leaves it out while it holds its
    default, so a mission of the paper's keys writes the results and trace it always wrote.
    """
    return field(default=default, metadata={"doc": doc, "rule": rule, "beyond_paper": beyond_paper})


def positive() -> Rule:
    return Rule("> 0", "must be > 0", lambda v, s: v > 0)


def non_negative() -> Rule:
    return Rule(">= 0", "must be >= 0", lambda v, s: v >= 0)


def at_least(n: int) -> Rule:
    return Rule(f">= {n}", f"must be >= {n}", lambda v, s: v >= n)


def interval(lo: float, hi: float, *, closed: str = "") -> Rule:
    """``(lo, hi)``, with ``closed`` naming the closed ends: ``"lo"``, ``"hi"`` or ``"both"``."""
    left = "[" if closed in ("lo", "both") else "("
    right = "]" if closed in ("hi", "both") else ")"
    text = f"{left}{lo:g}, {hi:g}{right}"

    def test(v: float, s: Any) -> bool:
        return (v >= lo if left == "[" else v > lo) and (v <= hi if right == "]" else v < hi)

    return Rule(text, f"must be in {text}", test)


def one_of(choices: tuple[str, ...]) -> Rule:
    return Rule(" \\| ".join(choices), f"must be one of {', '.join(choices)}", lambda v, s: v in choices)
