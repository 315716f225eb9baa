/* PneumaticPendulum: what the generic FMI glue needs to know of this model.
 *
 * States s = [x, x_dot, theta, theta_dot, F, F_dot, p_chamber_A, p_chamber_B, spool,
 * spool_dot, coupling_offset, coupling_slip_velocity]: the mechanics, the paper actuator's force model (eq. 22 of Wiboonjaroen &
 * Sujitjorn; model of Zilic, Pavkovic & Zorc 2009) and the pneumatic actuator's chambers
 * and valve spool (docs/pneumatic-model.md), the piston's offset from the slider and its
 * relative velocity while the magnetic coupling slips (both 0 while it holds).  Both actuators have every state; the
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
#define LOG_CATEGORIES {"logStatusError", "logStatusWarning", "logEvents"}
#define NX 12 /* continuous states */
#define NX_MECH 4 /* x, x_dot, theta, theta_dot */
#define IX_PA 6  /* index of p_chamber_A in s (then p_chamber_B, spool, spool_dot) */
#define IX_CPL 10 /* index of coupling_offset in s (then coupling_slip_velocity) */
#define NZ 4 /* event indicators */

/* Value references come in blocks, each starting at a fixed base (the numbers users and
 * logs have seen) and closed by an end marker VR_END_<block> = one past its last member,
 * which the compiler keeps right as members are added.  VR_BLOCK_FITS below refuses to
 * compile a block that has grown into the next one's base (C would otherwise give two
 * variables the same value reference without a word).  Free slots today: 2 after the
 * outputs, 3 after the real parameters, 5 after the integers, 2 after the pneumatic
 * states, 9 after F_a, 7 after the pneumatic parameters, 7 after the modes, 5 after the
 * coupling (base 110).  A full block continues in a new
 * block at a new base above the last one (with its own end marker and check), never by
 * moving existing references. */
typedef enum {
    /* Real: states (outputs, start values = initial state) */
    vr_x = 0, vr_x_dot, vr_theta, vr_theta_dot, vr_F, vr_F_dot,
    /* Real: state derivatives (local) */
    vr_der_x, vr_der_x_dot, vr_der_theta, vr_der_theta_dot, vr_der_F, vr_der_F_dot,
    /* Real: inputs */
    vr_u, vr_F_dist, vr_tau_dist,
    /* Real: further outputs */
    vr_p_A, vr_p_B, vr_F_fr,
    VR_END_OUTPUTS,
    /* Real: parameters, named like pendhil.plant.PendulumParams */
    vr_m_s = 20, vr_m_p, vr_L, vr_A_p, vr_V_0, vr_p_s, vr_p_0, vr_K_v, vr_K_0, vr_Omega_0,
    vr_zeta, vr_T_D, vr_F_s, vr_F_c, vr_b, vr_delta, vr_v_s, vr_g, vr_stroke, vr_u_max,
    vr_cs_tolerance,
    /* Real: the initial state as parameters (masters that set only parameters and inputs,
     * e.g. libcosim from SSP); before initialisation each is the same value as the start
     * value of its state (setting either sets both) */
    vr_x_start, vr_x_dot_start, vr_theta_start, vr_theta_dot_start, vr_F_start, vr_F_dot_start,
    VR_END_REAL_PARAMS,
    /* Integer */
    vr_friction = 50, vr_td_coupling, vr_stuck, vr_end_stop, vr_force_limited,
    VR_END_INTEGERS,
    /* Real: the pneumatic actuator's states s[6..9] and their derivatives */
    vr_p_chamber_A = 60, vr_p_chamber_B, vr_spool, vr_spool_dot,
    vr_der_p_chamber_A, vr_der_p_chamber_B, vr_der_spool, vr_der_spool_dot,
    VR_END_PNEU_STATES,
    /* Real: further output */
    vr_F_a = 70,
    VR_END_FORCE,
    /* Real: parameters of the pneumatic actuator (docs/pneumatic-model.md) */
    vr_V_dead = 80, vr_T_s, vr_C_valve, vr_b_cr, vr_r_lam, vr_leak, vr_omega_v, vr_zeta_v,
    vr_n_poly, vr_p_A_start, vr_p_B_start,
    /* the rodless cylinder's magnetic coupling (docs/pneumatic-model.md) */
    vr_F_hold, vr_m_piston,
    VR_END_PNEU_PARAMS,
    /* Integer */
    vr_actuator = 100, vr_cs_solver,
    /* Integer (local): +1 / -1 while the magnetic coupling slips, else 0 */
    vr_decoupled,
    VR_END_MODES,
    /* Real: the magnetic coupling's states s[10..11], their derivatives, its force */
    vr_coupling_offset = 110, vr_coupling_slip_velocity,
    vr_der_coupling_offset, vr_der_coupling_slip_velocity, vr_F_coupling,
    VR_END_COUPLING
} ValueReference;

