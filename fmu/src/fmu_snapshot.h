/* The serialized FMU state's checksum, shared by the FMI 2.0 and 3.0 glue (header only):
 * 64-bit FNV-1a over the snapshot's bytes with its `sum` field zero. A serialized state
 * whose bytes changed (a flipped byte in storage or transfer) is refused when it is
 * deserialized instead of being restored as a different state. */
#ifndef PENDHIL_FMU_SNAPSHOT_H
#define PENDHIL_FMU_SNAPSHOT_H

#include <stddef.h>

static unsigned long long fmu_fnv1a(const void *data, size_t n) {
    const unsigned char *p = (const unsigned char *)data;
    unsigned long long h = 1469598103934665603ull;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

#endif
