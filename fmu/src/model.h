/* Pneumatic inverted pendulum: the physics, independent of FMI.
 *
 * States s = [x, x_dot, theta, theta_dot, F, F_dot] (eq. 22 of Wiboonjaroen & Sujitjorn;
 * model of Zilic, Pavkovic & Zorc 2009).  The equations are derived in fmu/README.md.
 *
 * The value references below are the valueReference attributes of modelDescription.xml:
 * keep the two in step (tests/test_fmu.py checks every name against its reference).
 */
#ifndef PENDHIL_MODEL_H
#define PENDHIL_MODEL_H

#include <stddef.h>

#define NX 6 /* continuous states */
#define NZ 3 /* event indicators */

typedef enum {
    /* Real: states (outputs, start values = initial state) */
    vr_x = 0, vr_x_dot, vr_theta, vr_theta_dot, vr_F, vr_F_dot,
    /* Real: state derivatives (local) */
    vr_der_x, vr_der_x_dot, vr_der_theta, vr_der_theta_dot, vr_der_F, vr_der_F_dot,
    /* Real: inputs */
    vr_u, vr_F_dist, vr_tau_dist,
    /* Real: further outputs */
    vr_p_A, vr_p_B, vr_F_fr,
    /* Real: parameters, named like pendhil.plant.PendulumParams */
    vr_m_s = 20, vr_m_p, vr_L, vr_A_p, vr_V_0, vr_p_s, vr_p_0, vr_K_v, vr_K_0, vr_Omega_0,
    vr_zeta, vr_T_D, vr_F_s, vr_F_c, vr_b, vr_delta, vr_v_s, vr_g, vr_stroke, vr_u_max,
    vr_cs_tolerance,
    /* Integer */
    vr_friction = 50, vr_td_coupling, vr_stuck, vr_end_stop, vr_force_limited
} ValueReference;

#define VR_FIRST_REAL_PARAM vr_m_s
#define VR_LAST_REAL_PARAM vr_cs_tolerance

/* index into FRICTION_MODELS / TD_COUPLINGS of src/pendhil/plant/params.py */
enum { FRICTION_OFF = 0, FRICTION_VISCOUS = 1, FRICTION_STRIBECK = 2 };
enum { TD_CART = 0, TD_CONSISTENT = 1 };

/* event indicator bits (model_update's `forced` argument) */
enum { EV_SLIDER = 1u, EV_STOP = 2u, EV_FORCE = 4u };

typedef struct {
    double m_s, m_p, L, A_p, V_0, p_s, p_0, K_v, K_0, Omega_0, zeta, T_D, F_s, F_c, b,
        delta, v_s, g, stroke, u_max, cs_tolerance;
    int friction, td_coupling;
} Params;

typedef struct {
    Params p;
    double s[NX];              /* continuous state */
    double u, F_dist, tau_dist; /* inputs */
    double time;
    /* discrete (mode) state */
    int stuck;        /* 1: slider at rest, held by static friction and/or an end stop */
    int dir;          /* sliding direction (+1/-1) while not stuck (Stribeck friction) */
    int end_stop;     /* +1 / -1: resting against the end stop at +stroke / -stroke */
    int force_limit;  /* +1 / -1: cylinder force held at +F_max / -F_max */
    double h_last;    /* last internal step of the co-simulation solver, s */
} ModelData;

/* Everything the right-hand side computes for one state. */
typedef struct {
    double dx[NX];
    double N_x;    /* force on the slider that the rail must supply to hold it (N) */
    double F_fr;   /* friction force (N, opposes positive motion) */
    double F_wall; /* end-stop reaction (N) */
    double a_F;    /* unconstrained d2F/dt2 of the force model (N/s2) */
} Eval;

void model_set_defaults(ModelData *m);
/* NULL if the parameters and start state are valid, else a message (into buf). */
const char *model_check(const ModelData *m, char *buf, size_t len);
/* Derived quantities */
double model_force_limit(const Params *p);
void model_pressures(const ModelData *m, double *p_A, double *p_B);
/* Right-hand side for state s with the modes of m. */
void model_eval(const ModelData *m, const double *s, Eval *e);
/* Event indicators (> 0 while the current modes are valid). */
void model_indicators(const ModelData *m, const double *s, double z[NZ]);
/* Set the modes that hold at the current state (initialisation). */
void model_init_modes(ModelData *m);
/* Event iteration: switch modes, apply impacts. `forced` names indicators whose root was
 * located just now (their transition is taken even if round-off left the state a hair
 * short of it).  Returns 1 if continuous states were changed. */
int model_update(ModelData *m, unsigned forced);
/* Advance m by h seconds with the internal solver (inputs held). 0 on success. */
int model_do_step(ModelData *m, double h, char *msg, size_t len);

/* Value access for the FMI glue (0 ok, -1 unknown reference, -2 not settable) */
int model_get_real(const ModelData *m, unsigned vr, double *value);
int model_set_real(ModelData *m, unsigned vr, double value);
int model_get_integer(const ModelData *m, unsigned vr, int *value);
int model_set_integer(ModelData *m, unsigned vr, int value);

#endif
