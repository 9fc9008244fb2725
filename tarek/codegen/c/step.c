/* One pipeline step: the generated `control` function (Pipeline.step, and each step of driver.c).
 * control(t, q_meas, v_meas, x, p, reference) -> (tau, x_next, record); reference =
 * (use, q_ref, v_ref, a_ref): use != 0 takes the given reference instead of the trajectory. */
#include "workspace.h"

int tarek_control_step(tarek_workspace *ws, double t, const double *q_meas, const double *v_meas,
                       const double *x, const double *p, const double *reference,
                       double *tau, double *x_next, double *record) {
  ws->arg[0] = &t; ws->arg[1] = q_meas; ws->arg[2] = v_meas; ws->arg[3] = x; ws->arg[4] = p;
  ws->arg[5] = reference;
  ws->res[0] = tau; ws->res[1] = x_next; ws->res[2] = record;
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
