/* tarek's closed-loop driver: one call runs a whole simulation in C.
 *
 * Step order at each control instant t_k = k T (as tarek.simulate documents it):
 *   1. measure: q_meas = q + noise_q[k], v_meas = v + noise_v[k];
 *   2. control(t_k, q_meas, v_meas, x, p) -> tau (saturated), x', record;
 *   3. record row k; check divergence (non-finite q, v, tau or |q - q_ref| above the limit);
 *   4. hold tau for `substeps` RK4 plant steps (advance.c).
 * Every vector is laid out as layout.h says (generated from tarek/layout.py).
 */
#include <math.h>
#include <string.h>

#include "loop.h"

/* what one run keeps between steps, sized by the layouts */
typedef struct {
  double q[TAREK_N], v[TAREK_N], qm[TAREK_N], vm[TAREK_N], tau[TAREK_N];
  tarek_plant_run plant;  /* the plant's segment and parameter terms (advance.c) */
  double x[TAREK_STATE_SIZE + 1], x1[TAREK_STATE_SIZE + 1];
  double record[TAREK_RECORD_SIZE], reference[TAREK_REFERENCE_SIZE];
} tarek_run_buffers;

/* Runs control steps a->k0 .. a->k0 + a->steps - 1 from the state (q, v, x), which it leaves at
 * the end. Row j of rec_state (layout loop_row) and rec_control (layout record) is step k0 + j;
 * noise row j is that step's (noise_q, noise_v).
 * Returns 0 when the steps ran or stopped on divergence (a->status says which), 1 on failure. */
TAREK_EXPORT int tarek_run(tarek_run_args *a) {
  tarek_workspace ws = {0, 0, 0, 0};
  tarek_work_fn fns[2] = {control_work, tarek_plant_work};
  if (tarek_allocate(&ws, fns, 2)) return 1;
  tarek_run_buffers *b = malloc(sizeof(tarek_run_buffers));
  if (!b) { tarek_release(&ws); return 1; }
  const int n = TAREK_N, nx = TAREK_STATE_SIZE;
  memset(b->reference, 0, sizeof b->reference);  /* use = 0: the trajectory */
  memcpy(b->q, a->q, sizeof b->q);
  memcpy(b->v, a->v, sizeof b->v);
  if (nx) memcpy(b->x, a->x, sizeof(double) * nx);
  a->rows = 0; a->status = TAREK_STATUS_OK; a->joint = 0;
  const double limit = a->max_error;
  const double *q_ref = b->record + TAREK_RECORD_Q_REF;
  tarek_plant_run_start(&b->plant);
  int failed = 0;
  for (int k = 0; k < a->steps; ++k) {
    double t = (double)(a->k0 + k) * a->T;
    const double *nq = a->noise + (size_t)k * TAREK_NOISE_SIZE + TAREK_NOISE_Q;
    const double *nv = a->noise + (size_t)k * TAREK_NOISE_SIZE + TAREK_NOISE_V;
    for (int i = 0; i < n; ++i) { b->qm[i] = b->q[i] + nq[i]; b->vm[i] = b->v[i] + nv[i]; }
    if (tarek_control_step(&ws, t, b->qm, b->vm, b->x, a->p, b->reference, b->tau, b->x1, b->record)) {
      failed = 1;
      break;
    }
    double *row = a->rec_state + (size_t)k * TAREK_LOOP_ROW_SIZE;
    memcpy(row + TAREK_LOOP_ROW_Q, b->q, sizeof b->q);
    memcpy(row + TAREK_LOOP_ROW_V, b->v, sizeof b->v);
    memcpy(row + TAREK_LOOP_ROW_Q_MEAS, b->qm, sizeof b->qm);
    memcpy(row + TAREK_LOOP_ROW_V_MEAS, b->vm, sizeof b->vm);
    memcpy(a->rec_control + (size_t)k * TAREK_RECORD_SIZE, b->record, sizeof b->record);
    a->rows = k + 1;
    int status = tarek_divergence(b->q, b->v, b->tau, q_ref, limit, &a->joint);
    if (status != TAREK_STATUS_OK) { a->status = status; goto done; }
    if (nx) memcpy(b->x, b->x1, sizeof(double) * nx);
    if (tarek_advance_steps(&ws, &a->plant, b->q, b->v, b->tau, (a->k0 + k) * a->substeps, a->substeps, &b->plant)) { failed = 1; break; }
  }
done:
  memcpy(a->q, b->q, sizeof b->q);
  memcpy(a->v, b->v, sizeof b->v);
  if (nx) memcpy(a->x, b->x, sizeof(double) * nx);
  tarek_release(&ws);
  free(b);
  return failed;
}
