/* FMI 2.0 glue (Model Exchange and Co-Simulation), the same file for every model.
 *
 * Holds no model knowledge: it checks the calling sequence, moves values in and out of
 * ModelData through the functions of fmu_model.h, reports errors through the logger and
 * never returns NaN.  A model without HAS_MODEL_EXCHANGE is a co-simulation-only FMU:
 * its model-exchange functions report an error.
 */
#if !defined(_WIN32) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* dladdr (fmu_resources.h) */
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_instance.h"
#include "fmu_resources.h"

void logmsg(Instance *c, fmi2Status status, const char *category, const char *fmt,
                   ...) {
    char buf[1024], *p;
    va_list ap;
    if (!c || !c->cb.logger) return;
    if (status == fmi2OK && !(c->log_mask & log_bit(category))) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* pre-formatted: loggers differ in whether they format the message again */
    for (p = buf; *p; p++)
        if (*p == '%') *p = ' ';
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, buf);
}

fmi2Status fail(Instance *c, const char *fmt, const char *detail) {
    logmsg(c, fmi2Error, "logStatusError", fmt, detail);
    return fmi2Error;
}

/* checks the instance and that the call is allowed in the current phase */
int bad(Instance *c, const char *fn, unsigned allowed) {
    if (!c) return 1;
    if (!(c->phase & allowed)) {
        logmsg(c, fmi2Error, "logStatusError", "%s: not allowed in the current state%s", fn,
               c->phase == ST_ERROR ? " (an earlier call failed)" : "");
        return 1;
    }
    return 0;
}

/* ---- common functions ------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static const char *const log_categories[] = LOG_CATEGORIES;
#define N_LOG_CATEGORIES (sizeof log_categories / sizeof log_categories[0])
#define ALL_LOG_CATEGORIES ((1u << N_LOG_CATEGORIES) - 1u)

unsigned log_bit(const char *category) {
    size_t i;
    for (i = 0; category && i < N_LOG_CATEGORIES; i++)
        if (strcmp(category, log_categories[i]) == 0) return 1u << i;
    return 0;
}

/* loggingOn with no categories: all of them; with categories: exactly those */
fmi2Status fmi2SetDebugLogging(fmi2Component c_, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[]) {
    Instance *c = (Instance *)c_;
    unsigned mask = 0;
    size_t i;
    if (bad(c, "fmi2SetDebugLogging", ANY)) return fmi2Error;
    if (n > 0 && !categories) return fail(c, "fmi2SetDebugLogging: %s", "NULL categories");
    for (i = 0; i < n; i++) {
        unsigned bit = log_bit(categories[i]);
        if (!bit) {
            logmsg(c, fmi2Error, "logStatusError",
                   "fmi2SetDebugLogging: unknown log category %.80s",
                   categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        mask |= bit;
    }
    c->log_mask = !loggingOn ? 0u : (n == 0 ? ALL_LOG_CATEGORIES : mask);
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance *c;
    char dir[1024], lib[1024], msg[1400];
    const char *res;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (!HAS_MODEL_EXCHANGE && fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError",
                              "fmi2Instantiate: " MODEL_IDENTIFIER " is a co-simulation FMU");
        return NULL;
    }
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
    c->log_mask = loggingOn ? ALL_LOG_CATEGORIES : 0u;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : MODEL_IDENTIFIER);
    model_set_defaults(&c->m);
    res = fmu_load_start_values(&c->m, resourceLocation, dir, lib, sizeof dir, msg, sizeof msg);
    if (!res || model_load_resources(&c->m, res, msg, sizeof msg) != 0) {
        logmsg(c, fmi2Error, "logStatusError", "fmi2Instantiate: %s", msg);
        functions->freeMemory(c);
        return NULL;
    }
    c->m0 = c->m;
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
    if (bad(c, "fmi2SetupExperiment", ST_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) return fail(c, "fmi2SetupExperiment: startTime %s", "not finite");
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(c, "fmi2SetupExperiment: stopTime %s", "before startTime");
    c->m.time = startTime;
    c->stop_defined = stopTimeDefined ? 1 : 0;
    c->stop_time = stopTime;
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
    c->m = c->m0;
    c->stop_defined = 0;
    c->phase = ST_INSTANTIATED;
    return fmi2OK;
}

/* ---- values ----------------------------------------------------------------------- */

/* a failed get or set (unknown value reference, non-finite value, a variable that cannot
 * be set now) leaves the instance in its error state, as the Reference-FMUs do: every
 * later call but fmi2Reset, fmi2FreeInstance and the FMU-state frees is refused */
static fmi2Status to_error(Instance *c) {
    c->phase = ST_ERROR;
    return fmi2Error;
}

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
            return to_error(c);
        }
        if (!isfinite(value[i])) {
            logmsg(c, fmi2Error, "logStatusError",
                   "fmi2GetReal: value reference %u is not finite", vr[i]);
            value[i] = 0.0;
            return to_error(c);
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
            return to_error(c);
        }
        value[i] = v;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2GetBoolean", ST_INSTANTIATED | ST_INIT | RUNNING | ST_TERMINATED))
        return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(c, "fmi2GetBoolean: %s", "NULL argument");
    for (i = 0; i < nvr; i++) {
        int v = 0;
        if (model_get_boolean(&c->m, vr[i], &v) != VR_OK) {
            logmsg(c, fmi2Error, "logStatusError",
                   "fmi2GetBoolean: unknown value reference %u", vr[i]);
            return to_error(c);
        }
        value[i] = v ? fmi2True : fmi2False;
    }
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

