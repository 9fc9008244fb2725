/* The core of tarek's FMI wrappers (fmi2.c, fmi3.c): the instance, its defaults, where each
 * value reference lives and one doStep. Included by exactly one wrapper per FMU. */
#ifndef TAREK_FMU_CORE_H
#define TAREK_FMU_CORE_H

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "loop.h"
#include "model.h"

/* The mutable state: what get/set/serialize FMU state copy. */
typedef struct {
  double time;
  int initialized;
  int use_reference;
  double u[TAREK_NU + 1];  /* inputs */
  double p[TAREK_NP + 1];  /* parameters (runtime parameters of the generated code) */
  double x[TAREK_NX + 1];  /* pipeline: its state vector; plant: q, v */
  double y[TAREK_NY + 1];  /* pipeline: the last step's record; plant: unused */
  int segment;             /* Model Exchange: the plant's event segment in force (a discrete state) */
} tarek_data;

/* The lifecycle (as Reference-FMUs: every FMI function names the states it may be called in).
 * Co-simulation runs in step mode; Model Exchange (the plant) alternates event mode and
 * continuous-time mode. */
enum {
  TAREK_INSTANTIATED = 1 << 0,
  TAREK_INITIALIZATION = 1 << 1,
  TAREK_STEP_MODE = 1 << 2,
  TAREK_TERMINATED = 1 << 3,
  TAREK_ERROR = 1 << 4,
  TAREK_EVENT_MODE = 1 << 5,
  TAREK_CONTINUOUS_TIME_MODE = 1 << 6,
  TAREK_ANY_STATE = (1 << 7) - 1,
  TAREK_RUNNING = TAREK_STEP_MODE | TAREK_EVENT_MODE | TAREK_CONTINUOUS_TIME_MODE,
  /* where values may be read, and where an FMU state may be got, set or (de)serialized */
  TAREK_READABLE = TAREK_INITIALIZATION | TAREK_RUNNING | TAREK_TERMINATED | TAREK_ERROR,
  TAREK_STATEFUL = TAREK_INSTANTIATED | TAREK_READABLE,
  /* inputs and tunable parameters may be set before and during the run; fixed parameters and
   * the plant's start state before it */
  TAREK_SETTABLE = TAREK_INSTANTIATED | TAREK_INITIALIZATION | TAREK_RUNNING,
  TAREK_BEFORE_RUN = TAREK_INSTANTIATED | TAREK_INITIALIZATION,
};

typedef struct tarek_instance tarek_instance;
/* the FMI version's logger: error != 0 for an error message (always logged), else a discarded call's
 * (category logStatusDiscard, logged when logging is on) */
typedef void (*tarek_log_fn)(tarek_instance *m, int error, const char *text);

struct tarek_instance {
  tarek_data d;
  tarek_workspace ws;
  tarek_log_fn log;
  void *environment;        /* FMI 2: the importer's callbacks (a copy in storage); FMI 3: its instance environment */
  void *logger;             /* FMI 3: the importer's log message callback */
  void *storage[8];         /* FMI 2: the copy of fmi2CallbackFunctions */
  char name[256];
  int logging;
  int state;                /* a TAREK_* lifecycle state */
  int model_exchange;       /* instantiated for Model Exchange (else co-simulation) */
  double work[TAREK_MODEL_WORK_SIZE];  /* the model's scratch (model.h says how much) */
  double dx[TAREK_NX + 1];  /* Model Exchange: the derivatives of the state x */
};

/* The model an FMU wraps, in its own file: model_pipeline.c or model_plant.c. */
extern const tarek_work_fn tarek_model_work[];  /* the work sizes of its generated functions */
extern const int tarek_model_functions;         /* how many */
extern const double tarek_model_period;         /* its internal grid: control period, or RK4 step */
/* advance the instance from its time by h > 0 (0: done; 1: an error, already logged) */
int tarek_model_advance(tarek_instance *m, double h);
/* how many internal steps (control samples, RK4 steps) advancing by h > 0 takes, counted in
 * double (it may exceed any integer); and what one is called in messages */
