/* FMI 3.0 glue, the same file for every model: get and set values (Float64, Int32,
 * Boolean; the model has no other types). A failed get or set moves the instance to its
 * error state, as in the FMI 2.0 glue. */
#include <math.h>

#include "fmi3_instance.h"

static fmi3Status to_error3(Instance3 *c) {
    c->phase = S3_ERROR;
    return fmi3Error;
}

#define GET_OK (S3_INSTANTIATED | S3_INIT | RUNNING3 | S3_TERMINATED)
#define SET_OK (S3_INSTANTIATED | S3_INIT | RUNNING3)
#define BEFORE_INIT3(c) (((c)->phase & (S3_INSTANTIATED | S3_INIT)) != 0)

static int get_extra(const Instance3 *c, unsigned vr, double *v) {
    if (vr == FMI3_TIME_VR) {
        *v = c->m.time;
        return VR_OK;
    }
#if HAS_MODEL_EXCHANGE
    if (vr >= FMI3_INDICATOR_VR && vr < FMI3_INDICATOR_VR + NZ) {
        double z[NZ];
        model_get_indicators(&c->m, z);
        *v = z[vr - FMI3_INDICATOR_VR];
        return VR_OK;
    }
#endif
    return VR_UNKNOWN;
}

fmi3Status fmi3GetFloat64(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Instance3 *c = (Instance3 *)c_;
    size_t i;
    if (bad3(c, "fmi3GetFloat64", GET_OK)) return fmi3Error;
    if (nvr > 0 && (!vr || !values || nValues < nvr))
        return fail3(c, "fmi3GetFloat64: %s", "NULL argument or too few values");
    for (i = 0; i < nvr; i++) {
        if (model_get_real(&c->m, vr[i], &values[i]) != 0 &&
            get_extra(c, vr[i], &values[i]) != VR_OK) {
            log3(c, fmi3Error, "logStatusError", "fmi3GetFloat64: unknown value reference %u",
                 vr[i]);
            return to_error3(c);
        }
        if (!isfinite(values[i])) {
            log3(c, fmi3Error, "logStatusError",
                 "fmi3GetFloat64: value reference %u is not finite", vr[i]);
            values[i] = 0.0;
            return to_error3(c);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    Instance3 *c = (Instance3 *)c_;
    size_t i;
    if (bad3(c, "fmi3GetInt32", GET_OK)) return fmi3Error;
    if (nvr > 0 && (!vr || !values || nValues < nvr))
        return fail3(c, "fmi3GetInt32: %s", "NULL argument or too few values");
    for (i = 0; i < nvr; i++) {
        int v = 0;
        if (model_get_integer(&c->m, vr[i], &v) != 0) {
            log3(c, fmi3Error, "logStatusError", "fmi3GetInt32: unknown value reference %u",
                 vr[i]);
            return to_error3(c);
        }
        values[i] = v;
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    Instance3 *c = (Instance3 *)c_;
    size_t i;
    if (bad3(c, "fmi3GetBoolean", GET_OK)) return fmi3Error;
    if (nvr > 0 && (!vr || !values || nValues < nvr))
        return fail3(c, "fmi3GetBoolean: %s", "NULL argument or too few values");
    for (i = 0; i < nvr; i++) {
        int v = 0;
        if (model_get_boolean(&c->m, vr[i], &v) != VR_OK) {
            log3(c, fmi3Error, "logStatusError", "fmi3GetBoolean: unknown value reference %u",
                 vr[i]);
            return to_error3(c);
        }
        values[i] = v ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

static fmi3Status set_failed3(Instance3 *c, const char *fn, unsigned vr, int rc, double v) {
    if (rc == VR_NOT_FINITE)
        log3(c, fmi3Error, "logStatusError", "%s: value reference %u must be finite, got %g",
             fn, vr, v);
    else if (rc == VR_OUT_OF_RANGE)
        log3(c, fmi3Error, "logStatusError",
             "%s: value reference %u: %g is outside the parameter's allowed range", fn, vr, v);
    else if (rc == VR_FIXED)
        log3(c, fmi3Error, "logStatusError",
             "%s: value reference %u can only be set before initialisation ends", fn, vr);
    else
        log3(c, fmi3Error, "logStatusError", "%s: value reference %u %s", fn, vr,
             rc == VR_UNKNOWN ? "is unknown" : "is not settable (calculated)");
    return to_error3(c);
}

fmi3Status fmi3SetFloat64(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Instance3 *c = (Instance3 *)c_;
    size_t i;
    fmi3Status status = fmi3OK;
    if (bad3(c, "fmi3SetFloat64", SET_OK)) return fmi3Error;
    if (nvr > 0 && (!vr || !values || nValues < nvr))
        return fail3(c, "fmi3SetFloat64: %s", "NULL argument or too few values");
    for (i = 0; i < nvr; i++) {
        int rc = model_set_real(&c->m, vr[i], values[i], !BEFORE_INIT3(c));
        if (rc == VR_CLAMPED) {
            double held = values[i];
            model_get_real(&c->m, vr[i], &held);
            log3(c, fmi3Warning, "logStatusWarning",
                 "fmi3SetFloat64: input (value reference %u) %g is beyond its documented "
                 "bound: clamped to %g", vr[i], values[i], held);
            status = fmi3Warning;
        } else if (rc != VR_OK) {
            return set_failed3(c, "fmi3SetFloat64", vr[i], rc, values[i]);
        }
    }
    return status;
}

fmi3Status fmi3SetInt32(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
    Instance3 *c = (Instance3 *)c_;
    size_t i;
    if (bad3(c, "fmi3SetInt32", SET_OK)) return fmi3Error;
    if (nvr > 0 && (!vr || !values || nValues < nvr))
        return fail3(c, "fmi3SetInt32: %s", "NULL argument or too few values");
    for (i = 0; i < nvr; i++) {
        int rc = model_set_integer(&c->m, vr[i], values[i], !BEFORE_INIT3(c));
        if (rc != VR_OK) return set_failed3(c, "fmi3SetInt32", vr[i], rc, values[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    Instance3 *c = (Instance3 *)c_;
    size_t i;
    if (bad3(c, "fmi3SetBoolean", SET_OK)) return fmi3Error;
    if (nvr > 0 && (!vr || !values || nValues < nvr))
        return fail3(c, "fmi3SetBoolean: %s", "NULL argument or too few values");
    for (i = 0; i < nvr; i++) {
        int rc = model_set_boolean(&c->m, vr[i], values[i] ? 1 : 0, !BEFORE_INIT3(c));
        if (rc != VR_OK) return set_failed3(c, "fmi3SetBoolean", vr[i], rc, values[i]);
    }
    return fmi3OK;
}

/* the types the model does not have: any value reference is unknown */
#define NO_TYPE(T, CT)                                                                     \
    fmi3Status fmi3Get##T(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,      \
                          CT values[], size_t nValues) {                                   \
        Instance3 *c = (Instance3 *)c_;                                                    \
        (void)vr; (void)values; (void)nValues;                                             \
        if (bad3(c, "fmi3Get" #T, GET_OK)) return fmi3Error;                               \
        if (nvr) { fail3(c, "fmi3Get%s: the model has no variables of this type", #T);    \
                   return to_error3(c); }                                                  \
        return fmi3OK;                                                                     \
    }                                                                                      \
    fmi3Status fmi3Set##T(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,      \
                          const CT values[], size_t nValues) {                             \
        Instance3 *c = (Instance3 *)c_;                                                    \
        (void)vr; (void)values; (void)nValues;                                             \
        if (bad3(c, "fmi3Set" #T, SET_OK)) return fmi3Error;                               \
        if (nvr) { fail3(c, "fmi3Set%s: the model has no variables of this type", #T);    \
                   return to_error3(c); }                                                  \
        return fmi3OK;                                                                     \
    }

NO_TYPE(Float32, fmi3Float32)
NO_TYPE(Int8, fmi3Int8)
NO_TYPE(UInt8, fmi3UInt8)
NO_TYPE(Int16, fmi3Int16)
NO_TYPE(UInt16, fmi3UInt16)
NO_TYPE(UInt32, fmi3UInt32)
NO_TYPE(Int64, fmi3Int64)
NO_TYPE(UInt64, fmi3UInt64)
NO_TYPE(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    if (!nvr) return fmi3OK;
    return fail3((Instance3 *)c_, "fmi3GetBinary: %s", "the model has no Binary variables");
}

fmi3Status fmi3SetBinary(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    if (!nvr) return fmi3OK;
    return fail3((Instance3 *)c_, "fmi3SetBinary: %s", "the model has no Binary variables");
}

fmi3Status fmi3GetClock(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)vr; (void)values;
    if (!nvr) return fmi3OK;
    return fail3((Instance3 *)c_, "fmi3GetClock: %s", "the model has no clocks");
}

fmi3Status fmi3SetClock(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)vr; (void)values;
    if (!nvr) return fmi3OK;
    return fail3((Instance3 *)c_, "fmi3SetClock: %s", "the model has no clocks");
}
