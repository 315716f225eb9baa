/* FMI 2.0 glue, the same file for every model: get, set and serialize the FMU state
 * (a copy of ModelData and the phase). */
#include <stddef.h>
#include <string.h>

#include "fmi2_instance.h"
#include "fmu_snapshot.h"

/* what get/set FMU state saves */
typedef struct {
    unsigned magic, size;
    unsigned long long sum; /* serialized states: fmu_fnv1a with sum = 0 (fmu_snapshot.h) */
    ModelData m;
    Phase phase;
} Snapshot;
#define SNAP_MAGIC 0x50484631u /* "PHF1" */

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
    s->sum = 0;
    s->m = c->m;
    s->phase = c->phase;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c_, fmi2FMUstate state) {
    Instance *c = (Instance *)c_;
    const Snapshot *s = (const Snapshot *)state;
    /* allowed after an error too: restoring an earlier state is how a master rolls back
     * and retries (a state is never taken in the error state) */
    if (bad(c, "fmi2SetFMUstate", ANY)) return fmi2Error;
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
    {
        unsigned long long sum = 0;
        memcpy(bytes + offsetof(Snapshot, sum), &sum, sizeof sum);
        sum = fmu_fnv1a(bytes, sizeof(Snapshot));
        memcpy(bytes + offsetof(Snapshot, sum), &sum, sizeof sum);
    }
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
    {
        unsigned long long sum = tmp.sum;
        tmp.sum = 0;
        if (fmu_fnv1a(&tmp, sizeof tmp) != sum)
            return fail(c, "fmi2DeSerializeFMUstate: %s",
                        "checksum mismatch (the serialized bytes were changed)");
    }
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

