/* tarek's FMI 3.0 wrapper (co-simulation; Model Exchange for the plant): the FMI 3 API on the
 * shared core (fmu_core.h), the same for every FMU, written against the standard headers.
 * Semantics as fmi2.c: a pipeline doStep(t, h) takes every control sample of [t, t + h) with the
 * inputs held, a plant doStep integrates to t + h; a Model Exchange plant gives its derivatives
 * to the importer's solver and its event segments as time events; every function checks the
 * lifecycle state. Failures return fmi3Error with
 * a message through logMessage. The Boolean use_reference_inputs has value reference TAREK_NVR
 * and the independent variable time the next one (FMI 3 value references are unique across
 * types). Functions of other interfaces and types return fmi3Error. */
#include "fmi3Functions.h"
#include "fmu_core.h"

/* the independent variable time: after the Reals and (pipeline) the Boolean */
#define TAREK_TIME_VR (TAREK_NVR + TAREK_PIPELINE)

static void fmi3_log(tarek_instance *m, int error, const char *text) {
  fmi3LogMessageCallback log = (fmi3LogMessageCallback)m->logger;
  if (!error && !m->logging) return; /* errors always; discards when logging is on */
  if (log) log(m->environment, error ? fmi3Error : fmi3Discard, error ? "logStatusError" : "logStatusDiscard", text);
}

static fmi3Status unsupported(fmi3Instance instance, const char *what) {
  if (instance) say(instance, 1, "%s is not provided by this co-simulation FMU", what);
  return fmi3Error;
}

/* every function below starts here: a null instance, or a call in a state its mask does not
 * allow, is fmi3Error (with "Illegal call sequence" and the function's name through the logger) */
#define BEGIN(mask, name)                                        \
  tarek_instance *m = instance;                                  \
  if (!m || !tarek_allowed(m, (mask), name)) return fmi3Error;

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String categories[]) {
  (void)n; (void)categories;
  BEGIN(TAREK_ANY_STATE, "fmi3SetDebugLogging")
  m->logging = on;
  return fmi3OK;
}

