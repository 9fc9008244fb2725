"""Step-response metrics of a recorded joint position: rise time (10-90 %), overshoot (%),
settling time (2 % band) and steady-state error, of the last move of a ``step`` or ``waypoints``
reference (:meth:`~tarek.blocks.trajectories.Profile.last_move`): for a step the step itself, for
waypoints the last move that changes the position; the response is measured from the move's
start to the end of the run.

The levels are fractions of the move, from its start position to its target (the reference's
final position, not the response's final value): crossings are interpolated linearly between
samples, so the times are not quantized to the control period.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tarek.outputs.summary import StepResponseSummary
from tarek.simulation.result import SimulationResult

if TYPE_CHECKING:
    from tarek.simulation.experiment import Experiment

__all__ = [
    "RISE_LEVELS",
    "SETTLING_BAND",
    "STEADY_STATE_FRACTION",
    "rise_time",
    "overshoot_percent",
    "settling_time",
    "steady_state_error",
    "step_response_summary",
]

#: the rise time goes from the first crossing of 10 % of the move to the first crossing of 90 %
RISE_LEVELS = (0.1, 0.9)
#: settled: within 2 % of the move's size from the target, until the end
SETTLING_BAND = 0.02
#: the steady-state error is the mean error over this last fraction of the response's duration
STEADY_STATE_FRACTION = 0.1


def _progress(y: np.ndarray, start: float, target: float) -> np.ndarray:
    return (np.asarray(y, dtype=float) - start) / (target - start)


def _first_crossing(t: np.ndarray, x: np.ndarray, level: float) -> float | None:
    """The first time ``x`` reaches ``level`` (interpolated), None if it never does."""
    reached = x >= level
    if not reached.any():
        return None
    k = int(np.argmax(reached))
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - x[k - 1]) * (t[k] - t[k - 1]) / (x[k] - x[k - 1]))


def rise_time(t, y, start: float, target: float, levels: tuple[float, float] = RISE_LEVELS) -> float | None:
    """Seconds from the first crossing of ``levels[0]`` of the move from ``start`` to ``target`` to
    the first crossing of ``levels[1]``; None if the response never gets there."""
    t, x = np.asarray(t, dtype=float), _progress(y, start, target)
    low, high = _first_crossing(t, x, levels[0]), _first_crossing(t, x, levels[1])
    return None if low is None or high is None else high - low


def overshoot_percent(y, start: float, target: float) -> float:
    """How far the response goes past ``target``, in percent of the move (0 if it never does)."""
    return float(max(0.0, _progress(y, start, target).max() - 1.0) * 100.0)


def settling_time(t, y, t0: float, start: float, target: float, band: float = SETTLING_BAND) -> float | None:
    """Seconds from ``t0`` (the move's start) until the response stays within ``band`` of the
    move's size from ``target`` to the last sample (the last exit interpolated); None if the last
    sample is outside (it has not settled)."""
    t = np.asarray(t, dtype=float)
    distance = np.abs(_progress(y, start, target) - 1.0)
    outside = distance > band
    if outside[-1]:
        return None
    if not outside.any():
        return float(t[0] - t0)
    k = int(np.flatnonzero(outside)[-1])
    crossing = t[k] + (distance[k] - band) * (t[k + 1] - t[k]) / (distance[k] - distance[k + 1])
    return float(crossing - t0)


def steady_state_error(t, y, t0: float, target: float, fraction: float = STEADY_STATE_FRACTION) -> float:
    """The mean of ``y - target`` over the samples of the last ``fraction`` of [t0, t[-1]]."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    last = t >= t[-1] - fraction * (t[-1] - t0)
    return float(np.mean(y[last] - target))


def step_response_summary(result: SimulationResult, experiment: Experiment) -> StepResponseSummary | None:
    """The metrics of every joint whose reference has a last move (None for the others, and for a
    move the run does not reach or whose positions are not all finite), from the recorded
    positions (deg); None for a run without such a joint, or without samples."""
    trajectory = experiment.pipeline.trajectory
    moves = [profile.last_move() for profile in trajectory.profiles]
    if result.steps == 0 or all(move is None for move in moves):
        return None
    half_period = 0.5 * experiment.pipeline.dt
    n = len(moves)
    section = StepResponseSummary([None] * n, [None] * n, [None] * n, [None] * n, [None] * n)
    for j, move in enumerate(moves):
        if move is None or move[1] == move[2]:
            continue
        t0 = move[0]
        start, target = (float(np.rad2deg(x + trajectory.offsets[j])) for x in move[1:])
        window = result.t >= t0 - half_period
        t, y = result.t[window], np.rad2deg(result.q[window, j])
        if len(t) < 2 or not np.isfinite(y).all():  # the move begins at the end of the run or after; a run gone NaN
            continue
        section.step_time_s[j] = float(t0)
        section.step_rise_time_s[j] = rise_time(t, y, start, target)
        section.step_overshoot_percent[j] = overshoot_percent(y, start, target)
        section.step_settling_time_s[j] = settling_time(t, y, t0, start, target)
        section.step_steady_state_error_deg[j] = steady_state_error(t, y, t0, target)
    return section