/* compiles only while block `end` stays below the base `next` of the block after it (an
 * array of negative size otherwise: C99 has no _Static_assert) */
#define VR_BLOCK_FITS(name, end, next) typedef char vr_block_fits_##name[(end) <= (next) ? 1 : -1]
VR_BLOCK_FITS(outputs, VR_END_OUTPUTS, vr_m_s);
VR_BLOCK_FITS(real_params, VR_END_REAL_PARAMS, vr_friction);
VR_BLOCK_FITS(integers, VR_END_INTEGERS, vr_p_chamber_A);
VR_BLOCK_FITS(pneu_states, VR_END_PNEU_STATES, vr_F_a);
VR_BLOCK_FITS(force, VR_END_FORCE, vr_V_dead);
VR_BLOCK_FITS(pneu_params, VR_END_PNEU_PARAMS, vr_actuator);
VR_BLOCK_FITS(modes, VR_END_MODES, vr_coupling_offset);
/* the initial-state parameters x_start ... F_dot_start mirror the states x ... F_dot one
 * to one (variables.c indexes s_start by them); a new real parameter goes after them */
VR_BLOCK_FITS(start_values, vr_F_dot_start - vr_x_start, vr_F_dot - vr_x);
VR_BLOCK_FITS(start_values_all, vr_F_dot - vr_x, vr_F_dot_start - vr_x_start);

/* the ranges of settable real parameters (fixed once the FMU runs): first ... end − 1 */
#define VR_FIRST_REAL_PARAM vr_m_s
#define VR_FIRST_PNEU_PARAM vr_V_dead

/* Inputs beyond these bounds are clamped to them with a warning (fmu/README.md, Interface):
 * |u| <= INPUT_BOUND_U u_max, |F_dist| <= INPUT_BOUND_F_DIST N, |tau_dist| <=
 * INPUT_BOUND_TAU_DIST N m */
#define INPUT_BOUND_U 100.0
#define INPUT_BOUND_F_DIST 1e5
#define INPUT_BOUND_TAU_DIST 1e4

/* index into FRICTION_MODELS / TD_COUPLINGS of src/pendhil/plant/params.py */
enum { FRICTION_OFF = 0, FRICTION_VISCOUS = 1, FRICTION_STRIBECK = 2 };
enum { TD_CART = 0, TD_CONSISTENT = 1 };
/* the FMU's `actuator` parameter (docs/pneumatic-model.md) */
enum { ACT_PAPER = 0, ACT_PNEUMATIC = 1 };
/* the co-simulation solver (`cs_solver`, solver.c) */
enum { CS_DOPRI = 0, CS_ROSENBROCK = 1, CS_AUTO = 2 };

/* event indicator bits (model_update's `forced` argument) */
enum { EV_SLIDER = 1u, EV_STOP = 2u, EV_FORCE = 4u, EV_COUPLING = 8u };

typedef struct {
    double m_s, m_p, L, A_p, V_0, p_s, p_0, K_v, K_0, Omega_0, zeta, T_D, F_s, F_c, b,
        delta, v_s, g, stroke, u_max, cs_tolerance;
    /* pneumatic actuator */
    double V_dead, T_s, C_valve, b_cr, r_lam, leak, omega_v, zeta_v, n_poly, p_A_start,
        p_B_start;
    /* magnetic coupling: holding force (0 = rigid) and the piston's share of m_s */
    double F_hold, m_piston;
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
    int slip;         /* +1 / -1: the magnetic coupling slips, piston faster / slower than
                       * the slider (coupling_slip_velocity > 0 / < 0); 0: it holds */
    double h_last;    /* last internal step of the co-simulation solver, s */
    int auto_ros;     /* cs_solver = 2: 1 while Rosenbrock runs (chosen per doStep) */
    int auto_stiff;   /* cs_solver = 2: consecutive doSteps Dormand-Prince found stiff */
    int initialised;  /* 1 once model_init_modes has run (the modes above are valid) */
} ModelData;

#endif
