/* tarek's closed-loop driver: one call runs a whole simulation in C.
 *
 * Step order at each control instant t_k = k T (as tarek.simulate documents it):
 *   1. measure: q_meas = q + noise_q[k], v_meas = v + noise_v[k];
 *   2. control(t_k, q_meas, v_meas, x_c, p) -> tau (saturated), x_c', record (q_ref, v_ref, tau, signals);
 *   3. record row k; check divergence (non-finite q, v, tau or |q - q_ref| above the limit);
 *   4. hold tau for `substeps` RK4 plant steps, each with the segment's inertial parameters and
 *      disturbance in force at that plant step (payload and disturbance events).
 * The generated functions `control` and `plant` come from CasADi's code generator.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "loop.h"

typedef int (*work_fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

/* Work sizes of the generated functions: argument and result pointer arrays (an MX function
 * uses entries past its own inputs for the calls it makes), integer and real work vectors. */
typedef struct { casadi_int arg, res, iw, w; } sizes;

static int work(work_fn f, sizes *s) {
  casadi_int a, r, i, d;
  if (f(&a, &r, &i, &d)) return 1;
  if (a > s->arg) s->arg = a;
  if (r > s->res) s->res = r;
  if (i > s->iw) s->iw = i;
  if (d > s->w) s->w = d;
  return 0;
}

typedef struct { const double **arg; double **res; casadi_int *iw; double *w; } workspace;

static void release(workspace *ws) { free(ws->arg); free(ws->res); free(ws->iw); free(ws->w); }

static int allocate(workspace *ws, int with_plant) {
  sizes s = {5, 5, 0, 0};
  if (work(control_work, &s) || (with_plant && work(plant_work, &s))) return 1;
  ws->arg = malloc(sizeof(double *) * s.arg);
  ws->res = malloc(sizeof(double *) * s.res);
  ws->iw = malloc(sizeof(casadi_int) * (s.iw + 1));
  ws->w = malloc(sizeof(double) * (s.w + 1));
  if (!ws->arg || !ws->res || !ws->iw || !ws->w) { release(ws); return 1; }
  return 0;
}

/* Runs control steps k0 .. k0 + steps - 1 from the state (q, v, x), which it leaves at the end.
 * Row j of rec_state (q, v, q_meas, v_meas) and rec_control (the control record) is step k0 + j;
 * noise row j is that step's (noise_q, noise_v).
 * Returns 0 when the steps ran or stopped on divergence (info says which), 1 on failure.
 * info[0] = rows written, info[1] = status (0 ok, 1/2/3: q/v/tau not finite, 4: error limit),
 * info[2] = joint index (0-based) of a divergence. */
__attribute__((visibility("default"))) int tarek_run(int n, int nx, int n_record, int npi, long long k0, int steps, int substeps, double T,
              const double *p, const double *plant_p, double *q_io, double *v_io, double *x_io,
              const double *noise, int n_segments, const long long *segment_start, const double *segment_pi,
              const double *segment_disturbance, double max_error,
              double *rec_state, double *rec_control, long long *info) {
  workspace ws = {0, 0, 0, 0};
  if (allocate(&ws, 1)) return 1;
  const double **arg = ws.arg;
  double **res = ws.res;
  double *buf = malloc(sizeof(double) * (8 * n + 2 * nx + n_record + 1));
  if (!buf) { release(&ws); return 1; }
  double *q = buf, *v = q + n, *qm = v + n, *vm = qm + n, *tau = vm + n, *applied = tau + n;
  double *q1 = applied + n, *v1 = q1 + n, *x = v1 + n, *x1 = x + nx, *record = x1 + nx;
  memcpy(q, q_io, sizeof(double) * n);
  memcpy(v, v_io, sizeof(double) * n);
  if (nx) memcpy(x, x_io, sizeof(double) * nx);
  info[0] = 0; info[1] = 0; info[2] = 0;
  int segment = 0;
  long long plant_step = k0 * substeps;
  for (int k = 0; k < steps; ++k) {
    double t = (double)(k0 + k) * T;
    const double *nq = noise + (size_t)k * 2 * n, *nv = nq + n;
    for (int i = 0; i < n; ++i) { qm[i] = q[i] + nq[i]; vm[i] = v[i] + nv[i]; }
    arg[0] = &t; arg[1] = qm; arg[2] = vm; arg[3] = x; arg[4] = p;
    res[0] = tau; res[1] = x1; res[2] = record;
    if (control(arg, res, ws.iw, ws.w, 0)) { info[0] = k; release(&ws); free(buf); return 1; }
    double *row = rec_state + (size_t)k * 4 * n;
    memcpy(row, q, sizeof(double) * n);
    memcpy(row + n, v, sizeof(double) * n);
    memcpy(row + 2 * n, qm, sizeof(double) * n);
    memcpy(row + 3 * n, vm, sizeof(double) * n);
    memcpy(rec_control + (size_t)k * n_record, record, sizeof(double) * n_record);
    info[0] = k + 1;
    /* divergence: record starts with q_ref */
    double dd = 0.0;
    for (int i = 0; i < n; ++i) { double d = q[i] - record[i]; dd += d * d; }
    if (!(dd <= max_error * max_error)) {
      const double *vecs[3] = {q, v, tau};
      for (int c = 0; c < 3; ++c)
        for (int i = 0; i < n; ++i)
          if (!isfinite(vecs[c][i])) { info[1] = c + 1; info[2] = i; goto done; }
      int worst = -1; double largest = -1.0;
      for (int i = 0; i < n; ++i) {
        double e = fabs(q[i] - record[i]);
        if (e > max_error && e > largest) { largest = e; worst = i; }
      }
      if (worst >= 0) { info[1] = 4; info[2] = worst; goto done; }
    }
    if (nx) memcpy(x, x1, sizeof(double) * nx);
    for (int j = 0; j < substeps; ++j, ++plant_step) {
      while (segment + 1 < n_segments && segment_start[segment + 1] <= plant_step) ++segment;
      const double *d = segment_disturbance + (size_t)segment * n;
      for (int i = 0; i < n; ++i) applied[i] = tau[i] + d[i];
      arg[0] = q; arg[1] = v; arg[2] = applied; arg[3] = segment_pi + (size_t)segment * npi; arg[4] = plant_p;
      res[0] = q1; res[1] = v1;
      if (plant(arg, res, ws.iw, ws.w, 0)) { release(&ws); free(buf); return 1; }
      memcpy(q, q1, sizeof(double) * n);
      memcpy(v, v1, sizeof(double) * n);
    }
  }
done:
  memcpy(q_io, q, sizeof(double) * n);
  memcpy(v_io, v, sizeof(double) * n);
  if (nx) memcpy(x_io, x, sizeof(double) * nx);
  release(&ws);
  free(buf);
  return 0;
}

/* One pipeline step from Python (Pipeline.step): the generated control function. */
__attribute__((visibility("default"))) int tarek_control(double t, const double *q_meas, const double *v_meas, const double *x, const double *p,
                  double *tau, double *x_next, double *record) {
  workspace ws = {0, 0, 0, 0};
  if (allocate(&ws, 0)) return 1;
  ws.arg[0] = &t; ws.arg[1] = q_meas; ws.arg[2] = v_meas; ws.arg[3] = x; ws.arg[4] = p;
  ws.res[0] = tau; ws.res[1] = x_next; ws.res[2] = record;
  int failed = control(ws.arg, ws.res, ws.iw, ws.w, 0);
  release(&ws);
  return failed;
}