double tarek_model_steps(const tarek_instance *m, double h);
extern const char *const tarek_model_step_name;
/* Model Exchange (a model with TAREK_CONTINUOUS_STATES > 0): the derivatives of x at the instance's
 * time, state and inputs (0: done; 1: an error, already logged); the discrete state in force at
 * the instance's time (an event); the time of the next time event (0: none). */
int tarek_model_derivatives(tarek_instance *m, double *dx);
void tarek_model_event(tarek_instance *m);
int tarek_model_next_event(const tarek_instance *m, double *time);

static inline void say(tarek_instance *m, int error, const char *fmt, ...) {
  if (!m || !m->log) return;
  char text[1024];
  va_list args;
  va_start(args, fmt);
  vsnprintf(text, sizeof text, fmt, args);
  va_end(args);
  m->log(m, error, text);
}

static inline void set_defaults(tarek_instance *m) {
  memset(&m->d, 0, sizeof m->d);
  for (int i = 0; i < TAREK_NU; ++i) m->d.u[i] = TAREK_U0[i];
  for (int i = 0; i < TAREK_NP; ++i) m->d.p[i] = TAREK_P0[i];
  for (int i = 0; i < TAREK_NX; ++i) m->d.x[i] = TAREK_X0[i];
  for (int i = 0; i < TAREK_NY; ++i) m->d.y[i] = TAREK_Y0[i];
}

/* where value reference vr lives (NULL: no real has it); writable: whether it may be set now (inputs
 * and parameters; a plant's state before the run, being its start value) */
static inline double *real_slot(tarek_instance *m, unsigned int vr, int *writable) {
  if (vr >= TAREK_NVR) return NULL;
  int k = TAREK_VR_KIND[vr], i = TAREK_VR_INDEX[vr];
  *writable = k == TAREK_KIND_INPUT || k == TAREK_KIND_PARAMETER ||
              (k == TAREK_KIND_STATE && (m->state & TAREK_BEFORE_RUN));
  switch (k) {
    case TAREK_KIND_INPUT: return &m->d.u[i];
    case TAREK_KIND_PARAMETER: return &m->d.p[i];
    case TAREK_KIND_RECORD: return &m->d.y[i];
    case TAREK_KIND_STATE: return &m->d.x[i];
    case TAREK_KIND_DERIVATIVE: *writable = 0; return &m->dx[i]; /* computed by tarek_get_reals */
    default: return NULL;
  }
}

static inline int finite_all(const double *x, int n) {
  for (int i = 0; i < n; ++i) if (!isfinite(x[i])) return 0;
  return 1;
}

/* Relative tolerance of the time grid: a time within TAREK_GRID_TOL periods of a grid point is on it
 * (masters accumulate t += h and end a run with a leftover of 1e-12 s). */
#define TAREK_GRID_TOL 1e-9

/* The tolerance of a grid of ``period`` at times up to t: TAREK_GRID_TOL periods, and at least a few
 * rounding errors of t, so that a time on the grid is found on it however late (1e-13 s of a 1e-4 s
 * grid is below the resolution of a time past 512 s: a plant at t = k h_p = 1030.0002 s computed
 * floor((t + eps) / h_p) = k - 1, and its doStep failed with "no progress"). */
static inline double tarek_grid_eps(double period, double t) {
  return fmax(TAREK_GRID_TOL * period, 8 * DBL_EPSILON * fabs(t));
}

/* One doStep(t, h) of the FMU (0: done; 1: an error, already logged): t must be the instance's
 * time (the end of the previous step), h > 0. */
