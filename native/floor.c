/* pendhil_floor: the floor of benchmarks/masters.py — the closed loop of two FMI 2.0 CS
 * FMUs (a plant and a controller reading its states) stepped from a small C driver, with
 * nothing between the FMI calls.
 *
 *   pendhil_floor PLANT_DIR PLANT_ID PLANT_GUID CTRL_DIR CTRL_ID CTRL_GUID STEPS TS
 *                 OUT_VRS(6, comma) U_VR CTRL_IN_VRS(6) CTRL_U_VR [r:VR=VALUE | i:VR=VALUE …]
 *
 * Per step (sequential, pendhil's order): get the plant's 6 states, set them on the
 * controller, fmi2DoStep the controller, get u, set u on the plant, fmi2DoStep the plant.
 * r:/i: entries are plant Real/Integer parameters set before initialisation. Prints one
 * JSON object: steps, wall seconds, microseconds per step, the final theta (VR of out[2]).
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h" /* fmu/include/ (CMakeLists.txt) */

typedef struct {
    void *lib;
    fmi2Component c;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2SetIntegerTYPE *set_int;
    fmi2DoStepTYPE *do_step;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *leave;
} fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    (void)category;
    fprintf(stderr, "[%s %d] %s\n", name, (int)status, message);
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "pendhil_floor: missing symbol %s\n", name);
        exit(2);
    }
    return f;
}

static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};

static void open_fmu(fmu *f, const char *dir, const char *id, const char *guid) {
    char so[4096], uri[4200];
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    snprintf(so, sizeof so, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    f->lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "pendhil_floor: %s\n", dlerror());
        exit(2);
    }
    *(void **)&instantiate = sym(f->lib, "fmi2Instantiate");
    *(void **)&setup = sym(f->lib, "fmi2SetupExperiment");
    *(void **)&f->enter = sym(f->lib, "fmi2EnterInitializationMode");
    *(void **)&f->leave = sym(f->lib, "fmi2ExitInitializationMode");
    *(void **)&f->set_real = sym(f->lib, "fmi2SetReal");
    *(void **)&f->get_real = sym(f->lib, "fmi2GetReal");
    *(void **)&f->set_int = sym(f->lib, "fmi2SetInteger");
    *(void **)&f->do_step = sym(f->lib, "fmi2DoStep");
    f->c = instantiate(id, fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2False);
    if (!f->c || setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) {
        fprintf(stderr, "pendhil_floor: cannot instantiate %s\n", id);
        exit(1);
    }
}

static void vrs(const char *text, fmi2ValueReference *out, int n) {
    char *end;
    int i;
    for (i = 0; i < n; i++) {
        out[i] = (fmi2ValueReference)strtoul(text, &end, 10);
        text = *end == ',' ? end + 1 : end;
    }
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    fmu plant, ctrl;
    fmi2ValueReference out_vr[6], in_vr[6], u_vr, cu_vr;
    double x[6], u = 0.0, t = 0.0, ts, t0, wall;
    long steps, k;
    int a;
    if (argc < 13) {
        fprintf(stderr, "usage: see the comment at the top of native/floor.c\n");
        return 2;
    }
    steps = atol(argv[7]);
    ts = atof(argv[8]);
    vrs(argv[9], out_vr, 6);
    u_vr = (fmi2ValueReference)strtoul(argv[10], NULL, 10);
    vrs(argv[11], in_vr, 6);
    cu_vr = (fmi2ValueReference)strtoul(argv[12], NULL, 10);
    open_fmu(&plant, argv[1], argv[2], argv[3]);
    open_fmu(&ctrl, argv[4], argv[5], argv[6]);
    for (a = 13; a < argc; a++) {
        char kind = argv[a][0];
        char *eq = strchr(argv[a], '=');
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[a] + 2, NULL, 10);
        if (!eq || argv[a][1] != ':') return 2;
        if (kind == 'r') {
            double v = atof(eq + 1);
            plant.set_real(plant.c, &vr, 1, &v);
        } else {
            int v = atoi(eq + 1);
            plant.set_int(plant.c, &vr, 1, &v);
        }
    }
    if (plant.enter(plant.c) != fmi2OK || plant.leave(plant.c) != fmi2OK ||
        ctrl.enter(ctrl.c) != fmi2OK || ctrl.leave(ctrl.c) != fmi2OK) {
        fprintf(stderr, "pendhil_floor: initialisation failed\n");
        return 1;
    }
    t0 = now();
    for (k = 0; k < steps; k++) {
        if (plant.get_real(plant.c, out_vr, 6, x) > fmi2Warning ||
            ctrl.set_real(ctrl.c, in_vr, 6, x) > fmi2Warning ||
            ctrl.do_step(ctrl.c, t, ts, fmi2True) > fmi2Warning ||
            ctrl.get_real(ctrl.c, &cu_vr, 1, &u) > fmi2Warning ||
            plant.set_real(plant.c, &u_vr, 1, &u) > fmi2Warning ||
            plant.do_step(plant.c, t, ts, fmi2True) > fmi2Warning) {
            fprintf(stderr, "pendhil_floor: step %ld failed\n", k);
            return 1;
        }
        t += ts;
    }
    wall = now() - t0;
    plant.get_real(plant.c, out_vr, 6, x);
    printf("{\"steps\": %ld, \"wall_s\": %.6f, \"us_per_step\": %.4f, \"theta\": %.17g}\n",
           steps, wall, 1e6 * wall / (double)steps, x[2]);
    return 0;
}
