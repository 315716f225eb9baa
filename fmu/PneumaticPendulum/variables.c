/* PneumaticPendulum: the FMI-facing functions of fmu_model.h (value access by value
 * reference, the model-exchange adapters); the physics is in model.c. */
#include "model.h"

#include <math.h>
#include <stdio.h>

/* nominal magnitudes of s (also the co-simulation solver's absolute error scale) */
const double model_nominals[NX] = {0.25, 0.5, 0.1, 1.0, 100.0, 1000.0, 1e5, 1e5, 1.0, 100.0,
                                  1e-3, 0.1};

int model_load_resources(ModelData *m, const char *resource_dir, char *msg, size_t len) {
    (void)m; (void)resource_dir; (void)msg; (void)len;
    return 0; /* everything is in the start values */
}

void model_get_derivatives(const ModelData *m0, double dx[NX]) {
    ModelData tmp;
    const ModelData *m = model_effective(m0, &tmp);
    Eval e;
    int i;
    model_eval(m, m->s, &e);
    for (i = 0; i < NX; i++) dx[i] = e.dx[i];
}

void model_get_indicators(const ModelData *m0, double z[NZ]) {
    ModelData tmp;
    const ModelData *m = model_effective(m0, &tmp);
    model_indicators(m, m->s, z);
}

int model_event_update(ModelData *m) { return model_update(m, 0); }

void model_describe_modes(const ModelData *m, char *buf, size_t len) {
    snprintf(buf, len, "t=%g: stuck=%d end_stop=%d force_limited=%d decoupled=%d", m->time,
             m->stuck, m->end_stop, m->force_limit, m->slip);
}

int model_get_boolean(const ModelData *m, unsigned vr, int *value) {
    (void)m; (void)vr; (void)value;
    return VR_UNKNOWN; /* no Boolean variables */
}

int model_set_boolean(ModelData *m, unsigned vr, int value, int running) {
    (void)m; (void)vr; (void)value; (void)running;
    return VR_UNKNOWN;
}

/* state index of a state's value reference, or -1 */
static int state_index(unsigned vr) {
    if (vr <= vr_F_dot) return (int)vr;
    if (vr >= vr_p_chamber_A && vr <= vr_spool_dot) return IX_PA + (int)(vr - vr_p_chamber_A);
    if (vr == vr_coupling_offset || vr == vr_coupling_slip_velocity)
        return IX_CPL + (int)(vr - vr_coupling_offset);
    return -1;
}

/* state index of a derivative's value reference, or -1 */
static int derivative_index(unsigned vr) {
    if (vr >= vr_der_x && vr <= vr_der_F_dot) return (int)(vr - vr_der_x);
    if (vr >= vr_der_p_chamber_A && vr <= vr_der_spool_dot)
        return IX_PA + (int)(vr - vr_der_p_chamber_A);
    if (vr == vr_der_coupling_offset || vr == vr_der_coupling_slip_velocity)
        return IX_CPL + (int)(vr - vr_der_coupling_offset);
    return -1;
}

static int is_calculated(unsigned vr) {
    return derivative_index(vr) >= 0 || (vr >= vr_p_A && vr <= vr_F_fr) || vr == vr_F_a
           || vr == vr_F_coupling;
}

