/* tarek's FMI 2.0 co-simulation wrapper: the same for every FMU, written against the standard
 * headers. What differs between FMUs is generated: `generated.c/.h` (CasADi: the pipeline's
 * `control` or the plant's `plant` function) and `model.h` (sizes, default values, the value
 * reference table, the plant's event segments).
 *
 * Pipeline FMU: doStep(t, h) takes the inputs (the measurement at t) and gives the outputs to
 * hold on [t, t + h]; h must be a whole number of control periods. Plant FMU: doStep(t, h)
 * integrates from t to t + h holding the input torque (whole number of plant steps).
 * Every failure returns fmi2Error with a message through the logger; the instance stays usable
 * after fmi2Reset. No global state: every instance owns its memory. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "workspace.h"
#include "model.h"

#if TAREK_PIPELINE
int tarek_control_step(tarek_workspace *ws, double t, const double *q_meas, const double *v_meas,
                       const double *x, const double *p, const double *reference,
                       double *tau, double *x_next, double *record);
#else
int tarek_advance_steps(tarek_workspace *ws, int n, int npi, double *q, double *v, const double *tau,
                        long long first_step, int steps, int n_segments, const long long *segment_start,
                        const double *segment_pi, const double *segment_disturbance, const double *plant_p,
                        int *segment, double *buf);
#endif

/* The mutable state: what get/set/serialize FMU state copy. */
typedef struct {
  double time;
  int initialized;
  int use_reference;
  double u[TAREK_NU + 1];  /* inputs */
  double p[TAREK_NP + 1];  /* parameters (runtime parameters of the generated code) */
  double x[TAREK_NX + 1];  /* pipeline: its state vector; plant: q, v */
  double y[TAREK_NY + 1];  /* pipeline: the last step's record; plant: unused */
} tarek_data;

typedef struct {
  tarek_data d;
  tarek_workspace ws;
  fmi2CallbackFunctions callbacks;
  char name[256];
  int logging;
  double scratch[3 * TAREK_N + 8 * TAREK_N + 8];
} tarek_instance;

static void say(tarek_instance *m, fmi2Status status, const char *fmt, ...) {
  if (!m || !m->callbacks.logger) return;
  char text[1024];
  va_list args;
  va_start(args, fmt);
  vsnprintf(text, sizeof text, fmt, args);
  va_end(args);
  m->callbacks.logger(m->callbacks.componentEnvironment, m->name, status, status == fmi2OK ? "logAll" : "logStatusError",
                      "%s", text);
}

static void set_defaults(tarek_instance *m) {
  memset(&m->d, 0, sizeof m->d);
  for (int i = 0; i < TAREK_NU; ++i) m->d.u[i] = TAREK_U0[i];
  for (int i = 0; i < TAREK_NP; ++i) m->d.p[i] = TAREK_P0[i];
  for (int i = 0; i < TAREK_NX; ++i) m->d.x[i] = TAREK_X0[i];
  for (int i = 0; i < TAREK_NY; ++i) m->d.y[i] = TAREK_Y0[i];
}

/* ---------------------------------------------------------------- life cycle */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
  (void)location; (void)visible;
  tarek_instance *m = calloc(1, sizeof(tarek_instance));
  if (!m) return NULL;
  if (functions) m->callbacks = *functions;
  snprintf(m->name, sizeof m->name, "%s", name ? name : "tarek");
  m->logging = logging;
  if (type != fmi2CoSimulation) { say(m, fmi2Error, "tarek FMUs are co-simulation FMUs only"); free(m); return NULL; }
  if (!guid || strcmp(guid, TAREK_GUID) != 0) {
    say(m, fmi2Error, "wrong GUID %s (this FMU is %s)", guid ? guid : "(null)", TAREK_GUID);
    free(m);
    return NULL;
  }
#if TAREK_PIPELINE
  tarek_work_fn fns[1] = {control_work};
#else
  tarek_work_fn fns[1] = {plant_work};
#endif
  if (tarek_allocate(&m->ws, fns, 1)) { say(m, fmi2Error, "out of memory"); free(m); return NULL; }
  set_defaults(m);
  return m;
}

