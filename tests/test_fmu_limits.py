"""FMUs that always return (FMI 2 and 3): a doStep of more internal steps than one call counts
(2³¹ control samples or RK4 steps) is refused at once, before any work, and the instance goes on
as if it had not been called.

Before: a pipeline's ``doStep(t, 1e300)`` never returned (4 of 4 pipeline FMUs); a plant's was
refused after 2–44 s with "no progress from t = 1024.0002 s"."""

import time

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
