/* The plant: `steps` RK4 steps of the generated `plant` function holding tau, each with the
 * inertial parameters and disturbance of the event segment in force at that plant step (the
 * generated step adds the disturbance to the actuators' torque, after their saturation). */
#include <string.h>

#include "loop.h"

int tarek_advance_steps(tarek_workspace *ws, const tarek_plant_segments *segs, double *q, double *v,
                        const double *tau, long long first_step, int steps, int *segment, double *buf) {
  double *q1 = buf, *v1 = buf + TAREK_N;
  long long plant_step = first_step;
  for (int j = 0; j < steps; ++j, ++plant_step) {
    while (*segment + 1 < segs->n_segments && segs->segment_start[*segment + 1] <= plant_step) ++*segment;
    while (*segment > 0 && segs->segment_start[*segment] > plant_step) --*segment;
    ws->arg[TAREK_PLANT_IN_Q] = q;
    ws->arg[TAREK_PLANT_IN_V] = v;
    ws->arg[TAREK_PLANT_IN_TAU] = tau;
    ws->arg[TAREK_PLANT_IN_PI] = segs->segment_pi + (size_t)*segment * TAREK_NPI;
    ws->arg[TAREK_PLANT_IN_FP] = segs->plant_p;
    ws->arg[TAREK_PLANT_IN_DISTURBANCE] = segs->segment_disturbance + (size_t)*segment * TAREK_N;
    ws->res[TAREK_PLANT_OUT_Q_NEXT] = q1;
    ws->res[TAREK_PLANT_OUT_V_NEXT] = v1;
    if (plant(ws->arg, ws->res, ws->iw, ws->w, 0)) return 1;
    memcpy(q, q1, sizeof(double) * TAREK_N);
    memcpy(v, v1, sizeof(double) * TAREK_N);
  }
  return 0;
}

/* Plant.advance: q, v in place. Returns 0 on success. */
TAREK_EXPORT int tarek_advance(double *q, double *v, const double *tau, long long first_step, int steps,
                               const tarek_plant_segments *segs) {
  tarek_workspace ws = {0, 0, 0, 0};
  tarek_work_fn fns[1] = {plant_work};
  if (tarek_allocate(&ws, fns, 1)) return 1;
  double buf[TAREK_ADVANCE_SCRATCH_SIZE];
  int segment = 0;
  int failed = tarek_advance_steps(&ws, segs, q, v, tau, first_step, steps, &segment, buf);
  tarek_release(&ws);
  return failed;
}
