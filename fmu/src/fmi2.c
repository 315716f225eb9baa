/* FMI 2.0 glue (Model Exchange and Co-Simulation) for the PneumaticPendulum model.
 *
 * Holds no physics: it checks the calling sequence, moves values in and out of
 * ModelData (model.h), reports errors through the logger and never returns NaN.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define MODEL_GUID "{6f3c9a52-2b1e-4c61-9d0e-5e7a1c4b8f21}"

typedef enum {
    ST_INSTANTIATED = 1, ST_INIT = 2, ST_EVENT = 4, ST_CONT = 8, ST_STEP = 16,
    ST_TERMINATED = 32, ST_ERROR = 64
} Phase;

typedef struct {
    ModelData m;
    fmi2Type type;
    char name[128];
    fmi2CallbackFunctions cb;
    fmi2Boolean logging;
    Phase phase;
} Instance;

/* what get/set FMU state saves */
typedef struct {
    unsigned magic, size;
    ModelData m;
    Phase phase;
} Snapshot;
#define SNAP_MAGIC 0x50504631u /* "PPF1" */

static void logmsg(Instance *c, fmi2Status status, const char *category, const char *fmt,
                   ...) {
    char buf[512], *p;
    va_list ap;
    if (!c || !c->cb.logger) return;
    if (status == fmi2OK && !c->logging) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* pre-formatted: loggers differ in whether they format the message again */
    for (p = buf; *p; p++)
        if (*p == '%') *p = ' ';
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, buf);
}

static fmi2Status fail(Instance *c, const char *fmt, const char *detail) {
    logmsg(c, fmi2Error, "logStatusError", fmt, detail);
    return fmi2Error;
}

/* checks the instance and that the call is allowed in the current phase */
static int bad(Instance *c, const char *fn, unsigned allowed) {
    if (!c) return 1;
    if (!(c->phase & allowed)) {
        logmsg(c, fmi2Error, "logStatusError", "%s: not allowed in the current state%s", fn,
               c->phase == ST_ERROR ? " (an earlier call failed)" : "");
        return 1;
    }
    return 0;
}

#define ANY (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP | ST_TERMINATED | ST_ERROR)
#define RUNNING (ST_EVENT | ST_CONT | ST_STEP)

