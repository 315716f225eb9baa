/* FMI 3.0 glue (Model Exchange and Co-Simulation), the same file for every model: the
 * FMI 3.0 twin of fmi2.c / fmi2_modes.c / fmi2_state.c over the same model interface
 * (fmu_model.h), so one model.c builds both FMUs. Holds no model knowledge; values are
 * in fmi3_values.c. Scheduled execution, clocks, directional derivatives and the
 * co-simulation event mode are not provided (each returns fmi3Error with a message). */
#if !defined(_WIN32) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* dladdr (fmu_resources.h) */
#endif
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_instance.h"
#include "fmu_resources.h"
#include "fmu_snapshot.h"

static const char *const log_categories[] = LOG_CATEGORIES;
#define N_LOG_CATEGORIES (sizeof log_categories / sizeof log_categories[0])
#define ALL_LOG_CATEGORIES ((1u << N_LOG_CATEGORIES) - 1u)

unsigned log_bit3(const char *category) {
    size_t i;
    for (i = 0; category && i < N_LOG_CATEGORIES; i++)
        if (strcmp(category, log_categories[i]) == 0) return 1u << i;
    return 0;
}

void log3(Instance3 *c, fmi3Status status, const char *category, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (!c || !c->logger) return;
    if (status == fmi3OK && !(c->log_mask & log_bit3(category))) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    c->logger(c->env, status, category, buf);
}

fmi3Status fail3(Instance3 *c, const char *fmt, const char *detail) {
    log3(c, fmi3Error, "logStatusError", fmt, detail);
    return fmi3Error;
}

int bad3(Instance3 *c, const char *fn, unsigned allowed) {
    if (!c) return 1;
    if (!(c->phase & allowed)) {
        log3(c, fmi3Error, "logStatusError", "%s: not allowed in the current state%s", fn,
             c->phase == S3_ERROR ? " (an earlier call failed)" : "");
        return 1;
    }
    return 0;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c_, fmi3Boolean loggingOn, size_t n,
                               const fmi3String categories[]) {
    Instance3 *c = (Instance3 *)c_;
    unsigned mask = 0;
    size_t i;
    if (bad3(c, "fmi3SetDebugLogging", ANY3)) return fmi3Error;
    if (n > 0 && !categories) return fail3(c, "fmi3SetDebugLogging: %s", "NULL categories");
    for (i = 0; i < n; i++) {
        unsigned bit = log_bit3(categories[i]);
        if (!bit) {
            log3(c, fmi3Error, "logStatusError", "fmi3SetDebugLogging: unknown category %.80s",
                 categories[i] ? categories[i] : "(null)");
            return fmi3Error;
        }
        mask |= bit;
    }
    c->log_mask = !loggingOn ? 0u : (n == 0 ? ALL_LOG_CATEGORIES : mask);
    return fmi3OK;
}

/* resourcePath is a native directory path (with a trailing separator) in FMI 3.0;
 * fmu_resources.h finds the start values there or beside the library */
