/* The instance of the generic FMI 3.0 glue (fmi3.c, fmi3_modes.c): internal.
 *
 * The same model interface (fmu_model.h) as the FMI 2.0 glue: an FMU built from one
 * model directory with fmi3*.c instead of fmi2*.c is its FMI 3.0 twin. Two kinds of
 * variables exist only in FMI 3.0 and are served here: the independent variable `time`
 * (FMI3_TIME_VR) and the event indicators (FMI3_INDICATOR_VR + i), written into
 * modelDescription3.xml by fmu/fmi3/description.py. */
#ifndef PENDHIL_FMI3_INSTANCE_H
#define PENDHIL_FMI3_INSTANCE_H

#include "fmi3Functions.h"
#include "fmu_model.h"

#define FMI3_TIME_VR 1000000u
#define FMI3_INDICATOR_VR 1000001u

typedef enum {
    S3_INSTANTIATED = 1, S3_INIT = 2, S3_EVENT = 4, S3_CONT = 8, S3_STEP = 16,
    S3_TERMINATED = 32, S3_ERROR = 64
} Phase3;

typedef struct {
    ModelData m;
    ModelData m0; /* the instantiated state, for fmi3Reset */
    int model_exchange;
    char name[128];
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    int logging;       /* fmi3SetDebugLogging: fmi3OK messages on */
    unsigned log_mask; /* bit i: category LOG_CATEGORIES[i] on */
    int stop_defined;
    double stop_time;
    Phase3 phase;
} Instance3;

#define ANY3 (S3_INSTANTIATED | S3_INIT | S3_EVENT | S3_CONT | S3_STEP | S3_TERMINATED | S3_ERROR)
#define RUNNING3 (S3_EVENT | S3_CONT | S3_STEP)

void log3(Instance3 *c, fmi3Status status, const char *category, const char *fmt, ...);
fmi3Status fail3(Instance3 *c, const char *fmt, const char *detail);
int bad3(Instance3 *c, const char *fn, unsigned allowed);
unsigned log_bit3(const char *category);

#endif
