/* The MuJoCo plant of the closed loop: tarek_advance_steps (loop.h) as `steps` mj_step calls of a
 * MuJoCo model holding tau, so that driver.c runs the generated pipeline against MuJoCo's physics
 * in one C loop (tarek/simulation/mujoco_plant.py describes it; its Python path does the same
 * operations in the same order through MuJoCo's Python bindings, and the tests check both equal).
 *
 * Per call: q, v are written into qpos, qvel of the matched joints (locked joints are welded in
 * the model) and the torque is clipped to the plant's limit (+inf: none). Per plant
 * step: the event segment's body inertias are written when the segment changes (then mj_setConst
 * on a scratch mjData), the torque goes to ctrl (a motor: ctrl = tau / (gear gain)) or to
 * qfrc_applied, the segment's disturbance to qfrc_applied, then mj_step. A step that MuJoCo finds
 * unstable (mjWARN_BADQPOS, BADQVEL, BADQACC: it would reset the data and go on) leaves q, v NaN:
 * the driver stops the run there as diverged. tarek_mujoco_advance is that step on a plant passed
 * in, and TAREK_MUJOCO_PLANT_ONLY compiles it without the loop's entry point, for a program with
 * its own loop around an exported block (tests/mujoco_block_harness.c). */
#include <math.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "loop.h"

/* the plant tarek_mujoco_run binds for its call of tarek_run (per thread: a sweep's worker may run
 * loops in several threads at once) */
static __thread tarek_mujoco *bound = 0;

int tarek_plant_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  *sz_arg = 0; *sz_res = 0; *sz_iw = 0; *sz_w = 0;  /* no generated plant step: MuJoCo steps */
  return 0;
}

static void apply_segment(tarek_mujoco *p, const tarek_plant_segments *segs, int segment) {
  mjModel *m = (mjModel *)p->model;
  const double *row = segs->segment_pi + (size_t)segment * TAREK_NPI;
  for (int b = 0; b < p->n_bodies; ++b, row += TAREK_MUJOCO_BODY_VALUES) {
    long long id = p->bodies[b];
    m->body_mass[id] = row[0];
    memcpy(m->body_ipos + 3 * id, row + 1, 3 * sizeof(double));
    memcpy(m->body_iquat + 4 * id, row + 4, 4 * sizeof(double));
    memcpy(m->body_inertia + 3 * id, row + 8, 3 * sizeof(double));
  }
  if (p->n_bodies) mj_setConst(m, (mjData *)p->scratch);
  p->applied_segment = segment;
}

/* tarek_advance_steps on the MuJoCo plant p: the loop's passes the plant its run bound; a program
 * with its own loop around an exported block passes its own (tests/test_export_mujoco.py), so
 * that both step MuJoCo with this one piece of code. */
int tarek_mujoco_advance(tarek_mujoco *p, const tarek_plant_segments *segs, double *q, double *v,
                         const double *tau, long long first_step, int steps, tarek_plant_run *run) {
  const mjModel *m = (const mjModel *)p->model;
  mjData *d = (mjData *)p->data;
  const int n = TAREK_N;
  const double *limit = segs->plant_p + TAREK_MUJOCO_PARAMETERS_TORQUE_LIMIT;
  double *applied = run->q1;
  if (first_step == 0) { mj_resetData(m, d); p->applied_segment = -1; }
  for (int i = 0; i < n; ++i) {
    d->qpos[p->qpos[i]] = q[i];
    d->qvel[p->dof[i]] = v[i];
    double t = tau[i];  /* clipped as tarek.simulation.plant.clip: NaN stays NaN */
    applied[i] = t > limit[i] ? limit[i] : (t < -limit[i] ? -limit[i] : t);
  }
  long long plant_step = first_step;
  for (int j = 0; j < steps; ++j, ++plant_step) {
    while (run->segment + 1 < segs->n_segments && segs->segment_start[run->segment + 1] <= plant_step) ++run->segment;
    while (run->segment > 0 && segs->segment_start[run->segment] > plant_step) --run->segment;
    if (run->segment != p->applied_segment) apply_segment(p, segs, run->segment);
    const double *disturbance = segs->segment_disturbance + (size_t)run->segment * TAREK_N;
    for (int i = 0; i < n; ++i) {
      if (p->actuator[i] >= 0) {
        d->ctrl[p->actuator[i]] = applied[i] * p->ctrl_scale[i];
        d->qfrc_applied[p->dof[i]] = disturbance[i];
      } else {
        d->qfrc_applied[p->dof[i]] = applied[i] + disturbance[i];
      }
    }
    mj_step(m, d);
    const int unstable[3] = {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC};
    for (int w = 0; w < 3; ++w) {
      if (d->warning[unstable[w]].number > 0) {
        p->warning = unstable[w];
        p->warning_step = plant_step;
        for (int i = 0; i < n; ++i) { q[i] = NAN; v[i] = NAN; }
        return 0;
      }
    }
    for (int i = 0; i < n; ++i) {
      if (p->actuator[i] < 0) continue;
      double excess = fabs(d->qfrc_actuator[p->dof[i]] - applied[i]);
      if (excess > 1e-9 * (1.0 + fabs(applied[i]))) {
        p->clipped_steps[i] += 1.0;
        if (excess > p->clipped_max[i]) p->clipped_max[i] = excess;
      }
    }
  }
  for (int i = 0; i < n; ++i) { q[i] = d->qpos[p->qpos[i]]; v[i] = d->qvel[p->dof[i]]; }
  return 0;
}

int tarek_advance_steps(tarek_workspace *ws, const tarek_plant_segments *segs, double *q, double *v,
                        const double *tau, long long first_step, int steps, tarek_plant_run *run) {
  (void)ws;
  return tarek_mujoco_advance(bound, segs, q, v, tau, first_step, steps, run);
}

#ifndef TAREK_MUJOCO_PLANT_ONLY /* defined: the plant's steps alone, for a program with its own loop */

static void quiet(const char *message) { (void)message; }  /* tarek reports instability as a status */

/* tarek_run (driver.c) on the MuJoCo plant `plant`; MuJoCo's warning printer is silenced for the
 * call (it would write MUJOCO_LOG.TXT into the working directory), and its timer callback is
 * unset: importing the `mujoco` Python bindings installs an mjcb_time, and mj_step then reads
 * the clock at every one of its timers (d->timer, which tarek does not use): that doubled the
 * cost of a two-link arm's step (benchmarks/bench_mujoco.py). Both are process-wide: runs in
 * several threads at once share one change, made by the first to start and undone by the last to
 * end. Returns 1 on failure, 2 when the library runs another MuJoCo than the headers it was
 * compiled with. */
static int running = 0;
static void (*saved_printer)(const char *) = 0;
static mjfTime saved_clock = 0;

TAREK_EXPORT int tarek_mujoco_run(tarek_run_args *a, tarek_mujoco *plant) {
  if (mj_version() != mjVERSION_HEADER) return 2;
  if (__sync_fetch_and_add(&running, 1) == 0) {
    saved_printer = mju_user_warning;
    saved_clock = mjcb_time;
    mju_user_warning = quiet;
    mjcb_time = 0;
  }
  bound = plant;
  int failed = tarek_run(a);
  bound = 0;
  if (__sync_sub_and_fetch(&running, 1) == 0) {
    mjcb_time = saved_clock;
    mju_user_warning = saved_printer;
  }
  return failed;
}
#endif
