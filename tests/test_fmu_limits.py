"""FMUs that always return (FMI 2 and 3): a doStep of more internal steps than one call counts
(2³¹ control samples or RK4 steps) is refused at once, before any work, and the instance goes on
as if it had not been called; a torque beyond its bound (a tunable off by orders of magnitude) is
an error, not an output.

Before: a pipeline's ``doStep(t, 1e300)`` never returned (4 of 4 pipeline FMUs); a plant's was
refused after 2–44 s with "no progress from t = 1024.0002 s"; ``G = 1e300`` gave ch7_smfc
~1e301 N m with status OK."""

import time

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import CONFIGS

from tarek.fmu.cosim import FMUInstance

INT_MAX = 2**31 - 1


def _outputs(fmu):
    """Every output's value (the pipeline's record, the plant's q and v)."""
    return fmu.get_reals([v.valueReference for v in fmu.description.modelVariables if v.causality == "output"])


@pytest.mark.parametrize("config", CONFIGS)
@pytest.mark.parametrize("plant", [False, True], ids=["pipeline", "plant"])
@pytest.mark.parametrize("version", [2, 3])
def test_a_step_of_too_many_internal_steps_is_refused_at_once_and_changes_nothing(
    fmus, fmus3, config, plant, version, capfd
):
    """``doStep(t, 1e300)`` and a step just past 2³¹ - 1 internal steps are errors within
    milliseconds, naming the step and the limit; the outputs stay as they were, and the next
    steps give the same values as an instance that was never asked (bit for bit)."""
    path = (fmus if version == 2 else fmus3)[config][1 if plant else 0]
    fmu, twin = FMUInstance(path), FMUInstance(path)
    for instance in (fmu, twin):
        for k in range(5):
            instance.do_step(k * fmu.dt, fmu.dt)
    t, before = 5 * fmu.dt, _outputs(fmu)
    capfd.readouterr()
    # the internal step (the control period, or the plant's RK4 step) is at most the control period
    for h in (1e300, 1.5 * 2**31 * fmu.dt):
        start = time.perf_counter()
        with pytest.raises(FMICallException):
            fmu.do_step(t, h)
        assert time.perf_counter() - start < 5.0
        message = capfd.readouterr().out
        assert f"doStep: a step of {h:.17g} s is" in message
        assert f"more than one call takes ({INT_MAX})" in message
        assert _outputs(fmu) == before
    for k in range(5, 30):
        fmu.do_step(k * fmu.dt, fmu.dt)
        twin.do_step(k * fmu.dt, fmu.dt)
        assert _outputs(fmu) == _outputs(twin)


@pytest.mark.parametrize("version", [2, 3])
def test_a_torque_beyond_its_bound_is_an_error_naming_it(fmus, fmus3, version, capfd):
    """``G = 1e300`` is in G's range (>= 0), and the torque it gives (~1e300 N m, status OK
    before) fails the doStep with the joint, the value and the bound (1000 times ch7_smfc's
    200 N m effort limit). The runs with sane gains stay within it: the bit-identical FMU runs
    (test_fmi2.py, test_fmi3.py, test_cosim.py) pass through this check at every sample."""
    path = (fmus if version == 2 else fmus3)["ch7_smfc"][0]
    fmu = FMUInstance(path, {"G[1]": 1e300, "G[2]": 1e300})
    capfd.readouterr()
    with pytest.raises(FMICallException):
        fmu.do_step(0.0, fmu.dt)
    message = capfd.readouterr().out
    assert "the pipeline produced tau[1] = " in message
    assert "beyond its bound 200000 N m (1000 times the joint's effort limit): check the tunables" in message


def test_the_torque_bound_is_a_thousand_times_the_effort_limit_where_the_urdf_declares_one():
    """A joint without a declared limit (0, or infinite) is bounded only by finiteness; the
    header writes its bound as C's INFINITY."""
    from tarek.blocks.limits import torque_bound
    from tarek.codegen.emit import c_double

    bound = torque_bound(np.array([200.0, 0.0, np.inf, 12.0]))
    np.testing.assert_array_equal(bound, [2e5, np.inf, np.inf, 12e3])
    assert [c_double(x) for x in bound] == ["200000.0", "INFINITY", "INFINITY", "12000.0"]


def _started_at(path, start):
    """An instance whose run starts at time ``start`` (setupExperiment's or
    enterInitializationMode's startTime)."""
    fmu = FMUInstance(path, initialize=False)
    if fmu.version == 2:
        fmu.slave.setupExperiment(startTime=start)
        fmu.slave.enterInitializationMode()
    else:
        fmu.slave.enterInitializationMode(startTime=start)
    fmu.slave.exitInitializationMode()
    return fmu


@pytest.mark.parametrize("version", [2, 3])
def test_a_plant_steps_on_long_after_1024_s(fmus, fmus3, version, capfd):
    """At t = k h_p = 1030.0002 s the grid tolerance (1e-9 of h_p = 1e-13 s) was below the
    time's resolution: the plant found itself one RK4 step behind the grid point it was on and
    its doStep failed with "no progress" (a t += h master at 1024.0002 s, a k dt master at
    1030.0002 s). Started at 1030 s and at 20 000 s, 2000 steps of k dt give the run started at 0 s
    (the arm's dynamics do not depend on the time, and ch7_smfc has no events), to 1e-9 rad."""
    path = (fmus if version == 2 else fmus3)["ch7_smfc"][1]
    runs = {start: _started_at(path, start) for start in (0.0, 1030.0, 20000.0)}
    ends = {}
    for start, fmu in runs.items():
        k0 = round(start / fmu.dt)
        for k in range(k0, k0 + 2000):
            fmu.set_reals(fmu.refs("tau", 2), [1.0 + 1e-3 * (k - k0), -0.5])
            fmu.do_step(k * fmu.dt, fmu.dt)
        ends[start] = np.array(_outputs(fmu))
    assert "no progress" not in capfd.readouterr().out
    np.testing.assert_allclose(ends[1030.0], ends[0.0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ends[20000.0], ends[0.0], rtol=0, atol=1e-9)
