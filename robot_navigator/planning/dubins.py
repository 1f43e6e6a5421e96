"""Steering with the planner's control set: Dubins words at v_max to a pose, turn-then-straight to a
point, and the Dubins length of OMPL's ``DubinsStateSpace`` (the reference optimum).

L and R turn at +omega_max and -omega_max, S drives straight; a turn at speed v has radius
v / omega_max. The closed forms of the six words are those of Shkel & Lumelsky (2001), as in
A. Walker's dubins.c.
"""

from __future__ import annotations

import math
from typing import Iterable, NamedTuple

import numpy as np
from ompl import base as ob

from robot_navigator import kinematics
from robot_navigator.planning.geometry import TWO_PI, Pose
from robot_navigator.planning.validation import finite_number, finite_numbers

__all__ = ["WORDS", "MIN_DURATION", "mod2pi", "dubins_words", "turn_then_straight", "split_segment",
           "Steer", "dubins_length"]

#: Dubins words; L and R turn at +omega_max and -omega_max, S drives straight.
WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
_TURN = {"L": 1.0, "R": -1.0, "S": 0.0}
# A segment shorter than this (in time) is dropped; the end state moves by < v * 1e-9,
# and the plan's states are chained from the controls actually kept.
MIN_DURATION = 1e-9

Control = tuple[float, float, float]


def mod2pi(a: np.ndarray) -> np.ndarray:
    """``a`` modulo 2 pi in [0, 2 pi), with values within 1e-9 below 2 pi taken as 0."""
    out = np.mod(a, TWO_PI)
    # A zero turn must not come out as a full circle through rounding.
    return np.where(out > TWO_PI - 1e-9, 0.0, out)


class _Terms(NamedTuple):
    """The normalised problem of every word: headings ``a``, ``b`` relative to the start-end line and
    the distance ``d`` over the radius, each of shape (N,), with their sines and cosines."""

    a: np.ndarray
    b: np.ndarray
    d: np.ndarray
    sa: np.ndarray
    ca: np.ndarray
    sb: np.ndarray
    cb: np.ndarray
    cab: np.ndarray
    d2: np.ndarray


def _terms(a: np.ndarray, b: np.ndarray, d: np.ndarray) -> _Terms:
    return _Terms(a, b, d, np.sin(a), np.cos(a), np.sin(b), np.cos(b), np.cos(a - b), d * d)


#: A squared straight length this far below 0 is a rounded 0 (a word whose straight segment vanishes), as in
#: OMPL's DubinsStateSpace (DUBINS_ZERO): a start heading of -6e-14 instead of 0 must not lose the word.
_ZERO = -1e-7