/* a new instance of the FMU with instantiation token ``token`` (NULL, with a message, if it is not this FMU's) */
static tarek_instance *instantiate(fmi3String name, fmi3String token, fmi3Boolean logging,
                                   fmi3InstanceEnvironment environment, fmi3LogMessageCallback log, int model_exchange) {
  tarek_instance *m = tarek_new(name);
  if (!m) {
    if (log) log(environment, fmi3Error, "logStatusError", "out of memory");
    return NULL;
  }
  m->environment = environment;
  m->logger = (void *)log;
  m->log = fmi3_log;
  m->logging = logging;
  m->model_exchange = model_exchange;
  if (!token || strcmp(token, TAREK_GUID) != 0) {
    say(m, 1, "wrong instantiation token %s (this FMU is %s)", token ? token : "(null)", TAREK_GUID);
    tarek_free(m);
    return NULL;
  }
  return m;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean event_mode, fmi3Boolean early_return,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment environment, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update) {
  (void)resources; (void)visible; (void)early_return; (void)required; (void)n_required; (void)update;
  if (event_mode) {
    if (log) log(environment, fmi3Error, "logStatusError", "tarek co-simulation FMUs do not use event mode");
    return NULL;
  }
  return instantiate(name, token, logging, environment, log, 0);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment environment, fmi3LogMessageCallback log) {
  (void)resources; (void)visible;
  if (TAREK_CONTINUOUS_STATES == 0) {
    if (log) log(environment, fmi3Error, "logStatusError", "this tarek FMU is co-simulation only (the plant FMU is also Model Exchange)");
    return NULL;
  }
  return instantiate(name, token, logging, environment, log, 1);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                               fmi3Boolean logging, fmi3InstanceEnvironment environment,
                                               fmi3LogMessageCallback log, fmi3ClockUpdateCallback clock,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
  (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)clock; (void)lock; (void)unlock;
  if (log) log(environment, fmi3Error, "logStatusError", "tarek FMUs are co-simulation FMUs only");
  return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { tarek_free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
  (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
  BEGIN(TAREK_INSTANTIATED, "fmi3EnterInitializationMode")
  m->d.time = start;
  m->state = TAREK_INITIALIZATION;
  return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
  BEGIN(TAREK_INITIALIZATION, "fmi3ExitInitializationMode")
  m->d.initialized = 1;
  /* co-simulation has no event mode and goes straight to step mode; Model Exchange to event mode */
  m->state = m->model_exchange ? TAREK_EVENT_MODE : TAREK_STEP_MODE;
  tarek_model_event(m);
  return fmi3OK;
}

/* only from event mode, which these FMUs do not have */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
  BEGIN(0, "fmi3EnterStepMode")
  return fmi3Error;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
  BEGIN(TAREK_RUNNING, "fmi3Terminate")
  m->state = TAREK_TERMINATED;
  return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
  BEGIN(TAREK_ANY_STATE, "fmi3Reset")
  set_defaults(m);
  m->state = TAREK_INSTANTIATED;
  return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t n_values) {
  BEGIN(TAREK_READABLE, "fmi3GetFloat64")
  if (tarek_sizes_differ(m, n_values, nvr, "fmi3GetFloat64")) return fmi3Error;
  return tarek_get_reals(m, vr, nvr, values, TAREK_TIME_VR, "fmi3GetFloat64") ? fmi3Error : fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t n_values) {
  BEGIN(TAREK_SETTABLE, "fmi3SetFloat64")
  if (tarek_sizes_differ(m, n_values, nvr, "fmi3SetFloat64")) return fmi3Error;
  return tarek_set_reals(m, vr, nvr, values, "fmi3SetFloat64") ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t n_values) {
  BEGIN(TAREK_READABLE, "fmi3GetBoolean")
  if (tarek_sizes_differ(m, n_values, nvr, "fmi3GetBoolean")) return fmi3Error;
  for (size_t j = 0; j < nvr; ++j) {
    if (tarek_boolean(m, vr[j], TAREK_NVR, "fmi3GetBoolean")) return fmi3Error;
    values[j] = m->d.use_reference != 0;
  }
  return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean values[],
                          size_t n_values) {
  BEGIN(TAREK_BEFORE_RUN, "fmi3SetBoolean (use_reference_inputs is a fixed parameter)")
  if (tarek_sizes_differ(m, n_values, nvr, "fmi3SetBoolean")) return fmi3Error;
  for (size_t j = 0; j < nvr; ++j) {
    if (tarek_boolean(m, vr[j], TAREK_NVR, "fmi3SetBoolean")) return fmi3Error;
    m->d.use_reference = values[j] ? 1 : 0;
  }
  return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time) {
  (void)no_set_prior;
  BEGIN(TAREK_STEP_MODE, "fmi3DoStep")
  if (event_handling_needed) *event_handling_needed = fmi3False;
  if (terminate) *terminate = fmi3False;
  if (early_return) *early_return = fmi3False;
  int failed = tarek_step(m, t, h);
  if (last_successful_time) *last_successful_time = failed ? t : t + h;
  return failed ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
  BEGIN(TAREK_STATEFUL, "fmi3GetFMUState")
  if (tarek_null(m, state, "fmi3GetFMUState", "state")) return fmi3Error;
  return tarek_state_get(m, state) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
  BEGIN(TAREK_STATEFUL, "fmi3SetFMUState")
  if (tarek_null(m, state, "fmi3SetFMUState", "state")) return fmi3Error;
  return tarek_state_set(m, state) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
  BEGIN(TAREK_ANY_STATE, "fmi3FreeFMUState")
  if (tarek_null(m, state, "fmi3FreeFMUState", "state")) return fmi3Error;
  return tarek_state_free(m, state) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
  (void)state;
  BEGIN(TAREK_STATEFUL, "fmi3SerializedFMUStateSize")
  *size = tarek_state_size();
  return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
  BEGIN(TAREK_STATEFUL, "fmi3SerializeFMUState")
  return tarek_state_serialize(m, state, (unsigned char *)bytes, size) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size, fmi3FMUState *state) {
  BEGIN(TAREK_STATEFUL, "fmi3DeserializeFMUState")
  if (tarek_null(m, state, "fmi3DeserializeFMUState", "state")) return fmi3Error;
  return tarek_state_deserialize(m, (const unsigned char *)bytes, size, state) ? fmi3Error : fmi3OK;
}

/* ---------------------------------------------------------------- Model Exchange */
/* as BEGIN, and the instance must be a Model Exchange one */
#define BEGIN_ME(mask, name) \
  BEGIN(mask, name)          \
  if (!tarek_is_me(m, name)) return fmi3Error;

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
  BEGIN_ME(TAREK_EVENT_MODE | TAREK_CONTINUOUS_TIME_MODE, "fmi3EnterEventMode")
  m->state = TAREK_EVENT_MODE;
  return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *update_again, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_time_defined, fmi3Float64 *next_time) {
  BEGIN_ME(TAREK_EVENT_MODE, "fmi3UpdateDiscreteStates")
  double t = 0.0;
  int defined = tarek_me_update(m, &t);
  if (update_again) *update_again = fmi3False;
  if (terminate) *terminate = fmi3False;
  if (nominals_changed) *nominals_changed = fmi3False;
  if (values_changed) *values_changed = fmi3False;
  if (next_time_defined) *next_time_defined = defined ? fmi3True : fmi3False;
  if (next_time && defined) *next_time = t;
  return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
  BEGIN_ME(TAREK_EVENT_MODE, "fmi3EnterContinuousTimeMode")
  m->state = TAREK_CONTINUOUS_TIME_MODE;
  return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean no_set_prior, fmi3Boolean *enter_event_mode,
                                       fmi3Boolean *terminate) {
  (void)no_set_prior;
  BEGIN_ME(TAREK_CONTINUOUS_TIME_MODE, "fmi3CompletedIntegratorStep")
  if (enter_event_mode) *enter_event_mode = fmi3False;
  if (terminate) *terminate = fmi3False;
  return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
  BEGIN_ME(TAREK_EVENT_MODE | TAREK_CONTINUOUS_TIME_MODE, "fmi3SetTime")
  m->d.time = time;
  return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
  BEGIN_ME(TAREK_CONTINUOUS_TIME_MODE, "fmi3SetContinuousStates")
  return tarek_me_set_states(m, x, nx, "fmi3SetContinuousStates") ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
  BEGIN_ME(TAREK_READABLE, "fmi3GetContinuousStateDerivatives")
  return tarek_me_derivatives(m, dx, nx, "fmi3GetContinuousStateDerivatives") ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
  (void)z;
  BEGIN_ME(TAREK_READABLE, "fmi3GetEventIndicators")
  return tarek_miscounted(m, nz, 0, "fmi3GetEventIndicators", "event indicators") ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
  BEGIN_ME(TAREK_READABLE, "fmi3GetContinuousStates")
  return tarek_me_get_states(m, x, nx, "fmi3GetContinuousStates") ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nx) {
  BEGIN_ME(TAREK_READABLE, "fmi3GetNominalsOfContinuousStates")
  return tarek_me_nominals(m, nominals, nx, "fmi3GetNominalsOfContinuousStates") ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
  BEGIN(TAREK_ANY_STATE, "fmi3GetNumberOfEventIndicators")
  if (tarek_null(m, n, "fmi3GetNumberOfEventIndicators", "n")) return fmi3Error;
  *n = 0;
  return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
  BEGIN(TAREK_ANY_STATE, "fmi3GetNumberOfContinuousStates")
  if (tarek_null(m, n, "fmi3GetNumberOfContinuousStates", "n")) return fmi3Error;
  *n = m->model_exchange ? TAREK_CONTINUOUS_STATES : 0;
  return fmi3OK;
}

