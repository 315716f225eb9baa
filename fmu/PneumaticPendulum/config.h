/* PneumaticPendulum: what the generic FMI glue needs to know of this model.
 *
 * States s = [x, x_dot, theta, theta_dot, F, F_dot, p_chamber_A, p_chamber_B, spool,
 * spool_dot]: the mechanics, the paper actuator's force model (eq. 22 of Wiboonjaroen &
 * Sujitjorn; model of Zilic, Pavkovic & Zorc 2009) and the pneumatic actuator's chambers
 * and valve spool (docs/pneumatic-model.md).  Both actuators have every state; the
 * other actuator's states have derivative 0.  The equations are derived in fmu/README.md.
 *
 * The value references below are the valueReference attributes of modelDescription.xml:
 * keep the two in step (tests/fmu/test_fmu.py checks every name against its reference).
 */
#ifndef PENDHIL_CONFIG_H
#define PENDHIL_CONFIG_H

#define MODEL_IDENTIFIER "PneumaticPendulum"
#define HAS_MODEL_EXCHANGE 1
/* the LogCategories of modelDescription.xml */
#define LOG_CATEGORIES {"logStatusError", "logEvents"}
#define NX 10 /* continuous states */
#define NX_MECH 4 /* x, x_dot, theta, theta_dot */
#define IX_PA 6  /* index of p_chamber_A in s (then p_chamber_B, spool, spool_dot) */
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
    /* Real: the initial state as parameters (masters that set only parameters and inputs,
     * e.g. libcosim from SSP); before initialisation each is the same value as the start
     * value of its state (setting either sets both) */
    vr_x_start, vr_x_dot_start, vr_theta_start, vr_theta_dot_start, vr_F_start, vr_F_dot_start,
    /* Integer */
    vr_friction = 50, vr_td_coupling, vr_stuck, vr_end_stop, vr_force_limited,
    /* Real: the pneumatic actuator's states s[6..9] and their derivatives */
    vr_p_chamber_A = 60, vr_p_chamber_B, vr_spool, vr_spool_dot,
    vr_der_p_chamber_A, vr_der_p_chamber_B, vr_der_spool, vr_der_spool_dot,
    /* Real: further output */
    vr_F_a = 70,
    /* Real: parameters of the pneumatic actuator (docs/pneumatic-model.md) */
    vr_V_dead = 80, vr_T_s, vr_C_valve, vr_b_cr, vr_r_lam, vr_leak, vr_omega_v, vr_zeta_v,
    vr_n_poly, vr_p_A_start, vr_p_B_start,
    /* Integer */
    vr_actuator = 100, vr_cs_solver
} ValueReference;

#define VR_FIRST_REAL_PARAM vr_m_s
#define VR_LAST_REAL_PARAM vr_F_dot_start
#define VR_FIRST_PNEU_PARAM vr_V_dead
#define VR_LAST_PNEU_PARAM vr_p_B_start

/* index into FRICTION_MODELS / TD_COUPLINGS of src/pendhil/plant/params.py */
enum { FRICTION_OFF = 0, FRICTION_VISCOUS = 1, FRICTION_STRIBECK = 2 };
enum { TD_CART = 0, TD_CONSISTENT = 1 };
/* the FMU's `actuator` parameter (docs/pneumatic-model.md) */
enum { ACT_PAPER = 0, ACT_PNEUMATIC = 1 };
/* the co-simulation solver (`cs_solver`, solver.c) */
enum { CS_DOPRI = 0, CS_ROSENBROCK = 1 };

/* event indicator bits (model_update's `forced` argument) */
enum { EV_SLIDER = 1u, EV_STOP = 2u, EV_FORCE = 4u };

typedef struct {
    double m_s, m_p, L, A_p, V_0, p_s, p_0, K_v, K_0, Omega_0, zeta, T_D, F_s, F_c, b,
        delta, v_s, g, stroke, u_max, cs_tolerance;
    /* pneumatic actuator */
    double V_dead, T_s, C_valve, b_cr, r_lam, leak, omega_v, zeta_v, n_poly, p_A_start,
        p_B_start;
    int friction, td_coupling, actuator, cs_solver;
} Params;

typedef struct {
    Params p;
    double s[NX];              /* continuous state */
    double s_start[NX];        /* the initial state as given (x_start ... F_dot_start) */
    double u, F_dist, tau_dist; /* inputs */
    double time;
    /* discrete (mode) state */
    int stuck;        /* 1: slider at rest, held by static friction and/or an end stop */
    int dir;          /* sliding direction (+1/-1) while not stuck (Stribeck friction) */
    int end_stop;     /* +1 / -1: resting against the end stop at +stroke / -stroke */
    int force_limit;  /* +1 / -1: cylinder force held at +F_max / -F_max */
    double h_last;    /* last internal step of the co-simulation solver, s */
    int initialised;  /* 1 once model_init_modes has run (the modes above are valid) */
} ModelData;

#endif
