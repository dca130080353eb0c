/* FMI 2.0 Co-Simulation and Model Exchange layer over a model exported by tea_cosim's build.
 *
 * The build generates model.c (CasADi code for rhs, algebraics, checks, and their Model Exchange forms) and
 * model_info.h (sizes, value references, start values, bounds). As a Co-Simulation slave, this file
 * integrates rhs with a fixed-step classical Runge-Kutta scheme inside fmi2DoStep. Inputs are held over a step
 * unless fmi2SetRealInputDerivatives gave their first derivatives, in which case they are extrapolated
 * linearly; the derivatives apply to one step only and are then cleared.
 *
 * As a Model Exchange model it hands rhs to the importer's integrator. Every relation of states or inputs in
 * the model (the flags' thresholds, the end of the load path, the onset of slip and damage) is an event
 * indicator: between events the relations keep the values they had at the last event (rhs_frozen,
 * algebraics_frozen), so the right-hand side is smooth for the integrator and the Boolean flags, which are
 * discrete, change only at events; the importer's root finder locates each crossing and fmi2NewDiscreteStates
 * takes the new values.
 *
 * Every function checks the FMI 2.0 state machine (the masks follow the standard's tables, section 3.2.3 and
 * 4.2.4) and returns fmi2Error with a logged message when it is called outside it.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_info.h"

typedef long long casadi_int_t;
int tea_rhs(const double **arg, double **res, casadi_int_t *iw, double *w, int mem);
int tea_algebraics(const double **arg, double **res, casadi_int_t *iw, double *w, int mem);
int tea_checks(const double **arg, double **res, casadi_int_t *iw, double *w, int mem);
int tea_rhs_frozen(const double **arg, double **res, casadi_int_t *iw, double *w, int mem);
int tea_algebraics_frozen(const double **arg, double **res, casadi_int_t *iw, double *w, int mem);
int tea_events(const double **arg, double **res, casadi_int_t *iw, double *w, int mem);

#define N_Z_ALLOC (N_EVENTS > 0 ? N_EVENTS : 1)
/* relative width of the event indicators' hysteresis band (see fmi2GetEventIndicators) */
#define HYSTERESIS 1e-9

/* states of the FMI 2.0 state machine, as bits so that each function's allowed states are one mask */
enum {
    S_INSTANTIATED = 1 << 0,
    S_INIT = 1 << 1,
    S_STEP_COMPLETE = 1 << 2, /* Co-Simulation */
    S_EVENT = 1 << 3,         /* Model Exchange */
    S_CONTINUOUS = 1 << 4,    /* Model Exchange */
    S_TERMINATED = 1 << 5,
    S_ERROR = 1 << 6
};
#define ANY_STATE (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_EVENT | S_CONTINUOUS | S_TERMINATED | S_ERROR)
#define M_GET (S_INIT | S_STEP_COMPLETE | S_EVENT | S_CONTINUOUS | S_TERMINATED | S_ERROR)
#define M_SET_REAL (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_EVENT | S_CONTINUOUS)
#define M_TERMINATE (S_STEP_COMPLETE | S_EVENT | S_CONTINUOUS)
#define M_ME_GET (S_INIT | S_EVENT | S_CONTINUOUS | S_TERMINATED | S_ERROR)
#define M_DERIVATIVES (S_EVENT | S_CONTINUOUS | S_TERMINATED | S_ERROR)
#define M_SET_INPUT_DER (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE)

typedef struct {
    const fmi2CallbackFunctions *cb;
    char *name;
    int logging;
    double time;
    double x[N_STATES];
    double u[N_INPUTS];
    double du[N_INPUTS];
    double p[N_PARAMS];
    double alg[N_ALG];
    int alg_valid;
    double mode[N_Z_ALLOC]; /* Model Exchange: the relations' values held since the last event */
    double z[N_Z_ALLOC], mode_now[N_Z_ALLOC], zscale[N_Z_ALLOC];
    double step; /* internal step size */
    int state;   /* one of the S_* bits */
    int model_exchange;
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], xt[N_STATES], ut[N_INPUTS];
    double work[WORK_SIZE];
    casadi_int_t iwork[IWORK_SIZE];
} Instance;

