/* Several runs of one structure at once: TAREK_LANES runs, each a lane of a vector of doubles
 * (GCC's and Clang's vector extension: one AVX-512 register, two AVX or four SSE ones). The
 * generated lane functions (tarek/codegen/lanes.py) apply each operation of a CasADi function to
 * all lanes; every operation here gives each lane the bits the scalar generated code gives its
 * run (the same IEEE operations in the same order, comparisons as 1.0 or 0.0, selections by bit
 * masks, sin/cos by fast_trig.h's kernels and glibc's on the lanes beyond its range). */
#ifndef TAREK_LANES_H
#define TAREK_LANES_H

#include "fast_trig.h"

#define TAREK_LANES 8

typedef double tarek_lane __attribute__((vector_size(8 * TAREK_LANES)));
typedef long long tarek_lane_mask __attribute__((vector_size(8 * TAREK_LANES)));

static inline tarek_lane tarek_lane_of(double x) {
  tarek_lane r;
  for (int l = 0; l < TAREK_LANES; ++l) r[l] = x;
  return r;
}

/* m ? a : b, lane by lane (m: all ones or zero) */
static inline tarek_lane tarek_lane_select(tarek_lane_mask m, tarek_lane a, tarek_lane b) {
  return (tarek_lane)(((tarek_lane_mask)a & m) | ((tarek_lane_mask)b & ~m));
}

/* a comparison's mask as CasADi's 1.0 or 0.0 */
static inline tarek_lane tarek_lane_bool(tarek_lane_mask m) { return (tarek_lane)((tarek_lane_mask)tarek_lane_of(1.0) & m); }

static inline tarek_lane tarek_lane_fabs(tarek_lane x) {
  return (tarek_lane)((tarek_lane_mask)x & ~(tarek_lane_mask)tarek_lane_of(-0.0));
}

/* casadi_sign: x < 0 ? -1 : x > 0 ? 1 : x */
static inline tarek_lane tarek_lane_sign(tarek_lane x) {
  return tarek_lane_select(x < 0.0, tarek_lane_of(-1.0), tarek_lane_select(x > 0.0, tarek_lane_of(1.0), x));
}

/* c ? x : 0 (a NaN c is true, as in C) */
static inline tarek_lane tarek_lane_if_else_zero(tarek_lane c, tarek_lane x) {
  return tarek_lane_select(c != 0.0, x, tarek_lane_of(0.0));
}

/* a C math function of one or two arguments, lane by lane (the compiler vectorizes what it can,
 * sqrt) */
#define TAREK_LANE_MATH1(f)                                          \
  static inline tarek_lane tarek_lane_##f(tarek_lane x) {            \
    tarek_lane y;                                                    \
    for (int l = 0; l < TAREK_LANES; ++l) y[l] = f(x[l]);            \
    return y;                                                        \
  }
#define TAREK_LANE_MATH2(f)                                          \
  static inline tarek_lane tarek_lane_##f(tarek_lane x, tarek_lane z) { \
    tarek_lane y;                                                    \
    for (int l = 0; l < TAREK_LANES; ++l) y[l] = f(x[l], z[l]);      \
    return y;                                                        \
  }
TAREK_LANE_MATH1(sqrt)
TAREK_LANE_MATH1(exp)
TAREK_LANE_MATH1(log)
TAREK_LANE_MATH1(tan)
TAREK_LANE_MATH1(asin)
TAREK_LANE_MATH1(acos)
TAREK_LANE_MATH1(atan)
TAREK_LANE_MATH1(sinh)
TAREK_LANE_MATH1(cosh)
TAREK_LANE_MATH1(tanh)
TAREK_LANE_MATH1(floor)
TAREK_LANE_MATH1(ceil)
TAREK_LANE_MATH2(pow)
TAREK_LANE_MATH2(atan2)
TAREK_LANE_MATH2(fmod)
TAREK_LANE_MATH2(copysign)

TAREK_TRIG_KERNELS(tarek_lane, _lane)

/* tarek_sin (cosine = 0) or tarek_cos (cosine = 1) of every lane: fast_trig.h's reduction and
 * kernels, the quadrant chosen by masks; glibc's on a lane beyond TAREK_TRIG_LIMIT or not finite */
static inline tarek_lane tarek_lane_trig(tarek_lane x, int cosine) {
  tarek_lane r, e;
  tarek_lane_mask n = __builtin_convertvector(tarek_trig_reduce_lane(x, &r, &e), tarek_lane_mask);
  tarek_lane s = tarek_sin_kernel_lane(r, e), c = tarek_cos_kernel_lane(r, e);
  tarek_lane m = cosine ? tarek_lane_select((n & 1) != 0, -s, c) : tarek_lane_select((n & 1) != 0, c, s);
  tarek_lane y = tarek_lane_select((n & 2) != 0, -m, m);
  tarek_lane_mask inside = tarek_lane_fabs(x) <= TAREK_TRIG_LIMIT;
  for (int l = 0; l < TAREK_LANES; ++l)
    if (!inside[l]) y[l] = cosine ? (cos)(x[l]) : (sin)(x[l]); /* (sin): glibc's, not the macro */
  return y;
}

#endif