static inline int tarek_step(tarek_instance *m, double t, double h) {
  const double period = tarek_model_period;
  if (!(h > 0) || !isfinite(h)) {
    say(m, 1, "doStep: the communication step size must be > 0, got %.17g s", h);
    return 1;
  }
  if (!isfinite(t) || fabs(t - m->d.time) > TAREK_GRID_TOL * fmax(fabs(t), period)) {
    say(m, 1, "doStep: the communication point %.17g s is not the instance's time %.17g s (the end of the "
              "previous step)", t, m->d.time);
    return 1;
  }
  /* the internal steps are counted in an int: a longer step is refused at once, before any work,
   * and the instance is unchanged (it may go on with shorter steps) */
  const double steps = tarek_model_steps(m, h);
  if (!(steps <= INT_MAX)) {
    say(m, 1, "doStep: a step of %.17g s is %.17g %s of %.17g s, more than one call takes (%d)", h, steps,
        tarek_model_step_name, period, INT_MAX);
    return 1;
  }
  if (tarek_model_advance(m, h)) {
    m->state = TAREK_ERROR; /* the run cannot go on: reset, or set an FMU state got before */
    return 1;
  }
  m->d.time = t + h;
  return 0;
}


static inline const char *tarek_state_name(int state) {
  switch (state) {
    case TAREK_INSTANTIATED: return "instantiated";
    case TAREK_INITIALIZATION: return "in initialization mode";
    case TAREK_STEP_MODE: return "in step mode";
    case TAREK_TERMINATED: return "terminated";
    case TAREK_EVENT_MODE: return "in event mode";
    case TAREK_CONTINUOUS_TIME_MODE: return "in continuous-time mode";
    default: return "in error";
  }
}

/* 1 (with a message) when a pointer argument the function needs is NULL */
static inline int tarek_null(tarek_instance *m, const void *p, const char *function, const char *argument) {
  if (p) return 0;
  say(m, 1, "%s: the argument %s is NULL", function, argument);
  return 1;
}

/* 1 (with a message) when an FMI 3 array's size nValues is not its number of value references */
static inline int tarek_sizes_differ(tarek_instance *m, size_t n_values, size_t nvr, const char *function) {
  if (n_values == nvr) return 0;
  say(m, 1, "%s: nValues = %zu for %zu value references (these FMUs have scalar variables only)", function, n_values, nvr);
  return 1;
}

/* 1 when the instance's state is in ``mask``; else 0 with "Illegal call sequence" through the logger. */
static inline int tarek_allowed(tarek_instance *m, int mask, const char *function) {
  if (m->state & mask) return 1;
  say(m, 1, "%s: Illegal call sequence (the instance is %s)", function, tarek_state_name(m->state));
  return 0;
}

/* ---------------------------------------------------------------- values (0: done) */
/* time_vr: the value reference of an independent variable time, or -1 for none */
static inline int tarek_get_reals(tarek_instance *m, const unsigned int *vr, size_t n, double *values, long time_vr,
                           const char *what) {
  int derived = 0; /* the derivatives are computed once per call, when one is asked for */
  for (size_t j = 0; j < n; ++j) {
    if (vr[j] < TAREK_NVR && TAREK_VR_KIND[vr[j]] == TAREK_KIND_DERIVATIVE && !derived) {
      if (!m->model_exchange) tarek_model_event(m); /* co-simulation keeps no discrete state: the one at its time */
      if (tarek_model_derivatives(m, m->dx)) return 1;
      derived = 1;
    }
    int writable;
    double *slot = (long)vr[j] == time_vr ? &m->d.time : real_slot(m, vr[j], &writable);
    if (!slot) { say(m, 1, "%s: no real variable has value reference %u", what, vr[j]); return 1; }
    values[j] = *slot;
  }
  return 0;
}

static inline int tarek_set_reals(tarek_instance *m, const unsigned int *vr, size_t n, const double *values, const char *what) {
  for (size_t j = 0; j < n; ++j) {
    int writable;
    double *slot = real_slot(m, vr[j], &writable);
    if (!slot || !writable) {
      say(m, 1, "%s: value reference %u is not an input or parameter (a plant's q and v: before initialization ends)",
          what, vr[j]);
      return 1;
    }
    if (TAREK_VR_FIXED[vr[j]] && !(m->state & TAREK_BEFORE_RUN)) {
      say(m, 1, "%s: %s (value reference %u) is a fixed parameter: set it before initialization ends", what,
          TAREK_VR_NAME[vr[j]], vr[j]);
      return 1;
    }
    const double low = TAREK_VR_MIN[vr[j]];
    const int positive = TAREK_VR_POSITIVE[vr[j]];
    if (low > -INFINITY && (!(values[j] >= low) || (positive && !(values[j] > low)))) {
      say(m, 1, "%s: %s = %.17g is outside its range (%s %g)", what, TAREK_VR_NAME[vr[j]], values[j],
          positive ? ">" : ">=", low);
      return 1;
    }
  }
  for (size_t j = 0; j < n; ++j) { /* all or nothing: set only once every value is known to be valid */
    int writable;
    *real_slot(m, vr[j], &writable) = values[j];
  }
  return 0;
}

