/* PneumaticPendulum: the FMI-facing functions of fmu_model.h (value access by value
 * reference, the model-exchange adapters); the physics is in model.c. */
#include "model.h"

#include <math.h>
#include <stdio.h>

/* nominal magnitudes of s (also the co-simulation solver's absolute error scale) */
const double model_nominals[NX] = {0.25, 0.5, 0.1, 1.0, 100.0, 1000.0};

int model_load_resources(ModelData *m, const char *resource_dir, char *msg, size_t len) {
    (void)m; (void)resource_dir; (void)msg; (void)len;
    return 0; /* everything is in the start values */
}

void model_get_derivatives(const ModelData *m, double dx[NX]) {
    Eval e;
    int i;
    model_eval(m, m->s, &e);
    for (i = 0; i < NX; i++) dx[i] = e.dx[i];
}

void model_get_indicators(const ModelData *m, double z[NZ]) { model_indicators(m, m->s, z); }

int model_event_update(ModelData *m) { return model_update(m, 0); }

void model_describe_modes(const ModelData *m, char *buf, size_t len) {
    snprintf(buf, len, "t=%g: stuck=%d end_stop=%d force_limited=%d", m->time, m->stuck,
             m->end_stop, m->force_limit);
}

int model_get_boolean(const ModelData *m, unsigned vr, int *value) {
    (void)m; (void)vr; (void)value;
    return VR_UNKNOWN; /* no Boolean variables */
}

int model_set_boolean(ModelData *m, unsigned vr, int value, int running) {
    (void)m; (void)vr; (void)value; (void)running;
    return VR_UNKNOWN;
}

int model_get_real(const ModelData *m, unsigned vr, double *value) {
    const Params *p = &m->p;
    if (vr <= vr_F_dot) { *value = m->s[vr]; return VR_OK; }
    if (vr >= vr_x_start && vr <= vr_F_dot_start) {
        *value = m->s_start[vr - vr_x_start];
        return VR_OK;
    }
    if (vr >= vr_der_x && vr <= vr_der_F_dot) {
        Eval e;
        model_eval(m, m->s, &e);
        *value = e.dx[vr - vr_der_x];
        return VR_OK;
    }
    switch (vr) {
    case vr_u: *value = m->u; return VR_OK;
    case vr_F_dist: *value = m->F_dist; return VR_OK;
    case vr_tau_dist: *value = m->tau_dist; return VR_OK;
    case vr_p_A: { double a, b; model_pressures(m, &a, &b); *value = a; return VR_OK; }
    case vr_p_B: { double a, b; model_pressures(m, &a, &b); *value = b; return VR_OK; }
    case vr_F_fr: { Eval e; model_eval(m, m->s, &e); *value = e.F_fr; return VR_OK; }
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

int model_set_real(ModelData *m, unsigned vr, double value, int running) {
    Params *p = &m->p;
    if (is_input(vr) && !isfinite(value)) return VR_NOT_FINITE;
    if (running && !is_input(vr)) {
        if ((vr >= vr_der_x && vr <= vr_der_F_dot) || (vr >= vr_p_A && vr <= vr_F_fr))
            return VR_CALCULATED;
        if (vr <= vr_F_dot || (vr >= VR_FIRST_REAL_PARAM && vr <= VR_LAST_REAL_PARAM))
            return VR_FIXED;
        return VR_UNKNOWN;
    }
    if (vr <= vr_F_dot) { m->s[vr] = m->s_start[vr] = value; return VR_OK; }
    if (vr >= vr_x_start && vr <= vr_F_dot_start) {
        m->s[vr - vr_x_start] = m->s_start[vr - vr_x_start] = value;
        return VR_OK;
    }
    switch (vr) {
    case vr_u: m->u = value; return VR_OK;
    case vr_F_dist: m->F_dist = value; return VR_OK;
    case vr_tau_dist: m->tau_dist = value; return VR_OK;
    case vr_m_s: p->m_s = value; return VR_OK;
    case vr_m_p: p->m_p = value; return VR_OK;
    case vr_L: p->L = value; return VR_OK;
    case vr_A_p: p->A_p = value; return VR_OK;
    case vr_V_0: p->V_0 = value; return VR_OK;
    case vr_p_s: p->p_s = value; return VR_OK;
    case vr_p_0: p->p_0 = value; return VR_OK;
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
    if ((vr >= vr_der_x && vr <= vr_der_F_dot) || (vr >= vr_p_A && vr <= vr_F_fr)) return VR_CALCULATED;
    return VR_UNKNOWN;
}

int model_get_integer(const ModelData *m, unsigned vr, int *value) {
    switch (vr) {
    case vr_friction: *value = m->p.friction; return VR_OK;
    case vr_td_coupling: *value = m->p.td_coupling; return VR_OK;
    case vr_stuck: *value = m->stuck; return VR_OK;
    case vr_end_stop: *value = m->end_stop; return VR_OK;
    case vr_force_limited: *value = m->force_limit; return VR_OK;
    default: return VR_UNKNOWN;
    }
}

int model_set_integer(ModelData *m, unsigned vr, int value, int running) {
    if (running && (vr == vr_friction || vr == vr_td_coupling)) return VR_FIXED;
    switch (vr) {
    case vr_friction: m->p.friction = value; return VR_OK;
    case vr_td_coupling: m->p.td_coupling = value; return VR_OK;
    case vr_stuck: case vr_end_stop: case vr_force_limited: return VR_CALCULATED;
    default: return VR_UNKNOWN;
    }
}
