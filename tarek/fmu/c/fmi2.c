/* tarek's FMI 2.0 wrapper (co-simulation; Model Exchange for the plant): the same for every FMU, written against the standard
 * headers. What differs between FMUs is generated: `generated.c/.h` (CasADi: the pipeline's
 * `control` or the plant's `plant` function) and `model.h` (sizes, default values, the value
 * reference table, the plant's event segments).
 *
 * Pipeline FMU: doStep(t, h) takes every control sample of [t, t + h) with the inputs held and
 * gives the outputs to hold until the next sample. Plant FMU: doStep(t, h) integrates from t to
 * t + h holding the input torque (RK4 on its grid). Plant Model Exchange: the importer's solver
 * integrates the derivatives (fmi2GetDerivatives), the event segments (payloads, disturbances)
 * are time events (fmi2NewDiscreteStates). Every function checks the lifecycle state
 * (fmu_core.h); every failure returns fmi2Error with a message through the logger; the instance
 * is usable again after fmi2Reset. No global state: every instance owns its memory. */
#include "fmi2Functions.h"
#include "fmu_core.h"

static void fmi2_log(tarek_instance *m, int error, const char *text) {
  const fmi2CallbackFunctions *callbacks = m->environment;
  if (!callbacks || !callbacks->logger) return;
  if (!error && !m->logging) return; /* errors always; discards when logging is on */
  callbacks->logger(callbacks->componentEnvironment, m->name, error ? fmi2Error : fmi2Discard,
                    error ? "logStatusError" : "logStatusDiscard", "%s", text);
}

/* ---------------------------------------------------------------- life cycle */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
  (void)location; (void)visible;
  tarek_instance *m = tarek_new(name);
  if (!m) return NULL;
  _Static_assert(sizeof(fmi2CallbackFunctions) <= sizeof(m->storage), "room for the callbacks");
  if (functions) memcpy(m->storage, functions, sizeof(fmi2CallbackFunctions));
  m->environment = m->storage;
  m->log = fmi2_log;
  m->logging = logging;
  m->model_exchange = type == fmi2ModelExchange;
  if (type != fmi2CoSimulation && !(m->model_exchange && TAREK_CONTINUOUS_STATES > 0)) {
    say(m, 1, "this tarek FMU is a co-simulation FMU only (the plant FMU is also Model Exchange)");
    tarek_free(m);
    return NULL;
  }
  if (!guid || strcmp(guid, TAREK_GUID) != 0) {
    say(m, 1, "wrong GUID %s (this FMU is %s)", guid ? guid : "(null)", TAREK_GUID);
    tarek_free(m);
    return NULL;
  }
  return m;
}

void fmi2FreeInstance(fmi2Component c) {
  tarek_free(c);
}

/* every function below starts here: a null instance, or a call in a state its mask does not
 * allow, is fmi2Error (with "Illegal call sequence" and the function's name through the logger) */
#define BEGIN(mask, name)                                        \
  tarek_instance *m = c;                                         \
  if (!m || !tarek_allowed(m, (mask), name)) return fmi2Error;

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
  (void)n; (void)categories;
  BEGIN(TAREK_ANY_STATE, "fmi2SetDebugLogging")
  ((tarek_instance *)c)->logging = on;
  return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
  (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
  BEGIN(TAREK_INSTANTIATED, "fmi2SetupExperiment")
  m->d.time = start;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  BEGIN(TAREK_INSTANTIATED, "fmi2EnterInitializationMode")
  m->state = TAREK_INITIALIZATION;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  BEGIN(TAREK_INITIALIZATION, "fmi2ExitInitializationMode")
  m->d.initialized = 1;
  m->state = m->model_exchange ? TAREK_EVENT_MODE : TAREK_STEP_MODE;
  tarek_model_event(m);
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  BEGIN(TAREK_RUNNING, "fmi2Terminate")
  m->state = TAREK_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  BEGIN(TAREK_ANY_STATE, "fmi2Reset")
  set_defaults(m);
  m->state = TAREK_INSTANTIATED;
  return fmi2OK;
}

/* ---------------------------------------------------------------- variables */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
  BEGIN(TAREK_READABLE, "fmi2GetReal")
  return tarek_get_reals(m, vr, nvr, value, -1, "fmi2GetReal") ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
  BEGIN(TAREK_SETTABLE, "fmi2SetReal")
  return tarek_set_reals(m, vr, nvr, value, "fmi2SetReal") ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
  BEGIN(TAREK_READABLE, "fmi2GetBoolean")
  for (size_t j = 0; j < nvr; ++j) {
    if (tarek_boolean(m, vr[j], 0, "fmi2GetBoolean")) return fmi2Error;
    value[j] = m->d.use_reference;
  }
  return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
  BEGIN(TAREK_BEFORE_RUN, "fmi2SetBoolean (use_reference_inputs is a fixed parameter)")
  for (size_t j = 0; j < nvr; ++j) {
    if (tarek_boolean(m, vr[j], 0, "fmi2SetBoolean")) return fmi2Error;
    m->d.use_reference = value[j] ? 1 : 0;
  }
  return fmi2OK;
}

