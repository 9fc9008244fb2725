/* An exported tarek block (tarek export-controller) driving MuJoCo, with no Python in the process:
 * the loop a user writes around the block's API, and MuJoCo stepped by tarek's own plant code
 * (tarek_mujoco_advance of tarek/codegen/c/mujoco.c, compiled with TAREK_MUJOCO_PLANT_ONLY), on the
 * model tarek's MuJoCo plant simulates, loaded from its MJB. tests/test_export_mujoco.py builds it
 * and checks it reproduces `tarek run` of the same config bit for bit.
 *
 * Compiled with -DBLOCK=<name> -DBLOCK_UPPER=<NAME> -DBLOCK_HEADER='"<name>.h"', the block's
 * include/ and the loop's generated loop.h / layout.h of the same config (sizes, tarek_mujoco,
 * tarek_plant_segments).
 *
 *   harness MODEL.mjb INPUT OUTPUT
 *
 * INPUT (native byte order): long long steps, substeps, n_segments, n_bodies; long long qpos[N],
 * dof[N], actuator[N], bodies[n_bodies], segment_start[n_segments]; double q0[N], v0[N],
 * ctrl_scale[N], plant_p[TAREK_MUJOCO_PARAMETERS_SIZE], segment_pi[n_segments * TAREK_NPI],
 * segment_disturbance[n_segments * N], noise[steps * TAREK_NOISE_SIZE] (tarek run's noise).
 * OUTPUT: a row per control step of layout loop_row (q, v, q_meas, v_meas) then the block's
 * record (layout record: what the compiled loop records). Prints the rows written. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "loop.h"
#include BLOCK_HEADER

#define CAT(a, b) a##b
#define API(a, b) CAT(a, b)
#define B(suffix) API(BLOCK, suffix)

/* the block records what the compiled loop records */
#define RECORD_BYTES (TAREK_RECORD_SIZE * sizeof(double))
typedef char record_sizes_agree[sizeof(((B(_block) *)0)->record) == RECORD_BYTES ? 1 : -1];

static void *read_all(FILE *f, size_t bytes) {
  void *p = malloc(bytes ? bytes : 1);
  if (!p || fread(p, 1, bytes, f) != bytes) { fprintf(stderr, "short input\n"); exit(2); }
  return p;
}

int main(int argc, char **argv) {
  if (argc != 4) { fprintf(stderr, "usage: %s MODEL.mjb INPUT OUTPUT\n", argv[0]); return 2; }
  if (mj_version() != mjVERSION_HEADER) { fprintf(stderr, "libmujoco is not the headers' version\n"); return 2; }
  mjModel *m = mj_loadModel(argv[1], 0);
  if (!m) { fprintf(stderr, "cannot load %s\n", argv[1]); return 2; }
  mjData *d = mj_makeData(m), *scratch = mj_makeData(m);

  const int n = TAREK_N;
  FILE *in = fopen(argv[2], "rb");
  if (!in) return 2;
  long long *counts = read_all(in, 4 * sizeof(long long));
  const long long steps = counts[0], substeps = counts[1], n_segments = counts[2], n_bodies = counts[3];
  long long *qpos = read_all(in, n * sizeof(long long)), *dof = read_all(in, n * sizeof(long long));
  long long *actuator = read_all(in, n * sizeof(long long));
  long long *bodies = read_all(in, (size_t)n_bodies * sizeof(long long));
  long long *segment_start = read_all(in, (size_t)n_segments * sizeof(long long));
  double *q = read_all(in, n * sizeof(double)), *v = read_all(in, n * sizeof(double));
  double *ctrl_scale = read_all(in, n * sizeof(double));
  double *plant_p = read_all(in, TAREK_MUJOCO_PARAMETERS_SIZE * sizeof(double));
  double *segment_pi = read_all(in, (size_t)n_segments * TAREK_NPI * sizeof(double));
  double *segment_disturbance = read_all(in, (size_t)n_segments * n * sizeof(double));
  double *noise = read_all(in, (size_t)steps * TAREK_NOISE_SIZE * sizeof(double));
  fclose(in);

  double clipped_steps[TAREK_N] = {0}, clipped_max[TAREK_N] = {0};
  tarek_mujoco plant = {m, d, scratch, qpos, dof, actuator, ctrl_scale, (int)n_bodies, bodies,
                        clipped_steps, clipped_max, -1, -1, -1};
  tarek_plant_segments segs = {(int)n_segments, segment_start, segment_pi, segment_disturbance, plant_p};

  static B(_block) block;
  B(_inputs) u;
  B(_outputs) y;
  memset(&u, 0, sizeof u); /* use_reference = 0: the block's own trajectory */
  double row[TAREK_LOOP_ROW_SIZE + TAREK_RECORD_SIZE];
  FILE *out = fopen(argv[3], "wb");
  if (!out) return 2;
  if (B(_startup)(&block)) return 3;
  tarek_plant_run run;
  tarek_plant_run_start(&run);
  long long k = 0;
  for (; k < steps; ++k) {
    const double *nq = noise + k * TAREK_NOISE_SIZE + TAREK_NOISE_Q;
    const double *nv = noise + k * TAREK_NOISE_SIZE + TAREK_NOISE_V;
    for (int i = 0; i < n; ++i) { u.q_meas[i] = q[i] + nq[i]; u.v_meas[i] = v[i] + nv[i]; }
    if (k == 0 && B(_reinit)(&block, &u)) return 3;
    const int failed = API(BLOCK_UPPER, _INPUT_NOT_FINITE) | API(BLOCK_UPPER, _STEP_FAILED);
    if (B(_do_step)(&block, &u, &y) & failed) break; /* no torque to apply: the run ends here */
    memcpy(row + TAREK_LOOP_ROW_Q, q, n * sizeof(double));
    memcpy(row + TAREK_LOOP_ROW_V, v, n * sizeof(double));
    memcpy(row + TAREK_LOOP_ROW_Q_MEAS, u.q_meas, n * sizeof(double));
    memcpy(row + TAREK_LOOP_ROW_V_MEAS, u.v_meas, n * sizeof(double));
    memcpy(row + TAREK_LOOP_ROW_SIZE, block.record, RECORD_BYTES); /* every signal tarek run records */
    fwrite(row, sizeof row, 1, out);
    /* the torque held over the control period: `substeps` MuJoCo steps */
    tarek_mujoco_advance(&plant, &segs, q, v, y.tau, k * substeps, (int)substeps, &run);
    if (plant.warning >= 0) { ++k; break; } /* MuJoCo found its step unstable */
  }
  fclose(out);
  printf("%lld %lld\n", k, plant.warning);
  mj_deleteData(scratch);
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}