int model_get_real(const ModelData *m0, unsigned vr, double *value) {
    ModelData tmp;
    const ModelData *m = model_effective(m0, &tmp);
    const Params *p = &m->p;
    int k = state_index(vr);
    if (k >= 0) { *value = m->s[k]; return VR_OK; }
    if (vr >= vr_x_start && vr <= vr_F_dot_start) {
        *value = m->s_start[vr - vr_x_start];
        return VR_OK;
    }
    k = derivative_index(vr);
    if (k >= 0) {
        Eval e;
        model_eval(m, m->s, &e);
        *value = e.dx[k];
        return VR_OK;
    }
    switch (vr) {
    case vr_u: *value = m->u; return VR_OK;
    case vr_F_dist: *value = m->F_dist; return VR_OK;
    case vr_tau_dist: *value = m->tau_dist; return VR_OK;
    case vr_p_A: { double a, b; model_pressures(m, &a, &b); *value = a; return VR_OK; }
    case vr_p_B: { double a, b; model_pressures(m, &a, &b); *value = b; return VR_OK; }
    case vr_F_fr: { Eval e; model_eval(m, m->s, &e); *value = e.F_fr; return VR_OK; }
    case vr_F_a: *value = model_acting_force(m, m->s); return VR_OK;
    case vr_F_coupling: { Eval e; model_eval(m, m->s, &e); *value = e.F_k; return VR_OK; }
    case vr_F_hold: *value = p->F_hold; return VR_OK;
    case vr_m_piston: *value = p->m_piston; return VR_OK;
    case vr_V_dead: *value = p->V_dead; return VR_OK;
    case vr_T_s: *value = p->T_s; return VR_OK;
    case vr_C_valve: *value = p->C_valve; return VR_OK;
    case vr_b_cr: *value = p->b_cr; return VR_OK;
    case vr_r_lam: *value = p->r_lam; return VR_OK;
    case vr_leak: *value = p->leak; return VR_OK;
    case vr_omega_v: *value = p->omega_v; return VR_OK;
    case vr_zeta_v: *value = p->zeta_v; return VR_OK;
    case vr_n_poly: *value = p->n_poly; return VR_OK;
    case vr_p_A_start: *value = p->p_A_start; return VR_OK;
    case vr_p_B_start: *value = p->p_B_start; return VR_OK;
    case vr_m_s: *value = p->m_s; return VR_OK;
    case vr_m_p: *value = p->m_p; return VR_OK;
    case vr_L: *value = p->L; return VR_OK;
    case vr_A_p: *value = p->A_p; return VR_OK;
    case vr_V_0: *value = p->V_0; return VR_OK;
    case vr_p_s: *value = p->p_s; return VR_OK;
    case vr_p_0: *value = p->p_0; return VR_OK;
    case vr_K_v: *value = p->K_v; return VR_OK;
    case vr_K_0: *value = p->K_0; return VR_OK;
    case vr_Omega_0: *value = p->Omega_0; return VR_OK;
    case vr_zeta: *value = p->zeta; return VR_OK;
    case vr_T_D: *value = p->T_D; return VR_OK;
    case vr_F_s: *value = p->F_s; return VR_OK;
    case vr_F_c: *value = p->F_c; return VR_OK;
    case vr_b: *value = p->b; return VR_OK;
    case vr_delta: *value = p->delta; return VR_OK;
    case vr_v_s: *value = p->v_s; return VR_OK;
    case vr_g: *value = p->g; return VR_OK;
    case vr_stroke: *value = p->stroke; return VR_OK;
    case vr_u_max: *value = p->u_max; return VR_OK;
    case vr_cs_tolerance: *value = p->cs_tolerance; return VR_OK;
    default: return VR_UNKNOWN;
    }
}

static int is_input(unsigned vr) { return vr == vr_u || vr == vr_F_dist || vr == vr_tau_dist; }

/* an input, clamped to +-bound (a value beyond it is a unit or wiring error, not a
 * command: the glue logs a warning); u beyond u_max itself is clipped by the valve */
static int set_input(double *to, double value, double bound) {
    if (fabs(value) > bound) {
        *to = copysign(bound, value);
        return VR_CLAMPED;
    }
    *to = value;
    return VR_OK;
}

/* the pressure states follow the parameters they start from until initialisation */
static int set_pneumatic(ModelData *m, unsigned vr, double value) {
    Params *p = &m->p;
    switch (vr) {
    case vr_V_dead: p->V_dead = value; return VR_OK;
    case vr_T_s: p->T_s = value; return VR_OK;
    case vr_C_valve: p->C_valve = value; return VR_OK;
    case vr_b_cr: p->b_cr = value; break;
    case vr_r_lam: p->r_lam = value; break;
    case vr_leak: p->leak = value; return VR_OK;
    case vr_omega_v: p->omega_v = value; return VR_OK;
    case vr_zeta_v: p->zeta_v = value; return VR_OK;
    case vr_n_poly: p->n_poly = value; return VR_OK;
    case vr_F_hold: p->F_hold = value; return VR_OK;
    case vr_m_piston: p->m_piston = value; return VR_OK;
    case vr_p_A_start: p->p_A_start = value; break;
    case vr_p_B_start: p->p_B_start = value; break;
    default: return VR_UNKNOWN;
    }
    model_pressure_start(m);
    return VR_OK;
}

