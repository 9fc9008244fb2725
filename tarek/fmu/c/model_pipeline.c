/* The pipeline an FMU wraps: the generated `control` step (step.c) sampled on the control
 * period's grid, for the shared FMI core (fmu_core.h). */
#include "fmu_core.h"

const tarek_work_fn tarek_model_work[] = {control_work};
const int tarek_model_functions = 1;
const double tarek_model_period = TAREK_DT;
const char *const tarek_model_step_name = "control samples";

/* A sampled controller has no continuous states: it is co-simulation only (fmi2/3 Instantiate
 * refuse Model Exchange, so these are never reached). */
int tarek_model_derivatives(tarek_instance *m, double *dx) {
  (void)dx;
  say(m, 1, "the pipeline has no continuous states");
  return 1;
}
void tarek_model_event(tarek_instance *m) { (void)m; }
int tarek_model_next_event(const tarek_instance *m, double *time) { (void)m; (void)time; return 0; }

/* how many control samples [time, time + h) holds (tarek_model_advance's k) */
double tarek_model_steps(const tarek_instance *m, double h) {
  const double T = TAREK_DT, time = m->d.time, eps = tarek_grid_eps(T, time + h);
  return ceil((time + h - eps) / T) - ceil((time - eps) / T);
}

/* The control samples of [time, time + h): every grid point k T in it (T the control period),
 * each with the inputs held as set; the outputs are those of the last sample, to hold until the
 * next one. Any h > 0 of at most INT_MAX samples is accepted (tarek_step refuses a longer one;
 * a step shorter than a period may hold no sample). */
int tarek_model_advance(tarek_instance *m, double h) {
  const int n = TAREK_N;
  const double T = TAREK_DT, time = m->d.time, end = time + h, eps = tarek_grid_eps(T, end);
  double *q_meas = m->d.u + TAREK_INPUT_Q_MEAS, *v_meas = m->d.u + TAREK_INPUT_V_MEAS;
  double *given = m->work, *tau = m->work + TAREK_REFERENCE_SIZE;  /* TAREK_MODEL_WORK_SIZE */
  if (!finite_all(q_meas, n) || (TAREK_USES_V_MEAS && !finite_all(v_meas, n))) {
    say(m, 1, "non-finite measurement input at t = %.17g s", time);
    return 1;
  }
  given[TAREK_REFERENCE_USE] = m->d.use_reference;
  memcpy(given + TAREK_REFERENCE_Q_REF, m->d.u + TAREK_INPUT_Q_REF, sizeof(double) * TAREK_REFERENCE_Q_REF_SIZE);
  memcpy(given + TAREK_REFERENCE_V_REF, m->d.u + TAREK_INPUT_V_REF, sizeof(double) * TAREK_REFERENCE_V_REF_SIZE);
  memcpy(given + TAREK_REFERENCE_A_REF, m->d.u + TAREK_INPUT_A_REF, sizeof(double) * TAREK_REFERENCE_A_REF_SIZE);
  if (m->d.use_reference &&
      !(finite_all(given + TAREK_REFERENCE_Q_REF, n) && finite_all(given + TAREK_REFERENCE_V_REF, n) &&
        finite_all(given + TAREK_REFERENCE_A_REF, n))) {
    say(m, 1, "non-finite reference input at t = %.17g s", time);
    return 1;
  }
  double x_next[TAREK_NX + 1], record[TAREK_NY + 1];
  for (long long k = (long long)ceil((time - eps) / T); (double)k * T < end - eps; ++k) {
    const double t_k = (double)k * T;
    if (tarek_control_step(&m->ws, t_k, q_meas, v_meas, m->d.x, m->d.p, given, tau, x_next, record)) {
      say(m, 1, "the generated pipeline step failed at t = %.17g s", t_k);
      return 1;
    }
    if (!finite_all(tau, n)) {
      say(m, 1, "the pipeline produced a non-finite torque at t = %.17g s", t_k);
      return 1;
    }
    for (int i = 0; i < n; ++i) /* an absurd torque (a tunable off by orders of magnitude) is no output */
      if (fabs(tau[i]) > TAREK_TAU_BOUND[i]) {
        say(m, 1, "the pipeline produced tau[%d] = %.17g N m at t = %.17g s, beyond its bound %g N m (%g times the "
                  "joint's effort limit): check the tunables", i + 1, tau[i], t_k, TAREK_TAU_BOUND[i],
            TAREK_TORQUE_BOUND_FACTOR);
        return 1;
      }
    memcpy(m->d.x, x_next, sizeof(double) * TAREK_NX);
    memcpy(m->d.y, record, sizeof(double) * TAREK_NY);
  }
  return 0;
}
