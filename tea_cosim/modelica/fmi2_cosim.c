/* FMI 2.0 Co-Simulation and Model Exchange layer over a model exported by tea_cosim's build.
 *
 * The build generates model.c (CasADi code for rhs, algebraics, checks) and model_info.h (sizes, value
 * references, start values). As a Co-Simulation slave, this file integrates rhs with a fixed-step classical
 * Runge-Kutta scheme inside fmi2DoStep. Inputs are held over a step unless fmi2SetRealInputDerivatives gave
 * their first derivatives, in which case they are extrapolated linearly; the derivatives apply to one step only
 * and are then cleared. As a Model Exchange model it hands rhs to the importer's integrator. The model is
 * event-free by construction (damage states instead of when-clauses), so it has no event indicators and its
 * event iteration ends at once.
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
    double step; /* internal step size */
    int initialized;
    int model_exchange;
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], xt[N_STATES], ut[N_INPUTS];
    double work[WORK_SIZE];
    casadi_int_t iwork[IWORK_SIZE];
} Instance;

static void logf_(Instance *m, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[512], esc[1024];
    size_t i, j = 0;
    va_list ap;
    if (!m || !m->cb || !m->cb->logger) return;
    if (status == fmi2OK && !m->logging) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* pass the formatted text as the format itself (importers such as ctypes callbacks cannot read
       varargs), with every '%' doubled so that a printf-style logger prints it unchanged */
    for (i = 0; buf[i] && j + 2 < sizeof esc; i++) {
        esc[j++] = buf[i];
        if (buf[i] == '%') esc[j++] = '%';
    }
    esc[j] = 0;
    m->cb->logger(m->cb->componentEnvironment, m->name, status, category, esc);
}

static void eval_rhs(Instance *m, const double *x, const double *u, double *xdot) {
    const double *arg[3] = {x, u, m->p};
    double *res[1] = {xdot};
    tea_rhs(arg, res, m->iwork, m->work, 0);
}

static void update_algebraics(Instance *m) {
    if (m->alg_valid) return;
    const double *arg[3] = {m->x, m->u, m->p};
    double *res[1] = {m->alg};
    tea_algebraics(arg, res, m->iwork, m->work, 0);
    m->alg_valid = 1;
}

static void set_start(Instance *m) {
    memcpy(m->x, STATE_START, sizeof m->x);
    memcpy(m->u, INPUT_START, sizeof m->u);
    memcpy(m->p, PARAM_START, sizeof m->p);
    memset(m->du, 0, sizeof m->du);
    m->step = INTERNAL_STEP_START;
    m->time = 0.0;
    m->alg_valid = 0;
    m->initialized = 0;
}

