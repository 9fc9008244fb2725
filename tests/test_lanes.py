"""Runs simulated together in lanes (tarek.codegen.lanes, tarek.simulation.lanes) give each run the
bits it gets alone: every lane operation against CasADi's scalar C, and whole runs against
``experiment.run()`` (different masses, noise, payload events, a divergence, fewer runs than lanes)."""

import ctypes

import casadi as ca
import numpy as np
import pytest

from tarek.blocks.status import RunStatus
from tarek.codegen.compiler import c_compiler, shared_library
from tarek.codegen.lanes import LANES, LanesUnsupported, lane_source
from tarek.codegen.sources import generate_sources
from tarek.config.build import load_experiment
from tarek.simulation.lanes import lane_key, simulate_lanes

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler")

# inputs of the operations test: signed zeros, the trig range's edges and beyond, huge, tiny,
# non-finite, and ordinary numbers; (a, b) pairs run through every operation
_SPECIAL = [0.0, -0.0, 1.0, -1.0, 16.0, -16.0, 16.000000000000004, 1e300, -1e300, 5e-324, np.inf, -np.inf, np.nan]

_HARNESS = """
#include "lanes.h"
#include "workspace.h"
int lanes_of(const tarek_lane **arg, tarek_lane **res, tarek_workspace *ws);
/* f on `count` (a, b) pairs: scalar (CasADi's code) into out_scalar, in lanes into out_lanes */
__attribute__((visibility("default"))) int compare(const double *a, const double *b, int count, int n_out,
                                                   double *out_scalar, double *out_lanes) {
  tarek_workspace ws = {0, 0, 0, 0};
  tarek_work_fn fns[1] = {f_work};
  if (tarek_allocate(&ws, fns, 1)) return 1;
  for (int k = 0; k < count; ++k) {
    ws.arg[0] = a + k; ws.arg[1] = b + k; ws.res[0] = out_scalar + (long)k * n_out;
    if (f(ws.arg, ws.res, ws.iw, ws.w, 0)) return 1;
  }
  for (int k = 0; k < count; k += TAREK_LANES) {
    tarek_lane x, y, out[128];
    for (int l = 0; l < TAREK_LANES; ++l) { x[l] = a[k + l]; y[l] = b[k + l]; }
    const tarek_lane *arg[2] = {&x, &y};
    tarek_lane *res[1] = {out};
    if (lanes_of(arg, res, &ws)) return 1;
    for (int l = 0; l < TAREK_LANES; ++l)
      for (int j = 0; j < n_out; ++j) out_lanes[(long)(k + l) * n_out + j] = out[j][l];
  }
  tarek_release(&ws);
  return 0;
}
"""


def _operations_function() -> ca.Function:
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    outputs = [
        a + b,
        a - b,
        a * b,
        a / b,
        -a,
        a**2,  # casadi_sq
        2 * a,  # twice
        1 / a,
        ca.fabs(a),
        ca.sign(a),
        ca.sin(a),
        ca.cos(a),
        ca.sin(a * b) + ca.cos(a * b),  # one angle's sine and cosine
        a < b,
        a <= b,
        a == b,
        a != b,
        ca.logic_not(a),
        ca.logic_and(a, b),
        ca.logic_or(a, b),
        ca.if_else(a, b, 0.0),
        ca.if_else(a <= b, a * 3.5, -b),  # if_else: sum of two if_else_zero
        a * 0.1 - 1e-300,  # constants printed exactly
        -0.0 * a,
        ca.sqrt(a),
        ca.exp(a),
        ca.log(a),
        ca.tan(a),
        ca.asin(a),
        ca.acos(a),
        ca.atan(a),
        ca.sinh(a),
        ca.cosh(a),
        ca.tanh(a),
        ca.floor(a),
        ca.ceil(a),
        a**b,
        a**3.3,  # constpow
        ca.atan2(a, b),
        ca.fmod(a, b),
        ca.copysign(a, b),
    ]
    return ca.Function("f", [a, b], [ca.vertcat(*outputs)])


