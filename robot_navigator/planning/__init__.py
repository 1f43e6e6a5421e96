"""Kinodynamic planning of one leg: the RRT of Algorithm 3 on OMPL's ``control::RRT``, then kinodynamic
shortcutting of its path with Dubins steers of the same control set.

Modules, one algorithm each: :mod:`.geometry` (exact bounds and disc checks of a motion, the dead-end
test), :mod:`.dubins` (Dubins words and steers, the OMPL Dubins length), :mod:`.shortcut` (greedy
shortcutting), :mod:`.rrt` (one seeded OMPL solve), :mod:`.plan` (:class:`Plan` and :func:`plan_path`),
:mod:`.validation` (input checks). The design note: docs/PLANNING.md.
"""

from robot_navigator.planning.dubins import dubins_length
from robot_navigator.planning.plan import Plan, plan_path
from robot_navigator.planning.rrt import DEFAULT_GOAL_BIAS

__all__ = ["Plan", "plan_path", "dubins_length", "DEFAULT_GOAL_BIAS"]