/* Pass the formatted text as the format itself (importers such as ctypes callbacks cannot read varargs),
   with every '%' doubled so that a printf-style logger prints it unchanged. */
static void vlog(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status, const char *category,
                 const char *fmt, va_list ap) {
    char buf[512], esc[1024];
    size_t i, j = 0;
    if (!cb || !cb->logger) return;
    vsnprintf(buf, sizeof buf, fmt, ap);
    for (i = 0; buf[i] && j + 2 < sizeof esc; i++) {
        esc[j++] = buf[i];
        if (buf[i] == '%') esc[j++] = '%';
    }
    esc[j] = 0;
    cb->logger(cb->componentEnvironment, name ? name : "", status, category, esc);
}

static void log_cb(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(cb, name, status, "error", fmt, ap);
    va_end(ap);
}

static void logf_(Instance *m, fmi2Status status, const char *category, const char *fmt, ...) {
    va_list ap;
    if (!m) return;
    if (status == fmi2OK && !m->logging) return;
    va_start(ap, fmt);
    vlog(m->cb, m->name, status, category, fmt, ap);
    va_end(ap);
}

static const char *state_name(int state) {
    switch (state) {
    case S_INSTANTIATED: return "instantiated";
    case S_INIT: return "initialization mode";
    case S_STEP_COMPLETE: return "step complete";
    case S_EVENT: return "event mode";
    case S_CONTINUOUS: return "continuous-time mode";
    case S_TERMINATED: return "terminated";
    default: return "error";
    }
}

/* 1 (and a logged error) when `call` is not allowed in the instance's state or for its interface */
static int invalid(Instance *m, const char *call, int mask, int interface) {
    if (!m) return 1;
    if (interface == 1 && m->model_exchange) {
        logf_(m, fmi2Error, "error", "%s: a Co-Simulation function, called on a Model Exchange instance", call);
        return 1;
    }
    if (interface == 2 && !m->model_exchange) {
        logf_(m, fmi2Error, "error", "%s: a Model Exchange function, not allowed for a Co-Simulation instance", call);
        return 1;
    }
    if (!(m->state & mask)) {
        logf_(m, fmi2Error, "error", "%s: not allowed in state '%s' (FMI 2.0 state machine)", call, state_name(m->state));
        return 1;
    }
    return 0;
}
#define CS_ONLY 1
#define ME_ONLY 2
#define BOTH 0

static void eval_rhs(Instance *m, const double *x, const double *u, double *xdot) {
    const double *arg[3] = {x, u, m->p};
    double *res[1] = {xdot};
    tea_rhs(arg, res, m->iwork, m->work, 0);
}

/* Model Exchange: the right-hand side with the relations held at their last event values */
static void eval_rhs_frozen(Instance *m, double *xdot) {
    const double *arg[4] = {m->x, m->u, m->p, m->mode};
    double *res[1] = {xdot};
    tea_rhs_frozen(arg, res, m->iwork, m->work, 0);
}

static void eval_events(Instance *m) {
    const double *arg[4] = {m->x, m->u, m->p, m->mode};
    double *res[3] = {m->z, m->mode_now, m->zscale};
    tea_events(arg, res, m->iwork, m->work, 0);
}

/* Take the relations' current values, iterating because a relation's operands may contain others; returns
   whether any changed. */
static int update_mode(Instance *m) {
    int it, j, changed = 0, again = 1;
    for (it = 0; again && it <= N_EVENTS + 1; it++) {
        eval_events(m);
        again = 0;
        for (j = 0; j < N_EVENTS; j++) {
            if (m->mode_now[j] != m->mode[j]) {
                logf_(m, fmi2OK, "events", "t = %.9g: relation %d becomes %g (indicator %g)", m->time, j,
                      m->mode_now[j], m->z[j]);
                m->mode[j] = m->mode_now[j];
                again = changed = 1;
            }
        }
    }
    if (again) logf_(m, fmi2Warning, "warning", "the relations did not settle in %d event iterations at t = %g", it, m->time);
    if (changed) m->alg_valid = 0;
    return changed;
}

