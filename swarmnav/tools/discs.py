"""Random obstacle layouts covering a given fraction of the area, for sweeps over clutter.

``swarmnav sweep --param disc_coverage=0,0.1,0.2,0.3`` gives every mission its own layout, drawn from
``SeedSequence([seed, 0xD15C5])``: seeded by the mission's seed, independent of the mission's own streams
(so the same seed walks and detects the same way whatever the layout), and the same for every other
parameter of the grid, so two grid points at one coverage and seed meet the same discs.

How the discs are placed (:func:`random_discs`): one at a time, radius uniform in ``radii``, centre
uniform where the whole disc stays ``gap`` from the area's walls, ``gap`` from every disc placed before,
``CLEARANCE`` from the robot's start and ε + ``gap`` from the target (the ε circle stays free; a disc may
still stand in the detection zone, where it shadows the target from some sensors); a draw that breaks one of these is drawn again.
The last disc is shrunk so that the discs' total area is the coverage asked for (the discs are disjoint
and inside the area, so their total area is the covered area). A radius that finds no place in
``patience`` draws is shrunk by a fifth (down to a third of the least radius), so a crowded area fills with
smaller discs instead of jamming. Why the target and start stay reachable:
the free space is the area less disjoint closed discs that touch neither each other nor the walls, which
is connected, and every passage between two discs or a disc and a wall is at least ``gap`` wide.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from world_sim.sim.scenario import Scenario, ScenarioError

__all__ = ["random_discs", "coverage_obstacles", "parse_coverage", "covered_fraction", "LAYOUT_STREAM",
           "CLEARANCE", "GAP", "RADII"]

#: The stream tag of the layouts: SeedSequence([seed, LAYOUT_STREAM]).
LAYOUT_STREAM = 0xD15C5
#: Radii of the discs, the least passage between two discs or a disc and a wall, and the free radius around
#: the start.
RADII = (20.0, 50.0)
GAP = 10.0
CLEARANCE = 50.0
#: Coverage above this is refused: random sequential placement with these gaps jams well before it.
MAX_COVERAGE = 0.4


def random_discs(coverage: float, *, width: float, height: float, keep_free: Any, rng: np.random.Generator,
                 radii: tuple[float, float] = RADII, gap: float = GAP, tries: int = 100_000,
                 patience: int = 300) -> tuple[tuple[float, float, float], ...]:
    """Disjoint discs inside the area whose total area is ``coverage`` of it (see the module docstring).

    Parameters
    ----------
    coverage : float
        Fraction of the area, in [0, MAX_COVERAGE].
    width, height : float
    keep_free : array-like, shape (P, 3)
        Rows (x, y, clearance): no disc comes within clearance of (x, y).
    rng : numpy.random.Generator
    radii : (float, float)
        Least and greatest radius.
    gap : float
        Least distance between two discs and between a disc and a wall.
    tries : int
        Most draws in all.
    patience : int
        Draws for one radius before it is shrunk.

    Returns
    -------
    tuple of (x, y, r)

    Raises
    ------
    ValueError
        On a coverage out of range, or when ``tries`` draws do not place the discs.
    """
    if not 0.0 <= coverage <= MAX_COVERAGE:
        raise ValueError(f"coverage: must be in [0, {MAX_COVERAGE:g}], got {coverage!r}")
    free = np.asarray(keep_free, dtype=float).reshape(-1, 3)
    left = coverage * width * height
    smallest = radii[0] / 3.0  # less than this left over is not worth a disc (< 0.03 % of the paper's area)
    placed: list[tuple[float, float, float]] = []
    r = _next_radius(rng, radii, left)
    failed = 0
    for _ in range(tries):
        if left < math.pi * smallest ** 2:
            return tuple(placed)
        x = rng.uniform(r + gap, width - r - gap)
        y = rng.uniform(r + gap, height - r - gap)
        if _fits(x, y, r, placed, free, gap):
            placed.append((float(x), float(y), float(r)))
            left -= math.pi * r * r
            r, failed = _next_radius(rng, radii, left), 0
        elif (failed := failed + 1) >= patience:
            r, failed = max(0.8 * r, smallest), 0
    raise ValueError(f"coverage: could not place discs covering {coverage:g} of the area in {tries} draws")


def _next_radius(rng: np.random.Generator, radii: tuple[float, float], left: float) -> float:
    """A radius in ``radii``, shrunk to what is left of the coverage."""
    return min(float(rng.uniform(*radii)), math.sqrt(max(left, 0.0) / math.pi))


def _fits(x: float, y: float, r: float, placed: list, free: np.ndarray, gap: float) -> bool:
    """No disc within ``gap`` and no kept-free point within its clearance."""
    if placed:
        p = np.asarray(placed)
        if (np.hypot(p[:, 0] - x, p[:, 1] - y) < p[:, 2] + r + gap).any():
            return False
    return not (np.hypot(free[:, 0] - x, free[:, 1] - y) < r + free[:, 2]).any()


def covered_fraction(obstacles: Any, *, width: float, height: float) -> float:
    """Total area of ``obstacles`` (x, y, r) over the area's (exact for disjoint discs inside the area)."""
    discs = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    return float(np.sum(math.pi * discs[:, 2] ** 2) / (width * height))


def coverage_obstacles(scenario: Scenario, coverage: float, seed: int) -> tuple[tuple[float, float, float], ...]:
    """The layout of mission ``seed`` at ``coverage`` for ``scenario``'s area, start and target."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), LAYOUT_STREAM]))
    s = scenario
    return random_discs(coverage, width=s.area_width, height=s.area_height, rng=rng,
                        keep_free=[(*s.robot_start, CLEARANCE), (*s.target, s.epsilon + GAP)])


def parse_coverage(value: str) -> float:
    """A ``disc_coverage`` value of a sweep, checked (a one-line ScenarioError naming the key)."""
    try:
        out = float(value)
    except ValueError:
        raise ScenarioError(f"disc_coverage: expected a number, got {value!r}") from None
    if not 0.0 <= out <= MAX_COVERAGE:
        raise ScenarioError(f"disc_coverage: must be in [0, {MAX_COVERAGE:g}], got {value!r}")
    return out
