"""The FMUs' lifecycle against Reference-FMUs' masks (modelica/Reference-FMUs, src/fmi2Functions.c
and fmi3Functions.c): every call in a wrong state is an error with "Illegal call sequence" and
the function's name through the logger; fixed parameters are set only before initialization
ends, tunables and inputs at any time of the run; after terminate only getters, reset and free;
reset makes a new run possible. Each table runs in a subprocess, so a crash is a failure with
its output, not the end of the test session."""

import json
import subprocess
import sys

import pytest

# (call, state it is made in, expected): the oracle is Reference-FMUs' masks for a co-simulation FMU
FMI2_TABLE = [
    ("doStep", "instantiated", "error"),
    ("exitInitializationMode", "instantiated", "error"),
    ("getReal", "instantiated", "error"),
    ("setReal tunable", "instantiated", "ok"),
    ("setupExperiment", "instantiated", "ok"),
    ("enterInitializationMode", "instantiated", "ok"),
    ("setupExperiment", "initialization", "error"),
    ("enterInitializationMode", "initialization", "error"),
    ("doStep", "initialization", "error"),
    ("setReal fixed", "initialization", "ok"),
    ("exitInitializationMode", "initialization", "ok"),
    ("setBoolean fixed", "step", "error"),
    ("setReal fixed", "step", "error"),
    ("setReal tunable", "step", "ok"),
    ("setReal input", "step", "ok"),
    ("doStep", "step", "ok"),
    ("exitInitializationMode", "step", "error"),
    ("terminate", "step", "ok"),
    ("doStep", "terminated", "error"),
    ("setReal input", "terminated", "error"),
    ("getReal", "terminated", "ok"),
    ("terminate", "terminated", "error"),
    ("reset", "terminated", "ok"),
    ("setupExperiment", "instantiated", "ok"),
    ("enterInitializationMode", "instantiated", "ok"),
    ("exitInitializationMode", "initialization", "ok"),
    ("doStep", "step", "ok"),
]

FMI3_TABLE = [
    ("doStep", "instantiated", "error"),
    ("exitInitializationMode", "instantiated", "error"),
    ("getFloat64", "instantiated", "error"),
    ("setFloat64 tunable", "instantiated", "ok"),
    ("enterInitializationMode", "instantiated", "ok"),
    ("enterInitializationMode", "initialization", "error"),
    ("doStep", "initialization", "error"),
    ("setFloat64 fixed", "initialization", "ok"),
    ("exitInitializationMode", "initialization", "ok"),
    ("enterStepMode", "step", "error"),  # only from event mode, which these FMUs do not have
    ("setBoolean fixed", "step", "error"),
    ("setFloat64 fixed", "step", "error"),
    ("setFloat64 tunable", "step", "ok"),
    ("doStep", "step", "ok"),
    ("terminate", "step", "ok"),
    ("doStep", "terminated", "error"),
    ("getFloat64", "terminated", "ok"),
    ("reset", "terminated", "ok"),
    ("enterInitializationMode", "instantiated", "ok"),
    ("exitInitializationMode", "initialization", "ok"),
    ("doStep", "step", "ok"),
]

_RUNNER = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

path, version, calls = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
dt = float(md.defaultExperiment.stepSize)
kwargs = dict(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="lifecycle")
if version == 2:
    from fmpy.fmi2 import FMU2Slave as Slave
else:
    from fmpy.fmi3 import FMU3Slave as Slave
s = Slave(**kwargs)
s.instantiate()
time = [0.0]
setf = s.setReal if version == 2 else s.setFloat64
getf = s.getReal if version == 2 else s.getFloat64

def step():
    s.doStep(time[0], dt)
    time[0] += dt

actions = {
    "doStep": step,
    "exitInitializationMode": s.exitInitializationMode,
    "enterInitializationMode": (lambda: s.enterInitializationMode()) if version == 2
    else (lambda: s.enterInitializationMode(startTime=0.0)),
    "setupExperiment": lambda: s.setupExperiment(startTime=0.0),
    "enterStepMode": lambda: s.enterStepMode(),
    "terminate": s.terminate,
    "reset": lambda: (s.reset(), time.__setitem__(0, 0.0)),
    "getReal": lambda: getf([vr["tau[1]"]]),
    "getFloat64": lambda: getf([vr["tau[1]"]]),
    "setReal tunable": lambda: setf([vr["R[1]"]], [1e-4]),
    "setFloat64 tunable": lambda: setf([vr["R[1]"]], [1e-4]),
    "setReal fixed": lambda: setf([vr["theta_0[1]"]], [0.3]),
    "setFloat64 fixed": lambda: setf([vr["theta_0[1]"]], [0.3]),
    "setReal input": lambda: setf([vr["q_meas[1]"]], [0.4]),
    "setBoolean fixed": lambda: s.setBoolean([vr["use_reference_inputs"]], [True]),
}
results = []
for name in calls:
    try:
        actions[name]()
        results.append("ok")
    except FMICallException:
        results.append("error")
    sys.stdout.flush()
