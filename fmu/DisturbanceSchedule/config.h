/* DisturbanceSchedule: what the generic FMI glue needs to know of this model.
 *
 * The disturbance inputs of a pendhil scenario (pendhil.scenario.build.DisturbanceSchedule)
 * as a co-simulation FMU: piecewise-constant outputs F_dist (N, force on the slider, +x)
 * and tau_dist (N.m, torque on the pendulum, +theta) from a table of n change points
 *
 *   (t_edge[i], F_value[i], tau_value[i]),  i = 1..n,  t_edge strictly increasing,
 *
 * the outputs at time t being the row of the last change point t_edge[i] <= t (+1e-12 s,
 * pendhil's EDGE_TOLERANCE), 0 before the first. With Ts > 0 the schedule is sampled at
 * t_k = k.Ts, k = nearbyint(t / Ts) — exactly the time k*ts at which pendhil's loop reads
 * it, whatever sum of steps the master hands in — and held over each period.
 * The value references below are the valueReference attributes of modelDescription.xml.
 */
#ifndef PENDHIL_CONFIG_H
#define PENDHIL_CONFIG_H

#define MODEL_IDENTIFIER "DisturbanceSchedule"
#define HAS_MODEL_EXCHANGE 0
#define LOG_CATEGORIES {"logStatusError"}
#define NX 0
#define NZ 0
#define N_EDGES 32 /* the table's capacity */

typedef enum {
    /* Real outputs */
    vr_F_dist = 0, vr_tau_dist,
    /* Real parameters */
    vr_Ts = 10,
    vr_t_edge1 = 100,  /* t_edge[i]    = 100 + (i-1) */
    vr_F_value1 = 200, /* F_value[i]   = 200 + (i-1) */
    vr_tau_value1 = 300, /* tau_value[i] = 300 + (i-1) */
    /* Integer parameter */
    vr_n = 20
} ValueReference;

typedef struct {
    /* parameters */
    double Ts;
    int n;
    double t_edge[N_EDGES], F_value[N_EDGES], tau_value[N_EDGES];
    /* outputs */
    double F_dist, tau_dist;
    double time;
} ModelData;

#endif
