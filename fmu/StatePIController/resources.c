/* StatePIController: start values from resources/start_values.txt ("name value" per
 * line, written by `pendhil export controller` with %.17g, which strtod reads back to the
 * same double), so the binary runs the design its exported XML declares even in
 * importers that do not set start values. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_model.h"

static const struct { const char *name; unsigned vr; char type; } VARIABLES[] = {
    {"Kp[1]", vr_Kp1, 'R'}, {"Kp[2]", vr_Kp1 + 1, 'R'}, {"Kp[3]", vr_Kp1 + 2, 'R'},
    {"Kp[4]", vr_Kp1 + 3, 'R'}, {"Kp[5]", vr_Kp1 + 4, 'R'}, {"Kp[6]", vr_Kp1 + 5, 'R'},
    {"KI[1]", vr_KI1, 'R'}, {"KI[2]", vr_KI1 + 1, 'R'}, {"KI[3]", vr_KI1 + 2, 'R'},
    {"KI[4]", vr_KI1 + 3, 'R'}, {"KI[5]", vr_KI1 + 4, 'R'}, {"KI[6]", vr_KI1 + 5, 'R'},
    {"Ts", vr_Ts, 'R'}, {"u_min", vr_u_min, 'R'}, {"u_max", vr_u_max, 'R'},
    {"rate_limit", vr_rate_limit, 'R'}, {"Kb", vr_Kb, 'R'}, {"u_safe", vr_u_safe, 'R'},
    {"w0", vr_w0, 'R'}, {"w_reset", vr_w_reset, 'R'}, {"antiwindup", vr_antiwindup, 'I'},
    {"on_fault", vr_on_fault, 'I'}, {"bumpless", vr_bumpless, 'B'},
    {"estimator", vr_estimator, 'I'}, {"init_from_first", vr_init_from_first, 'B'},
};

/* the observer's arrays: name, first value reference, columns (0: a vector) */
static const struct { const char *name; unsigned vr; int rows, cols; } ARRAYS[] = {
    {"Phi", vr_Phi11, NS, NS}, {"Gam", vr_Gam1, NS, 0}, {"M", vr_M11, NS, NY},
    {"Ad", vr_Ad11, NS, NS}, {"Bd", vr_Bd1, NS, 0}, {"Cpinv", vr_Cpinv11, NS, NY},
    {"x_hat0", vr_x_hat0_1, NS, 0},
};

/* value reference and type ('R', 'I', 'B') of a variable name; 0 if unknown */
static int lookup(const char *name, unsigned *vr, char *type) {
    size_t k;
    for (k = 0; k < sizeof VARIABLES / sizeof VARIABLES[0]; k++) {
        if (strcmp(name, VARIABLES[k].name) == 0) {
            *vr = VARIABLES[k].vr;
            *type = VARIABLES[k].type;
            return 1;
        }
    }
    for (k = 0; k < sizeof ARRAYS / sizeof ARRAYS[0]; k++) {
        size_t n = strlen(ARRAYS[k].name);
        int i = 0, j = 1, used = 0;
        if (strncmp(name, ARRAYS[k].name, n) != 0 || name[n] != '[') continue;
        if (ARRAYS[k].cols ? sscanf(name + n, "[%d,%d]%n", &i, &j, &used) != 2
                           : sscanf(name + n, "[%d]%n", &i, &used) != 1)
            return 0;
        if (name[n + used] || i < 1 || i > ARRAYS[k].rows || j < 1 ||
            j > (ARRAYS[k].cols ? ARRAYS[k].cols : 1))
            return 0;
        *vr = ARRAYS[k].vr + (unsigned)((i - 1) * (ARRAYS[k].cols ? ARRAYS[k].cols : 1) + j - 1);
        *type = 'R';
        return 1;
    }
    return 0;
}

int model_load_resources(ModelData *m, const char *resource_dir, char *msg, size_t len) {
    char path[1200], line[256], name[64], value[128];
    FILE *f;
    int lineno = 0;
    if (!resource_dir) return 0;
    snprintf(path, sizeof path, "%s/start_values.txt", resource_dir);
    f = fopen(path, "r");
    if (!f) return 0; /* no resources: the defaults above */
    while (fgets(line, sizeof line, f)) {
        unsigned vr;
        char type;
        char *end = NULL;
        int rc = VR_UNKNOWN;
        lineno++;
        if (line[0] == '#' || line[0] == '\n') continue;
        if (sscanf(line, "%63s %127s", name, value) != 2) {
            snprintf(msg, len, "%s line %d: expected 'name value'", path, lineno);
            fclose(f);
            return -1;
        }
        if (!lookup(name, &vr, &type)) {
            rc = VR_UNKNOWN;
        } else if (type == 'R') {
            double v = strtod(value, &end);
            rc = *end ? VR_UNKNOWN : model_set_real(m, vr, v, 0);
        } else {
            long v = strtol(value, &end, 10);
            if (type == 'B' && !strcmp(value, "true")) v = 1, end = value + 4;
            if (type == 'B' && !strcmp(value, "false")) v = 0, end = value + 5;
            rc = *end ? VR_UNKNOWN
                      : (type == 'I' ? model_set_integer(m, vr, (int)v, 0)
                                     : model_set_boolean(m, vr, v != 0, 0));
        }
        if (rc != VR_OK) {
            snprintf(msg, len, "%s line %d: bad entry '%s %s'", path, lineno, name, value);
            fclose(f);
            return -1;
        }
    }
    fclose(f);
    return 0;
}