static fmi3Instance instantiate(fmi3String name, fmi3String token, fmi3String resources,
                                fmi3Boolean loggingOn, int me, fmi3InstanceEnvironment env,
                                fmi3LogMessageCallback logger) {
    Instance3 *c;
    char dir[1024], lib[1024], msg[1400];
    const char *res;
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        if (logger) {
            char buf[256];
            snprintf(buf, sizeof buf, "fmi3Instantiate: wrong instantiationToken %.100s, "
                     "expected %s", token ? token : "(null)", MODEL_GUID);
            logger(env, fmi3Error, "logStatusError", buf);
        }
        return NULL;
    }
    c = (Instance3 *)calloc(1, sizeof(Instance3));
    if (!c) return NULL;
    c->model_exchange = me;
    c->env = env;
    c->logger = logger;
    c->log_mask = loggingOn ? ALL_LOG_CATEGORIES : 0u;
    snprintf(c->name, sizeof c->name, "%s", name ? name : MODEL_IDENTIFIER);
    model_set_defaults(&c->m);
    res = fmu_load_start_values(&c->m, resources, dir, lib, sizeof dir, msg, sizeof msg);
    if (!res || model_load_resources(&c->m, res, msg, sizeof msg) != 0) {
        log3(c, fmi3Error, "logStatusError", "fmi3Instantiate: %s", msg);
        free(c);
        return NULL;
    }
    c->m0 = c->m;
    c->phase = S3_INSTANTIATED;
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String token,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logMessage) {
    (void)visible;
    if (!HAS_MODEL_EXCHANGE) {
        if (logMessage)
            logMessage(env, fmi3Error, "logStatusError",
                       "fmi3InstantiateModelExchange: " MODEL_IDENTIFIER
                       " is a co-simulation FMU");
        return NULL;
    }
    return instantiate(instanceName, token, resourcePath, loggingOn, 1, env, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String token, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequired,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequired; (void)intermediateUpdate;
    if (eventModeUsed) {
        if (logMessage)
            logMessage(env, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: hasEventMode is false");
        return NULL;
    }
    return instantiate(instanceName, token, resourcePath, loggingOn, 0, env, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String token, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lock,
    fmi3UnlockPreemptionCallback unlock) {
    (void)instanceName; (void)token; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lock; (void)unlock;
    if (logMessage)
        logMessage(env, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: not provided");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c_) { free(c_); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c_, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance3 *c = (Instance3 *)c_;
    (void)toleranceDefined; (void)tolerance;
    if (bad3(c, "fmi3EnterInitializationMode", S3_INSTANTIATED)) return fmi3Error;
    if (!isfinite(startTime)) return fail3(c, "fmi3EnterInitializationMode: %s", "startTime");
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail3(c, "fmi3EnterInitializationMode: stopTime %s", "before startTime");
    c->m.time = startTime;
    c->stop_defined = stopTimeDefined ? 1 : 0;
    c->stop_time = stopTime;
    c->phase = S3_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c_) {
    Instance3 *c = (Instance3 *)c_;
    char buf[256];
    const char *err;
    if (bad3(c, "fmi3ExitInitializationMode", S3_INIT)) return fmi3Error;
    err = model_check(&c->m, buf, sizeof buf);
    if (err) {
        c->phase = S3_ERROR;
        return fail3(c, "fmi3ExitInitializationMode: %s", err);
    }
    model_init_modes(&c->m);
    c->phase = c->model_exchange ? S3_EVENT : S3_STEP;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c_) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3EnterEventMode", S3_EVENT | S3_CONT)) return fmi3Error;
    if (!c->model_exchange) return fail3(c, "fmi3EnterEventMode: %s", "no event mode in CS");
    c->phase = S3_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c_) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3Terminate", RUNNING3)) return fmi3Error;
    c->phase = S3_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c_) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3Reset", ANY3)) return fmi3Error;
    c->m = c->m0;
    c->stop_defined = 0;
    c->phase = S3_INSTANTIATED;
    return fmi3OK;
}

/* ---- FMU state: a copy of ModelData and the phase ---------------------------------- */

typedef struct {
    unsigned magic, size;
    unsigned long long sum; /* serialized states: fmu_fnv1a with sum = 0 (fmu_snapshot.h) */
    ModelData m;
    Phase3 phase;
} Snapshot3;
#define SNAP3_MAGIC 0x50484633u /* "PHF3" */

fmi3Status fmi3GetFMUState(fmi3Instance c_, fmi3FMUState *state) {
    Instance3 *c = (Instance3 *)c_;
    Snapshot3 *s;
    if (bad3(c, "fmi3GetFMUState", ANY3 & ~S3_ERROR)) return fmi3Error;
    if (!state) return fail3(c, "fmi3GetFMUState: %s", "NULL argument");
    s = (Snapshot3 *)*state;
    if (!s && !(s = (Snapshot3 *)calloc(1, sizeof(Snapshot3))))
        return fail3(c, "fmi3GetFMUState: %s", "out of memory");
    s->magic = SNAP3_MAGIC;
    s->size = (unsigned)sizeof(Snapshot3);
    s->sum = 0;
    s->m = c->m;
    s->phase = c->phase;
    *state = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c_, fmi3FMUState state) {
    Instance3 *c = (Instance3 *)c_;
    const Snapshot3 *s = (const Snapshot3 *)state;
    /* allowed after an error too: restoring an earlier state is how a master rolls back
     * and retries (a state is never taken in the error state) */
    if (bad3(c, "fmi3SetFMUState", ANY3)) return fmi3Error;
    if (!s || s->magic != SNAP3_MAGIC || s->size != sizeof(Snapshot3))
        return fail3(c, "fmi3SetFMUState: %s", "not a state of this FMU");
    c->m = s->m;
    c->phase = s->phase;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c_, fmi3FMUState *state) {
    if (!c_) return fmi3Error;
    if (state && *state) {
        free(*state);
        *state = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c_, fmi3FMUState state, size_t *size) {
    (void)state;
    if (!c_ || !size) return fmi3Error;
    *size = sizeof(Snapshot3);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c_, fmi3FMUState state, fmi3Byte bytes[],
                                 size_t size) {
    Instance3 *c = (Instance3 *)c_;
    if (!c || !state || !bytes || size < sizeof(Snapshot3))
        return fail3(c, "fmi3SerializeFMUState: %s", "bad argument");
    memcpy(bytes, state, sizeof(Snapshot3));
    {
        unsigned long long sum = 0;
        memcpy(bytes + offsetof(Snapshot3, sum), &sum, sizeof sum);
        sum = fmu_fnv1a(bytes, sizeof(Snapshot3));
        memcpy(bytes + offsetof(Snapshot3, sum), &sum, sizeof sum);
    }
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c_, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state) {
    Instance3 *c = (Instance3 *)c_;
    Snapshot3 s;
    if (!c || !bytes || !state || size != sizeof(Snapshot3))
        return fail3(c, "fmi3DeserializeFMUState: %s", "bad argument");
    memcpy(&s, bytes, sizeof s);
    if (s.magic != SNAP3_MAGIC || s.size != sizeof(Snapshot3))
        return fail3(c, "fmi3DeserializeFMUState: %s", "not a state of this FMU build");
    {
        unsigned long long sum = s.sum;
        s.sum = 0;
        if (fmu_fnv1a(&s, sizeof s) != sum)
            return fail3(c, "fmi3DeserializeFMUState: %s",
                         "checksum mismatch (the serialized bytes were changed)");
    }
    if (!*state && !(*state = calloc(1, sizeof(Snapshot3))))
        return fail3(c, "fmi3DeserializeFMUState: %s", "out of memory");
    memcpy(*state, &s, sizeof s);
    return fmi3OK;
}
