/* The plant: `steps` RK4 steps of the generated `plant` function holding tau, each with the
 * inertial parameters and disturbance of the event segment in force at that plant step. */
#include <string.h>

#include "workspace.h"

/* segment: in/out index of the segment in force (search starts there). buf: 3n doubles. */
int tarek_advance_steps(tarek_workspace *ws, int n, int npi, double *q, double *v, const double *tau,
                        long long first_step, int steps, int n_segments, const long long *segment_start,
                        const double *segment_pi, const double *segment_disturbance, const double *plant_p,
                        int *segment, double *buf) {
  double *applied = buf, *q1 = buf + n, *v1 = buf + 2 * n;
  long long plant_step = first_step;
  for (int j = 0; j < steps; ++j, ++plant_step) {
    while (*segment + 1 < n_segments && segment_start[*segment + 1] <= plant_step) ++*segment;
    while (*segment > 0 && segment_start[*segment] > plant_step) --*segment;
    const double *d = segment_disturbance + (size_t)*segment * n;
    for (int i = 0; i < n; ++i) applied[i] = tau[i] + d[i];
    ws->arg[0] = q; ws->arg[1] = v; ws->arg[2] = applied;
    ws->arg[3] = segment_pi + (size_t)*segment * npi; ws->arg[4] = plant_p;
    ws->res[0] = q1; ws->res[1] = v1;
    if (plant(ws->arg, ws->res, ws->iw, ws->w, 0)) return 1;
    memcpy(q, q1, sizeof(double) * n);
    memcpy(v, v1, sizeof(double) * n);
  }
  return 0;
}

/* Plant.advance: q, v in place. Returns 0 on success. */
TAREK_EXPORT int tarek_advance(int n, int npi, double *q, double *v, const double *tau, long long first_step, int steps,
                               int n_segments, const long long *segment_start, const double *segment_pi,
                               const double *segment_disturbance, const double *plant_p) {
  tarek_workspace ws = {0, 0, 0, 0};
  tarek_work_fn fns[1] = {plant_work};
  if (tarek_allocate(&ws, fns, 1)) return 1;
  double *buf = malloc(sizeof(double) * 3 * n);
  int segment = 0, failed = buf == 0;
  if (!failed)
    failed = tarek_advance_steps(&ws, n, npi, q, v, tau, first_step, steps, n_segments, segment_start, segment_pi,
                                 segment_disturbance, plant_p, &segment, buf);
  free(buf);
  tarek_release(&ws);
  return failed;
}
