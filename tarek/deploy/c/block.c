/* A tarek pipeline as a real-time block: caller-owned memory (the block struct holds the state,
 * the tunables and CasADi's work arrays), four calls, no allocation, lock, log or I/O.
 * Written once for every config: the names, sizes and field tables come from block_config.h,
 * generated with <name>.h by tarek export-controller from the pipeline's layouts. */
#include <math.h>
#include <string.h>

#include "block_config.h"

static int finite_all(const double *x, int n) {
  for (int i = 0; i < n; ++i)
    if (!isfinite(x[i])) return 0;
  return 1;
}

/* the fields of a struct of doubles: where each lies in the struct and in its flat vector */
#define FIELD(s, f) ((const double *)((const char *)(s) + (f).offset))

static void set_outputs(const tarek_block *b, tarek_outputs *y) {
  for (int f = 0; f < TAREK_NUM_OUTPUT_FIELDS; ++f)
    memcpy((char *)y + TAREK_OUTPUT_FIELDS[f].offset, b->record + TAREK_OUTPUT_FIELDS[f].index,
           sizeof(double) * (size_t)TAREK_OUTPUT_FIELDS[f].size);
  memcpy(y->tau, b->tau_last, sizeof y->tau); /* the torque to apply: the last good one */
}

int TAREK_API(startup)(tarek_block *b) {
  if (!b) return TAREK_BAD_ARGUMENT;
  memset(b, 0, sizeof *b); /* the time, the held and last good torque at zero */
  for (int i = 0; i < TAREK_NP; ++i) b->p[i] = TAREK_P0[i];
  for (int i = 0; i < TAREK_NX; ++i) b->x[i] = TAREK_X0[i];
  for (int i = 0; i < TAREK_NY; ++i) b->record[i] = TAREK_Y0[i];
  return TAREK_OK;
}

/* every value of p in its range first (all or nothing, as the FMU's parameters), then all set */
int TAREK_API(recalibrate)(tarek_block *b, const tarek_tunables *p) {
  if (!b || !p) return TAREK_BAD_ARGUMENT;
  for (int f = 0; f < TAREK_NUM_TUNABLE_FIELDS; ++f) {
    const tarek_field_range *r = &TAREK_TUNABLE_FIELDS[f];
    const double *v = FIELD(p, *r);
    for (int i = 0; i < r->size; ++i)
      if (!isfinite(v[i]) || v[i] < r->minimum || (r->positive && !(v[i] > r->minimum)))
        return TAREK_TUNABLE_OUT_OF_RANGE;
  }
  for (int f = 0; f < TAREK_NUM_TUNABLE_FIELDS; ++f) {
    const tarek_field_range *r = &TAREK_TUNABLE_FIELDS[f];
    memcpy(b->p + r->index, FIELD(p, *r), sizeof(double) * (size_t)r->size);
  }
  return TAREK_OK;
}

int TAREK_API(reinit)(tarek_block *b, const tarek_inputs *u) {
  if (!b || !u) return TAREK_BAD_ARGUMENT;
  if (!finite_all(u->q_meas, TAREK_N) || (TAREK_USES_V_MEAS && !finite_all(u->v_meas, TAREK_N)))
    return TAREK_INPUT_NOT_FINITE;
  /* the controller's state (a PID's error integral) back to its start: zero */
  for (int i = TAREK_STATE_CONTROLLER; i < TAREK_STATE_CONTROLLER + TAREK_STATE_CONTROLLER_SIZE; ++i)
    b->x[i] = TAREK_X0[i];
#if TAREK_HAS_ESTIMATOR
  /* a filter that has not started yet starts at the next measurement, as in tarek run; a running
   * one restarts at this one: mean [q_meas, v_meas (0 if not finite), theta_hat kept (theta_0 if
   * not finite)], covariance diag(P0), NIS 0. The time, the held torque and the outputs are kept. */
  if (b->x[TAREK_EKF_STARTED] != 0.0) {
    double *mean = b->x + TAREK_EKF_MEAN, *covariance = b->x + TAREK_EKF_COVARIANCE;
    const int v_given = finite_all(u->v_meas, TAREK_N);
    for (int i = 0; i < TAREK_N; ++i) {
      mean[i] = u->q_meas[i];
      mean[TAREK_N + i] = v_given ? u->v_meas[i] : 0.0;
    }
    if (!finite_all(mean + 2 * TAREK_N, TAREK_EKF_SIZE - 2 * TAREK_N))
      memcpy(mean + 2 * TAREK_N, b->p + TAREK_PARAMETERS_THETA_0, sizeof(double) * TAREK_PARAMETERS_THETA_0_SIZE);
    for (int i = 0; i < TAREK_EKF_SIZE * TAREK_EKF_SIZE; ++i) covariance[i] = 0.0;
    for (int i = 0; i < TAREK_EKF_SIZE; ++i) covariance[i * (TAREK_EKF_SIZE + 1)] = b->p[TAREK_PARAMETERS_P0 + i];
    b->x[TAREK_EKF_NIS] = 0.0;
  }
#endif
  return TAREK_OK;
}

