/* StatePIController: what the generic FMI glue needs to know of this model.
 *
 * The discrete state-PI block of pendhil.control.StatePI, stepped once per fmi2DoStep of
 * Ts (u in V relative to the valve neutral, paper convention u = Kp x + KI * integral x):
 *
 *   u_req_k = Kp.x_k + w_k,   u_k = shape(u_req_k),   w_{k+1} = w_k + Ts KI.x_k (+ anti-windup)
 *
 * The value references below are the valueReference attributes of modelDescription.xml
 * (tests/export/test_controller_fmu.py checks every name against its reference).
 */
#ifndef PENDHIL_CONFIG_H
#define PENDHIL_CONFIG_H

#define MODEL_IDENTIFIER "StatePIController"
#define HAS_MODEL_EXCHANGE 0
/* the LogCategories of modelDescription.xml */
#define LOG_CATEGORIES {"logStatusError", "logStatusWarning"}
#define NX 0
#define NZ 0
#define NS 6 /* states of the plant the block feeds back */
#define NY 3 /* measured outputs y = [x, theta, F] when the estimator is inside */

typedef enum {
    /* Real inputs: the plant state x = [x, x_dot, theta, theta_dot, F, F_dot], then the
     * actuator value applied for the previous output (tracking, bumpless start) */
    vr_x = 0, vr_x_dot, vr_theta, vr_theta_dot, vr_F, vr_F_dot, vr_u_applied,
    /* Real inputs of the wire sensor model (sensors = 1): the chamber pressures */
    vr_p_A, vr_p_B,
    /* Real outputs */
    vr_u = 10, vr_u_req, vr_w,
    /* Real parameters: gains (tunable), then the block's configuration */
    vr_Kp1 = 20, /* Kp[1..6] = 20..25 */
    vr_KI1 = 30, /* KI[1..6] = 30..35 */
    vr_Ts = 40, vr_u_min, vr_u_max, vr_rate_limit, vr_Kb, vr_u_safe, vr_w0, vr_w_reset,
    /* Boolean inputs */
    vr_fault = 100, vr_reset, vr_track,
    /* Boolean parameters */
    vr_bumpless = 110, vr_init_from_first,
    /* Integer outputs */
    vr_flags = 200, vr_steps,
    /* Integer parameters */
    vr_antiwindup = 210, vr_on_fault, vr_estimator, vr_sensors,
    /* Real outputs: the state the block used (the estimate with the estimator inside) */
    vr_x_hat1 = 250, /* x_hat[1..6] = 250..255 */
    /* Real parameters of the linear observer (pendhil.control.Estimator), row-major:
     * Phi = (I - M C) Ad, Gam = (I - M C) Bd, M, Ad, Bd, Cpinv = pinv(C), x_hat0 */
    vr_Phi11 = 300,   /* Phi[i,j]   = 300 + 6 (i-1) + (j-1) */
    vr_Gam1 = 340,    /* Gam[i]     = 340 + (i-1) */
    vr_M11 = 350,     /* M[i,j]     = 350 + 3 (i-1) + (j-1) */
    vr_Ad11 = 370,    /* Ad[i,j]    = 370 + 6 (i-1) + (j-1) */
    vr_Bd1 = 410,     /* Bd[i]      = 410 + (i-1) */
    vr_Cpinv11 = 420, /* Cpinv[i,j] = 420 + 3 (i-1) + (j-1) */
    vr_x_hat0_1 = 440, /* x_hat0[i]  = 440 + (i-1) */
    /* Real parameters of the sensor model (estimator.c, estimator_measure) */
    vr_q_x = 460, vr_q_theta, vr_q_F, vr_q_p, vr_A_p, vr_count_min, vr_count_max,
    vr_p_count_max
} ValueReference;

/* anti-windup modes: index into pendhil.control.blocks.ANTIWINDUP_MODES */
enum { AW_NONE = 0, AW_CLAMPING = 1, AW_BACK_CALCULATION = 2, AW_TRACKING = 3 };
/* fault outputs: index into pendhil.control.blocks.FAULT_OUTPUTS */
enum { FAULT_HOLD = 0, FAULT_SAFE = 1 };
/* sensor models: how the observer's y = [x, theta, F] is measured from the inputs */
enum { SENSORS_EXACT = 0, SENSORS_WIRE = 1, SENSORS_STEPS = 2 };
/* status bits of the flags output (pendhil.loop.FLAG_*) */
enum { FLAG_SATURATED = 1, FLAG_ANTIWINDUP = 2, FLAG_HELD = 4, FLAG_RATE_LIMITED = 8 };

typedef struct {
    /* parameters */
    double Kp[NS], KI[NS], Ts, u_min, u_max, rate_limit, Kb, u_safe, w0, w_reset;
    int antiwindup, on_fault, bumpless;
    int estimator;       /* 0: the inputs are the states; 1: x, theta, F are y, observed */
    int init_from_first; /* the first valid y sets x_hat = Cpinv y */
    double Phi[NS * NS], Gam[NS], M[NS * NY], Ad[NS * NS], Bd[NS], Cpinv[NS * NY], x_hat0[NS];
    int sensors; /* SENSORS_*: y exact, as the wire quantises it, or rounded to steps */
    double q_x, q_theta, q_F, q_p, A_p, count_min, count_max, p_count_max;
    /* inputs */
    double x[NS], u_applied, p_A, p_B;
    int fault, reset, track;
    /* outputs and state */
    double u, u_req, w;
    int flags, steps;
    /* derived at initialisation (and when a gain is tuned): Ts.KI, Ts.Kb, Ts.rate_limit */
    double tki[NS], tkb, du;
    int started; /* a step has been taken since initialisation */
    double x_hat[NS]; /* the state fed back in the last step */
    int est_started;  /* the estimator has had a valid measurement */
    double u_prev;    /* the output of the last step (0 before the first): the observer's input */
    double time;
} ModelData;

#endif