/* ---- value references: see model_info.h ---- */
static double *real_slot(Instance *m, fmi2ValueReference vr) {
    if (vr < VR_INPUT0) return &m->p[vr - VR_PARAM0];
    if (vr < VR_STATE0) return &m->u[vr - VR_INPUT0];
    if (vr < VR_ALG0) return &m->x[vr - VR_STATE0];
    if (vr < VR_STEP) { update_algebraics(m); return &m->alg[vr - VR_ALG0]; }
    if (vr == VR_STEP) return &m->step;
    if (vr >= VR_DER0 && vr < VR_DER0 + N_STATES) {
        eval_rhs(m, m->x, m->u, m->k1);  /* k1 doubles as the derivative buffer outside fmi2DoStep */
        return &m->k1[vr - VR_DER0];
    }
    return NULL;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Instance *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String location, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)location; (void)visible;
    if (!functions || !functions->allocateMemory) return NULL;
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "error",
                              "fmi2Instantiate: unknown FMU type %d", (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "error",
                              "fmi2Instantiate: GUID %s does not match the binary's %s", fmuGUID ? fmuGUID : "(null)",
                              MODEL_GUID);
        return NULL;
    }
    Instance *m = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (!m) return NULL;
    m->cb = functions;
    m->name = (char *)functions->allocateMemory(strlen(instanceName ? instanceName : "") + 1, 1);
    if (m->name) strcpy(m->name, instanceName ? instanceName : "");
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
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Instance *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    double ok[N_CHECKS + 1];
    const double *arg[1] = {m->p};
    double *res[1] = {ok};
    int i, failed = 0;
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
    if (!(m->step > 0.0) || !isfinite(m->step)) {
        logf_(m, fmi2Error, "error", "internalStepSize = %g must be > 0", m->step);
        failed = 1;
    }
    if (failed) return fmi2Error;
    m->initialized = 1;
    m->alg_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    set_start((Instance *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        double *slot = real_slot(m, vr[i]);
        if (!slot) { logf_(m, fmi2Error, "error", "fmi2GetReal: unknown value reference %u", vr[i]); return fmi2Error; }
        value[i] = *slot;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= VR_ALG0 && vr[i] != VR_STEP) {  /* algebraics and derivatives are computed */
            logf_(m, fmi2Error, "error", "fmi2SetReal: value reference %u cannot be set", vr[i]);
            return fmi2Error;
        }
        if (!isfinite(value[i])) {
            if (vr[i] >= VR_INPUT0 && vr[i] < VR_STATE0)
                logf_(m, fmi2Error, "error", "fmi2SetReal: input %s = %g is not finite", INPUT_NAMES[vr[i] - VR_INPUT0], value[i]);
            else if (vr[i] < VR_INPUT0)
                logf_(m, fmi2Error, "error", "fmi2SetReal: parameter %s = %g is not finite", PARAM_NAMES[vr[i]], value[i]);
            else
                logf_(m, fmi2Error, "error", "fmi2SetReal: value %g for reference %u is not finite", value[i], vr[i]);
            return fmi2Error;
        }
        if (m->initialized && vr[i] < VR_INPUT0) {
            logf_(m, fmi2Error, "error", "fmi2SetReal: parameter %s is fixed after initialization",
                  PARAM_NAMES[vr[i] - VR_PARAM0]);
            return fmi2Error;
        }
        *real_slot(m, vr[i]) = value[i];
    }
    m->alg_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    update_algebraics(m);
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_BOOLEANS) { logf_(m, fmi2Error, "error", "fmi2GetBoolean: unknown value reference %u", vr[i]); return fmi2Error; }
        value[i] = m->alg[BOOLEAN_ALG_INDEX[vr[i]]] > 0.5 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2GetInteger: the model has no Integer variables");
    return fmi2Error;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2GetString: the model has no String variables");
    return fmi2Error;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return fmi2GetInteger(c, vr, nvr, (fmi2Integer *)value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2SetBoolean: the Boolean variables are outputs");
    return fmi2Error;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return fmi2GetString(c, vr, nvr, (fmi2String *)value);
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
        m->du[vr[i] - VR_INPUT0] = value[i];
    }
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
    int n, k, j;
    double hs, tau;
    (void)noSetPrior;
    if (!m->initialized) {
        logf_(m, fmi2Error, "error", "fmi2DoStep called before fmi2ExitInitializationMode");
        return fmi2Error;
    }
    if (!(h > 0.0) || !isfinite(h)) {
        logf_(m, fmi2Error, "error", "fmi2DoStep: communication step %g must be > 0", h);
        return fmi2Error;
    }
    if (fabs(t - m->time) > 1e-9 * (1.0 + fabs(t))) {
        logf_(m, fmi2Error, "error", "fmi2DoStep: currentCommunicationPoint %.9g differs from the FMU's time %.9g", t, m->time);
        return fmi2Error;
    }
    n = (int)ceil(h / m->step - 1e-9);
    if (n < 1) n = 1;
    hs = h / n;
    for (k = 0; k < n; k++) {
        tau = k * hs;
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
    for (j = 0; j < N_STATES; j++) {
        if (!isfinite(m->x[j])) {
            logf_(m, fmi2Error, "error", "fmi2DoStep: state %s became %g at t = %g", STATE_NAMES[j], m->x[j], t + h);
            return fmi2Error;
        }
    }
    /* inputs at the end of the step are the extrapolated ones; their derivatives applied to this step only */
    inputs_at(m, h, m->u);
    memset(m->du, 0, sizeof m->du);
    m->time = t + h;
    m->alg_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s == fmi2LastSuccessfulTime) { *value = ((Instance *)c)->time; return fmi2OK; }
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
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    Instance *m = (Instance *)c;
    int j;
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    for (j = 0; j < N_STATES; j++) {
        if (!isfinite(m->x[j])) {
            logf_(m, fmi2Error, "error", "fmi2CompletedIntegratorStep: state %s is %g at t = %g", STATE_NAMES[j],
                  m->x[j], m->time);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance *m = (Instance *)c;
    m->time = time;
    m->alg_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    size_t j;
    if (nx != N_STATES) {
        logf_(m, fmi2Error, "error", "fmi2SetContinuousStates: expected %d states, got %zu", N_STATES, nx);
        return fmi2Error;
    }
    for (j = 0; j < nx; j++) {
        if (!isfinite(x[j])) {
            logf_(m, fmi2Error, "error", "fmi2SetContinuousStates: state %s = %g is not finite", STATE_NAMES[j], x[j]);
            return fmi2Error;
        }
        m->x[j] = x[j];
    }
    m->alg_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    if (nx != N_STATES) {
        logf_(m, fmi2Error, "error", "fmi2GetContinuousStates: expected %d states, got %zu", N_STATES, nx);
        return fmi2Error;
    }
    memcpy(x, m->x, sizeof m->x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    Instance *m = (Instance *)c;
    if (nx != N_STATES) {
        logf_(m, fmi2Error, "error", "fmi2GetDerivatives: expected %d states, got %zu", N_STATES, nx);
        return fmi2Error;
    }
    eval_rhs(m, m->x, m->u, derivatives);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    if (ni == 0) return fmi2OK;
    logf_((Instance *)c, fmi2Error, "error", "fmi2GetEventIndicators: the model has no event indicators, asked for %zu", ni);
    return fmi2Error;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    size_t j;
    (void)c;
    for (j = 0; j < nx; j++) x_nominal[j] = 1.0;
    return fmi2OK;
}
