/* The functions of the closed loop's C, declared once: step.c, advance.c and driver.c define
 * them; driver.c and the FMU wrapper call them. Sizes and offsets come from the generated
 * layout.h (tarek/codegen/emit.py), never from numbers written here. */
#ifndef TAREK_LOOP_H
#define TAREK_LOOP_H

#include <math.h>

#include "workspace.h"
#include "layout.h"

#ifndef TAREK_PLANT_TERMS_SIZE /* a plant without a generated step (MuJoCo's) has no parameter terms */
#define TAREK_PLANT_TERMS_SIZE 0
#endif

/* What tarek_advance_steps keeps from one call to the next of a run: the event segment in force
 * and the parameter terms of the generated step (plant_terms: Plant.step_functions) for the
 * segment they were evaluated for, with the RK4 step's scratch q and v. A run starts with
 * tarek_plant_run_start; a caller that changes segs->plant_p starts again. */
typedef struct {
  int segment;        /* the segment in force (the search starts there) */
  int terms_segment;  /* the segment `terms` holds the terms of; -1: none yet */
  double q1[TAREK_N], v1[TAREK_N];
  double terms[TAREK_PLANT_TERMS_SIZE + 1];
} tarek_plant_run;

static inline void tarek_plant_run_start(tarek_plant_run *run) {
  run->segment = 0;
  run->terms_segment = -1;
}

/* driver.c's divergence check of a recorded row (q, v, tau at q_ref, limit in rad): TAREK_STATUS_OK,
 * or the first non-finite q, v or tau (in that order) or, when |q - q_ref| exceeds the limit, the
 * joint with the largest excess, as the status it returns and *joint */
static inline int tarek_divergence(const double *q, const double *v, const double *tau, const double *q_ref,
                                   double limit, long long *joint) {
  double dd = 0.0;
  for (int i = 0; i < TAREK_N; ++i) { double d = q[i] - q_ref[i]; dd += d * d; }
  if (dd <= limit * limit) return TAREK_STATUS_OK;
  const double *vecs[3] = {q, v, tau};
  const int codes[3] = {TAREK_STATUS_Q_NOT_FINITE, TAREK_STATUS_V_NOT_FINITE, TAREK_STATUS_TAU_NOT_FINITE};
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < TAREK_N; ++i)
      if (!isfinite(vecs[c][i])) { *joint = i; return codes[c]; }
  int worst = -1;
  double largest = -1.0;
  for (int i = 0; i < TAREK_N; ++i) {
    double e = fabs(q[i] - q_ref[i]);
    if (e > limit && e > largest) { largest = e; worst = i; }
  }
  if (worst < 0) return TAREK_STATUS_OK;
  *joint = worst;
  return TAREK_STATUS_ERROR_LIMIT;
}

/* One pipeline step: control(t, q_meas, v_meas, x, p, reference) -> (tau, x_next, record), with
 * reference, x and record laid out as TAREK_REFERENCE_*, TAREK_STATE_* and TAREK_RECORD_*. */
int tarek_control_step(tarek_workspace *ws, double t, const double *q_meas, const double *v_meas,
                       const double *x, const double *p, const double *reference,
                       double *tau, double *x_next, double *record);

/* The work sizes of the generated functions tarek_advance_steps calls (advance.c: plant_terms and
 * plant; mujoco.c: none), for tarek_allocate. */
int tarek_plant_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);

/* The event segment in force at plant step `plant_step` into run->segment, and its parameter
 * terms into run->terms when the segment changed (advance.c). Returns 0 (the same segment), 1
 * (new terms) or -1 (plant_terms failed). */
int tarek_plant_segment(tarek_workspace *ws, const tarek_plant_segments *segs, long long plant_step,
                        tarek_plant_run *run);

/* `steps` RK4 plant steps from plant step `first_step` holding tau: q, v in place; `run` is the
 * run's state (above). Returns 0 on success. */
int tarek_advance_steps(tarek_workspace *ws, const tarek_plant_segments *segs, double *q, double *v,
                        const double *tau, long long first_step, int steps, tarek_plant_run *run);

#ifdef TAREK_MUJOCO_BODY_VALUES /* a MuJoCo plant: tarek_advance_steps on a given plant (mujoco.c) */
int tarek_mujoco_advance(tarek_mujoco *p, const tarek_plant_segments *segs, double *q, double *v,
                         const double *tau, long long first_step, int steps, tarek_plant_run *run);
#endif

#endif