static void update_algebraics(Instance *m) {
    if (m->alg_valid) return;
    if (m->model_exchange) {
        const double *arg[4] = {m->x, m->u, m->p, m->mode};
        double *res[1] = {m->alg};
        tea_algebraics_frozen(arg, res, m->iwork, m->work, 0);
    } else {
        const double *arg[3] = {m->x, m->u, m->p};
        double *res[1] = {m->alg};
        tea_algebraics(arg, res, m->iwork, m->work, 0);
    }
    m->alg_valid = 1;
}

static void set_start(Instance *m) {
    int j;
    memcpy(m->x, STATE_START, sizeof m->x);
    memcpy(m->u, INPUT_START, sizeof m->u);
    memcpy(m->p, PARAM_START, sizeof m->p);
    memset(m->du, 0, sizeof m->du);
    for (j = 0; j < N_Z_ALLOC; j++) m->mode[j] = 1.0;
    m->step = INTERNAL_STEP_START;
    m->time = 0.0;
    m->alg_valid = 0;
    m->state = S_INSTANTIATED;
}

/* ---- value references: see model_info.h ---- */
static double *real_slot(Instance *m, fmi2ValueReference vr) {
    if (vr < VR_INPUT0) return &m->p[vr - VR_PARAM0];
    if (vr < VR_STATE0) return &m->u[vr - VR_INPUT0];
    if (vr < VR_ALG0) return &m->x[vr - VR_STATE0];
    if (vr < VR_STEP) { update_algebraics(m); return &m->alg[vr - VR_ALG0]; }
    if (vr == VR_STEP) return &m->step;
    if (vr >= VR_DER0 && vr < VR_DER0 + N_STATES) {
        /* k1 doubles as the derivative buffer outside fmi2DoStep */
        if (m->model_exchange) eval_rhs_frozen(m, m->k1);
        else eval_rhs(m, m->x, m->u, m->k1);
        return &m->k1[vr - VR_DER0];
    }
    return NULL;
}

