/* Pneumatic inverted pendulum: the physics, independent of FMI (the FMI-facing functions
 * are declared in fmu_model.h, the types in config.h). */
#ifndef PENDHIL_MODEL_H
#define PENDHIL_MODEL_H

#include "fmu_model.h"

/* Everything the right-hand side computes for one state. */
typedef struct {
    double dx[NX];
    double N_x;    /* force on the slider that the rail must supply to hold it (N) */
    double F_fr;   /* friction force (N, opposes positive motion) */
    double F_wall; /* end-stop reaction (N) */
    double a_F;    /* unconstrained d2F/dt2 of the force model (N/s2) */
} Eval;

/* Derived quantities */
double model_force_limit(const Params *p);
void model_pressures(const ModelData *m, double *p_A, double *p_B);
/* Right-hand side for state s with the modes of m. */
void model_eval(const ModelData *m, const double *s, Eval *e);
/* Event indicators (> 0 while the current modes are valid). */
void model_indicators(const ModelData *m, const double *s, double z[NZ]);
/* Event iteration: switch modes, apply impacts. `forced` names indicators whose root was
 * located just now (their transition is taken even if round-off left the state a hair
 * short of it).  Returns 1 if continuous states were changed. */
int model_update(ModelData *m, unsigned forced);

#endif