int model_set_real(ModelData *m, unsigned vr, double value, int running) {
    Params *p = &m->p;
    int k;
    if (is_input(vr) && !isfinite(value)) return VR_NOT_FINITE;
    if (running && !is_input(vr)) {
        if (is_calculated(vr)) return VR_CALCULATED;
        if (vr <= vr_F_dot || (vr >= VR_FIRST_REAL_PARAM && vr < VR_END_REAL_PARAMS)
            || (vr >= VR_FIRST_PNEU_PARAM && vr < VR_END_PNEU_PARAMS))
            return VR_FIXED;
        if (state_index(vr) >= 0) return VR_CALCULATED;
        return VR_UNKNOWN;
    }
    if (vr <= vr_F_dot) { m->s[vr] = m->s_start[vr] = value; return VR_OK; }
    if (vr >= vr_x_start && vr <= vr_F_dot_start) {
        m->s[vr - vr_x_start] = m->s_start[vr - vr_x_start] = value;
        return VR_OK;
    }
    if (vr >= VR_FIRST_PNEU_PARAM && vr < VR_END_PNEU_PARAMS) return set_pneumatic(m, vr, value);
    k = state_index(vr);
    if (k >= 0) return VR_CALCULATED; /* chamber and spool states start from parameters */
    switch (vr) {
    case vr_u: return set_input(&m->u, value, INPUT_BOUND_U * p->u_max);
    case vr_F_dist: return set_input(&m->F_dist, value, INPUT_BOUND_F_DIST);
    case vr_tau_dist: return set_input(&m->tau_dist, value, INPUT_BOUND_TAU_DIST);
    case vr_m_s: p->m_s = value; return VR_OK;
    case vr_m_p: p->m_p = value; return VR_OK;
    case vr_L: p->L = value; return VR_OK;
    case vr_A_p: p->A_p = value; return VR_OK;
    case vr_V_0: p->V_0 = value; return VR_OK;
    case vr_p_s: p->p_s = value; model_pressure_start(m); return VR_OK;
    case vr_p_0: p->p_0 = value; model_pressure_start(m); return VR_OK;
    case vr_K_v: p->K_v = value; return VR_OK;
    case vr_K_0: p->K_0 = value; return VR_OK;
    case vr_Omega_0: p->Omega_0 = value; return VR_OK;
    case vr_zeta: p->zeta = value; return VR_OK;
    case vr_T_D: p->T_D = value; return VR_OK;
    case vr_F_s: p->F_s = value; return VR_OK;
    case vr_F_c: p->F_c = value; return VR_OK;
    case vr_b: p->b = value; return VR_OK;
    case vr_delta: p->delta = value; return VR_OK;
    case vr_v_s: p->v_s = value; return VR_OK;
    case vr_g: p->g = value; return VR_OK;
    case vr_stroke: p->stroke = value; return VR_OK;
    case vr_u_max: p->u_max = value; return VR_OK;
    case vr_cs_tolerance: p->cs_tolerance = value; return VR_OK;
    default: break;
    }
    if (is_calculated(vr)) return VR_CALCULATED;
    return VR_UNKNOWN;
}

int model_get_integer(const ModelData *m0, unsigned vr, int *value) {
    ModelData tmp;
    const ModelData *m = model_effective(m0, &tmp);
    switch (vr) {
    case vr_friction: *value = m->p.friction; return VR_OK;
    case vr_td_coupling: *value = m->p.td_coupling; return VR_OK;
    case vr_actuator: *value = m->p.actuator; return VR_OK;
    case vr_cs_solver: *value = m->p.cs_solver; return VR_OK;
    case vr_stuck: *value = m->stuck; return VR_OK;
    case vr_end_stop: *value = m->end_stop; return VR_OK;
    case vr_force_limited: *value = m->force_limit; return VR_OK;
    case vr_decoupled: *value = m->slip; return VR_OK;
    default: return VR_UNKNOWN;
    }
}

int model_set_integer(ModelData *m, unsigned vr, int value, int running) {
    if (running && (vr == vr_friction || vr == vr_td_coupling || vr == vr_actuator
                    || vr == vr_cs_solver))
        return VR_FIXED;
    switch (vr) {
    case vr_friction: m->p.friction = value; return VR_OK;
    case vr_td_coupling: m->p.td_coupling = value; return VR_OK;
    case vr_actuator: m->p.actuator = value; return VR_OK;
    case vr_cs_solver: m->p.cs_solver = value; return VR_OK;
    case vr_stuck: case vr_end_stop: case vr_force_limited: case vr_decoupled:
        return VR_CALCULATED;
    default: return VR_UNKNOWN;
    }
}