static fmi2Status no_variables(fmi2Component c, const char *what, size_t nvr) {
  if (!c) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  say(c, 1, "%s: this FMU has no such variables", what);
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
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
  (void)no_set_prior;
  BEGIN(TAREK_STEP_MODE, "fmi2DoStep")
  return tarek_step(m, t, h) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
  BEGIN(TAREK_STEP_MODE, "fmi2CancelStep")
  say(m, 1, "fmi2CancelStep: doStep never runs asynchronously here");
  return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
  (void)s;
  BEGIN(TAREK_STEP_MODE | TAREK_TERMINATED | TAREK_ERROR, "fmi2GetStatus")
  *value = m->state == TAREK_ERROR ? fmi2Error : fmi2OK;
  return fmi2OK;
}
/* the status kinds these FMUs do not have (doStep never runs asynchronously) */
static fmi2Status no_status(fmi2Component c, const char *function) {
  if (c) say(c, 0, "%s: no such status (only fmi2LastSuccessfulTime, by fmi2GetRealStatus)", function);
  return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
  BEGIN(TAREK_STEP_MODE | TAREK_TERMINATED | TAREK_ERROR, "fmi2GetRealStatus")
  if (s != fmi2LastSuccessfulTime) return no_status(c, "fmi2GetRealStatus");
  if (tarek_null(m, value, "fmi2GetRealStatus", "value")) return fmi2Error;
  *value = m->d.time;
  return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
  (void)s; (void)value;
  return no_status(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
  (void)s; (void)value;
  return no_status(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
  (void)s; (void)value;
  return no_status(c, "fmi2GetStringStatus");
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
  if (c) say(c, 1, "fmi2GetDirectionalDerivative is not provided");
  return fmi2Error;
}

/* ---------------------------------------------------------------- Model Exchange */
/* as BEGIN, and the instance must be a Model Exchange one */
#define BEGIN_ME(mask, name) \
  BEGIN(mask, name)          \
  if (!tarek_is_me(m, name)) return fmi2Error;

fmi2Status fmi2EnterEventMode(fmi2Component c) {
  BEGIN_ME(TAREK_EVENT_MODE | TAREK_CONTINUOUS_TIME_MODE, "fmi2EnterEventMode")
  m->state = TAREK_EVENT_MODE;
  return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
  BEGIN_ME(TAREK_EVENT_MODE, "fmi2NewDiscreteStates")
  if (tarek_null(m, info, "fmi2NewDiscreteStates", "info")) return fmi2Error;
  info->nextEventTimeDefined = tarek_me_update(m, &info->nextEventTime) ? fmi2True : fmi2False;
  info->newDiscreteStatesNeeded = fmi2False;
  info->terminateSimulation = fmi2False;
  info->nominalsOfContinuousStatesChanged = fmi2False;
  info->valuesOfContinuousStatesChanged = fmi2False;
  return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
  BEGIN_ME(TAREK_EVENT_MODE, "fmi2EnterContinuousTimeMode")
  m->state = TAREK_CONTINUOUS_TIME_MODE;
  return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior, fmi2Boolean *enter_event_mode,
                                       fmi2Boolean *terminate) {
  (void)no_set_prior;
  BEGIN_ME(TAREK_CONTINUOUS_TIME_MODE, "fmi2CompletedIntegratorStep")
  if (enter_event_mode) *enter_event_mode = fmi2False;
  if (terminate) *terminate = fmi2False;
  return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
  BEGIN_ME(TAREK_EVENT_MODE | TAREK_CONTINUOUS_TIME_MODE, "fmi2SetTime")
  m->d.time = time;
  return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
  BEGIN_ME(TAREK_CONTINUOUS_TIME_MODE, "fmi2SetContinuousStates")
  return tarek_me_set_states(m, x, nx, "fmi2SetContinuousStates") ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
  BEGIN_ME(TAREK_READABLE, "fmi2GetDerivatives")
  return tarek_me_derivatives(m, dx, nx, "fmi2GetDerivatives") ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
  (void)z;
  BEGIN_ME(TAREK_READABLE, "fmi2GetEventIndicators")
  return tarek_miscounted(m, nz, 0, "fmi2GetEventIndicators", "event indicators") ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
  BEGIN_ME(TAREK_READABLE, "fmi2GetContinuousStates")
  return tarek_me_get_states(m, x, nx, "fmi2GetContinuousStates") ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t nx) {
  BEGIN_ME(TAREK_READABLE, "fmi2GetNominalsOfContinuousStates")
  return tarek_me_nominals(m, nominals, nx, "fmi2GetNominalsOfContinuousStates") ? fmi2Error : fmi2OK;
}

/* ---------------------------------------------------------------- FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
  BEGIN(TAREK_STATEFUL, "fmi2GetFMUstate")
  if (tarek_null(m, state, "fmi2GetFMUstate", "state")) return fmi2Error;
  return tarek_state_get(m, state) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
  BEGIN(TAREK_STATEFUL, "fmi2SetFMUstate")
  if (tarek_null(m, state, "fmi2SetFMUstate", "state")) return fmi2Error;
  return tarek_state_set(m, state) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
  BEGIN(TAREK_ANY_STATE, "fmi2FreeFMUstate")
  if (tarek_null(m, state, "fmi2FreeFMUstate", "state")) return fmi2Error;
  return tarek_state_free(m, state) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
  (void)state;
  BEGIN(TAREK_STATEFUL, "fmi2SerializedFMUstateSize")
  *size = tarek_state_size();
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
  BEGIN(TAREK_STATEFUL, "fmi2SerializeFMUstate")
  return tarek_state_serialize(m, state, (unsigned char *)bytes, size) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
  BEGIN(TAREK_STATEFUL, "fmi2DeSerializeFMUstate")
  if (tarek_null(m, state, "fmi2DeSerializeFMUstate", "state")) return fmi2Error;
  return tarek_state_deserialize(m, (const unsigned char *)bytes, size, state) ? fmi2Error : fmi2OK;
}