/* the one Boolean, use_reference_inputs, of a pipeline FMU at value reference boolean_vr */
static inline int tarek_boolean(tarek_instance *m, unsigned int vr, unsigned int boolean_vr, const char *what) {
  if (TAREK_PIPELINE && vr == boolean_vr) return 0;
  say(m, 1, "%s: no Boolean variable has value reference %u", what, vr);
  return 1;
}

/* ---------------------------------------------------------------- Model Exchange (0: done) */
/* 1 for a Model Exchange instance; else 0 with a message (a co-simulation instance called it) */
static inline int tarek_is_me(tarek_instance *m, const char *function) {
  if (m->model_exchange) return 1;
  say(m, 1, "%s: a Model Exchange function, and this instance is co-simulation", function);
  return 0;
}

/* 0 when an array has the expected number of entries; else 1 with a message */
static inline int tarek_miscounted(tarek_instance *m, size_t n, size_t expected, const char *function, const char *what) {
  if (n == expected) return 0;
  say(m, 1, "%s: %s: this FMU has %zu, not %zu", function, what, expected, n);
  return 1;
}

/* the continuous states x (TAREK_CONTINUOUS_STATES of them): set, got, their derivatives, nominals */
static inline int tarek_me_set_states(tarek_instance *m, const double *x, size_t nx, const char *function) {
  if (tarek_miscounted(m, nx, TAREK_CONTINUOUS_STATES, function, "continuous states")) return 1;
  memcpy(m->d.x, x, sizeof(double) * nx);
  return 0;
}

static inline int tarek_me_get_states(tarek_instance *m, double *x, size_t nx, const char *function) {
  if (tarek_miscounted(m, nx, TAREK_CONTINUOUS_STATES, function, "continuous states")) return 1;
  memcpy(x, m->d.x, sizeof(double) * nx);
  return 0;
}

static inline int tarek_me_derivatives(tarek_instance *m, double *dx, size_t nx, const char *function) {
  if (tarek_miscounted(m, nx, TAREK_CONTINUOUS_STATES, function, "continuous states")) return 1;
  return nx > 0 && tarek_model_derivatives(m, dx);
}

static inline int tarek_me_nominals(tarek_instance *m, double *nominals, size_t nx, const char *function) {
  if (tarek_miscounted(m, nx, TAREK_CONTINUOUS_STATES, function, "continuous states")) return 1;
  for (size_t i = 0; i < nx; ++i) nominals[i] = 1.0; /* rad and rad/s of order one */
  return 0;
}

/* the event update: the discrete state at the instance's time; 1 and the next time event's time, or 0 */
static inline int tarek_me_update(tarek_instance *m, double *next_time) {
  tarek_model_event(m);
  return tarek_model_next_event(m, next_time);
}

/* ---------------------------------------------------------------- FMU state (0: done) */
/* An FMU state handle: its first field points to itself. fmusim (Reference-FMUs 0.0.39, FMIUtil.c)
 * passes the handle where FreeFMUstate expects the address of the importer's handle variable; with
 * this first field both calls read the handle, so both free it (and a garbage pointer is refused). */
typedef struct tarek_state_handle {
  struct tarek_state_handle *self;
  tarek_data d;
} tarek_state_handle;

/* the handle ``state`` is, or NULL with a message when it is not one of these FMUs' */
static inline tarek_state_handle *tarek_handle(tarek_instance *m, const void *state, const char *function) {
  tarek_state_handle *h = (tarek_state_handle *)state;
  if (h && h->self == h) return h;
  say(m, 1, "%s: %s", function, h ? "not an FMU state of this FMU" : "the FMU state is NULL");
  return NULL;
}

