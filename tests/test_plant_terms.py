"""The plant's generated step split into its parameter terms and the step that reads them
(``Plant.step_functions``): the same numbers as the one-function step (``Plant.step_function``)
bit for bit, in CasADi's virtual machine and in the compiled code, across event segments; the
6-joint arm's stages are one called function reading the terms, the two-link arm's step stays
one inlined function with its terms in it."""

from __future__ import annotations

import numpy as np
import pytest

from tarek.simulation.plant import INLINE_STEP_LIMIT, DisturbanceEvent, PayloadEvent, Plant

DT = 1e-4


def _plants(robot):
    """The plain plant, and one with every limit, a payload and a disturbance (two segments each)."""
    n = robot.n
    last = robot.model.names[-1]
    events = ([PayloadEvent(last, 1.5, 0.0003)], [DisturbanceEvent(tuple(0.3 * np.arange(1, n + 1)), 0.0005)])
    return [
        Plant(robot, DT, *events),
        Plant(robot, DT, *events, torque_limit=np.full(n, 20.0), hard_stops=True),
    ]


def _states(robot, rng, count):
    """Random states and torques, some beyond the position limits (the hard stops act) and
    one with a NaN (it stays NaN)."""
    lower, upper = robot.position_limits
    span = np.where(np.isfinite(upper - lower) & (np.abs(upper - lower) < 1e3), upper - lower, 2 * np.pi)
    centre = np.where(np.isfinite(lower + upper) & (np.abs(lower + upper) < 1e3), 0.5 * (lower + upper), 0.0)
    for k in range(count):
        q = centre + span * rng.uniform(-0.6, 0.6, robot.n)
        v = rng.normal(0.0, 3.0, robot.n)
        tau = rng.normal(0.0, 30.0, robot.n)
        if k == count - 1:
            v[0] = np.nan
        yield q, v, tau


def _same(a, b) -> bool:
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    return bool(np.array_equal(a, b, equal_nan=True))


@pytest.mark.parametrize("name", ["two_link", "ur5"])
def test_the_split_step_equals_the_one_function_step_bit_for_bit(name, request):
    """At random states, every segment and with or without limits: plant_terms then plant give
    exactly step_function's q and v (tolerance 0: each number is the same operations)."""
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(7)
    for plant in _plants(robot):
        whole = plant.step_function()
        terms, step = plant.step_functions()
        _, pis, disturbances = plant.segments()
        fp = plant.step_parameters()
        assert len(pis) == 3
        for pi, disturbance in zip(pis, disturbances, strict=True):
            w = terms(pi, fp, disturbance)
            for q, v, tau in _states(robot, rng, 12):
                expected = whole(q, v, tau, pi, fp, disturbance)
                got = step(q, v, tau, pi, fp, disturbance, w)
                assert _same(expected[0], got[0]) and _same(expected[1], got[1])


def test_the_terms_differ_between_segments_and_the_step_reads_them(ur5):
    """The terms are what changes with the parameters: a payload changes them, and the step run
    with another segment's terms gives another result (they are not dead inputs)."""
    plant = _plants(ur5)[0]
    terms, step = plant.step_functions()
    _, pis, disturbances = plant.segments()
    fp = plant.step_parameters()
    w0, w1 = (np.asarray(terms(pi, fp, d)).ravel() for pi, d in zip(pis[:2], disturbances[:2], strict=True))
    assert w0.size > 0 and not np.array_equal(w0, w1)
    rng = np.random.default_rng(5)
    q, v, tau = rng.normal(size=ur5.n), rng.normal(size=ur5.n), rng.normal(0.0, 10.0, ur5.n)
    right = step(q, v, tau, pis[1], fp, disturbances[1], w1)
    wrong = step(q, v, tau, pis[1], fp, disturbances[1], w0)
    assert not _same(right[1], wrong[1])


def test_a_six_joint_step_calls_one_stage_function_and_a_two_link_step_is_inlined(two_link, ur5):
    """The layout: the UR5's four inlined stages would be over INLINE_STEP_LIMIT operations, so its
    step is an MX function calling plant_stage; the two-link arm's stays one SX function under it."""
    small_terms, small = Plant(two_link, DT).step_functions()
    assert small.is_a("SXFunction") and small.n_instructions() <= INLINE_STEP_LIMIT
    assert small_terms.size1_out(0) == 0  # inlined, the terms stay in the step
    big_plant = Plant(ur5, DT)
    big = big_plant.step_functions()[1]
    assert big.is_a("MXFunction")
    assert big_plant.step_function().n_instructions() > INLINE_STEP_LIMIT
    from tarek.codegen.sources import generate_sources

    code = generate_sources([big], (), "")["generated.c"]
    assert code.count("/* plant_stage:") == 1  # generated once
    assert code.count(" = plant_stage(") == 4  # called for each of the four RK4 stages
    inlined = generate_sources([big_plant.step_function()], (), "")["generated.c"]
    assert 4 * code.count("sin(") == inlined.count("sin(") > 0  # one stage's code, not four copies


@pytest.mark.parametrize("name", ["two_link", "ur5"])
def test_the_compiled_steps_equal_the_one_function_step_across_segments(name, request):
    """Plant.advance in the compiled code (terms evaluated once per segment in advance.c) over
    the payload's and the disturbance's start, in one call and in calls that start inside a
    segment, against step_function stepped in CasADi's virtual machine: bit for bit."""
    robot = request.getfixturevalue(name)
    for plant in _plants(robot):
        whole = plant.step_function()
        starts, pis, disturbances = plant.segments()
        fp = plant.step_parameters()
        rng = np.random.default_rng(3)
        q0, v0 = 0.1 * rng.normal(size=robot.n), 0.2 * rng.normal(size=robot.n)
        tau = rng.normal(0.0, 5.0, robot.n)
        q, v = q0.copy(), v0.copy()
        for k in range(9):
            segment = int(np.searchsorted(starts, k, side="right")) - 1
            q, v = (np.asarray(r).ravel() for r in whole(q, v, tau, pis[segment], fp, disturbances[segment]))
        stepper = plant.stepper("compiled")
        q1, v1 = stepper(q0, v0, tau, 0, 9)
        assert _same(q1, q) and _same(v1, v)
        qa, va = stepper(q0, v0, tau, 0, 4)
        qb, vb = stepper(qa, va, tau, 4, 5)
        assert _same(qb, q) and _same(vb, v)
        qv, vv = plant.stepper("vm")(q0, v0, tau, 0, 9)
        assert _same(qv, q) and _same(vv, v)
