/* One pipeline step: the generated `control` function (Pipeline.step, and each step of driver.c).
 * control(t, q_meas, v_meas, x, p, reference) -> (tau, x_next, record), its inputs and outputs at
 * the positions layout.h names (TAREK_CONTROL_IN_*, TAREK_CONTROL_OUT_*). */
#include "loop.h"

int tarek_control_step(tarek_workspace *ws, double t, const double *q_meas, const double *v_meas,
                       const double *x, const double *p, const double *reference,
                       double *tau, double *x_next, double *record) {
  ws->arg[TAREK_CONTROL_IN_T] = &t;
  ws->arg[TAREK_CONTROL_IN_Q_MEAS] = q_meas;
  ws->arg[TAREK_CONTROL_IN_V_MEAS] = v_meas;
  ws->arg[TAREK_CONTROL_IN_X] = x;
  ws->arg[TAREK_CONTROL_IN_P] = p;
  ws->arg[TAREK_CONTROL_IN_REFERENCE] = reference;
  ws->res[TAREK_CONTROL_OUT_TAU] = tau;
  ws->res[TAREK_CONTROL_OUT_X_NEXT] = x_next;
  ws->res[TAREK_CONTROL_OUT_RECORD] = record;
  return control(ws->arg, ws->res, ws->iw, ws->w, 0);
}

TAREK_EXPORT void *tarek_control_new(void) {
  tarek_workspace *ws = calloc(1, sizeof(tarek_workspace));
  tarek_work_fn fns[1] = {control_work};
  if (ws && tarek_allocate(ws, fns, 1)) { free(ws); return 0; }
  return ws;
}

TAREK_EXPORT void tarek_control_free(void *ws) {
  if (ws) { tarek_release((tarek_workspace *)ws); free(ws); }
}

TAREK_EXPORT int tarek_control(void *ws, double t, const double *q_meas, const double *v_meas, const double *x,
                               const double *p, const double *reference, double *tau, double *x_next, double *record) {
  return tarek_control_step((tarek_workspace *)ws, t, q_meas, v_meas, x, p, reference, tau, x_next, record);
}
