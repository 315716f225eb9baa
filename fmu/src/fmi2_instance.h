/* The instance of the generic FMI 2.0 glue (fmi2.c, fmi2_modes.c): internal. */
#ifndef PENDHIL_FMI2_INSTANCE_H
#define PENDHIL_FMI2_INSTANCE_H

#include "fmi2Functions.h"
#include "fmu_model.h"

typedef enum {
    ST_INSTANTIATED = 1, ST_INIT = 2, ST_EVENT = 4, ST_CONT = 8, ST_STEP = 16,
    ST_TERMINATED = 32, ST_ERROR = 64
} Phase;

typedef struct {
    ModelData m;
    ModelData m0; /* the instantiated state, for fmi2Reset */
    fmi2Type type;
    char name[128];
    fmi2CallbackFunctions cb;
    unsigned log_mask; /* bit i: category LOG_CATEGORIES[i] on (debug logging) */
    int stop_defined;  /* fmi2SetupExperiment gave a stop time: no step beyond it */
    double stop_time;
    Phase phase;
} Instance;

/* bit of a log category in Instance.log_mask (LOG_CATEGORIES of config.h) */
unsigned log_bit(const char *category);


#define ANY (ST_INSTANTIATED | ST_INIT | ST_EVENT | ST_CONT | ST_STEP | ST_TERMINATED | ST_ERROR)
#define RUNNING (ST_EVENT | ST_CONT | ST_STEP)


/* log through the importer's callback: errors and warnings always, fmi2OK messages only
 * while their category is on (fmi2SetDebugLogging) */
void logmsg(Instance *c, fmi2Status status, const char *category, const char *fmt, ...);
/* log fmt (with one %s for detail) as an error; returns fmi2Error */
fmi2Status fail(Instance *c, const char *fmt, const char *detail);
/* 1 (and an error logged) if c is NULL or the call fn is not allowed in its phase */
int bad(Instance *c, const char *fn, unsigned allowed);

#endif
