/* fmu_bench: microseconds per fmi2DoStep of PneumaticPendulum, called from C.
 *
 *   fmu_bench <unzipped FMU directory> [steps=5000] [repeats=5] [h=0.001]
 *
 * Loads binaries/<platform>/PneumaticPendulum.so with dlopen (the same binary any FMI
 * tool would load), runs a co-simulation with a stick-slip drive (u = 0.6 V sin(2 pi 2 t),
 * Stribeck friction, theta0 = 0.01) and times each set-input / doStep / get-9-outputs
 * cycle.  Prints one JSON object: the median over repeats of the per-repeat medians, the
 * p99 and the mean, in microseconds.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#include "fmu_guid.h" /* MODEL_GUID, generated from modelDescription.xml */
#define GUID MODEL_GUID

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    (void)category;
    fprintf(stderr, "[%s %d] %s\n", name, (int)status, message);
}

static void *load(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "fmu_bench: missing symbol %s\n", name);
        exit(2);
    }
    return f;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    char so[4096], uri[4200];
    int steps = argc > 2 ? atoi(argv[2]) : 5000, repeats = argc > 3 ? atoi(argv[3]) : 5;
    double h = argc > 4 ? atof(argv[4]) : 1e-3;
    double *dt, *medians, all_mean = 0.0, p99 = 0.0;
    const char *platform = sizeof(void *) == 8 ? "linux64" : "linux32";
    void *lib;
    int r, k;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const fmi2ValueReference vr_in[3] = {12, 13, 14};
    const fmi2ValueReference vr_out[9] = {0, 1, 2, 3, 4, 5, 15, 16, 17};
    const fmi2ValueReference vr_theta = 2;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *leave;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2FreeInstanceTYPE *free_instance;

    if (argc < 2 || steps < 1 || repeats < 1 || !(h > 0.0)) {
        fprintf(stderr, "usage: fmu_bench <unzipped FMU dir> [steps] [repeats] [h]\n");
        return 2;
    }
    snprintf(so, sizeof so, "%s/binaries/%s/PneumaticPendulum.so", argv[1], platform);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "fmu_bench: %s\n", dlerror());
        return 2;
    }
    *(void **)&instantiate = load(lib, "fmi2Instantiate");
    *(void **)&setup = load(lib, "fmi2SetupExperiment");
    *(void **)&enter = load(lib, "fmi2EnterInitializationMode");
    *(void **)&leave = load(lib, "fmi2ExitInitializationMode");
    *(void **)&set_real = load(lib, "fmi2SetReal");
    *(void **)&get_real = load(lib, "fmi2GetReal");
    *(void **)&do_step = load(lib, "fmi2DoStep");
    *(void **)&free_instance = load(lib, "fmi2FreeInstance");

    dt = malloc(sizeof(double) * (size_t)steps);
    medians = malloc(sizeof(double) * (size_t)repeats);
    for (r = 0; r < repeats; r++) {
        double theta0 = 0.01, t = 0.0, out[9], in[3] = {0.0, 0.0, 0.0};
        fmi2Component c = instantiate("bench", fmi2CoSimulation, GUID, uri, &cb, fmi2False,
                                      fmi2False);
        if (!c || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
            set_real(c, &vr_theta, 1, &theta0) != fmi2OK || enter(c) != fmi2OK ||
            leave(c) != fmi2OK) {
            fprintf(stderr, "fmu_bench: initialisation failed\n");
            return 1;
        }
        for (k = 0; k < steps; k++) {
            double t0 = now();
            in[0] = 0.6 * sin(2.0 * 3.14159265358979 * 2.0 * t);
            if (set_real(c, vr_in, 3, in) != fmi2OK || do_step(c, t, h, fmi2True) != fmi2OK ||
                get_real(c, vr_out, 9, out) != fmi2OK) {
                fprintf(stderr, "fmu_bench: step %d failed\n", k);
                return 1;
            }
            dt[k] = now() - t0;
            t += h;
        }
        free_instance(c);
        for (k = 0; k < steps; k++) all_mean += dt[k] / ((double)steps * repeats);
        qsort(dt, (size_t)steps, sizeof(double), cmp);
        medians[r] = dt[steps / 2];
        p99 = fmax(p99, dt[(size_t)(0.99 * (steps - 1))]);
    }
    qsort(medians, (size_t)repeats, sizeof(double), cmp);
    printf("{\"steps\": %d, \"repeats\": %d, \"h\": %g, \"median_us\": %.4f, "
           "\"p99_us\": %.4f, \"mean_us\": %.4f}\n",
           steps, repeats, h, 1e6 * medians[repeats / 2], 1e6 * p99, 1e6 * all_mean);
    free(dt);
    free(medians);
    dlclose(lib);
    return 0;
}