/* ---- common functions ------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c_, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[]) {
    Instance *c = (Instance *)c_;
    (void)n;
    (void)categories;
    if (bad(c, "fmi2SetDebugLogging", ANY)) return fmi2Error;
    c->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance *c;
    (void)resourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        if (functions->logger) {
            char buf[256];
            snprintf(buf, sizeof buf, "fmi2Instantiate: wrong GUID %.100s, expected %s",
                     guid ? guid : "(null)", MODEL_GUID);
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", buf);
        }
        return NULL;
    }
    c = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (!c) return NULL;
    memset(c, 0, sizeof *c);
    c->cb = *functions;
    c->type = fmuType;
    c->logging = loggingOn;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : "PneumaticPendulum");
    model_set_defaults(&c->m);
    c->phase = ST_INSTANTIATED;
    return c;
}

void fmi2FreeInstance(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (c) c->cb.freeMemory(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c_, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = (Instance *)c_;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (bad(c, "fmi2SetupExperiment", ST_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) return fail(c, "fmi2SetupExperiment: startTime %s", "not finite");
    c->m.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2EnterInitializationMode", ST_INSTANTIATED)) return fmi2Error;
    c->phase = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    char buf[256];
    const char *err;
    if (bad(c, "fmi2ExitInitializationMode", ST_INIT)) return fmi2Error;
    err = model_check(&c->m, buf, sizeof buf);
    if (err) {
        c->phase = ST_ERROR;
        return fail(c, "fmi2ExitInitializationMode: %s", err);
    }
    model_init_modes(&c->m);
    c->phase = (c->type == fmi2ModelExchange) ? ST_EVENT : ST_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2Terminate", RUNNING)) return fmi2Error;
    c->phase = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2Reset", ANY)) return fmi2Error;
    model_set_defaults(&c->m);
    c->phase = ST_INSTANTIATED;
    return fmi2OK;
}

/* ---- values ----------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2GetReal", ST_INSTANTIATED | ST_INIT | RUNNING | ST_TERMINATED))
        return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(c, "fmi2GetReal: %s", "NULL argument");
    for (i = 0; i < nvr; i++) {
        if (model_get_real(&c->m, vr[i], &value[i]) != 0) {
            logmsg(c, fmi2Error, "logStatusError", "fmi2GetReal: unknown value reference %u",
                   vr[i]);
            return fmi2Error;
        }
        if (!isfinite(value[i])) {
            logmsg(c, fmi2Error, "logStatusError",
                   "fmi2GetReal: value reference %u is not finite", vr[i]);
            value[i] = 0.0;
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2GetInteger", ST_INSTANTIATED | ST_INIT | RUNNING | ST_TERMINATED))
        return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(c, "fmi2GetInteger: %s", "NULL argument");
    for (i = 0; i < nvr; i++) {
        int v = 0;
        if (model_get_integer(&c->m, vr[i], &v) != 0) {
            logmsg(c, fmi2Error, "logStatusError",
                   "fmi2GetInteger: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = v;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    Instance *c = (Instance *)c_;
    (void)vr;
    (void)value;
    if (bad(c, "fmi2GetBoolean", ANY & ~ST_ERROR)) return fmi2Error;
    if (nvr) return fail(c, "fmi2GetBoolean: %s", "the model has no Boolean variables");
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    Instance *c = (Instance *)c_;
    (void)vr;
    (void)value;
    if (bad(c, "fmi2GetString", ANY & ~ST_ERROR)) return fmi2Error;
    if (nvr) return fail(c, "fmi2GetString: %s", "the model has no String variables");
    return fmi2OK;
}

static int is_input(unsigned vr) { return vr == vr_u || vr == vr_F_dist || vr == vr_tau_dist; }

fmi2Status fmi2SetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2SetReal", ST_INSTANTIATED | ST_INIT | RUNNING)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(c, "fmi2SetReal: %s", "NULL argument");
    for (i = 0; i < nvr; i++) {
        int before_init = c->phase & (ST_INSTANTIATED | ST_INIT);
        int rc;
        if (is_input(vr[i]) && !isfinite(value[i])) {
            logmsg(c, fmi2Error, "logStatusError",
                   "fmi2SetReal: input (value reference %u) must be finite, got %g", vr[i],
                   value[i]);
            return fmi2Error;
        }
        if (!before_init && !is_input(vr[i])) {
            logmsg(c, fmi2Error, "logStatusError",
                   "fmi2SetReal: value reference %u can only be set before initialisation "
                   "ends (parameters are fixed, states are set by their start values)",
                   vr[i]);
            return fmi2Error;
        }
        rc = model_set_real(&c->m, vr[i], value[i]);
        if (rc != 0) {
            logmsg(c, fmi2Error, "logStatusError", "fmi2SetReal: value reference %u %s",
                   vr[i], rc == -1 ? "is unknown" : "is not settable (calculated)");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2SetInteger", ST_INSTANTIATED | ST_INIT)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(c, "fmi2SetInteger: %s", "NULL argument");
    for (i = 0; i < nvr; i++) {
        int rc = model_set_integer(&c->m, vr[i], value[i]);
        if (rc != 0) {
            logmsg(c, fmi2Error, "logStatusError", "fmi2SetInteger: value reference %u %s",
                   vr[i], rc == -1 ? "is unknown" : "is not settable (calculated)");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    Instance *c = (Instance *)c_;
    (void)vr;
    (void)value;
    if (bad(c, "fmi2SetBoolean", ANY & ~ST_ERROR)) return fmi2Error;
    if (nvr) return fail(c, "fmi2SetBoolean: %s", "the model has no Boolean variables");
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    Instance *c = (Instance *)c_;
    (void)vr;
    (void)value;
    if (bad(c, "fmi2SetString", ANY & ~ST_ERROR)) return fmi2Error;
    if (nvr) return fail(c, "fmi2SetString: %s", "the model has no String variables");
    return fmi2OK;
}

/* ---- FMU state -------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c_, fmi2FMUstate *state) {
    Instance *c = (Instance *)c_;
    Snapshot *s;
    if (bad(c, "fmi2GetFMUstate", ANY & ~ST_ERROR)) return fmi2Error;
    if (!state) return fail(c, "fmi2GetFMUstate: %s", "NULL argument");
    s = (Snapshot *)*state;
    if (!s) {
        s = (Snapshot *)c->cb.allocateMemory(1, sizeof(Snapshot));
        if (!s) return fail(c, "fmi2GetFMUstate: %s", "out of memory");
    }
    s->magic = SNAP_MAGIC;
    s->size = (unsigned)sizeof(Snapshot);
    s->m = c->m;
    s->phase = c->phase;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c_, fmi2FMUstate state) {
    Instance *c = (Instance *)c_;
    const Snapshot *s = (const Snapshot *)state;
    if (bad(c, "fmi2SetFMUstate", ANY & ~ST_ERROR)) return fmi2Error;
    if (!s || s->magic != SNAP_MAGIC || s->size != sizeof(Snapshot))
        return fail(c, "fmi2SetFMUstate: %s", "not a state of this FMU");
    c->m = s->m;
    c->phase = s->phase;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c_, fmi2FMUstate *state) {
    Instance *c = (Instance *)c_;
    if (!c) return fmi2Error;
    if (state && *state) {
        c->cb.freeMemory(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c_, fmi2FMUstate state, size_t *size) {
    Instance *c = (Instance *)c_;
    (void)state;
    if (!c || !size) return fmi2Error;
    *size = sizeof(Snapshot);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c_, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    Instance *c = (Instance *)c_;
    if (!c) return fmi2Error;
    if (!state || !bytes || size < sizeof(Snapshot))
        return fail(c, "fmi2SerializeFMUstate: %s", "bad state or buffer too small");
    memcpy(bytes, state, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c_, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    Instance *c = (Instance *)c_;
    Snapshot tmp;
    if (!c) return fmi2Error;
    if (!bytes || !state || size != sizeof(Snapshot))
        return fail(c, "fmi2DeSerializeFMUstate: %s", "wrong size");
    memcpy(&tmp, bytes, sizeof tmp);
    if (tmp.magic != SNAP_MAGIC || tmp.size != sizeof(Snapshot))
        return fail(c, "fmi2DeSerializeFMUstate: %s", "not a state of this FMU");
    if (!*state) {
        *state = c->cb.allocateMemory(1, sizeof(Snapshot));
        if (!*state) return fail(c, "fmi2DeSerializeFMUstate: %s", "out of memory");
    }
    memcpy(*state, &tmp, sizeof tmp);
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c_, const fmi2ValueReference vu[],
                                        size_t nu, const fmi2ValueReference vk[], size_t nk,
                                        const fmi2Real dvk[], fmi2Real dvu[]) {
    (void)vu; (void)nu; (void)vk; (void)nk; (void)dvk; (void)dvu;
    return fail((Instance *)c_, "fmi2GetDirectionalDerivative: %s", "not provided");
}

/* ---- Model Exchange --------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2EnterEventMode", ST_EVENT | ST_CONT)) return fmi2Error;
    c->phase = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c_, fmi2EventInfo *info) {
    Instance *c = (Instance *)c_;
    int changed;
    if (bad(c, "fmi2NewDiscreteStates", ST_EVENT)) return fmi2Error;
    if (!info) return fail(c, "fmi2NewDiscreteStates: %s", "NULL argument");
    changed = model_update(&c->m, 0);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    if (changed)
        logmsg(c, fmi2OK, "logEvents",
               "t=%g: stuck=%d end_stop=%d force_limited=%d", c->m.time, c->m.stuck,
               c->m.end_stop, c->m.force_limit);
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2EnterContinuousTimeMode", ST_EVENT)) return fmi2Error;
    c->phase = ST_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c_, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    Instance *c = (Instance *)c_;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (bad(c, "fmi2CompletedIntegratorStep", ST_CONT)) return fmi2Error;
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c_, fmi2Real time) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2SetTime", ST_EVENT | ST_CONT)) return fmi2Error;
    if (!isfinite(time)) return fail(c, "fmi2SetTime: %s", "time not finite");
    c->m.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c_, const fmi2Real x[], size_t nx) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2SetContinuousStates", ST_EVENT | ST_CONT)) return fmi2Error;
    if (nx != NX || !x) return fail(c, "fmi2SetContinuousStates: %s", "expected 6 states");
    for (i = 0; i < NX; i++)
        if (!isfinite(x[i])) return fail(c, "fmi2SetContinuousStates: %s", "state not finite");
    memcpy(c->m.s, x, sizeof c->m.s);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c_, fmi2Real derivatives[], size_t nx) {
    Instance *c = (Instance *)c_;
    Eval e;
    size_t i;
    if (bad(c, "fmi2GetDerivatives", ST_INIT | RUNNING | ST_TERMINATED)) return fmi2Error;
    if (nx != NX || !derivatives) return fail(c, "fmi2GetDerivatives: %s", "expected 6");
    model_eval(&c->m, c->m.s, &e);
    for (i = 0; i < NX; i++) {
        if (!isfinite(e.dx[i])) return fail(c, "fmi2GetDerivatives: %s", "not finite");
        derivatives[i] = e.dx[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c_, fmi2Real z[], size_t ni) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2GetEventIndicators", ST_INIT | RUNNING | ST_TERMINATED)) return fmi2Error;
    if (ni != NZ || !z) return fail(c, "fmi2GetEventIndicators: %s", "expected 3");
    model_indicators(&c->m, c->m.s, z);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c_, fmi2Real x[], size_t nx) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2GetContinuousStates", ST_INIT | RUNNING | ST_TERMINATED)) return fmi2Error;
    if (nx != NX || !x) return fail(c, "fmi2GetContinuousStates: %s", "expected 6 states");
    memcpy(x, c->m.s, sizeof c->m.s);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c_, fmi2Real x_nominal[],
                                             size_t nx) {
    static const double nominal[NX] = {0.25, 0.5, 0.1, 1.0, 100.0, 1000.0};
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2GetNominalsOfContinuousStates", ANY & ~ST_ERROR)) return fmi2Error;
    if (nx != NX || !x_nominal) return fail(c, "fmi2GetNominals: %s", "expected 6 states");
    memcpy(x_nominal, nominal, sizeof nominal);
    return fmi2OK;
}

/* ---- Co-Simulation ---------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c_, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((Instance *)c_, "fmi2SetRealInputDerivatives: %s", "inputs are held constant");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c_, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((Instance *)c_, "fmi2GetRealOutputDerivatives: %s", "not provided");
}

fmi2Status fmi2DoStep(fmi2Component c_, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *c = (Instance *)c_;
    char msg[256];
    (void)noSetPrior;
    if (bad(c, "fmi2DoStep", ST_STEP)) return fmi2Error;
    if (!(h > 0.0) || !isfinite(h)) {
        logmsg(c, fmi2Error, "logStatusError", "fmi2DoStep: step size %g must be > 0", h);
        return fmi2Error;
    }
    if (fabs(t - c->m.time) > 1e-9 * fmax(1.0, fabs(t))) {
        logmsg(c, fmi2Error, "logStatusError",
               "fmi2DoStep: communication point %.17g differs from the FMU time %.17g", t,
               c->m.time);
        return fmi2Error;
    }
    c->m.time = t;
    if (model_do_step(&c->m, h, msg, sizeof msg) != 0) {
        c->phase = ST_ERROR;
        return fail(c, "fmi2DoStep: %s", msg);
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c_) {
    return fail((Instance *)c_, "fmi2CancelStep: %s", "doStep is synchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return fail((Instance *)c_, "fmi2GetStatus: %s", "doStep is synchronous");
}

fmi2Status fmi2GetRealStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = (Instance *)c_;
    if (!c) return fmi2Error;
    if (s == fmi2LastSuccessfulTime && value) {
        *value = c->m.time;
        return fmi2OK;
    }
    return fail(c, "fmi2GetRealStatus: %s", "only fmi2LastSuccessfulTime");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return fail((Instance *)c_, "fmi2GetIntegerStatus: %s", "no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s; (void)value;
    return fail((Instance *)c_, "fmi2GetBooleanStatus: %s", "no boolean status");
}

fmi2Status fmi2GetStringStatus(fmi2Component c_, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return fail((Instance *)c_, "fmi2GetStringStatus: %s", "no string status");
}
