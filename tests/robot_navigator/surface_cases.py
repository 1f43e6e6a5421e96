"""Inputs and helpers shared by the surface, waypoint and ML-waypoint tests."""

import numpy as np

from robot_navigator.waypoint import find_waypoint

SIGMA = 50.0
RADIUS = 150.0
GRID = 5.0
# Valid keyword arguments of find_waypoint (ml_waypoint adds noise, samples, rng); each validation
# case overrides one.
GOOD = {"kernel": "imq", "sigma": SIGMA, "radius": RADIUS, "grid": GRID}


def disc_points(rng: np.random.Generator, m: int, radius: float = RADIUS) -> np.ndarray:
    r = radius * np.sqrt(rng.random(m))
    a = rng.random(m) * 2 * np.pi
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def search(points, beliefs, kernel, **kw):
    kw = {"sigma": SIGMA, "radius": RADIUS, "grid": GRID, **kw}
    return find_waypoint(points, beliefs, kernel=kernel, **kw)


def sensor_data() -> tuple[np.ndarray, np.ndarray]:
    """20 sensors in the disc with beliefs in [0, 1), the same every call."""
    rng = np.random.default_rng(11)
    pts = disc_points(rng, 20)
    return pts, rng.random(20)
