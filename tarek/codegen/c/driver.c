/* tarek's closed-loop driver: one call runs a whole simulation in C.
 *
 * Step order at each control instant t_k = k T (as tarek.simulate documents it):
 *   1. measure: q_meas = q + noise_q[k], v_meas = v + noise_v[k];
 *   2. control(t_k, q_meas, v_meas, x, p) -> tau (saturated), x', record (q_ref, v_ref, tau, signals);
 *   3. record row k; check divergence (non-finite q, v, tau or |q - q_ref| above the limit);
 *   4. hold tau for `substeps` RK4 plant steps (advance.c).
 */
#include <math.h>
#include <string.h>

#include "workspace.h"

int tarek_control_step(tarek_workspace *ws, double t, const double *q_meas, const double *v_meas,
                       const double *x, const double *p, const double *reference,
                       double *tau, double *x_next, double *record);
int tarek_advance_steps(tarek_workspace *ws, int n, int npi, double *q, double *v, const double *tau,
                        long long first_step, int steps, int n_segments, const long long *segment_start,
                        const double *segment_pi, const double *segment_disturbance, const double *plant_p,
                        int *segment, double *buf);

/* Runs control steps k0 .. k0 + steps - 1 from the state (q, v, x), which it leaves at the end.
 * Row j of rec_state (q, v, q_meas, v_meas) and rec_control (the control record) is step k0 + j;
 * noise row j is that step's (noise_q, noise_v).
 * Returns 0 when the steps ran or stopped on divergence (info says which), 1 on failure.
 * info[0] = rows written, info[1] = status (0 ok, 1/2/3: q/v/tau not finite, 4: error limit),
 * info[2] = joint index (0-based) of a divergence. */
TAREK_EXPORT int tarek_run(int n, int nx, int n_record, int npi, long long k0, int steps, int substeps, double T,
                           const double *p, const double *plant_p, double *q_io, double *v_io, double *x_io,
                           const double *noise, int n_segments, const long long *segment_start,
                           const double *segment_pi, const double *segment_disturbance, double max_error,
                           double *rec_state, double *rec_control, long long *info) {
  tarek_workspace ws = {0, 0, 0, 0};
  tarek_work_fn fns[2] = {control_work, plant_work};
  if (tarek_allocate(&ws, fns, 2)) return 1;
  double *buf = malloc(sizeof(double) * (11 * n + 2 * nx + n_record + 2));  /* see the layout below */
  if (!buf) { tarek_release(&ws); return 1; }
  double *q = buf, *v = q + n, *qm = v + n, *vm = qm + n, *tau = vm + n, *scratch = tau + n;
  double *x = scratch + 3 * n, *x1 = x + nx, *record = x1 + nx, *reference = record + n_record;
  memset(reference, 0, sizeof(double) * (3 * n + 1));  /* use = 0: the trajectory */
  memcpy(q, q_io, sizeof(double) * n);
  memcpy(v, v_io, sizeof(double) * n);
  if (nx) memcpy(x, x_io, sizeof(double) * nx);
  info[0] = 0; info[1] = 0; info[2] = 0;
  int segment = 0, failed = 0;
  for (int k = 0; k < steps; ++k) {
    double t = (double)(k0 + k) * T;
    const double *nq = noise + (size_t)k * 2 * n, *nv = nq + n;
    for (int i = 0; i < n; ++i) { qm[i] = q[i] + nq[i]; vm[i] = v[i] + nv[i]; }
    if (tarek_control_step(&ws, t, qm, vm, x, p, reference, tau, x1, record)) { failed = 1; break; }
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
    if (tarek_advance_steps(&ws, n, npi, q, v, tau, (k0 + k) * substeps, substeps, n_segments, segment_start,
                            segment_pi, segment_disturbance, plant_p, &segment, scratch)) { failed = 1; break; }
  }
done:
  memcpy(q_io, q, sizeof(double) * n);
  memcpy(v_io, v, sizeof(double) * n);
  if (nx) memcpy(x_io, x, sizeof(double) * nx);
  tarek_release(&ws);
  free(buf);
  return failed;
}
