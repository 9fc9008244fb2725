"""FMU parameters keep their physical range, and failed calls say why (FMI 2 and 3).

Before: ``G[1] = -1`` was accepted and gave 5354 N m after 200 steps; negative ``lambda``, ``n``,
``K_Fz_max``, ``Q``, ``R`` were accepted; 25 error returns had no message."""

import ctypes
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from tarek.fmu.cosim import FMUInstance

#: (config, parameter, a value outside its range, the range the message names)
OUTSIDE = [
    ("ch7_smfc", "G[1]", -1.0, ">= 0"),
    ("ch7_smfc", "lambda[2]", -2.0, "> 0"),
    ("ch7_smfc", "lambda[1]", 0.0, "> 0"),  # lambda = 0 is no sliding surface
    ("ch7_smfc", "n[1]", -0.1, "> 0"),
    ("ch7_smfc", "phi[2]", 0.0, "> 0"),
    ("ch7_smfc", "K_Fz_max[1]", -5.0, ">= 0"),
    ("ch7_smfc", "G[2]", float("nan"), ">= 0"),
    ("ch9_tarek", "R[1]", 0.0, "> 0"),
    ("ch9_tarek", "Q1[2]", -1e-3, ">= 0"),
    ("ch9_tarek", "Q2[1]", -1.0, ">= 0"),
]


def _instances(fmus, fmus3, config):
    return [FMUInstance(fmus[config][0]), FMUInstance(fmus3[config][0])]


@pytest.mark.parametrize(("config", "name", "value", "bound"), OUTSIDE)
def test_a_tunable_outside_its_range_is_refused_with_its_name_and_the_run_is_unchanged(
    fmus, fmus3, config, name, value, bound, capfd
):
    """The set is an error naming the variable, the value and the range; the parameter keeps its
    value, so the next steps give the torque of a run without the bad set (bit for bit)."""
    for bad, good in zip(_instances(fmus, fmus3, config), _instances(fmus, fmus3, config), strict=True):
        before = bad.get_reals([bad.vr[name]])
        with pytest.raises(FMICallException):
            bad.set_reals([bad.vr[name]], [value])
        assert f"{name} = {value:.17g}" in capfd.readouterr().out
        assert bad.get_reals([bad.vr[name]]) == before
        tau = bad.refs("tau", 2)
        for k in range(200):
            bad.do_step(k * bad.dt, bad.dt)
            good.do_step(k * good.dt, good.dt)
        assert bad.get_reals(tau) == good.get_reals(tau)


def test_the_message_names_the_range(fmus, fmus3, capfd):
    for config, name, value, bound in OUTSIDE:
        fmu = FMUInstance(fmus[config][0])
        with pytest.raises(FMICallException):
            fmu.set_reals([fmu.vr[name]], [value])
        assert f"is outside its range ({bound})" in capfd.readouterr().out


def test_a_set_of_several_values_is_all_or_nothing(fmus):
    """One value outside its range: none of the values of the call is set."""
    fmu = FMUInstance(fmus["ch7_smfc"][0])
    refs = [fmu.vr["lambda[1]"], fmu.vr["G[1]"]]
    before = fmu.get_reals(refs)
    with pytest.raises(FMICallException):
        fmu.set_reals(refs, [before[0] * 2, -1.0])
    assert fmu.get_reals(refs) == before
    fmu.set_reals(refs, [before[0] * 2, 0.0])  # G = 0 is in range
    assert fmu.get_reals(refs) == [before[0] * 2, 0.0]


@pytest.mark.parametrize("version", [2, 3])
def test_the_ranges_are_declared(fmus, fmus3, version):
    """Every ranged tunable declares min="0.0" (FMI's min is inclusive; lambda, n, phi and R must
    also differ from 0, which the FMU checks and docs/fmu.md says); the others declare none."""
    path = (fmus if version == 2 else fmus3)["ch9_tarek"][0]
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    if version == 2:
        minimum = {
            v.get("name"): v.find("Real").get("min") for v in root.iter("ScalarVariable") if v.find("Real") is not None
        }
    else:
        minimum = {v.get("name"): v.get("min") for v in root.iter("Float64")}
    ranged = {name for name, low in minimum.items() if low is not None}
    assert all(minimum[name] == "0.0" for name in ranged)
    assert {name.split("[")[0] for name in ranged} == {"lambda", "n", "phi", "K_Fz_max", "G", "R", "Q1", "Q2"}


def test_discarded_calls_are_logged_only_when_logging_is_on_and_null_arguments_are_named(fmus, capfd):
    """fmi2GetIntegerStatus (no such status) returns fmi2Discard, with a logStatusDiscard message
    only once logging is on; a NULL FMU state pointer is an error that names the argument."""
    fmu = FMUInstance(fmus["ch7_smfc"][0])
    dll, component = fmu.slave.dll, ctypes.c_void_p(fmu.slave.component)
    status = dll.fmi2GetIntegerStatus
    status.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
    value = ctypes.c_int()
    fmu.do_step(0.0, fmu.dt)
    capfd.readouterr()
    assert status(component, 0, ctypes.byref(value)) == 2  # fmi2Discard
    assert capfd.readouterr().out == ""
    fmu.slave.setDebugLogging(True, [])
    assert status(component, 0, ctypes.byref(value)) == 2
    assert "fmi2GetIntegerStatus: no such status" in capfd.readouterr().out
    get_state = dll.fmi2GetFMUstate
    get_state.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    assert get_state(component, None) == 3  # fmi2Error
    assert "fmi2GetFMUstate: the argument state is NULL" in capfd.readouterr().out
    assert np.isfinite(fmu.get_reals(fmu.refs("tau", 2))).all()