static fmi2Status unknown_real(Instance *m, const char *call, fmi2ValueReference vr) {
    if (vr >= VR_BOOL0 && vr < VR_BOOL0 + N_BOOLEANS)
        logf_(m, fmi2Error, "error", "%s: value reference %u is the Boolean %s, not a Real", call, vr,
              BOOLEAN_NAMES[vr - VR_BOOL0]);
    else
        logf_(m, fmi2Error, "error", "%s: unknown value reference %u", call, vr);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    Instance *m = (Instance *)c;
    (void)n; (void)cats;
    if (invalid(m, "fmi2SetDebugLogging", ANY_STATE, BOTH)) return fmi2Error;
    m->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String location, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *m;
    (void)location; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) {
        log_cb(functions, instanceName, fmi2Error, "fmi2Instantiate: the callbacks allocateMemory and freeMemory are required");
        return NULL;
    }
    if (!instanceName || !instanceName[0]) {
        log_cb(functions, instanceName, fmi2Error, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        log_cb(functions, instanceName, fmi2Error, "fmi2Instantiate: unknown FMU type %d", (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_cb(functions, instanceName, fmi2Error, "fmi2Instantiate: GUID %s does not match the binary's %s",
               fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }
    m = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (!m) {
        log_cb(functions, instanceName, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    m->cb = functions;
    m->name = (char *)functions->allocateMemory(strlen(instanceName) + 1, 1);
    if (m->name) strcpy(m->name, instanceName);
    m->logging = loggingOn;
    m->model_exchange = fmuType == fmi2ModelExchange;
    set_start(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return;
    void (*release)(void *) = m->cb->freeMemory;
    if (m->name) release(m->name);
    release(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    Instance *m = (Instance *)c;
    (void)tolDefined; (void)tol;
    if (invalid(m, "fmi2SetupExperiment", S_INSTANTIATED, BOTH)) return fmi2Error;
    if (!isfinite(start) || (stopDefined && !(stop >= start))) {
        logf_(m, fmi2Error, "error", "fmi2SetupExperiment: startTime %g and stopTime %g must be finite, stopTime >= startTime",
              start, stop);
        return fmi2Error;
    }
    m->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2EnterInitializationMode", S_INSTANTIATED, BOTH)) return fmi2Error;
    m->state = S_INIT;
    return fmi2OK;
}

static int step_in_bounds(double h) { return isfinite(h) && h >= INTERNAL_STEP_MIN && h <= INTERNAL_STEP_MAX; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    double ok[N_CHECKS + 1];
    const double *arg[1];
    double *res[1] = {ok};
    int i, failed = 0;
    if (invalid(m, "fmi2ExitInitializationMode", S_INIT, BOTH)) return fmi2Error;
    arg[0] = m->p;
    for (i = 0; i < N_PARAMS; i++) {
        if (!isfinite(m->p[i])) {
            logf_(m, fmi2Error, "error", "parameter %s = %g is not finite", PARAM_NAMES[i], m->p[i]);
            failed = 1;
        } else if (m->p[i] < PARAM_MIN[i] || m->p[i] > PARAM_MAX[i]) {
            logf_(m, fmi2Error, "error", "parameter %s = %g is outside [%g, %g]", PARAM_NAMES[i], m->p[i],
                  PARAM_MIN[i], PARAM_MAX[i]);
            failed = 1;
        }
    }
    if (N_CHECKS > 0) {
        tea_checks(arg, res, m->iwork, m->work, 0);
        for (i = 0; i < N_CHECKS; i++) {
            if (ok[i] < 0.5) {
                logf_(m, fmi2Error, "error", "assertion failed: %s", CHECK_MESSAGES[i]);
                failed = 1;
            }
        }
    }
    if (!step_in_bounds(m->step)) {
        logf_(m, fmi2Error, "error", "internalStepSize = %g s is outside [%g, %g] s", m->step, INTERNAL_STEP_MIN,
              INTERNAL_STEP_MAX);
        failed = 1;
    }
    if (failed) {
        m->state = S_ERROR;
        return fmi2Error;
    }
    m->alg_valid = 0;
    if (m->model_exchange) {
        update_mode(m);
        m->state = S_EVENT;
    } else {
        m->state = S_STEP_COMPLETE;
    }
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2Terminate", M_TERMINATE, BOTH)) return fmi2Error;
    m->state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2Reset", ANY_STATE, BOTH)) return fmi2Error;
    set_start(m);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (invalid(m, "fmi2GetReal", M_GET, BOTH)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        double *slot = real_slot(m, vr[i]);
        if (!slot) return unknown_real(m, "fmi2GetReal", vr[i]);
        value[i] = *slot;
    }
    return fmi2OK;
}

static int real_slot_settable(fmi2ValueReference r) { return r < VR_ALG0 || r == VR_STEP; }

/* FMI 2.0 causality/variability rules: fixed parameters and the states (initial = exact) before the end of
   initialization; inputs in every state that allows fmi2SetReal; computed variables never. */
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    int before_init;
    if (invalid(m, "fmi2SetReal", M_SET_REAL, BOTH)) return fmi2Error;
    before_init = m->state & (S_INSTANTIATED | S_INIT);
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r >= VR_BOOL0 && r < VR_BOOL0 + N_BOOLEANS) return unknown_real(m, "fmi2SetReal", r);
        if (!real_slot_settable(r)) {
            if (r >= VR_ALG0 && (r < VR_STEP || (r >= VR_DER0 && r < VR_DER0 + N_STATES)))
                logf_(m, fmi2Error, "error", "fmi2SetReal: value reference %u is computed by the model and cannot be set", r);
            else
                logf_(m, fmi2Error, "error", "fmi2SetReal: unknown value reference %u", r);
            return fmi2Error;
        }
        if (!isfinite(value[i])) {
            if (r >= VR_INPUT0 && r < VR_STATE0)
                logf_(m, fmi2Error, "error", "fmi2SetReal: input %s = %g is not finite", INPUT_NAMES[r - VR_INPUT0], value[i]);
            else if (r < VR_INPUT0)
                logf_(m, fmi2Error, "error", "fmi2SetReal: parameter %s = %g is not finite", PARAM_NAMES[r - VR_PARAM0], value[i]);
            else if (r < VR_ALG0)
                logf_(m, fmi2Error, "error", "fmi2SetReal: state %s = %g is not finite", STATE_NAMES[r - VR_STATE0], value[i]);
            else
                logf_(m, fmi2Error, "error", "fmi2SetReal: internalStepSize = %g is not finite", value[i]);
            return fmi2Error;
        }
        if (!before_init && r < VR_INPUT0) {
            logf_(m, fmi2Error, "error", "fmi2SetReal: parameter %s is fixed after initialization (state '%s')",
                  PARAM_NAMES[r - VR_PARAM0], state_name(m->state));
            return fmi2Error;
        }
        if (!before_init && r >= VR_STATE0 && r < VR_ALG0) {
            logf_(m, fmi2Error, "error", "fmi2SetReal: state %s can only be set before the end of initialization%s",
                  STATE_NAMES[r - VR_STATE0], m->model_exchange ? " (use fmi2SetContinuousStates)" : "");
            return fmi2Error;
        }
        if (r == VR_STEP) {
            if (!before_init) {
                logf_(m, fmi2Error, "error", "fmi2SetReal: internalStepSize is fixed after initialization (state '%s')",
                      state_name(m->state));
                return fmi2Error;
            }
            if (!step_in_bounds(value[i])) {
                logf_(m, fmi2Error, "error", "fmi2SetReal: internalStepSize = %g s is outside [%g, %g] s", value[i],
                      INTERNAL_STEP_MIN, INTERNAL_STEP_MAX);
                return fmi2Error;
            }
        }
    }
    for (i = 0; i < nvr; i++) *real_slot(m, vr[i]) = value[i];
    m->alg_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (invalid(m, "fmi2GetBoolean", M_GET, BOTH)) return fmi2Error;
    update_algebraics(m);
    for (i = 0; i < nvr; i++) {
        if (vr[i] < VR_BOOL0 || vr[i] >= VR_BOOL0 + N_BOOLEANS) {
            logf_(m, fmi2Error, "error", "fmi2GetBoolean: value reference %u is not a Boolean", vr[i]);
            return fmi2Error;
        }
        value[i] = m->alg[BOOLEAN_ALG_INDEX[vr[i] - VR_BOOL0]] > 0.5 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr; (void)value;
    if (invalid((Instance *)c, "fmi2GetInteger", M_GET, BOTH)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2GetInteger: the model has no Integer variables");
    return fmi2Error;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value;
    if (invalid((Instance *)c, "fmi2GetString", M_GET, BOTH)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2GetString: the model has no String variables");
    return fmi2Error;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr; (void)value;
    if (invalid((Instance *)c, "fmi2SetInteger", M_SET_REAL & ~S_CONTINUOUS, BOTH)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2SetInteger: the model has no Integer variables");
    return fmi2Error;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr; (void)value;
    if (invalid((Instance *)c, "fmi2SetBoolean", M_SET_REAL & ~S_CONTINUOUS, BOTH)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2SetBoolean: the Boolean variables are outputs");
    return fmi2Error;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr; (void)value;
    if (invalid((Instance *)c, "fmi2SetString", M_SET_REAL & ~S_CONTINUOUS, BOTH)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2SetString: the model has no String variables");
    return fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char *call) {
    logf_((Instance *)c, fmi2Error, "error", "%s is not supported by this FMU", call);
    return fmi2Error;
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return unsupported(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; return unsupported(c, "fmi2SerializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; return unsupported(c, "fmi2SerializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)s; (void)b; (void)n; return unsupported(c, "fmi2DeSerializeFMUstate"); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (invalid(m, "fmi2SetRealInputDerivatives", M_SET_INPUT_DER, CS_ONLY)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] < VR_INPUT0 || vr[i] >= VR_STATE0) {
            logf_(m, fmi2Error, "error", "fmi2SetRealInputDerivatives: reference %u is not an input", vr[i]);
            return fmi2Error;
        }
        if (order[i] != 1) {
            logf_(m, fmi2Error, "error", "fmi2SetRealInputDerivatives: only order 1 is supported, got %d", order[i]);
            return fmi2Error;
        }
        if (!isfinite(value[i])) {
            logf_(m, fmi2Error, "error", "fmi2SetRealInputDerivatives: derivative %g is not finite", value[i]);
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; i++) m->du[vr[i] - VR_INPUT0] = value[i];
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

static void inputs_at(Instance *m, double dt, double *ut) {
    int j;
    for (j = 0; j < N_INPUTS; j++) ut[j] = m->u[j] + m->du[j] * dt;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *m = (Instance *)c;
    long n, k;
    int j;
    double hs, tau, substeps;
    (void)noSetPrior;
    if (invalid(m, "fmi2DoStep", S_STEP_COMPLETE, CS_ONLY)) return fmi2Error;
    if (!(h > 0.0) || !isfinite(h)) {
        logf_(m, fmi2Error, "error", "fmi2DoStep: communication step %g must be > 0", h);
        return fmi2Error;
    }
    if (fabs(t - m->time) > 1e-9 * (1.0 + fabs(t))) {
        logf_(m, fmi2Error, "error", "fmi2DoStep: currentCommunicationPoint %.9g differs from the FMU's time %.9g", t, m->time);
        return fmi2Error;
    }
    /* count the substeps in floating point and bound them before any conversion to an integer */
    substeps = ceil(h / m->step - 1e-9);
    if (!(substeps <= MAX_SUBSTEPS)) {
        logf_(m, fmi2Error, "error", "fmi2DoStep: communication step %g s would take %.3g internal steps of %g s "
              "(at most %g); use shorter communication steps", h, substeps, m->step, (double)MAX_SUBSTEPS);
        return fmi2Error;
    }
    n = substeps < 1.0 ? 1 : (long)substeps;
    hs = h / (double)n;
    for (k = 0; k < n; k++) {
        tau = (double)k * hs;
        inputs_at(m, tau, m->ut);
        eval_rhs(m, m->x, m->ut, m->k1);
        for (j = 0; j < N_STATES; j++) m->xt[j] = m->x[j] + 0.5 * hs * m->k1[j];
        inputs_at(m, tau + 0.5 * hs, m->ut);
        eval_rhs(m, m->xt, m->ut, m->k2);
        for (j = 0; j < N_STATES; j++) m->xt[j] = m->x[j] + 0.5 * hs * m->k2[j];
        eval_rhs(m, m->xt, m->ut, m->k3);
        for (j = 0; j < N_STATES; j++) m->xt[j] = m->x[j] + hs * m->k3[j];
        inputs_at(m, tau + hs, m->ut);
        eval_rhs(m, m->xt, m->ut, m->k4);
        for (j = 0; j < N_STATES; j++) m->x[j] += hs / 6.0 * (m->k1[j] + 2.0 * m->k2[j] + 2.0 * m->k3[j] + m->k4[j]);
    }
    m->alg_valid = 0;
    for (j = 0; j < N_STATES; j++) {
        if (!isfinite(m->x[j])) {
            logf_(m, fmi2Error, "error", "fmi2DoStep: state %s became %g at t = %g", STATE_NAMES[j], m->x[j], t + h);
            m->state = S_ERROR;
            return fmi2Error;
        }
    }
    /* inputs at the end of the step are the extrapolated ones; their derivatives applied to this step only */
    inputs_at(m, h, m->u);
    memset(m->du, 0, sizeof m->du);
    m->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    if (invalid((Instance *)c, "fmi2CancelStep", S_STEP_COMPLETE, CS_ONLY)) return fmi2Error;
    return unsupported(c, "fmi2CancelStep (fmi2DoStep is synchronous)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2GetRealStatus", S_STEP_COMPLETE | S_TERMINATED | S_ERROR, CS_ONLY)) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = m->time; return fmi2OK; }
    return unsupported(c, "fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}

/* ---- Model Exchange ---- */
fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2EnterEventMode", S_EVENT | S_CONTINUOUS, ME_ONLY)) return fmi2Error;
    m->state = S_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2NewDiscreteStates", S_EVENT, ME_ONLY)) return fmi2Error;
    /* the relations are the only discrete state; update_mode iterates them to a fixed point itself */
    update_mode(m);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2EnterContinuousTimeMode", S_EVENT, ME_ONLY)) return fmi2Error;
    m->state = S_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    Instance *m = (Instance *)c;
    int j;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (invalid(m, "fmi2CompletedIntegratorStep", S_CONTINUOUS, ME_ONLY)) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    for (j = 0; j < N_STATES; j++) {
        if (!isfinite(m->x[j])) {
            logf_(m, fmi2Error, "error", "fmi2CompletedIntegratorStep: state %s is %g at t = %g", STATE_NAMES[j],
                  m->x[j], m->time);
            m->state = S_ERROR;
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2SetTime", S_EVENT | S_CONTINUOUS, ME_ONLY)) return fmi2Error;
    if (!isfinite(time)) {
        logf_(m, fmi2Error, "error", "fmi2SetTime: time %g is not finite", time);
        return fmi2Error;
    }
    m->time = time;
    m->alg_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    size_t j;
    if (invalid(m, "fmi2SetContinuousStates", S_CONTINUOUS, ME_ONLY)) return fmi2Error;
    if (nx != N_STATES) {
        logf_(m, fmi2Error, "error", "fmi2SetContinuousStates: expected %d states, got %zu", N_STATES, nx);
        return fmi2Error;
    }
    for (j = 0; j < nx; j++) {
        if (!isfinite(x[j])) {
            logf_(m, fmi2Error, "error", "fmi2SetContinuousStates: state %s = %g is not finite", STATE_NAMES[j], x[j]);
            return fmi2Error;
        }
    }
    memcpy(m->x, x, sizeof m->x);
    m->alg_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2GetContinuousStates", M_ME_GET, ME_ONLY)) return fmi2Error;
    if (nx != N_STATES) {
        logf_(m, fmi2Error, "error", "fmi2GetContinuousStates: expected %d states, got %zu", N_STATES, nx);
        return fmi2Error;
    }
    memcpy(x, m->x, sizeof m->x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    Instance *m = (Instance *)c;
    if (invalid(m, "fmi2GetDerivatives", M_DERIVATIVES, ME_ONLY)) return fmi2Error;
    if (nx != N_STATES) {
        logf_(m, fmi2Error, "error", "fmi2GetDerivatives: expected %d states, got %zu", N_STATES, nx);
        return fmi2Error;
    }
    eval_rhs_frozen(m, derivatives);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    Instance *m = (Instance *)c;
    size_t j;
    if (invalid(m, "fmi2GetEventIndicators", M_ME_GET, ME_ONLY)) return fmi2Error;
    if (ni != N_EVENTS) {
        logf_(m, fmi2Error, "error", "fmi2GetEventIndicators: the model has %d event indicators, asked for %zu", N_EVENTS, ni);
        return fmi2Error;
    }
    if (ni == 0) return fmi2OK;
    eval_events(m);
    /* hysteresis: a relation held true (z < 0) is reported to cross at z = +eps, one held false at z = -eps,
       so that at the root the importer locates the relation has already changed when fmi2NewDiscreteStates
       evaluates it (a root located a rounding error short of z = 0 would otherwise be lost) */
    for (j = 0; j < N_EVENTS; j++) {
        double eps = HYSTERESIS * (1.0 + m->zscale[j]);
        eventIndicators[j] = m->mode[j] > 0.5 ? m->z[j] - eps : m->z[j] + eps;
    }
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    Instance *m = (Instance *)c;
    size_t j;
    if (invalid(m, "fmi2GetNominalsOfContinuousStates", S_INSTANTIATED | M_DERIVATIVES, ME_ONLY)) return fmi2Error;
    if (nx != N_STATES) {
        logf_(m, fmi2Error, "error", "fmi2GetNominalsOfContinuousStates: expected %d states, got %zu", N_STATES, nx);
        return fmi2Error;
    }
    for (j = 0; j < nx; j++) x_nominal[j] = 1.0;
    return fmi2OK;
}
