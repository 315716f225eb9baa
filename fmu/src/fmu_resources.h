/* Where an instance's resources are, and the start values every FMU of ours keeps there:
 * shared by the FMI 2.0 and FMI 3.0 glue (included once by fmi2.c and by fmi3.c; header
 * only, so the FMI 2.0 modelDescription.xml source lists need not name another file).
 *
 * Every FMU ships resources/start_values.txt. The built FMUs' file has no entries (the
 * compiled defaults are the XML's start values); `pendhil export` writes one entry per
 * value it changes, in the same file the XML's start values come from, so the XML and the
 * library agree. One entry per line, by value reference (the glue knows no names):
 *
 *     R <vr> <value>   [name]     Real / Float64 (%.17g parses back to the same double)
 *     I <vr> <value>   [name]     Integer / Int32
 *     B <vr> true|false [name]    Boolean
 *
 * '#' starts a comment line. The directory is, in this order: the resource location the
 * importer gives (FMI 2.0 a file: URI, or a plain path, which some importers pass; FMI 3.0
 * a path), if start_values.txt is there; else resources/ beside the library's own
 * binaries/<platform>/ folder (importers that pass NULL or a wrong location). Found in
 * neither: instantiation fails with a message naming both places, never silently running
 * on the compiled defaults instead of the values its XML declares.
 */
#ifndef PENDHIL_FMU_RESOURCES_H
#define PENDHIL_FMU_RESOURCES_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#include <windows.h>
#else
#include <dlfcn.h>
#endif

#include "fmu_model.h"

#define START_VALUES_FILE "start_values.txt"

/* the local path of a resource location: a file: URI (file:///a/b, file:/a/b,
 * file://localhost/a/b, percent-decoded) or a plain path; trailing separators removed;
 * NULL for none, another scheme or a remote host */
static const char *fmu_resource_path(const char *loc, char *buf, size_t len) {
    const char *p = loc;
    size_t n = 0;
    if (!loc || !*loc || len == 0) return NULL;
    if (strncmp(loc, "file:", 5) == 0) {
        p = loc + 5;
        if (strncmp(p, "//localhost/", 12) == 0) p += 11;
        else if (strncmp(p, "///", 3) == 0) p += 2;
        else if (strncmp(p, "//", 2) == 0) return NULL; /* a remote host */
#if defined(_WIN32)
        if (p[0] == '/' && p[1] && p[2] == ':') p++; /* file:///C:/x -> C:/x */
#endif
        for (; *p && n + 1 < len; p++) {
            unsigned v;
            if (*p == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &v) == 1) {
                buf[n++] = (char)v;
                p += 2;
            } else {
                buf[n++] = *p;
            }
        }
        buf[n] = '\0';
    } else if (strstr(loc, "://") != NULL) {
        return NULL; /* http://… and the like */
    } else {
        snprintf(buf, len, "%s", loc);
        n = strlen(buf);
    }
    while (n > 1 && (buf[n - 1] == '/' || buf[n - 1] == '\\')) buf[--n] = '\0';
    return buf;
}

/* an object of this library, whose address names the library (a data address: MSVC
 * warns on casting a function pointer to a data pointer) */
static const char fmu_library_anchor = 0;

/* resources/ of the unpacked FMU this library was loaded from
 * (<fmu>/binaries/<platform>/<lib> -> <fmu>/resources); NULL if unknown */
static const char *fmu_library_resources(char *buf, size_t len) {
    char *cut;
    int i;
#if defined(_WIN32)
    HMODULE h = NULL;
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS |
                                GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCSTR)&fmu_library_anchor, &h))
        return NULL;
    if (GetModuleFileNameA(h, buf, (DWORD)len) == 0) return NULL;
    buf[len - 1] = '\0';
#else
    Dl_info info;
    if (!dladdr((const void *)&fmu_library_anchor, &info) || !info.dli_fname) return NULL;
    snprintf(buf, len, "%s", info.dli_fname);
#endif
    for (i = 0; i < 3; i++) { /* the file, <platform>, binaries */
        char *s = strrchr(buf, '/'), *b = strrchr(buf, '\\');
        cut = (b && (!s || b > s)) ? b : s;
        if (!cut) return NULL;
        *cut = '\0';
    }
    if (strlen(buf) + sizeof "/resources" > len) return NULL;
    strcat(buf, "/resources");
    return buf;
}

/* apply <dir>/start_values.txt to m: 1 if applied, 0 if the file is not there, -1 on a
 * bad entry (message in msg) */
static int fmu_apply_start_values(ModelData *m, const char *dir, char *msg, size_t len) {
    char path[1200], line[256], type[4], value[128];
    unsigned vr;
    int lineno = 0;
    FILE *f;
    if (!dir) return 0;
    snprintf(path, sizeof path, "%s/%s", dir, START_VALUES_FILE);
    f = fopen(path, "r");
    if (!f) return 0;
    while (fgets(line, sizeof line, f)) {
        char *end = NULL;
        int rc;
        lineno++;
        if (line[0] == '#' || line[0] == '\n' || line[0] == '\r') continue;
        if (sscanf(line, "%3s %u %127s", type, &vr, value) != 3 || type[1]) {
            rc = VR_UNKNOWN;
        } else if (type[0] == 'R') {
            double v = strtod(value, &end);
            rc = *end ? VR_UNKNOWN : model_set_real(m, vr, v, 0);
        } else if (type[0] == 'I') {
            long v = strtol(value, &end, 10);
            rc = *end ? VR_UNKNOWN : model_set_integer(m, vr, (int)v, 0);
        } else if (type[0] == 'B' && (!strcmp(value, "true") || !strcmp(value, "false"))) {
            rc = model_set_boolean(m, vr, value[0] == 't', 0);
        } else {
            rc = VR_UNKNOWN;
        }
        if (rc != VR_OK) {
            size_t n = strcspn(line, "\r\n");
            line[n] = '\0';
            snprintf(msg, len, "%.900s line %d: bad entry '%.80s' (expected 'R|I|B vr value')",
                     path, lineno, line);
            fclose(f);
            return -1;
        }
    }
    fclose(f);
    return 1;
}

/* The resource directory of a new instance (see the top of this file), its start values
 * applied to m: the directory, or NULL with a message in msg (no start values found, or a
 * bad entry). dir and lib are buffers of len bytes. */
static const char *fmu_load_start_values(ModelData *m, const char *location, char *dir,
                                         char *lib, size_t len, char *msg, size_t mlen) {
    const char *given = fmu_resource_path(location, dir, len);
    const char *beside = fmu_library_resources(lib, len);
    int rc = fmu_apply_start_values(m, given, msg, mlen);
    if (rc > 0) return given;
    if (rc == 0) {
        rc = fmu_apply_start_values(m, beside, msg, mlen);
        if (rc > 0) return beside;
    }
    if (rc == 0)
        snprintf(msg, mlen, "resources/" START_VALUES_FILE " not found, neither in the "
                 "resource location %.300s nor beside the library (%.300s): the FMU would "
                 "not run the start values its modelDescription.xml declares",
                 location ? location : "(none given)", beside ? beside : "unknown");
    return NULL;
}

#endif
