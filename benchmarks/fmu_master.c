/* A minimal C co-simulation master for benchmarks/bench_fmu.py: loads an FMI 2.0 FMU's binary,
 * instantiates it and times N exchanges (fmi2SetReal of the inputs, fmi2DoStep, fmi2GetReal of
 * the outputs): what the FMU itself costs, without a Python master's per-call overhead.
 * Usage: fmu_master BINARY GUID STEP N_IN VR_IN... N_OUT VR_OUT... */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
  (void)env; (void)name; (void)status; (void)category;
  fprintf(stderr, "%s\n", message);
}

int main(int argc, char **argv) {
  if (argc < 5) { fprintf(stderr, "usage: fmu_master BINARY GUID STEP N_IN VR... N_OUT VR...\n"); return 2; }
  void *library = dlopen(argv[1], RTLD_NOW);
  if (!library) { fprintf(stderr, "%s\n", dlerror()); return 1; }
  fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)dlsym(library, "fmi2Instantiate");
  fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(library, "fmi2EnterInitializationMode");
  fmi2ExitInitializationModeTYPE *leave = (fmi2ExitInitializationModeTYPE *)dlsym(library, "fmi2ExitInitializationMode");
  fmi2SetRealTYPE *set = (fmi2SetRealTYPE *)dlsym(library, "fmi2SetReal");
  fmi2GetRealTYPE *get = (fmi2GetRealTYPE *)dlsym(library, "fmi2GetReal");
  fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(library, "fmi2DoStep");
  double h = atof(argv[3]);
  int a = 4, n_in = atoi(argv[a++]);
  fmi2ValueReference in[64], out[64];
  for (int i = 0; i < n_in; ++i) in[i] = (fmi2ValueReference)atoi(argv[a++]);
  int n_out = atoi(argv[a++]);
  for (int i = 0; i < n_out; ++i) out[i] = (fmi2ValueReference)atoi(argv[a++]);
  fmi2CallbackFunctions callbacks = {logger, 0, 0, 0, 0};
  fmi2Component c = instantiate("bench", fmi2CoSimulation, argv[2], "", &callbacks, fmi2False, fmi2False);
  if (!c || enter(c) != fmi2OK || leave(c) != fmi2OK) return 1;
  double x[64], y[64];
  for (int i = 0; i < n_in; ++i) x[i] = i < 2 ? 0.43 : 0.0;
  const int steps = 200000;
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (int k = 0; k < steps; ++k) {
    if (set(c, in, n_in, x) != fmi2OK || step(c, k * h, h, fmi2True) != fmi2OK || get(c, out, n_out, y) != fmi2OK) return 1;
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  printf("%.4f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / steps / 1e3);
  return 0;
}
