"""Inputs and helpers shared by the planning tests (the scenario's defaults, obstacle layouts)."""

import hashlib
import math
from pathlib import Path

import numpy as np

from robot_navigator.kinematics import rollout
from robot_navigator.planning import Plan

REPO = Path(__file__).resolve().parents[3]

# Scenario defaults (world_sim.sim.scenario.Scenario).
KW = dict(bounds=(0.0, 0.0, 500.0, 500.0), v_min=2.0, v_max=10.0, omega_max=0.5, step=0.5,
          min_steps=1, max_steps=10, iterations=3000, goal_tolerance=5.0)
START = (100.0, 100.0, 0.3)
GOAL = (220.0, 180.0)
# An obstacle on the straight line between start and goal.
BLOCKING = ((160.0, 140.0, 30.0),)
# Posts thinner than one propagation step (v_max * step = 5): checking the states at
# the step ends alone would let the motion jump across them.
POSTS = tuple((x, y, 1.0) for x in np.arange(130.0, 200.0, 7.0)
              for y in np.arange(110.0, 180.0, 7.0))
# A row of discs across the whole straight route (gaps of 2 units between them).
WALL = tuple((160.0 + 12.0 * k * 0.6, 140.0 - 12.0 * k * 0.8, 5.0) for k in range(-6, 7))


def ang_diff(a, b):
    return np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)


def digest(plan: Plan) -> str:
    return hashlib.sha256(plan.controls.tobytes() + plan.states.tobytes()).hexdigest()


def dense(plan: Plan) -> np.ndarray:
    return rollout(tuple(plan.states[0]), plan.controls, 0.05)