/* the handle to write a state into: *state when the importer passes one back, else a new one (the
 * importer's *state is set); NULL, with a message, when neither can be had */
static inline tarek_state_handle *tarek_writable_handle(tarek_instance *m, void **state, const char *function) {
  tarek_state_handle *h = *state ? tarek_handle(m, *state, function) : malloc(sizeof(tarek_state_handle));
  if (!h) {
    if (!*state) say(m, 1, "out of memory");
    return NULL;
  }
  h->self = h;
  *state = h;
  return h;
}

static inline int tarek_state_get(tarek_instance *m, void **state) {
  tarek_state_handle *h = tarek_writable_handle(m, state, "get FMU state");
  if (!h) return 1;
  h->d = m->d;
  return 0;
}

/* restore a state got by tarek_state_get: the run goes on from it (an error is left behind; Model
 * Exchange stays in its mode, or goes to event mode) */
static inline int tarek_state_set(tarek_instance *m, const void *state) {
  const tarek_state_handle *h = tarek_handle(m, state, "set FMU state");
  if (!h) return 1;
  m->d = h->d;
  if (!m->d.initialized) m->state = TAREK_INSTANTIATED;
  else if (!m->model_exchange) m->state = TAREK_STEP_MODE;
  else if (!(m->state & (TAREK_EVENT_MODE | TAREK_CONTINUOUS_TIME_MODE))) m->state = TAREK_EVENT_MODE;
  return 0;
}

/* free *state and set it to NULL (also when ``state`` is the handle itself: see tarek_state_handle) */
static inline int tarek_state_free(tarek_instance *m, void **state) {
  if (!*state) return 0; /* nothing to free */
  tarek_state_handle *h = tarek_handle(m, *state, "free FMU state");
  if (!h) return 1;
  *state = NULL; /* the importer's variable, or (fmusim) the handle's own first field */
  free(h);
  return 0;
}

static inline size_t tarek_state_size(void) { return sizeof(tarek_data) + sizeof(TAREK_GUID); }

/* the FMU's identity first, so that a state of another FMU is refused */
static inline int tarek_state_serialize(tarek_instance *m, const void *state, unsigned char *bytes, size_t size) {
  const tarek_state_handle *h = tarek_handle(m, state, "serialize FMU state");
  if (!h) return 1;
  if (!bytes || size < tarek_state_size()) {
    say(m, 1, "serialize FMU state: %s", !bytes ? "the bytes are NULL" : "too few bytes");
    return 1;
  }
  memcpy(bytes, TAREK_GUID, sizeof(TAREK_GUID));
  memcpy(bytes + sizeof(TAREK_GUID), &h->d, sizeof(tarek_data));
  return 0;
}

static inline int tarek_state_deserialize(tarek_instance *m, const unsigned char *bytes, size_t size, void **state) {
  if (!bytes || size != tarek_state_size() || memcmp(bytes, TAREK_GUID, sizeof(TAREK_GUID)) != 0) {
    say(m, 1, "serialized state is not one of this FMU's");
    return 1;
  }
  tarek_state_handle *h = tarek_writable_handle(m, state, "deserialize FMU state");
  if (!h) return 1;
  memcpy(&h->d, bytes + sizeof(TAREK_GUID), sizeof(tarek_data));
  return 0;
}

static inline tarek_instance *tarek_new(const char *name) {
  tarek_instance *m = calloc(1, sizeof(tarek_instance));
  if (!m) return NULL;
  snprintf(m->name, sizeof m->name, "%s", name ? name : "tarek");
  if (tarek_allocate(&m->ws, tarek_model_work, tarek_model_functions)) { free(m); return NULL; }
  set_defaults(m);
  m->state = TAREK_INSTANTIATED;
  return m;
}

static inline void tarek_free(tarek_instance *m) {
  if (!m) return;
  tarek_release(&m->ws);
  free(m);
}

#endif
