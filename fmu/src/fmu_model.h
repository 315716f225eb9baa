/* The interface between the generic FMI 2.0 glue (fmi2.c) and one model.
 *
 * Every model directory (fmu/<ModelIdentifier>/) holds
 *   config.h              MODEL_IDENTIFIER, NX, NZ, HAS_MODEL_EXCHANGE, LOG_CATEGORIES
 *                         (the XML's LogCategories, an initializer list), the ValueReference
 *                         enum (= the valueReference attributes of its modelDescription.xml)
 *                         and the ModelData struct (which has a `double time` member);
 *   model.c (and helpers) the functions declared below;
 *   modelDescription.xml  the variables; its guid is the one place the GUID is written:
 *                         CMake copies it into the generated header fmu_guid.h.
 * fmi2.c is the same file for every model and holds no model knowledge: it checks the
 * calling sequence, moves values through these functions, logs, and never returns NaN.
 */
#ifndef PENDHIL_FMU_MODEL_H
#define PENDHIL_FMU_MODEL_H

#include <stddef.h>

#include "config.h"
#include "fmu_guid.h" /* MODEL_GUID, generated from modelDescription.xml */

/* Result of the value accessors. */
enum {
    VR_OK = 0,
    VR_UNKNOWN = -1,    /* no variable of this type has this value reference */
    VR_CALCULATED = -2, /* the variable is computed by the model, not settable */
    VR_FIXED = -3,      /* settable only before initialisation ends */
    VR_NOT_FINITE = -4, /* the variable must be finite */
    VR_OUT_OF_RANGE = -5, /* a tuned parameter outside the range model_check allows */
    VR_CLAMPED = 1      /* set, but clamped to the input's documented bound (a warning) */
};

/* Start values: every variable to the start value its modelDescription.xml gives. */
void model_set_defaults(ModelData *m);
/* After model_set_defaults at instantiation: read what the model keeps in resources/
 * (resource_dir is a local directory path, or NULL when the importer gave none).
 * 0 on success, else a message in msg. */
int model_load_resources(ModelData *m, const char *resource_dir, char *msg, size_t len);
/* NULL if parameters, start values and inputs are valid, else a message (into buf). */
const char *model_check(const ModelData *m, char *buf, size_t len);
/* fmi2ExitInitializationMode, after a successful model_check. */
void model_init_modes(ModelData *m);
/* Co-simulation: advance m from m->time by h seconds, inputs held. 0 on success; < 0 on
 * failure (the glue returns Error), > 0 when the step was taken but deserves a warning
 * (the glue returns Warning and logs it as logStatusWarning); a message in msg for both. */
int model_do_step(ModelData *m, double h, char *msg, size_t len);

/* Value access; `running` is nonzero after initialisation (VR_* results). */
int model_get_real(const ModelData *m, unsigned vr, double *value);
int model_set_real(ModelData *m, unsigned vr, double value, int running);
int model_get_integer(const ModelData *m, unsigned vr, int *value);
int model_set_integer(ModelData *m, unsigned vr, int value, int running);
int model_get_boolean(const ModelData *m, unsigned vr, int *value);
int model_set_boolean(ModelData *m, unsigned vr, int value, int running);

#if HAS_MODEL_EXCHANGE
/* Nominal magnitudes of the continuous states (also the solver's absolute scale). */
extern const double model_nominals[NX];
void model_get_derivatives(const ModelData *m, double dx[NX]);
void model_get_indicators(const ModelData *m, double z[NZ]);
/* Event iteration at the current state; returns 1 if continuous states changed. */
int model_event_update(ModelData *m);
/* One line naming the current discrete modes (for the logEvents category). */
void model_describe_modes(const ModelData *m, char *buf, size_t len);
#endif

#endif
