/* StatePIController: what the generic FMI glue needs to know of this model.
 *
 * The discrete state-PI block of pendhil.control.StatePI, stepped once per fmi2DoStep of
 * Ts (u in V relative to the valve neutral, paper convention u = Kp x + KI * integral x):
 *
 *   u_req_k = Kp.x_k + w_k,   u_k = shape(u_req_k),   w_{k+1} = w_k + Ts KI.x_k (+ anti-windup)
 *
 * The value references below are the valueReference attributes of modelDescription.xml
 * (tests/test_controller_fmu.py checks every name against its reference).
 */
#ifndef PENDHIL_CONFIG_H
#define PENDHIL_CONFIG_H

#define MODEL_IDENTIFIER "StatePIController"
#define HAS_MODEL_EXCHANGE 0
#define NX 0
#define NZ 0
#define NS 6 /* states of the plant the block feeds back */

typedef enum {
    /* Real inputs: the plant state x = [x, x_dot, theta, theta_dot, F, F_dot], then the
     * actuator value applied for the previous output (tracking, bumpless start) */
    vr_x = 0, vr_x_dot, vr_theta, vr_theta_dot, vr_F, vr_F_dot, vr_u_applied,
    /* Real outputs */
    vr_u = 10, vr_u_req, vr_w,
    /* Real parameters: gains (tunable), then the block's configuration */
    vr_Kp1 = 20, /* Kp[1..6] = 20..25 */
    vr_KI1 = 30, /* KI[1..6] = 30..35 */
    vr_Ts = 40, vr_u_min, vr_u_max, vr_rate_limit, vr_Kb, vr_u_safe, vr_w0, vr_w_reset,
    /* Boolean inputs */
    vr_fault = 100, vr_reset, vr_track,
    /* Boolean parameter */
    vr_bumpless = 110,
    /* Integer outputs */
    vr_flags = 200, vr_steps,
    /* Integer parameters */
    vr_antiwindup = 210, vr_on_fault
} ValueReference;

/* anti-windup modes: index into pendhil.control.blocks.ANTIWINDUP_MODES */
enum { AW_NONE = 0, AW_CLAMPING = 1, AW_BACK_CALCULATION = 2, AW_TRACKING = 3 };
/* fault outputs: index into pendhil.control.blocks.FAULT_OUTPUTS */
enum { FAULT_HOLD = 0, FAULT_SAFE = 1 };
/* status bits of the flags output (pendhil.loop.FLAG_*) */
enum { FLAG_SATURATED = 1, FLAG_ANTIWINDUP = 2, FLAG_HELD = 4, FLAG_RATE_LIMITED = 8 };

typedef struct {
    /* parameters */
    double Kp[NS], KI[NS], Ts, u_min, u_max, rate_limit, Kb, u_safe, w0, w_reset;
    int antiwindup, on_fault, bumpless;
    /* inputs */
    double x[NS], u_applied;
    int fault, reset, track;
    /* outputs and state */
    double u, u_req, w;
    int flags, steps;
    /* derived at initialisation (and when a gain is tuned): Ts.KI, Ts.Kb, Ts.rate_limit */
    double tki[NS], tkb, du;
    int started; /* a step has been taken since initialisation */
    double time;
} ModelData;

#endif