/* the message for a failed set: what rc (VR_*) says about value reference vr */
static fmi2Status set_failed(Instance *c, const char *fn, unsigned vr, int rc, double v) {
    switch (rc) {
    case VR_NOT_FINITE:
        logmsg(c, fmi2Error, "logStatusError",
               "%s: input (value reference %u) must be finite, got %g", fn, vr, v);
        break;
    case VR_OUT_OF_RANGE:
        logmsg(c, fmi2Error, "logStatusError",
               "%s: value reference %u: %g is outside the parameter's allowed range", fn, vr, v);
        break;
    case VR_FIXED:
        logmsg(c, fmi2Error, "logStatusError",
               "%s: value reference %u can only be set before initialisation ends "
               "(parameters are fixed, states are set by their start values)", fn, vr);
        break;
    default:
        logmsg(c, fmi2Error, "logStatusError", "%s: value reference %u %s", fn, vr,
               rc == VR_UNKNOWN ? "is unknown" : "is not settable (calculated)");
    }
    return to_error(c);
}

#define BEFORE_INIT(c) (((c)->phase & (ST_INSTANTIATED | ST_INIT)) != 0)

fmi2Status fmi2SetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *c = (Instance *)c_;
    size_t i;
    fmi2Status status = fmi2OK;
    if (bad(c, "fmi2SetReal", ST_INSTANTIATED | ST_INIT | RUNNING)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(c, "fmi2SetReal: %s", "NULL argument");
    for (i = 0; i < nvr; i++) {
        int rc = model_set_real(&c->m, vr[i], value[i], !BEFORE_INIT(c));
        if (rc == VR_CLAMPED) {
            double held = value[i];
            model_get_real(&c->m, vr[i], &held);
            logmsg(c, fmi2Warning, "logStatusWarning",
                   "fmi2SetReal: input (value reference %u) %g is beyond its documented "
                   "bound: clamped to %g", vr[i], value[i], held);
            status = fmi2Warning;
        } else if (rc != VR_OK) {
            return set_failed(c, "fmi2SetReal", vr[i], rc, value[i]);
        }
    }
    return status;
}

fmi2Status fmi2SetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2SetInteger", ST_INSTANTIATED | ST_INIT | RUNNING)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(c, "fmi2SetInteger: %s", "NULL argument");
    for (i = 0; i < nvr; i++) {
        int rc = model_set_integer(&c->m, vr[i], value[i], !BEFORE_INIT(c));
        if (rc != VR_OK) return set_failed(c, "fmi2SetInteger", vr[i], rc, value[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2SetBoolean", ST_INSTANTIATED | ST_INIT | RUNNING)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(c, "fmi2SetBoolean: %s", "NULL argument");
    for (i = 0; i < nvr; i++) {
        int rc = model_set_boolean(&c->m, vr[i], value[i] != fmi2False, !BEFORE_INIT(c));
        if (rc != VR_OK) return set_failed(c, "fmi2SetBoolean", vr[i], rc, value[i]);
    }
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