def _where(exists: np.ndarray, t: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rows (t, p, q), shape (N, 3), NaN where the word does not exist."""
    return np.where(exists[:, None], np.stack([t, p, q], 1), np.nan)


def _lsl(w: _Terms) -> np.ndarray:
    p2 = 2 + w.d2 - 2 * w.cab + 2 * w.d * (w.sa - w.sb)
    tmp = np.arctan2(w.cb - w.ca, w.d + w.sa - w.sb)
    return _where(p2 >= _ZERO, mod2pi(tmp - w.a), np.sqrt(np.maximum(p2, 0.0)), mod2pi(w.b - tmp))


def _rsr(w: _Terms) -> np.ndarray:
    p2 = 2 + w.d2 - 2 * w.cab + 2 * w.d * (w.sb - w.sa)
    tmp = np.arctan2(w.ca - w.cb, w.d - w.sa + w.sb)
    return _where(p2 >= _ZERO, mod2pi(w.a - tmp), np.sqrt(np.maximum(p2, 0.0)), mod2pi(tmp - w.b))


def _lsr(w: _Terms) -> np.ndarray:
    p2 = -2 + w.d2 + 2 * w.cab + 2 * w.d * (w.sa + w.sb)
    p = np.sqrt(np.maximum(p2, 0.0))
    tmp = np.arctan2(-w.ca - w.cb, w.d + w.sa + w.sb) - np.arctan2(-2.0, p)
    return _where(p2 >= _ZERO, mod2pi(tmp - w.a), p, mod2pi(tmp - w.b))


def _rsl(w: _Terms) -> np.ndarray:
    p2 = -2 + w.d2 + 2 * w.cab - 2 * w.d * (w.sa + w.sb)
    p = np.sqrt(np.maximum(p2, 0.0))
    tmp = np.arctan2(w.ca + w.cb, w.d - w.sa - w.sb) - np.arctan2(2.0, p)
    return _where(p2 >= _ZERO, mod2pi(w.a - tmp), p, mod2pi(w.b - tmp))


def _rlr(w: _Terms) -> np.ndarray:
    c6 = (6 - w.d2 + 2 * w.cab + 2 * w.d * (w.sa - w.sb)) / 8
    phi = np.arctan2(w.ca - w.cb, w.d - w.sa + w.sb)
    p = mod2pi(TWO_PI - np.arccos(c6))
    t = mod2pi(w.a - phi + mod2pi(p / 2))
    return _where(np.abs(c6) <= 1, t, p, mod2pi(w.a - w.b - t + p))


def _lrl(w: _Terms) -> np.ndarray:
    c6 = (6 - w.d2 + 2 * w.cab + 2 * w.d * (w.sb - w.sa)) / 8
    phi = np.arctan2(w.ca - w.cb, w.d + w.sa - w.sb)
    p = mod2pi(TWO_PI - np.arccos(c6))
    t = mod2pi(-w.a - phi + p / 2)
    return _where(np.abs(c6) <= 1, t, p, mod2pi(w.b - w.a - t + p))


# In the order of WORDS.
_WORD_SEGMENTS = (_lsl, _rsr, _lsr, _rsl, _rlr, _lrl)


def dubins_words(start: Pose, ends: np.ndarray, radius: float) -> np.ndarray:
    """Segment lengths of the six Dubins words from ``start`` to every pose of ``ends``.

    Parameters
    ----------
    start : (x, y, yaw)
    ends : ndarray, shape (N, 3)
    radius : float
        Turning radius, > 0.

    Returns
    -------
    ndarray, shape (N, 6, 3)
        For each end pose and word of ``WORDS``, the (t, p, q) lengths of its three
        segments over ``radius`` (turn angles for turns); NaN where the word does not exist.
    """
    x0, y0, yaw0 = start
    dx, dy = ends[:, 0] - x0, ends[:, 1] - y0
    d = np.hypot(dx, dy) / radius
    theta = np.where(d > 0, np.arctan2(dy, dx), 0.0)
    w = _terms(np.mod(yaw0 - theta, TWO_PI), np.mod(ends[:, 2] - theta, TWO_PI), d)
    out = np.full((len(ends), 6, 3), np.nan)
    with np.errstate(invalid="ignore"):
        for k, segments in enumerate(_WORD_SEGMENTS):
            out[:, k] = segments(w)
    return out


def turn_then_straight(start: Pose, point: tuple[float, float], radius: float
                       ) -> list[tuple[float, float, float]]:
    """Turn-then-straight paths from ``start`` to a point, any heading at the end.

    Returns
    -------
    list of (turn sign, turn angle, straight length)
        Left (+1) and right (-1) turns of ``radius`` (0 turns on the spot) until the
        heading points at ``point``, then straight to it; a side is missing when the point
        is inside its turning circle.
    """
    x0, y0, yaw0 = start
    out = []
    for side in (1.0, -1.0):
        cx, cy = x0 - side * radius * math.sin(yaw0), y0 + side * radius * math.cos(yaw0)
        ox, oy = point[0] - cx, point[1] - cy
        rem = ox * ox + oy * oy - radius * radius
        if rem < -1e-9 * radius * radius:
            continue
        # A point on the circle (up to rounding) is reached by the turn alone.
        straight = math.sqrt(max(rem, 0.0))
        # The straight leaves the circle on a tangent: the point is at angle atan2(r, L)
        # beyond the final heading, seen from the centre.
        heading = math.atan2(oy, ox) + side * math.atan2(radius, straight)
        turn = float(mod2pi(np.float64(side * (heading - yaw0))))
        out.append((side, turn, straight))
    return out


def split_segment(v: float, omega: float, duration: float, max_duration: float) -> list[Control]:
    """One segment as controls of ``max_duration`` (whole steps), then the remainder (dropped when
    not longer than ``MIN_DURATION``)."""
    full = int(duration // max_duration)
    rest = duration - full * max_duration
    out = [(v, omega, max_duration)] * full
    if rest > MIN_DURATION:
        out.append((v, omega, rest))
    return out


class Steer:
    """Steering functions of the control space: Dubins words at v_max to a pose, and
    turn-then-straight to a point (v_max turns first, turns at v_min only as a fallback).

    Parameters
    ----------
    v_min, v_max, omega_max : float
        The control limits, ``omega_max > 0``.
    max_duration : float
        Longest control (``max_steps * step``); longer segments are split.
    """

    def __init__(self, *, v_min: float, v_max: float, omega_max: float, max_duration: float) -> None:
        self.v_min, self.v_max, self.omega_max = v_min, v_max, omega_max
        self.radius = v_max / omega_max
        self.max_duration = max_duration

    def controls_of(self, segments: Iterable[tuple[float, float, float]]) -> list[Control]:
        """Controls of ``(v, turn sign, duration)`` segments; segments of at most ``MIN_DURATION`` are
        dropped."""
        out: list[Control] = []
        for v, turn, duration in segments:
            if duration > MIN_DURATION:
                out.extend(split_segment(v, turn * self.omega_max, duration, self.max_duration))
        return out

    def to_point(self, start: Pose, point: tuple[float, float]
                 ) -> list[tuple[float, list[Control], bool]]:
        """(length, controls, slow) candidates, shortest first, turns at v_max and at v_min
        (``slow`` True) alike: a slow turn is the short way to a point inside the fast
        turning circle."""
        out = []
        for v_turn in ((self.v_max, self.v_min) if self.v_min < self.v_max else (self.v_max,)):
            cands = []
            for side, turn, straight in turn_then_straight(start, point, v_turn / self.omega_max):
                length = v_turn * turn / self.omega_max + straight
                segs = ((v_turn, side, turn / self.omega_max), (self.v_max, 0.0, straight / self.v_max))
                cands.append((length, self.controls_of(segs), v_turn < self.v_max))
            out.extend(cands)
        return sorted(out, key=lambda c: c[0])

    def to_poses(self, start: Pose, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lengths (N, 6) of the Dubins words to every end pose of ``ends`` (N, 3) (NaN: no such word)
        and their segments (N, 6, 3), see :func:`dubins_words`."""
        segs = dubins_words(start, ends, self.radius)
        return self.radius * segs.sum(axis=2), segs

    def word_controls(self, word: int, segs: np.ndarray) -> list[Control]:
        """Controls of word ``WORDS[word]`` with segments ``segs`` (3,) from :meth:`to_poses`."""
        r = self.radius
        return self.controls_of((self.v_max, _TURN[ch], r * seg / self.v_max)
                                for ch, seg in zip(WORDS[word], segs))


def dubins_length(start: tuple[float, float, float], goal: tuple[float, float, float],
                  turning_radius: float) -> float:
    """Length of the shortest forward path of bounded curvature (Dubins) between two poses.

    Parameters
    ----------
    start, goal : (x, y, yaw)
    turning_radius : float
        Minimum turning radius, > 0 (``v / omega_max`` for the unicycle at speed ``v``).

    Returns
    -------
    float
        OMPL ``DubinsStateSpace`` distance.
    """
    s = finite_numbers("start", start, 3)
    g = finite_numbers("goal", goal, 3)
    turning_radius = finite_number("turning_radius", turning_radius)
    if turning_radius <= 0:
        raise ValueError(f"turning_radius: must be > 0, got {turning_radius!r}")
    space = ob.DubinsStateSpace(turning_radius)
    a = space.allocState()
    b = space.allocState()
    a.setXY(s[0], s[1])
    a.setYaw(kinematics.wrap_angle(s[2]))
    b.setXY(g[0], g[1])
    b.setYaw(kinematics.wrap_angle(g[2]))
    out = float(space.distance(a, b))
    del a, b, space
    return out
