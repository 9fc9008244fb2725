"""The generated code's sin/cos (tarek/codegen/c/fast_trig.h) against glibc's.

A C program compiled with the loop's flags evaluates both over 1.17 million points: every double
within 2000 ulps of each multiple of pi/2 in [-4 pi, 4 pi] and at 2^-k (k = 1..60) either side of
it, 2^-k around 0 (down to the subnormals, both zeros), 10^6 uniform random points of +-4 pi, and
outside the kernels' range (up to 1e6, infinities, NaN) where glibc is used. Tolerance: at most
1 ulp from glibc over +-4 pi, equal bits outside it and for zeros (the sign kept). The program's
results are the same bits compiled with and without -march=native (no fma, no contraction).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from tarek.codegen.compiler import FLAGS, PORTABLE_FLAGS, c_compiler

HEADER = Path(__file__).resolve().parents[1] / "tarek" / "codegen" / "c" / "fast_trig.h"

PROGRAM = r"""
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fast_trig.h"

static uint64_t bits(double x) { uint64_t u; memcpy(&u, &x, sizeof u); return u; }
/* position of x on the line of doubles: ulp distance = difference of positions */
static int64_t order(double x) { uint64_t u = bits(x); return (u >> 63) ? -(int64_t)(u & ~(1ull << 63)) : (int64_t)u; }

static long long points, differ_sin, differ_cos, mismatched_outside;
static int64_t worst_sin, worst_cos;
static double worst_sin_x, worst_cos_x;
static uint64_t digest = 1469598103934665603ull;

static void check(double x) {
  volatile double vx = x;  /* not folded by the compiler */
  double s = sin(vx), c = cos(vx), gs = (sin)(vx), gc = (cos)(vx);
  digest = (digest ^ bits(s)) * 1099511628211ull;
  digest = (digest ^ bits(c)) * 1099511628211ull;
  ++points;
  if (!(fabs(x) <= 4 * 3.14159265358979323846 + 1e-9)) {
    if (fabs(x) > TAREK_TRIG_LIMIT || x != x) {  /* glibc's own */
      if (bits(s) != bits(gs) || bits(c) != bits(gc)) ++mismatched_outside;
      return;
    }
  }
  if (x == 0.0 && bits(s) != bits(x)) ++mismatched_outside;  /* sin(+-0) = +-0 */
  int64_t ds = llabs(order(s) - order(gs)), dc = llabs(order(c) - order(gc));
  if (ds) ++differ_sin;
  if (dc) ++differ_cos;
  if (ds > worst_sin) { worst_sin = ds; worst_sin_x = x; }
  if (dc > worst_cos) { worst_cos = dc; worst_cos_x = x; }
}

