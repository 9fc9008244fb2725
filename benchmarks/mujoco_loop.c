/* MuJoCo's own closed loop, the reference of benchmarks/bench_mujoco.py: mj_step with a trivial
 * PD controller written in C, the torque held for `sub` steps (the same zero-order hold as
 * tarek's loop at its control rate).
 *
 *   mujoco_loop MODEL.mjb STEPS SUB KP KD REPEAT
 *
 * loads the binary model tarek simulates (mj_saveModel), and REPEAT times: resets the data,
 * runs STEPS mj_step calls, timing the loop alone with CLOCK_MONOTONIC. Prints the best
 * nanoseconds per step and the final qpos (so the loop cannot be optimized away). The torque
 * goes through the model's actuators (ctrl = tau / gear) when it has one per joint, else to
 * qfrc_applied. */
#include <mujoco/mujoco.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(int argc, char** argv) {
  if (argc != 7) {
    fprintf(stderr, "usage: %s MODEL.mjb STEPS SUB KP KD REPEAT\n", argv[0]);
    return 2;
  }
  mjModel* m = mj_loadModel(argv[1], NULL);
  if (!m) {
    fprintf(stderr, "cannot load %s\n", argv[1]);
    return 1;
  }
  long steps = atol(argv[2]);
  int sub = atoi(argv[3]), repeat = atoi(argv[6]);
  double kp = atof(argv[4]), kd = atof(argv[5]);
  mjData* d = mj_makeData(m);
  int motors = m->nu == m->nv;
  double best = 1e300;
  for (int r = 0; r < repeat; r++) {
    mj_resetData(m, d);
    double start = now();
    for (long k = 0; k < steps; k++) {
      if (k % sub == 0) {
        for (int i = 0; i < m->nv; i++) {
          double tau = kp * (0.3 - d->qpos[i]) - kd * d->qvel[i];
          if (motors)
            d->ctrl[i] = tau / m->actuator_gear[6 * i];
          else
            d->qfrc_applied[i] = tau;
        }
      }
      mj_step(m, d);
    }
    double spent = now() - start;
    if (spent < best) best = spent;
  }
  printf("%.3f", 1e9 * best / steps);
  for (int i = 0; i < m->nq; i++) printf(" %.6g", d->qpos[i]);
  printf("\n");
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}
