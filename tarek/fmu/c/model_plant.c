/* The plant an FMU wraps, for the shared FMI core (fmu_core.h). Co-simulation: the generated RK4
 * `plant` step (advance.c) on its grid, with the config's event segments. Model Exchange: the
 * generated continuous dynamics `plant_ode` (q' = v, v' = ABA) for the importer's solver, the
 * event segments as time events. */
#include <limits.h>

#include "fmu_core.h"

const tarek_work_fn tarek_model_work[] = {tarek_plant_work, plant_ode_work};
const int tarek_model_functions = 2;
const double tarek_model_period = TAREK_PLANT_H;
const char *const tarek_model_step_name = "RK4 steps";

/* how many RK4 steps advancing from the instance's time by h takes: the grid steps [k h_p, (k + 1)
 * h_p) the interval touches, whole or not (tarek_model_advance's steps, counted in double, so that
 * tarek_step can refuse a step of more than INT_MAX before any work) */
double tarek_model_steps(const tarek_instance *m, double h) {
  const double hp = TAREK_PLANT_H, time = m->d.time, eps = tarek_grid_eps(hp, time + h);
  return fmax(ceil((time + h - eps) / hp) - floor((time + eps) / hp), 1.0);
}

/* RK4 from time to time + h holding the input torque: whole steps of the plant's grid k h_p
 * (where the event segments change), and a shorter step to reach a grid point or the end of a
 * step that is not on the grid. */
int tarek_model_advance(tarek_instance *m, double h) {
  const int n = TAREK_N;
  const double hp = TAREK_PLANT_H, end = m->d.time + h, eps = tarek_grid_eps(hp, end);
  const double *tau = m->d.u + TAREK_PLANT_INPUT_TAU;
  if (!finite_all(tau, n)) { say(m, 1, "non-finite input tau at t = %.17g s", m->d.time); return 1; }
  double q[TAREK_N], v[TAREK_N], partial_p[TAREK_PLANT_PARAMETERS_SIZE];
  memcpy(q, m->d.x + TAREK_PLANT_STATE_Q, sizeof q);
  memcpy(v, m->d.x + TAREK_PLANT_STATE_V, sizeof v);
  memcpy(partial_p, TAREK_PLANT_P, sizeof partial_p);
  tarek_plant_run run, partial_run; /* per call: the terms of the segments it steps through */
  tarek_plant_run_start(&run);
  const tarek_plant_segments segs = {.n_segments = TAREK_NSEG, .segment_start = TAREK_SEG_START,
                                     .segment_pi = TAREK_SEG_PI, .segment_disturbance = TAREK_SEG_DIST,
                                     .plant_p = TAREK_PLANT_P};
  tarek_plant_segments partial = segs;
  partial.plant_p = partial_p;
  double time = m->d.time;
  while (time < end - eps) {
    const double before = time;
    long long k = (long long)floor((time + eps) / hp); /* the grid step the time is in */
    double on_grid = (double)k * hp, next = (double)(k + 1) * hp;
    int failed;
    if (fabs(time - on_grid) <= eps && next <= end + eps) { /* whole steps up to the end */
      /* at least one: next <= end + eps, though (end + eps) / hp may round below k + 1 (a master
       * that adds h to its time drifts off the grid: fmuCheck -h 1e-4 at t = 1.0568999999999) */
      long long last = (long long)floor((end + eps) / hp), steps = last > k ? last - k : 1;
      if (steps > INT_MAX) { /* hours of RK4 steps in one call (tarek_step refuses them first): not wrapped around */
        say(m, 1, "doStep: a step of %.17g s is %lld RK4 steps of %.17g s, more than one call takes (%d)", h, steps,
            hp, INT_MAX);
        return 1;
      }
      failed = tarek_advance_steps(&m->ws, &segs, q, v, tau, k, (int)steps, &run);
      time = (double)(k + steps) * hp;
    } else { /* to the next grid point or the end, whichever comes first */
      double stop = next < end ? next : end;
      partial_p[TAREK_PLANT_PARAMETERS_H] = stop - time;
      tarek_plant_run_start(&partial_run); /* another h: the step's terms are evaluated for it */
      partial_run.segment = run.segment;
      failed = tarek_advance_steps(&m->ws, &partial, q, v, tau, k, 1, &partial_run);
      run.segment = partial_run.segment;
      time = stop;
    }
    if (failed) {
      say(m, 1, "the generated plant step failed at t = %.17g s", time);
      return 1;
    }
    if (!(time > before)) { /* never loop without progress */
      say(m, 1, "doStep: no progress from t = %.17g s towards %.17g s", before, end);
      return 1;
    }
  }
  if (!finite_all(q, n) || !finite_all(v, n)) {
    say(m, 1, "the plant state became non-finite during the step from t = %.17g s", m->d.time);
    return 1;
  }
  memcpy(m->d.x + TAREK_PLANT_STATE_Q, q, sizeof q);
  memcpy(m->d.x + TAREK_PLANT_STATE_V, v, sizeof v);
  return 0;
}

/* ---------------------------------------------------------------- Model Exchange */
/* the segment in force at time t: the last one that starts at or before it (on the grid's tolerance) */
static int segment_at(double t) {
  int segment = 0;
  while (segment + 1 < TAREK_NSEG && (double)TAREK_SEG_START[segment + 1] * TAREK_PLANT_H <= t + TAREK_GRID_TOL * TAREK_PLANT_H)
    ++segment;
  return segment;
}

void tarek_model_event(tarek_instance *m) { m->d.segment = segment_at(m->d.time); }

int tarek_model_next_event(const tarek_instance *m, double *time) {
  if (m->d.segment + 1 >= TAREK_NSEG) return 0;
  *time = (double)TAREK_SEG_START[m->d.segment + 1] * TAREK_PLANT_H;
  return 1;
}

/* q' = v, v' = ABA(q, v, tau (saturated when the actuators are) + disturbance - friction) with the
 * segment's inertial parameters */
int tarek_model_derivatives(tarek_instance *m, double *dx) {
  tarek_workspace *ws = &m->ws;
  ws->arg[TAREK_PLANT_ODE_IN_Q] = m->d.x + TAREK_PLANT_STATE_Q;
  ws->arg[TAREK_PLANT_ODE_IN_V] = m->d.x + TAREK_PLANT_STATE_V;
  ws->arg[TAREK_PLANT_ODE_IN_TAU] = m->d.u + TAREK_PLANT_INPUT_TAU;
  ws->arg[TAREK_PLANT_ODE_IN_PI] = TAREK_SEG_PI + (size_t)m->d.segment * TAREK_NPI;
  ws->arg[TAREK_PLANT_ODE_IN_FP] = TAREK_PLANT_P;
  ws->arg[TAREK_PLANT_ODE_IN_DISTURBANCE] = TAREK_SEG_DIST + (size_t)m->d.segment * TAREK_N;
  ws->res[TAREK_PLANT_ODE_OUT_Q_DOT] = dx + TAREK_PLANT_STATE_Q;
  ws->res[TAREK_PLANT_ODE_OUT_V_DOT] = dx + TAREK_PLANT_STATE_V;
  if (plant_ode(ws->arg, ws->res, ws->iw, ws->w, 0) || !finite_all(dx, TAREK_NX)) {
    say(m, 1, "the plant's derivatives are not finite at t = %.17g s", m->d.time);
    return 1;
  }
  return 0;
}
