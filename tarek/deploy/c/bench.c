/* make bench: 10^6 do_step calls of the block on recorded inputs, timed one by one with
 * CLOCK_MONOTONIC; memory locked (mlockall) and SCHED_FIFO when permitted (said when not).
 * The inputs: 10^4 samples of the arm following the block's own trajectory (each measurement
 * the previous sample's reference, a deterministic ripple added), replayed in a cycle. */
#define _GNU_SOURCE
#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/utsname.h>
#include <time.h>

#include "TAREK_NAME.h"

#define CALLS 1000000
#define RECORDED 10000

static TAREK_NAME_block block;
static TAREK_NAME_inputs inputs[RECORDED];
static float took_us[CALLS];

static int by_value(const void *a, const void *b) {
  float x = *(const float *)a, y = *(const float *)b;
  return (x > y) - (x < y);
}

int main(void) {
  int locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  struct sched_param sp;
  memset(&sp, 0, sizeof sp);
  sp.sched_priority = 80;
  int fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
  TAREK_NAME_outputs y;
  memset(&y, 0, sizeof y);
  TAREK_NAME_startup(&block);
  for (int k = 0; k < RECORDED; ++k) {
    TAREK_NAME_inputs *u = &inputs[k];
    memset(u, 0, sizeof *u);
    for (int i = 0; i < (int)(sizeof u->q_meas / sizeof u->q_meas[0]); ++i) {
      u->q_meas[i] = y.q_ref[i] + 1e-4 * sin(0.01 * k + i);
      u->v_meas[i] = y.v_ref[i];
    }
    if (k == 0) TAREK_NAME_reinit(&block, u);
    TAREK_NAME_do_step(&block, u, &y);
  }
  TAREK_NAME_reinit(&block, &inputs[0]);
  int statuses = 0;
  struct timespec t0, t1;
  for (long k = 0; k < CALLS; ++k) {
    clock_gettime(CLOCK_MONOTONIC, &t0);
    statuses |= TAREK_NAME_do_step(&block, &inputs[k % RECORDED], &y);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    took_us[k] = (float)((t1.tv_sec - t0.tv_sec) * 1e6 + (t1.tv_nsec - t0.tv_nsec) * 1e-3);
  }
  qsort(took_us, CALLS, sizeof took_us[0], by_value);
  struct utsname host;
  uname(&host);
  printf("{\"calls\": %d, \"p50_us\": %.3f, \"p99_us\": %.3f, \"p99_9_us\": %.3f, \"max_us\": %.3f, "
         "\"mlockall\": %s, \"sched_fifo\": %s, \"machine\": \"%s %s\", \"statuses\": %d}\n",
         CALLS, took_us[CALLS / 2], took_us[CALLS / 100 * 99], took_us[CALLS / 1000 * 999], took_us[CALLS - 1],
         locked ? "true" : "false", fifo ? "true" : "false", host.machine, host.release, statuses);
  if (!locked) fprintf(stderr, "bench: mlockall not permitted (memory may page)\n");
  if (!fifo) fprintf(stderr, "bench: SCHED_FIFO not permitted (ran at normal priority)\n");
  return 0;
}