void fmi2FreeInstance(fmi2Component c) {
  tarek_instance *m = c;
  if (!m) return;
  tarek_release(&m->ws);
  free(m);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
  (void)n; (void)categories;
  if (!c) return fmi2Error;
  ((tarek_instance *)c)->logging = on;
  return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
  (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
  if (!c) return fmi2Error;
  ((tarek_instance *)c)->d.time = start;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  if (!c) return fmi2Error;
  ((tarek_instance *)c)->d.initialized = 1;
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2Reset(fmi2Component c) {
  if (!c) return fmi2Error;
  set_defaults((tarek_instance *)c);
  return fmi2OK;
}

/* ---------------------------------------------------------------- variables */
static double *real_slot(tarek_instance *m, fmi2ValueReference vr, int *writable) {
  if (vr >= TAREK_NVR) return NULL;
  int k = TAREK_VR_KIND[vr], i = TAREK_VR_INDEX[vr];
  *writable = k == 0 || k == 1;
  switch (k) {
    case 0: return &m->d.u[i];
    case 1: return &m->d.p[i];
    case 2: return &m->d.y[i];
    case 3: return &m->d.x[i];
    default: return NULL;
  }
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
  tarek_instance *m = c;
  if (!m) return fmi2Error;
  for (size_t j = 0; j < nvr; ++j) {
    int writable;
    double *slot = real_slot(m, vr[j], &writable);
    if (!slot) { say(m, fmi2Error, "fmi2GetReal: no Real variable has value reference %u", (unsigned)vr[j]); return fmi2Error; }
    value[j] = *slot;
  }
  return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
  tarek_instance *m = c;
  if (!m) return fmi2Error;
  for (size_t j = 0; j < nvr; ++j) {
    int writable;
    double *slot = real_slot(m, vr[j], &writable);
    if (!slot || !writable) {
      say(m, fmi2Error, "fmi2SetReal: value reference %u is not an input or parameter", (unsigned)vr[j]);
      return fmi2Error;
    }
    *slot = value[j];
  }
  return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
  tarek_instance *m = c;
  if (!m) return fmi2Error;
  for (size_t j = 0; j < nvr; ++j) {
    if (!TAREK_PIPELINE || vr[j] != 0) { say(m, fmi2Error, "fmi2GetBoolean: no Boolean variable has value reference %u", (unsigned)vr[j]); return fmi2Error; }
    value[j] = m->d.use_reference;
  }
  return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
  tarek_instance *m = c;
  if (!m) return fmi2Error;
  for (size_t j = 0; j < nvr; ++j) {
    if (!TAREK_PIPELINE || vr[j] != 0) { say(m, fmi2Error, "fmi2SetBoolean: no Boolean variable has value reference %u", (unsigned)vr[j]); return fmi2Error; }
    m->d.use_reference = value[j] ? 1 : 0;
  }
  return fmi2OK;
}

static fmi2Status no_variables(fmi2Component c, const char *what, size_t nvr) {
  if (!c) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  say(c, fmi2Error, "%s: this FMU has no such variables", what);
  return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
  (void)vr; (void)value; return no_variables(c, "fmi2GetInteger", nvr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
  (void)vr; (void)value; return no_variables(c, "fmi2SetInteger", nvr);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
  (void)vr; (void)value; return no_variables(c, "fmi2GetString", nvr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
  (void)vr; (void)value; return no_variables(c, "fmi2SetString", nvr);
}

/* ---------------------------------------------------------------- stepping */
static int finite_all(const double *x, int n) {
  for (int i = 0; i < n; ++i) if (!isfinite(x[i])) return 0;
  return 1;
}

/* steps = h / period when that is a whole number >= 1, else -1 */
static long long whole_periods(double h, double period) {
  if (!(h > 0) || !isfinite(h)) return -1;
  double ratio = h / period;
  long long k = llround(ratio);
  if (k < 1 || fabs(ratio - (double)k) > 1e-9 * ratio) return -1;
  return k;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
  (void)no_set_prior;
  tarek_instance *m = c;
  if (!m) return fmi2Error;
  if (!m->d.initialized) {
    say(m, fmi2Error, "doStep before initialization: call fmi2EnterInitializationMode/fmi2ExitInitializationMode first");
    return fmi2Error;
  }
#if TAREK_PIPELINE
  if (whole_periods(h, TAREK_DT) < 0) {
    say(m, fmi2Error, "step size %.17g s is not a whole number of control periods of %.17g s", h, TAREK_DT);
    return fmi2Error;
  }
  const int n = TAREK_N;
  double *q_meas = m->d.u, *v_meas = m->d.u + n, *given = m->scratch, *tau = given + 3 * n + 1;
  if (!finite_all(q_meas, n) || (TAREK_USES_V_MEAS && !finite_all(v_meas, n))) {
    say(m, fmi2Error, "non-finite measurement input at t = %.17g s", t);
    return fmi2Error;
  }
  given[0] = m->d.use_reference;
  for (int i = 0; i < 3 * n; ++i) given[1 + i] = m->d.u[2 * n + i];
  if (m->d.use_reference && !finite_all(given + 1, 3 * n)) {
    say(m, fmi2Error, "non-finite reference input at t = %.17g s", t);
    return fmi2Error;
  }
  double x_next[TAREK_NX + 1], record[TAREK_NY + 1];
  if (tarek_control_step(&m->ws, t, q_meas, v_meas, m->d.x, m->d.p, given, tau, x_next, record)) {
    say(m, fmi2Error, "the generated pipeline step failed at t = %.17g s", t);
    return fmi2Error;
  }
  if (!finite_all(tau, n)) {
    say(m, fmi2Error, "the pipeline produced a non-finite torque at t = %.17g s", t);
    return fmi2Error;
  }
  memcpy(m->d.x, x_next, sizeof(double) * TAREK_NX);
  memcpy(m->d.y, record, sizeof(double) * TAREK_NY);
#else
  long long steps = whole_periods(h, TAREK_PLANT_H);
  if (steps < 0) {
    say(m, fmi2Error, "step size %.17g s is not a whole number of plant steps of %.17g s", h, TAREK_PLANT_H);
    return fmi2Error;
  }
  const int n = TAREK_N;
  if (!finite_all(m->d.u, n)) { say(m, fmi2Error, "non-finite input tau at t = %.17g s", t); return fmi2Error; }
  double q[TAREK_N], v[TAREK_N];
  memcpy(q, m->d.x, sizeof q);
  memcpy(v, m->d.x + n, sizeof v);
  int segment = 0;
  if (tarek_advance_steps(&m->ws, n, TAREK_NPI, q, v, m->d.u, llround(t / TAREK_PLANT_H), (int)steps, TAREK_NSEG,
                          TAREK_SEG_START, TAREK_SEG_PI, TAREK_SEG_DIST, TAREK_PLANT_P, &segment, m->scratch)) {
    say(m, fmi2Error, "the generated plant step failed at t = %.17g s", t);
    return fmi2Error;
  }
  if (!finite_all(q, n) || !finite_all(v, n)) {
    say(m, fmi2Error, "the plant state became non-finite during the step from t = %.17g s", t);
    return fmi2Error;
  }
  memcpy(m->d.x, q, sizeof q);
  memcpy(m->d.x + n, v, sizeof v);
#endif
  m->d.time = t + h;
  return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
  (void)s; if (!c) return fmi2Error; *value = fmi2OK; return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
  tarek_instance *m = c;
  if (!m || s != fmi2LastSuccessfulTime) return fmi2Discard;
  *value = m->d.time;
  return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
  (void)vr; (void)order; (void)value; return no_variables(c, "fmi2SetRealInputDerivatives", nvr);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
  (void)vr; (void)order; (void)value; return no_variables(c, "fmi2GetRealOutputDerivatives", nvr);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
  (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
  if (c) say(c, fmi2Error, "fmi2GetDirectionalDerivative is not provided");
  return fmi2Error;
}

/* ---------------------------------------------------------------- FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
  tarek_instance *m = c;
  if (!m || !state) return fmi2Error;
  tarek_data *copy = *state ? (tarek_data *)*state : malloc(sizeof(tarek_data));
  if (!copy) { say(m, fmi2Error, "out of memory"); return fmi2Error; }
  *copy = m->d;
  *state = copy;
  return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
  tarek_instance *m = c;
  if (!m || !state) return fmi2Error;
  m->d = *(tarek_data *)state;
  return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
  if (!c || !state) return fmi2Error;
  free(*state);
  *state = NULL;
  return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
  (void)state;
  if (!c) return fmi2Error;
  *size = sizeof(tarek_data) + sizeof(TAREK_GUID);
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
  if (!c || !state || size < sizeof(tarek_data) + sizeof(TAREK_GUID)) return fmi2Error;
  memcpy(bytes, TAREK_GUID, sizeof(TAREK_GUID));
  memcpy(bytes + sizeof(TAREK_GUID), state, sizeof(tarek_data));
  return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
  tarek_instance *m = c;
  if (!m || !state) return fmi2Error;
  if (size != sizeof(tarek_data) + sizeof(TAREK_GUID) || memcmp(bytes, TAREK_GUID, sizeof(TAREK_GUID)) != 0) {
    say(m, fmi2Error, "serialized state is not one of this FMU's");
    return fmi2Error;
  }
  tarek_data *copy = *state ? (tarek_data *)*state : malloc(sizeof(tarek_data));
  if (!copy) return fmi2Error;
  memcpy(copy, bytes + sizeof(TAREK_GUID), sizeof(tarek_data));
  *state = copy;
  return fmi2OK;
}
