/* The plant: `steps` RK4 steps of the generated `plant` function holding tau, each with the
 * inertial parameters and disturbance of the event segment in force at that plant step (the
 * generated step adds the disturbance to the actuators' torque, after their saturation). The
 * step's parameter terms (`plant_terms`) are evaluated when the segment changes, not every step. */
#include <string.h>

#include "loop.h"

int tarek_plant_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  casadi_int arg, res, iw, w;
  if (plant_terms_work(sz_arg, sz_res, sz_iw, sz_w) || plant_work(&arg, &res, &iw, &w)) return 1;
  if (arg > *sz_arg) *sz_arg = arg;
  if (res > *sz_res) *sz_res = res;
  if (iw > *sz_iw) *sz_iw = iw;
  if (w > *sz_w) *sz_w = w;
  return 0;
}

int tarek_plant_segment(tarek_workspace *ws, const tarek_plant_segments *segs, long long plant_step,
                        tarek_plant_run *run) {
  while (run->segment + 1 < segs->n_segments && segs->segment_start[run->segment + 1] <= plant_step) ++run->segment;
  while (run->segment > 0 && segs->segment_start[run->segment] > plant_step) --run->segment;
  if (run->terms_segment == run->segment) return 0;
  ws->arg[TAREK_PLANT_TERMS_IN_PI] = segs->segment_pi + (size_t)run->segment * TAREK_NPI;
  ws->arg[TAREK_PLANT_TERMS_IN_FP] = segs->plant_p;
  ws->arg[TAREK_PLANT_TERMS_IN_DISTURBANCE] = segs->segment_disturbance + (size_t)run->segment * TAREK_N;
  ws->res[TAREK_PLANT_TERMS_OUT_TERMS] = run->terms;
  if (plant_terms(ws->arg, ws->res, ws->iw, ws->w, 0)) return -1;
  run->terms_segment = run->segment;
  return 1;
}

int tarek_advance_steps(tarek_workspace *ws, const tarek_plant_segments *segs, double *q, double *v,
                        const double *tau, long long first_step, int steps, tarek_plant_run *run) {
  long long plant_step = first_step;
  for (int j = 0; j < steps; ++j, ++plant_step) {
    if (tarek_plant_segment(ws, segs, plant_step, run) < 0) return 1;
    const double *pi = segs->segment_pi + (size_t)run->segment * TAREK_NPI;
    const double *disturbance = segs->segment_disturbance + (size_t)run->segment * TAREK_N;
    ws->arg[TAREK_PLANT_IN_Q] = q;
    ws->arg[TAREK_PLANT_IN_V] = v;
    ws->arg[TAREK_PLANT_IN_TAU] = tau;
    ws->arg[TAREK_PLANT_IN_PI] = pi;
    ws->arg[TAREK_PLANT_IN_FP] = segs->plant_p;
    ws->arg[TAREK_PLANT_IN_DISTURBANCE] = disturbance;
    ws->arg[TAREK_PLANT_IN_TERMS] = run->terms;
    ws->res[TAREK_PLANT_OUT_Q_NEXT] = run->q1;
    ws->res[TAREK_PLANT_OUT_V_NEXT] = run->v1;
    if (plant(ws->arg, ws->res, ws->iw, ws->w, 0)) return 1;
    memcpy(q, run->q1, sizeof(double) * TAREK_N);
    memcpy(v, run->v1, sizeof(double) * TAREK_N);
  }
  return 0;
}

/* Plant.advance: q, v in place. Returns 0 on success. */
TAREK_EXPORT int tarek_advance(double *q, double *v, const double *tau, long long first_step, int steps,
                               const tarek_plant_segments *segs) {
  tarek_workspace ws = {0, 0, 0, 0};
  tarek_work_fn fns[1] = {tarek_plant_work};
  if (tarek_allocate(&ws, fns, 1)) return 1;
  tarek_plant_run run;
  tarek_plant_run_start(&run);
  int failed = tarek_advance_steps(&ws, segs, q, v, tau, first_step, steps, &run);
  tarek_release(&ws);
  return failed;
}