/* ---------------------------------------------------------------- not provided */
/* the typed getters and setters of the types these FMUs do not have */
#define TAREK_NO_GETTER(T)                                                                                 \
  fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                        size_t nValueReferences, fmi3##T values[], size_t nValues) {                       \
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;                            \
    return unsupported(instance, "fmi3Get" #T);                                                            \
  }
#define TAREK_NO_SETTER(T)                                                                                 \
  fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                        size_t nValueReferences, const fmi3##T values[], size_t nValues) {                 \
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;                            \
    return unsupported(instance, "fmi3Set" #T);                                                            \
  }
#define TAREK_NO_TYPE(T) TAREK_NO_GETTER(T) TAREK_NO_SETTER(T)
TAREK_NO_TYPE(Float32)
TAREK_NO_TYPE(Int8)
TAREK_NO_TYPE(UInt8)
TAREK_NO_TYPE(Int16)
TAREK_NO_TYPE(UInt16)
TAREK_NO_TYPE(Int32)
TAREK_NO_TYPE(UInt32)
TAREK_NO_TYPE(Int64)
TAREK_NO_TYPE(UInt64)
TAREK_NO_TYPE(String)
fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
  (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
  return unsupported(instance, "fmi3GetBinary");
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[]) {
  (void)valueReferences; (void)nValueReferences; (void)values;
  return unsupported(instance, "fmi3GetClock");
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
  (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
  return unsupported(instance, "fmi3SetBinary");
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[]) {
  (void)valueReferences; (void)nValueReferences; (void)values;
  return unsupported(instance, "fmi3SetClock");
}
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t* nDependencies) {
  (void)valueReference; (void)nDependencies;
  return unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
  (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
  return unsupported(instance, "fmi3GetVariableDependencies");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity; (void)nSensitivity;
  return unsupported(instance, "fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity; (void)nSensitivity;
  return unsupported(instance, "fmi3GetAdjointDerivative");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
  return unsupported(instance, "fmi3EnterConfigurationMode");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
  return unsupported(instance, "fmi3ExitConfigurationMode");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
  (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
  return unsupported(instance, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
  (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
  return unsupported(instance, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 shifts[]) {
  (void)valueReferences; (void)nValueReferences; (void)shifts;
  return unsupported(instance, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
  (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
  return unsupported(instance, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 intervals[]) {
  (void)valueReferences; (void)nValueReferences; (void)intervals;
  return unsupported(instance, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
  return unsupported(instance, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 shifts[]) {
  (void)valueReferences; (void)nValueReferences; (void)shifts;
  return unsupported(instance, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
  return unsupported(instance, "fmi3SetShiftFraction");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
  return unsupported(instance, "fmi3EvaluateDiscreteStates");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
  (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
  return unsupported(instance, "fmi3GetOutputDerivatives");
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
  (void)clockReference; (void)activationTime;
  return unsupported(instance, "fmi3ActivateModelPartition");
}
