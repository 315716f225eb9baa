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
    double F_a;    /* force of the air on the piston, A_p (p_A - p_B) or the paper's (N) */
    double F_k;    /* force the magnetic coupling transmits to the slider (N; F_a if rigid) */
} Eval;

/* Derived quantities */
double model_force_limit(const Params *p);
/* the chamber pressures p_A, p_B (outputs, both actuators) */
void model_pressures(const ModelData *m, double *p_A, double *p_B);
/* the force the cylinder exerts on the slider at state s */
double model_acting_force(const ModelData *m, const double *s);
/* ISO 6358 mass flow through an edge (signed, kg/s) and the valve-at-null pressure */
double model_edge_flow(const Params *p, double C, double p_u, double p_d);
double model_null_pressure(const Params *p);
/* the chamber pressure states from p_A_start, p_B_start (0: the valve-at-null pressure) */
void model_pressure_start(ModelData *m);
/* number of states the current actuator integrates (the solver's error norm) */
int model_active_states(const ModelData *m);
/* m itself once initialised; before (Initialization Mode) a copy in tmp with the modes
 * and start values model_init_modes gives, so derivatives, outputs and indicators read in
 * Initialization Mode equal those right after it */
const ModelData *model_effective(const ModelData *m, ModelData *tmp);
/* Right-hand side for state s with the modes of m. */
void model_eval(const ModelData *m, const double *s, Eval *e);
/* Event indicators (> 0 while the current modes are valid). */
void model_indicators(const ModelData *m, const double *s, double z[NZ]);
/* Event iteration: switch modes, apply impacts. `forced` names indicators whose root was
 * located just now (their transition is taken even if round-off left the state a hair
 * short of it).  Returns 1 if continuous states were changed. */
int model_update(ModelData *m, unsigned forced);

#endif
