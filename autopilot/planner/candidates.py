"""The bounded planner's search over path shapes: course sequences made of a few straight legs, built for
hundreds at once in numpy.

Each candidate sails one or two chosen legs (a course for a time) and then a tail that fetches the goal:
straight to it when it is sailable, else the tack it is on to the layline and the other tack to the goal.
Short tacks (legs of equal length, alternating) cover a beat up a channel. One candidate sails both sides
of every obstacle and every tack pattern the planner can reach from it; the search keeps the cheapest
whose path is clear, and the Newton steps (`bounded`) only improve it.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from autopilot.planner.polar_setup import PolarSetup
from autopilot.planner.problem import PlanRequest
from sailcommon.angles import wrap_pi_array

__all__ = ["candidate_courses", "unwrapped"]

Density = Literal["coarse", "fine", "wide"]
"""coarse: ~50 candidates, for a re-plan (the last plan is among them, so they only have to show a much
better shape); fine: ~330, for a first plan; wide: thousands, when no fine one is clear"""
_OFFSETS_DEG = {"coarse": np.arange(-90.0, 90.1, 22.5), "fine": np.arange(-90.0, 90.1, 7.5)}
_DURATIONS = {"coarse": np.array([3, 8, 16]), "fine": np.array([1, 2, 3, 4, 6, 8, 10, 13, 16, 20, 25])}
"""first-leg lengths, in intervals"""
_WIDE_OFFSETS_DEG = np.array([-90.0, -60.0, -45.0, -30.0, -15.0, 15.0, 30.0, 45.0, 60.0, 90.0])
_WIDE_FIRST = np.array([2, 4, 7, 11, 16])
_WIDE_SECOND = np.array([2, 4, 7, 11])
_TANGENT_ENDS = 12
"""tangents are drawn to this many nearest obstacle ends (a circle has one end, a wall two)"""
_TANGENT_EXTRA_M = 0.3
"""a tangent first leg passes this much outside the margin (its interval courses round the leg's corners)"""
_ZIGZAG = {"coarse": np.array([3, 6]), "fine": np.array([2, 3, 4, 6, 8])}
"""short-tack leg lengths, in intervals"""


def unwrapped(courses: np.ndarray, heading_rad: float) -> np.ndarray:
    """(C, N) courses as continuous angles: the first within pi of the heading, each turn the short way."""
    first = heading_rad + wrap_pi_array(courses[:, :1] - heading_rad)
    turns = wrap_pi_array(np.diff(courses, axis=1))
    return np.concatenate([first, first + np.cumsum(turns, axis=1)], axis=1)


def candidate_courses(request: PlanRequest, setup: PolarSetup, *, density: Density, margin_m: float) -> np.ndarray:
    """(C, N) candidate courses, unwrapped about the heading, none inside the no-go zone, none against the
    tack lock. coarse and fine: one leg then the tail, and short tacks when beating; wide: every pair of legs from a
    coarser set, then the tail. The first legs include the tangents to each obstacle (grown by margin_m),
    on either side: a gap two margins wide between two of them is threaded by one (no grid of angles is
    that fine)."""
    n, dt = setup.steps, setup.dt_s
    wind, close = setup.wind_from_rad, setup.close_hauled_rad
    bearing = math.atan2(request.goal_xy_m[1] - request.y_m, request.goal_xy_m[0] - request.x_m)
    tacks = np.array([wind + close, wind - close])
    if density == "wide":
        seconds = _sailable(
            np.concatenate([bearing + np.radians(_WIDE_OFFSETS_DEG), tacks]), wind, request.no_go_rad, close
        )
        a, b, ta, tb = np.meshgrid(seconds, seconds, _WIDE_FIRST * dt, _WIDE_SECOND * dt, indexing="ij")
        legs = np.stack([a.ravel(), b.ravel()], axis=1)
        durations = np.stack([ta.ravel(), tb.ravel()], axis=1)
        courses = _from_legs(request, setup, legs, durations, close)
    else:
        offsets, lengths, zigzag = _OFFSETS_DEG[density], _DURATIONS[density], _ZIGZAG[density]
        tangents = _tangents(request, setup.table, margin_m)
        firsts = np.concatenate([bearing + np.radians(offsets), tacks, [request.yaw_rad], tangents])
        if request.course_ref_rad is not None:
            firsts = np.append(firsts, request.course_ref_rad)
        firsts = _sailable(firsts, wind, request.no_go_rad, close)
        # The tail alone starts on either tack: a leg of no time on it.
        legs = np.concatenate([tacks, np.repeat(firsts, lengths.size)])[:, None]
        durations = np.concatenate([np.zeros(2), np.tile(lengths * dt, firsts.size)])[:, None]
        courses = _from_legs(request, setup, legs, durations, close)
        if setup.beating:
            # Short tacks over the whole horizon (so no tail): legs of `length` intervals, either tack first.
            board = (np.arange(n)[None, :] // zigzag[:, None]) % 2 == 0  # (lengths, N): on the first tack
            first_tack = np.where(board, 1.0, -1.0)
            courses = np.concatenate([courses, wind + close * first_tack, wind - close * first_tack])
    courses = unwrapped(courses, request.yaw_rad)
    if setup.tack_lock:
        # Held to the locked side over the lock: a course on the other side becomes close-hauled on this
        # one (so there is always a candidate: dropping them left none for a goal a few metres across the
        # wind from a slow boat).
        locked = min(setup.lock_steps, n)
        head = courses[:, :locked]
        held = wind + setup.tack_lock * close
        head[setup.tack_lock * np.sin(head - wind) < 0.0] = held
        courses = unwrapped(courses, request.yaw_rad)
    return courses


def _tangents(request: PlanRequest, table: np.ndarray, margin_m: float) -> np.ndarray:
    """The courses from the start that touch, on either side, each capsule's end circles grown by the
    margin and a little more (a circle has one; none for a circle the start is inside)."""
    if not len(table):
        return np.zeros(0)
    centres = np.concatenate([table[:, 0:2], table[:, 2:4]])
    radii = np.concatenate([table[:, 4], table[:, 4]]) + margin_m + _TANGENT_EXTRA_M
    offset = centres - np.array([request.x_m, request.y_m])
    distance = np.hypot(offset[:, 0], offset[:, 1])
    outside = distance > radii
    # the nearest only: a fence of hundreds of walls would otherwise multiply the search (and memory)
    outside &= np.argsort(np.argsort(np.where(outside, distance - radii, np.inf))) < _TANGENT_ENDS
    towards = np.arctan2(offset[outside, 1], offset[outside, 0])
    half = np.arcsin(radii[outside] / distance[outside])
    return np.concatenate([towards + half, towards - half])


def _sailable(courses: np.ndarray, wind: float, no_go_rad: float, close: float) -> np.ndarray:
    """The courses with those inside the no-go zone moved to close-hauled on their side, once each."""
    twa = wrap_pi_array(courses - wind)
    inside = np.abs(twa) < no_go_rad
    moved = np.where(inside, wind + np.where(twa >= 0, close, -close), courses)
    return np.unique(np.round(np.remainder(moved, 2 * math.pi), 9))


def _from_legs(
    request: PlanRequest, setup: PolarSetup, leg_courses: np.ndarray, leg_durations_s: np.ndarray, close: float
) -> np.ndarray:
    """(C, N) courses: the legs (C, L) sailed in turn, then the tail to the goal from where they end; the
    tail's first tack (beating) is the last leg's side."""
    n, dt = setup.steps, setup.dt_s
    speed = setup.speed(leg_courses)
    moved = speed * leg_durations_s
    end = np.array([request.x_m, request.y_m]) + np.stack(
        [np.sum(moved * np.cos(leg_courses), axis=1), np.sum(moved * np.sin(leg_courses), axis=1)], axis=1
    )
    side = np.where(np.sin(leg_courses[:, -1] - setup.wind_from_rad) >= 0, 1.0, -1.0)
    tail_courses, tail_durations = _tail(request, setup, end, side, close)
    courses = np.concatenate([leg_courses, tail_courses], axis=1)
    ends = np.cumsum(np.concatenate([leg_durations_s, tail_durations], axis=1), axis=1)
    middles = (np.arange(n) + 0.5) * dt
    index = np.minimum(np.sum(middles[None, :, None] > ends[:, None, :], axis=2), courses.shape[1] - 1)
    return np.take_along_axis(courses, index, axis=1)


def _tail(
    request: PlanRequest, setup: PolarSetup, start_xy_m: np.ndarray, side: np.ndarray, close: float
) -> tuple[np.ndarray, np.ndarray]:
    """(C, 2) courses and durations that fetch the goal from each start: straight when its bearing is
    sailable; else close-hauled on `side` to the layline, then the other tack (the goal lies in the no-go
    zone, between the laylines, so both legs are >= 0). The second leg is held after the goal."""
    wind = setup.wind_from_rad
    offset = np.asarray(request.goal_xy_m) - start_xy_m
    bearing = np.arctan2(offset[:, 1], offset[:, 0])
    straight = np.abs(wrap_pi_array(bearing - wind)) >= request.no_go_rad
    first, second = wind + side * close, wind - side * close
    along_first, along_second = _legs_to(offset, first, second)
    along_first, along_second = np.maximum(along_first, 0.0), np.maximum(along_second, 0.0)  # rounding on a layline
    distance = np.hypot(offset[:, 0], offset[:, 1])
    courses = np.where(straight[:, None], np.stack([bearing, bearing], axis=1), np.stack([first, second], axis=1))
    lengths = np.where(
        straight[:, None], np.stack([distance, distance], axis=1), np.stack([along_first, along_second], axis=1)
    )
    durations = lengths / np.maximum(setup.speed(courses), 0.05)
    durations[:, 1] = 1e6  # held to the horizon's end
    return courses, durations


def _legs_to(offset: np.ndarray, first: np.ndarray, second: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lengths a, b with a u(first) + b u(second) = offset (Cramer's rule; the two tacks are never parallel)."""
    u1 = np.stack([np.cos(first), np.sin(first)], axis=1)
    u2 = np.stack([np.cos(second), np.sin(second)], axis=1)
    det = u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0]
    det = np.where(np.abs(det) < 1e-9, 1e-9, det)
    a = (offset[:, 0] * u2[:, 1] - offset[:, 1] * u2[:, 0]) / det
    b = (u1[:, 0] * offset[:, 1] - u1[:, 1] * offset[:, 0]) / det
    return a, b