int TAREK_API(do_step)(tarek_block *b, const tarek_inputs *u, tarek_outputs *y) {
  if (!b || !u || !y) return TAREK_BAD_ARGUMENT;
  const double t = (double)b->k * TAREK_DT;
  b->k += 1; /* the sample is taken (its time passes) whatever happens to it */
  double *given = b->reference;
  given[TAREK_REFERENCE_USE] = u->use_reference ? 1.0 : 0.0;
  memcpy(given + TAREK_REFERENCE_Q_REF, u->q_ref, sizeof u->q_ref);
  memcpy(given + TAREK_REFERENCE_V_REF, u->v_ref, sizeof u->v_ref);
  memcpy(given + TAREK_REFERENCE_A_REF, u->a_ref, sizeof u->a_ref);
  if (!finite_all(u->q_meas, TAREK_N) || (TAREK_USES_V_MEAS && !finite_all(u->v_meas, TAREK_N)) ||
      (u->use_reference && !finite_all(given + TAREK_REFERENCE_Q_REF, 3 * TAREK_N))) {
    set_outputs(b, y); /* state unchanged; the last good torque held for this sample */
    return TAREK_INPUT_NOT_FINITE;
  }
  b->arg[TAREK_CONTROL_IN_T] = &t;
  b->arg[TAREK_CONTROL_IN_Q_MEAS] = u->q_meas;
  b->arg[TAREK_CONTROL_IN_V_MEAS] = u->v_meas;
  b->arg[TAREK_CONTROL_IN_X] = b->x;
  b->arg[TAREK_CONTROL_IN_P] = b->p;
  b->arg[TAREK_CONTROL_IN_REFERENCE] = given;
  b->res[TAREK_CONTROL_OUT_TAU] = b->tau;
  b->res[TAREK_CONTROL_OUT_X_NEXT] = b->x_next;
  b->res[TAREK_CONTROL_OUT_RECORD] = b->record_next;
  if (TAREK_CONTROL_FUNCTION(b->arg, b->res, b->iw, b->w, 0) || !finite_all(b->tau, TAREK_N)) {
    set_outputs(b, y);
    return TAREK_STEP_FAILED;
  }
  int status = TAREK_OK;
  for (int i = 0; i < TAREK_N; ++i) {
    if (fabs(b->tau[i]) > TAREK_TAU_BOUND[i]) {
      set_outputs(b, y); /* an absurd torque (a tunable off by orders of magnitude) is no output */
      return TAREK_STEP_FAILED;
    }
    if (fabs(b->tau[i]) >= TAREK_SATURATION(b, i)) status |= TAREK_TORQUE_SATURATED;
  }
  memcpy(b->x, b->x_next, sizeof(double) * TAREK_NX);
  memcpy(b->record, b->record_next, sizeof(double) * TAREK_NY);
  memcpy(b->tau_last, b->tau, sizeof b->tau_last);
#if TAREK_HAS_ESTIMATOR
  if (!finite_all(b->record + TAREK_RECORD_Q_HAT, TAREK_RECORD_Q_HAT_SIZE) ||
      !finite_all(b->record + TAREK_RECORD_V_HAT, TAREK_RECORD_V_HAT_SIZE) ||
      !finite_all(b->record + TAREK_RECORD_THETA_HAT, TAREK_RECORD_THETA_HAT_SIZE) ||
      !(b->record[TAREK_RECORD_NIS] <= TAREK_NIS_BOUND))
    status |= TAREK_ESTIMATOR_SUSPECT;
#endif
#if TAREK_HAS_SURFACE
  for (int i = 0; i < TAREK_N; ++i)
    if (!(fabs(b->record[TAREK_RECORD_S + i]) <= b->p[TAREK_PARAMETERS_PHI + i])) status |= TAREK_OUTSIDE_LAYER;
#endif
  set_outputs(b, y);
  return status;
}
