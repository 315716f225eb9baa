/* Pneumatic inverted pendulum: the parameters' checks (model_check, declared in
 * fmu_model.h): the first parameter out of its range, named in buf, or NULL when all are
 * valid. The glue calls it before Initialization Mode ends; pendhil's ParameterError and
 * the FMI error name the same parameter (docs/pneumatic-model.md has the ranges). */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

const char *model_check(const ModelData *m, char *buf, size_t len) {
    const Params *p = &m->p;
    struct { const char *name; double v; int positive; } c[] = {
        {"m_s", p->m_s, 1}, {"m_p", p->m_p, 1}, {"L", p->L, 1}, {"A_p", p->A_p, 1},
        {"V_0", p->V_0, 1}, {"p_0", p->p_0, 1}, {"K_0", p->K_0, 1},
        {"Omega_0", p->Omega_0, 1}, {"zeta", p->zeta, 1}, {"delta", p->delta, 1},
        {"v_s", p->v_s, 1}, {"g", p->g, 1}, {"stroke", p->stroke, 1}, {"u_max", p->u_max, 1},
        {"cs_tolerance", p->cs_tolerance, 1},
        {"p_s", p->p_s, 1}, {"K_v", p->K_v, 0}, {"T_D", p->T_D, 0}, {"F_s", p->F_s, 0},
        {"F_c", p->F_c, 0}, {"b", p->b, 0},
    };
    size_t i;
    for (i = 0; i < sizeof(c) / sizeof(c[0]); i++) {
        if (!isfinite(c[i].v)) {
            snprintf(buf, len, "parameter %s must be finite, got %g", c[i].name, c[i].v);
            return buf;
        }
        if (c[i].positive ? !(c[i].v > 0.0) : !(c[i].v >= 0.0)) {
            snprintf(buf, len, "parameter %s must be %s, got %g", c[i].name,
                     c[i].positive ? "> 0" : ">= 0", c[i].v);
            return buf;
        }
    }
    {   /* the pneumatic actuator's parameters (checked in both actuators) */
        struct { const char *name; double v, lo, hi; int lo_open, hi_open; } r[] = {
            {"V_dead", p->V_dead, 0.0, INFINITY, 1, 1},
            {"T_s", p->T_s, 0.0, INFINITY, 1, 1},
            {"C_valve", p->C_valve, 0.0, INFINITY, 1, 1},
            {"b_cr", p->b_cr, 0.0, 1.0, 1, 1},
            {"r_lam", p->r_lam, p->b_cr, 1.0, 1, 1},
            {"leak", p->leak, 0.0, INFINITY, 0, 1},
            {"omega_v", p->omega_v, 0.0, INFINITY, 1, 1},
            {"zeta_v", p->zeta_v, 0.0, INFINITY, 1, 1},
            {"n_poly", p->n_poly, 1.0, 1.4, 0, 0},
            {"p_A_start", p->p_A_start, 0.0, INFINITY, 0, 1},
            {"p_B_start", p->p_B_start, 0.0, INFINITY, 0, 1},
            {"F_hold", p->F_hold, 0.0, INFINITY, 0, 1},
            {"m_piston", p->m_piston, 0.0, INFINITY, 1, 1},
        };
        for (i = 0; i < sizeof(r) / sizeof(r[0]); i++) {
            int ok = isfinite(r[i].v) && (r[i].lo_open ? r[i].v > r[i].lo : r[i].v >= r[i].lo)
                     && (r[i].hi_open ? r[i].v < r[i].hi : r[i].v <= r[i].hi);
            if (!ok) {
                snprintf(buf, len, "parameter %s must lie in %s%g, %g%s, got %g", r[i].name,
                         r[i].lo_open ? "(" : "[", r[i].lo, r[i].hi, r[i].hi_open ? ")" : "]",
                         r[i].v);
                return buf;
            }
        }
    }
    if (p->cs_solver != CS_DOPRI && p->cs_solver != CS_ROSENBROCK && p->cs_solver != CS_AUTO) {
        snprintf(buf, len, "parameter cs_solver must be 0 (Dormand-Prince), 1 (Rosenbrock) or "
                 "2 (automatic), got %d", p->cs_solver);
        return buf;
    }
    if (p->actuator != ACT_PAPER && p->actuator != ACT_PNEUMATIC) {
        snprintf(buf, len, "parameter actuator must be 0 (paper) or 1 (pneumatic), got %d",
                 p->actuator);
        return buf;
    }
    if (p->F_hold > 0.0 && !(p->m_piston < p->m_s)) {
        snprintf(buf, len, "piston mass m_piston=%g kg must be less than the moving mass "
                 "m_s=%g kg it is part of (F_hold > 0)", p->m_piston, p->m_s);
        return buf;
    }
    if (!(p->cs_tolerance < 0.1)) {
        snprintf(buf, len, "parameter cs_tolerance must be < 0.1, got %g", p->cs_tolerance);
        return buf;
    }
    if (!(p->p_s > p->p_0)) {
        snprintf(buf, len, "supply pressure p_s=%g Pa must exceed atmospheric p_0=%g Pa",
                 p->p_s, p->p_0);
        return buf;
    }
    if (p->F_s < p->F_c) {
        snprintf(buf, len, "breakaway friction F_s=%g N must be >= Coulomb friction F_c=%g N",
                 p->F_s, p->F_c);
        return buf;
    }
    if (p->friction < FRICTION_OFF || p->friction > FRICTION_STRIBECK) {
        snprintf(buf, len, "parameter friction must be 0 (off), 1 (viscous) or 2 (stribeck), "
                 "got %d", p->friction);
        return buf;
    }
    if (p->td_coupling < TD_CART || p->td_coupling > TD_CONSISTENT) {
        snprintf(buf, len, "parameter td_coupling must be 0 (cart) or 1 (consistent), got %d",
                 p->td_coupling);
        return buf;
    }
    {
        static const char *names[NX] = {"x", "x_dot", "theta", "theta_dot", "F", "F_dot",
                                        "p_chamber_A", "p_chamber_B", "spool", "spool_dot",
                                        "coupling_offset", "coupling_slip_velocity"};
        for (i = 0; i < NX; i++) {
            if (!isfinite(m->s[i])) {
                snprintf(buf, len, "start value of %s must be finite, got %g", names[i],
                         m->s[i]);
                return buf;
            }
        }
    }
    if (fabs(m->s[0]) > p->stroke) {
        snprintf(buf, len, "start value x=%g m lies outside the stroke +-%g m", m->s[0],
                 p->stroke);
        return buf;
    }
    if (p->actuator == ACT_PAPER && fabs(m->s[4]) > model_force_limit(p)) {
        snprintf(buf, len, "start value F=%g N exceeds the force limit A_p (p_s - p_0) = %g N",
                 m->s[4], model_force_limit(p));
        return buf;
    }
    if (!isfinite(m->u) || !isfinite(m->F_dist) || !isfinite(m->tau_dist)) {
        snprintf(buf, len, "inputs must be finite (u=%g, F_dist=%g, tau_dist=%g)", m->u,
                 m->F_dist, m->tau_dist);
        return buf;
    }
    return NULL;
}