print("RESULTS " + json.dumps(results))
"""


@pytest.mark.parametrize("version, table", [(2, FMI2_TABLE), (3, FMI3_TABLE)])
def test_every_wrong_order_call_is_an_illegal_call_sequence_error(version, table, fmus, fmus3):
    path = (fmus if version == 2 else fmus3)["ch9_tarek"][0]
    calls = [call for call, _, _ in table]
    run = subprocess.run(
        [sys.executable, "-c", _RUNNER, str(path), str(version), json.dumps(calls)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    results = json.loads(run.stdout.split("RESULTS ", 1)[1])
    for (call, state, expected), got in zip(table, results, strict=True):
        assert got == expected, f"{call} {state}: {got}, expected {expected}"
    log = run.stdout.split("RESULTS ", 1)[0]
    illegal = [
        (c, s) for c, s, e in table if e == "error" and not c.startswith("set") or (c, s) == ("enterStepMode", "step")
    ]
    assert log.count("Illegal call sequence") >= len(illegal), log[-3000:]
    assert "fixed parameter" in log
    for call, _ in illegal:
        assert f"fmi{version}{call[0].upper()}{call[1:].split()[0]}: Illegal call sequence" in log, call


_FREE_RUNNER = r"""
import ctypes, sys
from fmpy import extract, read_model_description

path, version = sys.argv[1], int(sys.argv[2])
md = read_model_description(path)
if version == 2:
    from fmpy.fmi2 import FMU2Slave as Slave
else:
    from fmpy.fmi3 import FMU3Slave as Slave
s = Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier)
s.instantiate()
s.enterInitializationMode(*([] if version == 2 else [False, 0.0, 0.0]))
s.exitInitializationMode()
prefix, state_word = ("fmi2", "FMUstate") if version == 2 else ("fmi3", "FMUState")
get, free = getattr(s.dll, f"{prefix}Get{state_word}"), getattr(s.dll, f"{prefix}Free{state_word}")
setter = getattr(s.dll, f"{prefix}Set{state_word}")
for f in (get, free, setter):
    f.argtypes, f.restype = [ctypes.c_void_p, ctypes.c_void_p], ctypes.c_int
component = ctypes.c_void_p(s.component)
for round in range(1000):
    handle = ctypes.c_void_p()
    assert get(component, ctypes.byref(handle)) == 0
    assert setter(component, handle) == 0
    # fmusim 0.0.39 (FMIUtil.c) passes the handle itself where its address is expected
    assert free(component, handle) == 0
    handle2 = ctypes.c_void_p()
    assert get(component, ctypes.byref(handle2)) == 0
    assert free(component, ctypes.byref(handle2)) == 0 and handle2.value is None  # the right way
garbage = ctypes.create_string_buffer(64)
print("GARBAGE", setter(component, garbage))
print("DONE")
"""


@pytest.mark.parametrize("version", [2, 3])
def test_freeing_a_state_the_way_fmusim_does_is_safe(version, fmus, fmus3):
    """fmusim 0.0.39 frees an FMU state by passing the handle instead of its address; a handle
    whose first field points to itself makes that free the handle (1000 rounds with the right
    and the wrong call, in a subprocess so that a crash is a failure, not the end of the suite)
    and a buffer that is no state is refused with an error."""
    path = (fmus if version == 2 else fmus3)["ch7_smfc"][1]
    run = subprocess.run(
        [sys.executable, "-c", _FREE_RUNNER, str(path), str(version)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0 and "DONE" in run.stdout, run.stdout[-2000:] + run.stderr[-2000:]
    assert "GARBAGE 3" in run.stdout  # fmi2Error / fmi3Error
    assert "not an FMU state of this FMU" in run.stdout