def test_every_lane_operation_gives_each_lane_the_bits_of_casadi_s_scalar_code():
    f = _operations_function()
    code = lane_source(f, "lanes_of")
    sources = generate_sources([f], ("lanes.h",), "/* no layout */\n")
    sources.update({"lanes.c": '#include "lanes.h"\n#include "workspace.h"\n' + code.text, "harness.c": _HARNESS})
    sources.pop("loop.h")
    library = ctypes.CDLL(str(shared_library(sources, "lanes_test")[0]))
    rng = np.random.default_rng(3)
    pairs = [(x, y) for x in _SPECIAL for y in _SPECIAL]
    pairs += list(zip(rng.uniform(-14, 14, 400), rng.uniform(-3, 3, 400), strict=True))  # within the kernels' range
    pairs += list(zip(rng.standard_normal(200) * 1e3, rng.choice([0.0, 1.0, -2.5], 200), strict=True))
    pairs += [(x, x) for x in rng.uniform(-4 * np.pi, 4 * np.pi, 100)]
    pairs += [(0.0, 0.0)] * (-len(pairs) % LANES)
    a, b = (np.ascontiguousarray(v, dtype=float) for v in zip(*pairs, strict=True))
    n_out = f.nnz_out(0)
    scalar, lanes = np.zeros((len(a), n_out)), np.ones((len(a), n_out))
    pointer = ctypes.c_void_p
    assert (
        library.compare(
            *(pointer(x.ctypes.data) for x in (a, b)), len(a), n_out, *(pointer(x.ctypes.data) for x in (scalar, lanes))
        )
        == 0
    )
    assert np.array_equal(scalar.view(np.int64), lanes.view(np.int64))  # bit for bit, NaNs and signed zeros too
    assert np.isnan(scalar).any() and (np.signbit(scalar) & (scalar == 0)).any()  # the specials reached the outputs


def test_an_operation_without_a_lane_form_or_an_mx_function_is_refused_by_name():
    x = ca.SX.sym("x")
    for op, name in ((ca.erf, "OP_ERF"), (lambda v: ca.fmin(v, 0.0), "OP_FMIN")):
        with pytest.raises(LanesUnsupported, match=name):
            lane_source(ca.Function("g", [x], [op(x)]), "g_lanes")
    y = ca.MX.sym("y")
    with pytest.raises(LanesUnsupported, match="h is an MX function"):
        lane_source(ca.Function("h", [y], [2 * y]), "h_lanes")


def _experiments(name: str, cases: list[list[str]]):
    duration = "duration=2.1" if name == "ch7_smc_payload" else "duration=0.3"  # the payload comes at 2 s
    return [load_experiment(f"configs/{name}.yaml", [duration, *overrides]) for overrides in cases]


_CASES = [
    [],
    ["plant.link_masses_kg.link1=3.1", "plant.link_masses_kg.link2=1.9"],
    ["measurement.position_noise_deg=0.01", "measurement.velocity_noise_deg_s=0.1", "seed=7"],
    ["plant.link_masses_kg.link2=3.2", "plant.initial_q_deg=[5, -3]"],
    ["divergence.max_position_error_deg=LIMIT"],  # diverges: the lane stops, the others run on
]
#: a limit each controller's run exceeds after tens of steps
_LIMIT = {"ch7_pid_test1": "1.0", "ch9_tarek_noise": "0.012"}


def _equal_alone(experiments, together) -> None:
    for experiment, result in zip(experiments, together, strict=True):
        alone = experiment.run()
        assert result.steps == alone.steps and result.status == alone.status
        for field in ("t", "q", "v", "tau", "q_ref", "v_ref", "q_meas", "v_meas"):
            assert np.array_equal(getattr(result, field), getattr(alone, field)), field
        assert result.signals.keys() == alone.signals.keys()
        for signal, values in alone.signals.items():
            assert np.array_equal(result.signals[signal], values), signal


# ch9_tarek_noise: the EKF (its square roots lane by lane) with measurement noise
@pytest.mark.parametrize("name", ["ch7_pid_test1", "ch7_smc", "ch7_smfc", "ch7_smc_payload", "ch9_tarek_noise"])
def test_runs_in_lanes_equal_each_run_alone_bit_for_bit(name):
    experiments = _experiments(name, [[o.replace("LIMIT", _LIMIT.get(name, "0.0005")) for o in c] for c in _CASES])
    assert len({lane_key(e) for e in experiments}) == 1 and len(experiments) < LANES
    together = simulate_lanes(experiments)
    _equal_alone(experiments, together)
    assert {r.run_status for r in together[:-1]} == {RunStatus.OK} and together[-1].run_status != RunStatus.OK
    assert 10 < together[-1].steps < together[0].steps  # the limited run diverged after steps of its own


def test_more_runs_than_lanes_take_several_calls_with_the_same_results():
    masses = np.linspace(1.7, 3.3, LANES + 2)
    experiments = _experiments("ch7_pid_test1", [[f"plant.link_masses_kg.link1={m}"] for m in masses])
    _equal_alone(experiments, simulate_lanes(experiments))


def test_experiments_of_another_structure_are_not_run_together():
    pid, smc = _experiments("ch7_pid_test1", [[]])[0], _experiments("ch7_smc", [[]])[0]
    assert lane_key(pid) != lane_key(smc)
    with pytest.raises(LanesUnsupported, match="one lane key"):
        simulate_lanes([pid, smc])
