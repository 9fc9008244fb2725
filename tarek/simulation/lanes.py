"""Runs of one structure simulated together: several experiments in one C call
(:class:`tarek.codegen.lanes.LaneLoop`), each with the result :func:`~tarek.simulation.simulate.simulate`
gives it alone, bit for bit.

A sweep's worker groups the runs of a batch by :func:`lane_key` and runs each group with
:func:`simulate_lanes`; a run without a key (a MuJoCo plant, the vm backend, code the lanes cannot
write) runs alone. A run's ``wall_time_s`` is its share of the call's: the call's over its runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from tarek.codegen.lanes import LANES, LaneLoop, LaneRun, LanesUnsupported
from tarek.simulation.pipeline import Pipeline
from tarek.simulation.plant import Plant
from tarek.simulation.result import SimulationResult
from tarek.simulation.simulate import compiled_result, control_steps, noise_rows, run_start

if TYPE_CHECKING:
    from tarek.simulation.experiment import Experiment

__all__ = ["LANES", "lane_key", "simulate_lanes"]


def lane_key(experiment: Experiment) -> tuple | None:
    """What the experiments of one :func:`simulate_lanes` call share: the generated code of the
    pipeline and the plant, the control period, the plant step and the run's length; None for
    an experiment that runs alone (a MuJoCo plant, the vm backend)."""
    from tarek.codegen.dynamics import Dynamics
    from tarek.codegen.loop import resolve_backend

    plant, pipeline = experiment.plant, experiment.pipeline
    if type(plant) is not Plant or not isinstance(pipeline, Pipeline):
        return None
    if resolve_backend(pipeline.backend) != "compiled":
        return None
    steps = control_steps(experiment.duration, pipeline.dt)
    return (pipeline.code_key, Dynamics.of(plant.robot).key, plant.structure, pipeline.dt, plant.dt, steps)


def simulate_lanes(experiments: list[Experiment]) -> list[SimulationResult]:
    """Simulate ``experiments`` (of one :func:`lane_key`) together, :data:`LANES` per C call;
    each result equals ``experiment.run()``'s. Raises :class:`~tarek.codegen.lanes.LanesUnsupported`
    when their code cannot run in lanes (then run them one by one)."""
    if not experiments:
        return []
    keys = {lane_key(experiment) for experiment in experiments}
    if None in keys or len(keys) > 1:
        raise LanesUnsupported("the experiments do not share one lane key")
    loop = LaneLoop(experiments[0].pipeline, experiments[0].plant)
    return [result for k in range(0, len(experiments), LANES) for result in _call(loop, experiments[k : k + LANES])]


def _call(loop: LaneLoop, experiments: list[Experiment]) -> list[SimulationResult]:
    runs, times = [], []
    for e in experiments:
        t, q, v, noise_q, noise_v = run_start(
            e.plant, e.pipeline, e.duration, e.q0, e.v0, e.position_noise, e.velocity_noise, e.seed
        )
        noise = noise_rows(e.plant.n, len(t), noise_q, noise_v)
        runs.append(LaneRun(e.plant, e.pipeline.new_context(), q, v, noise, e.max_position_error))
        times.append(t)
    rows, wall = loop.run(len(times[0]), runs)
    share = wall / len(experiments)
    return [
        compiled_result(e.pipeline, t, run_rows, e.max_position_error, share, loop.build_time_s, [])
        for e, t, run_rows in zip(experiments, times, rows, strict=True)
    ]