int main(void) {
  const double pio2 = 1.57079632679489661923;
  for (int k = -8; k <= 8; ++k) {
    double c = k * pio2;
    double lo = c, hi = c;
    check(c);
    for (int i = 0; i < 2000; ++i) {
      lo = nextafter(lo, -INFINITY); hi = nextafter(hi, INFINITY);
      check(lo); check(hi);
    }
    for (int e = 1; e <= 60; ++e) { check(c + ldexp(1.0, -e)); check(c - ldexp(1.0, -e)); }
  }
  check(0.0); check(-0.0);
  for (int e = 1; e <= 1074; ++e) { check(ldexp(1.0, -e)); check(-ldexp(1.0, -e)); check(ldexp(1.5, -e)); }
  uint64_t state = 88172645463325252ull;
  for (int i = 0; i < 1000000; ++i) {  /* xorshift64 */
    state ^= state << 13; state ^= state >> 7; state ^= state << 17;
    double u = (double)(state >> 11) * 0x1.0p-53;
    check((2.0 * u - 1.0) * 4 * 3.14159265358979323846);
  }
  for (int i = 0; i < 100000; ++i) {
    state ^= state << 13; state ^= state >> 7; state ^= state << 17;
    double u = (double)(state >> 11) * 0x1.0p-53;
    check((i & 1 ? -1 : 1) * (4 * 3.14159265358979323846 + u * 1e6));
  }
  check(INFINITY); check(-INFINITY); check(NAN); check(TAREK_TRIG_LIMIT); check(-TAREK_TRIG_LIMIT);
  check(nextafter(TAREK_TRIG_LIMIT, INFINITY));
  printf("%lld %lld %lld %lld %lld %lld %.17g %.17g %llx\n", points, (long long)worst_sin, (long long)worst_cos,
         differ_sin, differ_cos, mismatched_outside, worst_sin_x, worst_cos_x, (unsigned long long)digest);
  return 0;
}
"""


def _run(tmp_path: Path, flags: tuple[str, ...], name: str) -> list[str]:
    cc = c_compiler()
    if cc is None:
        pytest.skip("no C compiler")
    source = tmp_path / "trig.c"
    source.write_text(PROGRAM)
    (tmp_path / "fast_trig.h").write_text(HEADER.read_text())
    exe = tmp_path / name
    build = [f for f in flags if f not in ("-fPIC", "-shared", "-fvisibility=hidden")]
    subprocess.run([cc, *build, f"-I{tmp_path}", str(source), "-o", str(exe), "-lm"], check=True)
    return subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()


def test_within_one_ulp_of_glibc(tmp_path):
    out = _run(tmp_path, FLAGS, "native")
    points, worst_sin, worst_cos, differ_sin, differ_cos, outside = map(int, out[:6])
    print(f"{points} points: sin max {worst_sin} ulp ({differ_sin} differ), cos {worst_cos} ulp ({differ_cos})")
    assert points > 1_000_000
    assert worst_sin <= 1, f"sin {worst_sin} ulp from glibc at x = {out[6]}"
    assert worst_cos <= 1, f"cos {worst_cos} ulp from glibc at x = {out[7]}"
    assert outside == 0  # glibc's own bits outside the range, and sin(+-0) = +-0
    portable = _run(tmp_path, PORTABLE_FLAGS, "portable")
    assert portable[8] == out[8]  # the same bits without -march=native


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_compiled_dynamics_equal_pinocchio(name, request, tmp_path):
    """The generated dynamics compiled as every consumer compiles them (generate_sources, so with
    these sin/cos) against Pinocchio at 100 random states, joints up to +-20 rad (past the kernels'
    range too): 1e-13 relative to the largest magnitude of the reference (floored at 1)."""
    import casadi as ca
    import numpy as np
    import pinocchio as pin

    from tarek.codegen.dynamics import Dynamics
    from tarek.codegen.sources import generate_sources

    cc = c_compiler()
    if cc is None:
        pytest.skip("no C compiler")
    robot = request.getfixturevalue(name)
    dyn = Dynamics.of(robot)
    functions = {"aba": dyn.aba_pi, "crba": dyn.crba_pi, "rnea": dyn.rnea_pi}
    sources = generate_sources(list(functions.values()), (), "")
    assert '#include "fast_trig.h"' in sources["generated.c"] and "<math.h>" not in sources["generated.c"]
    for file, text in sources.items():
        (tmp_path / file).write_text(text)
    library = tmp_path / "dynamics.so"
    flags = [f for f in FLAGS if f != "-fvisibility=hidden"]  # CasADi's loader finds the functions by name
    subprocess.run([cc, *flags, str(tmp_path / "generated.c"), "-o", str(library), "-lm"], check=True)
    compiled = {key: ca.external(f.name(), str(library)) for key, f in functions.items()}
    model, data, pi = robot.model, robot.model.createData(), robot.standard_parameters()
    rng = np.random.default_rng(5)

    def close(value, reference):
        value = np.asarray(value, float).reshape(np.shape(reference))
        assert np.abs(value - reference).max() <= 1e-13 * max(1.0, np.abs(reference).max())

    for k in range(100):
        q = rng.uniform(-20.0, 20.0, robot.n) if k % 4 == 0 else rng.uniform(-np.pi, np.pi, robot.n)
        v, a = rng.normal(0.0, 2.0, robot.n), rng.normal(0.0, 5.0, robot.n)
        tau = pin.rnea(model, data, q, v, a)
        close(compiled["rnea"](q, v, a, pi), tau)
        M = pin.crba(model, data, q)
        close(compiled["crba"](q, pi), np.triu(M) + np.triu(M, 1).T)
        close(compiled["aba"](q, v, tau, pi), pin.aba(model, data, q, v, tau))


def test_python_port_equals_the_header_bit_for_bit(tmp_path):
    """tarek.blocks.fast_trig (arrays and floats) against the header compiled with the loop's flags,
    over 200 000 points of +-20 rad and the multiples of pi/2: the same bits."""
    import ctypes

    import numpy as np

    from tarek.blocks import fast_trig

    cc = c_compiler()
    if cc is None:
        pytest.skip("no C compiler")
    (tmp_path / "fast_trig.h").write_text(HEADER.read_text())
    (tmp_path / "trig.c").write_text(
        '#include "fast_trig.h"\n'
        "void both(const double *x, double *s, double *c, long n) {\n"
        "  for (long i = 0; i < n; ++i) { s[i] = sin(x[i]); c[i] = cos(x[i]); }\n}\n"
    )
    library = tmp_path / "trig.so"
    flags = [f for f in FLAGS if f != "-fvisibility=hidden"]
    subprocess.run([cc, *flags, str(tmp_path / "trig.c"), "-o", str(library), "-lm"], check=True)
    both = ctypes.CDLL(str(library)).both
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-20.0, 20.0, 200_000), np.arange(-12, 13) * (np.pi / 2), [0.0, -0.0, 16.0]])
    s, c = np.empty_like(x), np.empty_like(x)
    pointer = ctypes.POINTER(ctypes.c_double)
    both(*(a.ctypes.data_as(pointer) for a in (x, s, c)), ctypes.c_long(x.size))
    assert np.array_equal(fast_trig.sin(x).view(np.int64), s.view(np.int64))
    assert np.array_equal(fast_trig.cos(x).view(np.int64), c.view(np.int64))
    for i in range(0, x.size, 997):
        assert (fast_trig.sin(float(x[i])), fast_trig.cos(float(x[i]))) == (s[i], c[i])
    assert np.signbit(fast_trig.sin(-0.0)) and np.signbit(s[-2])
