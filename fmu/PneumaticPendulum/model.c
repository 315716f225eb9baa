/* Pneumatic inverted pendulum: physics only (see fmu/README.md for the derivation).
 *
 * Slider (mass m_s) on a horizontal rail, uniform rod (mass m_p, total length 2L) on a
 * pivot on the slider, theta from the upright, positive when the rod's top moves to +x.
 * Generalised forces: Q_x on the slider, Q_theta = m_p g L sin(theta) + tau_dist.
 *
 *   (m_s + m_p) xdd + m_p L cos(th) thdd - m_p L sin(th) thd^2 = F_a - F_fr + F_dist
 *   m_p L cos(th) xdd + (4/3) m_p L^2 thdd                     = Q_theta
 *
 * solved for xdd and thdd in the structure of eq. (23):
 *
 *   xdd  = [F_a - F_fr + F_dist + m_p L thd^2 sin - (3/(4L)) cos Q_theta] / m_eff
 *   m_eff = m_s + m_p (1 - 3/4 cos^2)
 *   thdd = [3g/(4L) sin + 3 tau/(4 m_p L^2) - 3 cos/(4 L M) Q_p] / (1 - 3/4 m_p/M cos^2)
 *   Q_p  = F_p - F_fr + F_dist + m_p L thd^2 sin,   M = m_s + m_p
 *
 * with F_a = sat(F + T_D F_dot, +-A_p (p_s - p_0)) in the slider equation and F_p = F (td_coupling "cart", the
 * paper) or F_p = F_a ("consistent").  While the slider is stuck the rail holds xdd = 0
 * and the rod follows its own equation, thdd = 3 (Q_theta - m_p L cos xdd) / (4 m_p L^2),
 * whatever the coupling (otherwise the paper's "cart" convention would let the lead term
 * tip the rod on a slider that does not move).
 *
 * actuator = 1 (pneumatic, docs/pneumatic-model.md): F_a = A_p (p_A - p_B) from the
 * chamber states, F_p = F_a; a second-order valve spool, ISO 6358 edge flows with a
 * linear laminar tail, polytropic chambers whose volumes change with x.
 *
 * F_hold > 0 (both actuators): the rodless cylinder's piston (mass m_piston, part of m_s)
 * drives the slider through a magnetic coupling that holds while the force it transmits,
 * F_k = F_a - m_piston xdd, stays below F_hold, and slips above it: while slipping it
 * transmits F_k = slip F_hold (a force-limited coupling), the slider (mass m_s - m_piston)
 * moves under F_k in place of F_a, the piston under F_a - F_k, and the two re-couple when
 * their relative velocity crosses zero with |F_k| < F_hold (else slip on the other way).
 * The chambers see the piston: x_piston = x + coupling_offset.  F_hold = 0: rigid, the
 * equations above unchanged to the bit (the coupling's states stay exactly 0).
 */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static double clamp(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

void model_set_defaults(ModelData *m) {
    memset(m, 0, sizeof(*m));
    Params *p = &m->p;
    p->m_s = 0.91;
    p->m_p = 0.06;
    p->L = 0.2;
    p->A_p = 1.8e-4;
    p->V_0 = 9e-5;
    p->p_s = 10e5;
    p->p_0 = 1e5;
    p->K_v = 3.9e-6;
    p->K_0 = 62.1;
    p->Omega_0 = 28.0;
    p->zeta = 0.68;
    p->T_D = 0.037;
    p->F_s = 31.2;
    p->F_c = 14.5;
    p->b = 26.0;
    p->delta = 1.0;
    p->v_s = 0.02;
    p->g = 9.81;
    p->stroke = 0.25;
    p->u_max = 5.0;
    p->cs_tolerance = 1e-8;
    p->friction = FRICTION_STRIBECK;
    p->td_coupling = TD_CART;
    p->actuator = ACT_PAPER;
    p->cs_solver = CS_DOPRI;
    p->V_dead = 5e-6;
    p->T_s = 293.15;
    p->C_valve = 2.75e-8;
    p->b_cr = 0.3;
    p->r_lam = 0.995;
    p->leak = 0.002;
    p->omega_v = 628.3185307179586;
    p->zeta_v = 0.7;
    p->n_poly = 1.2;
    p->p_A_start = 0.0;
    p->p_B_start = 0.0;
    p->F_hold = 0.0;
    p->m_piston = 0.05;
    m->dir = 1;
    m->h_last = 1e-3;
    model_pressure_start(m);
}

/* ---- pneumatic actuator: valve edges and chambers (docs/pneumatic-model.md) ---------- */

#define GAS_R 287.058   /* J/(kg K) */
#define RHO_0 1.185     /* kg/m3, ISO 6358 reference density */
#define T_REF 293.15    /* K, ISO 6358 reference temperature */

/* ISO 6358 flow function of the pressure ratio r = p_d / p_u (0 <= r <= 1) */
static double flow_phi(const Params *p, double r) {
    double q;
    if (r <= p->b_cr) return 1.0;
    if (r <= p->r_lam) {
        q = (r - p->b_cr) / (1.0 - p->b_cr);
        return sqrt(1.0 - q * q);
    }
    q = (p->r_lam - p->b_cr) / (1.0 - p->b_cr);
    return sqrt(1.0 - q * q) * (1.0 - r) / (1.0 - p->r_lam);
}

/* mass flow (kg/s) through an edge of sonic conductance C from p_u to p_d, signed:
 * m(C, p_u, p_d) = -m(C, p_d, p_u) */
double model_edge_flow(const Params *p, double C, double p_u, double p_d) {
    if (p_u < p_d) return -model_edge_flow(p, C, p_d, p_u);
    if (!(p_u > 0.0) || C == 0.0) return 0.0;
    return C * RHO_0 * p_u * sqrt(T_REF / p->T_s) * flow_phi(p, p_d / p_u);
}

/* the chamber pressure p* at which the two equal edges P->chamber and chamber->E carry the
 * same flow (valve at null); independent of the conductance, so also the leak -> 0 limit */
double model_null_pressure(const Params *p) {
    double lo = p->p_0, hi = p->p_s;
    int it;
    if (!(hi > lo)) return 0.5 * (lo + hi);
    for (it = 0; it < 200 && hi - lo > 1e-12 * hi; it++) {
        double mid = 0.5 * (lo + hi);
        double net = model_edge_flow(p, 1.0, p->p_s, mid) - model_edge_flow(p, 1.0, mid, p->p_0);
        if (net > 0.0) lo = mid; else hi = mid;
    }
    return 0.5 * (lo + hi);
}

void model_pressure_start(ModelData *m) {
    const Params *p = &m->p;
    double eq = (p->p_A_start == 0.0 || p->p_B_start == 0.0) ? model_null_pressure(p) : 0.0;
    m->s[IX_PA] = p->p_A_start != 0.0 ? p->p_A_start : eq;
    m->s[IX_PA + 1] = p->p_B_start != 0.0 ? p->p_B_start : eq;
}

/* the pneumatic actuator's derivatives ds[6..9] for state s; returns F_a */
static double pneumatic_eval(const ModelData *m, const double *s, double *ds) {
    const Params *p = &m->p;
    /* the chambers follow the piston: x + coupling_offset, x_dot + its slip velocity (both
     * exactly 0 while the coupling holds, so x and v themselves) */
    const double x = s[0] + s[IX_CPL], v = s[1] + s[IX_CPL + 1];
    const double pA = s[IX_PA], pB = s[IX_PA + 1];
    const double sp = s[IX_PA + 2], spd = s[IX_PA + 3];
    const double s_ref = clamp(m->u, -p->u_max, p->u_max) / p->u_max;
    const double sg = clamp(sp, -1.0, 1.0), Cl = p->leak * p->C_valve;
    const double C_open = p->C_valve * fmax(sg, 0.0), C_close = p->C_valve * fmax(-sg, 0.0);
    const double V_A = p->V_dead + p->A_p * (p->stroke + x);
    const double V_B = p->V_dead + p->A_p * (p->stroke - x);
    const double nRT = p->n_poly * GAS_R * p->T_s;
    /* P->A and B->E open with sigma > 0; P->B and A->E with sigma < 0 */
    const double mA = model_edge_flow(p, C_open + Cl, p->p_s, pA)
                      - model_edge_flow(p, C_close + Cl, pA, p->p_0);
    const double mB = model_edge_flow(p, C_close + Cl, p->p_s, pB)
                      - model_edge_flow(p, C_open + Cl, pB, p->p_0);
    ds[IX_PA] = (nRT * mA - p->n_poly * pA * p->A_p * v) / V_A;
    ds[IX_PA + 1] = (nRT * mB + p->n_poly * pB * p->A_p * v) / V_B;
    ds[IX_PA + 2] = spd;
    ds[IX_PA + 3] = p->omega_v * p->omega_v * (s_ref - sp) - 2.0 * p->zeta_v * p->omega_v * spd;
    return p->A_p * (pA - pB);
}

double model_force_limit(const Params *p) { return p->A_p * (p->p_s - p->p_0); }

void model_pressures(const ModelData *m, double *p_A, double *p_B) {
    const Params *p = &m->p;
    if (p->actuator == ACT_PNEUMATIC) {
        *p_A = m->s[IX_PA];
        *p_B = m->s[IX_PA + 1];
    } else { /* symmetric chambers about (p_s + p_0)/2 that make the acting force F_a */
        double mean = 0.5 * (p->p_s + p->p_0), half = 0.5 * model_acting_force(m, m->s) / p->A_p;
        *p_A = clamp(mean + half, p->p_0, p->p_s);
        *p_B = clamp(mean - half, p->p_0, p->p_s);
    }
}

double model_acting_force(const ModelData *m, const double *s) {
    const Params *p = &m->p;
    if (p->actuator == ACT_PNEUMATIC) return p->A_p * (s[IX_PA] - s[IX_PA + 1]);
    return clamp(s[4] + p->T_D * s[5], -model_force_limit(p), model_force_limit(p));
}

/* Kinetic friction while sliding (Stribeck curve, or viscous, or none). */
static double slip_friction(const ModelData *m, double v) {
    const Params *p = &m->p;
    if (p->friction == FRICTION_STRIBECK) {
        double sv = m->dir * v, w = 0.0;
        if (sv > 0.0) w = (p->delta == 1.0) ? sv / p->v_s : pow(sv / p->v_s, p->delta);
        return m->dir * (p->F_c + (p->F_s - p->F_c) * exp(-w)) + p->b * v;
    }
    if (p->friction == FRICTION_VISCOUS) return p->b * v;
    return 0.0;
}

/* Range of the rail reaction (friction + end stop) that can hold the slider at rest. */
static void hold_range(const ModelData *m, double *lo, double *hi) {
    double fs = (m->p.friction == FRICTION_STRIBECK) ? m->p.F_s : 0.0;
    *lo = -fs;
    *hi = fs;
    if (m->end_stop > 0) *hi = INFINITY;
    if (m->end_stop < 0) *lo = -INFINITY;
}

/* 0 while the rail can hold the stuck slider against N_x, else the direction it moves.
 * Mid-stroke the hold band is open (-F_s, F_s); against a stop the pull-away limit is
 * included only when there is static friction, so an exact equilibrium stays put. */
static int leave_dir(const ModelData *m, double N_x) {
    double lo, hi;
    hold_range(m, &lo, &hi);
    if (m->end_stop > 0) return (lo < 0.0 ? N_x <= lo : N_x < lo) ? -1 : 0;
    if (m->end_stop < 0) return (hi > 0.0 ? N_x >= hi : N_x > hi) ? 1 : 0;
    if (N_x >= hi) return 1;
    if (N_x <= lo) return -1;
    return 0;
}

void model_eval(const ModelData *m, const double *s, Eval *e) {
    const Params *p = &m->p;
    const double v = s[1], th = s[2], w = s[3], F = s[4], Fd = s[5];
    /* while the coupling slips the slider is m_s - m_piston, driven by F_k = slip F_hold */
    const double m_sl = m->slip ? p->m_s - p->m_piston : p->m_s;
    const double sn = sin(th), cs = cos(th), M = m_sl + p->m_p;
    const double W2 = p->Omega_0 * p->Omega_0;
    const double ue = clamp(m->u, -p->u_max, p->u_max);
    double F_a, F_p, cent, Q_th, m_eff, R;

    if (p->actuator == ACT_PNEUMATIC) {
        e->a_F = 0.0;
        e->dx[4] = 0.0;
        e->dx[5] = 0.0;
        F_a = pneumatic_eval(m, s, e->dx);
        F_p = F_a;
    } else {
        /* force model: F'' = -W0^2 F - 2 zeta W0 F' + K0 W0^2 u, held at +-F_max */
        e->a_F = -W2 * F - 2.0 * p->zeta * p->Omega_0 * Fd + p->K_0 * W2 * ue;
        e->dx[4] = Fd;
        e->dx[5] = e->a_F;
        if (m->force_limit > 0) e->dx[5] = fmin(e->a_F, 0.0);
        if (m->force_limit < 0) e->dx[5] = fmax(e->a_F, 0.0);
        e->dx[IX_PA] = e->dx[IX_PA + 1] = e->dx[IX_PA + 2] = e->dx[IX_PA + 3] = 0.0;

        /* the force that acts on the slider, limited like F by what the supply can make:
         * at F's own limit F_dot = 0, so F_a is continuous (a kink, no jump, no event) */
        F_a = clamp(F + p->T_D * Fd, -model_force_limit(p), model_force_limit(p));
        F_p = (p->td_coupling == TD_CONSISTENT) ? F_a : F;
    }
    e->F_a = F_a;
    if (m->slip) F_a = F_p = m->slip * p->F_hold; /* what reaches the slider */
    cent = p->m_p * p->L * w * w * sn;
    Q_th = p->m_p * p->g * p->L * sn + m->tau_dist;
    e->N_x = F_a + m->F_dist + cent - 0.75 * cs * Q_th / p->L;
    m_eff = m_sl + p->m_p * (1.0 - 0.75 * cs * cs);

    if (m->stuck) {
        double lo, hi;
        hold_range(m, &lo, &hi);
        R = clamp(e->N_x, lo, hi);
        e->F_wall = 0.0;
        if (m->end_stop > 0 && R > 0.0) e->F_wall = R;
        if (m->end_stop < 0 && R < 0.0) e->F_wall = R;
        e->F_fr = R - e->F_wall;
    } else {
        e->F_fr = slip_friction(m, v);
        e->F_wall = 0.0;
        R = e->F_fr;
    }
    e->dx[0] = v;
    e->dx[1] = (e->N_x - R) / m_eff;
    e->dx[2] = w;
    if (m->slip) { /* the piston: m_piston (xdd + slip_velocity_dot) = F_a - F_k */
        e->F_k = F_a;
        e->dx[IX_CPL] = s[IX_CPL + 1];
        e->dx[IX_CPL + 1] = (e->F_a - e->F_k) / p->m_piston - e->dx[1];
    } else {
        e->F_k = p->F_hold > 0.0 ? F_a - p->m_piston * e->dx[1] : F_a;
        e->dx[IX_CPL] = e->dx[IX_CPL + 1] = 0.0;
    }
    if (m->stuck) { /* the rod on a (nearly) held pivot: its own Lagrange equation */
        e->dx[3] = 0.75 * (Q_th - p->m_p * p->L * cs * e->dx[1]) / (p->m_p * p->L * p->L);
        return;
    }
    e->dx[3] = (0.75 * p->g / p->L * sn + 0.75 * m->tau_dist / (p->m_p * p->L * p->L)
                - 0.75 * cs / (p->L * M) * (F_p + m->F_dist + cent - R))
               / (1.0 - 0.75 * p->m_p / M * cs * cs);
}

void model_indicators(const ModelData *m, const double *s, double z[NZ]) {
    const Params *p = &m->p;
    Eval e;
    model_eval(m, s, &e);
    /* z0: slider stick / slip */
    if (m->stuck) {
        double lo, hi;
        hold_range(m, &lo, &hi);
        z[0] = fmin(e.N_x - lo, hi - e.N_x);
    } else if (p->friction == FRICTION_STRIBECK) {
        z[0] = m->dir * s[1];
    } else {
        z[0] = 1.0;
    }
    /* z1: end stops */
    z[1] = m->end_stop ? 1.0 : p->stroke - fabs(s[0]);
    /* z2: force limit (the paper actuator's only) */
    if (p->actuator == ACT_PNEUMATIC) z[2] = 1.0;
    else if (m->force_limit) z[2] = m->force_limit * e.a_F;
    else z[2] = model_force_limit(p) - fabs(s[4]);
    /* z3: magnetic coupling holds (force below F_hold) / slips (relative velocity) */
    if (!(p->F_hold > 0.0)) z[3] = 1.0;
    else if (m->slip) z[3] = m->slip * s[IX_CPL + 1];
    else z[3] = p->F_hold - fabs(e.F_k);
}

void model_init_modes(ModelData *m) {
    const Params *p = &m->p;
    double *s = m->s;
    m->stuck = 0;
    m->end_stop = 0;
    m->force_limit = 0;
    m->slip = 0;
    s[IX_CPL] = s[IX_CPL + 1] = 0.0; /* the piston starts coupled, centred on the slider */
    m->dir = s[1] >= 0.0 ? 1 : -1;
    if (fabs(s[0]) >= p->stroke) { /* starting against a stop */
        int side = s[0] > 0.0 ? 1 : -1;
        if (side * s[1] >= 0.0) {
            s[0] = side * p->stroke;
            s[1] = 0.0;
            m->stuck = 1;
            m->end_stop = side;
        }
    } else if (s[1] == 0.0 && p->friction == FRICTION_STRIBECK) {
        m->stuck = 1;
    }
    if (p->actuator == ACT_PAPER && fabs(s[4]) >= model_force_limit(p)) {
        int side = s[4] > 0.0 ? 1 : -1;
        s[4] = side * model_force_limit(p);
        if (side * s[5] > 0.0) s[5] = 0.0;
        m->force_limit = side;
    }
    model_pressure_start(m);
    s[IX_PA + 2] = s[IX_PA + 3] = 0.0; /* the spool at rest at null */
    m->initialised = 1;
    model_update(m, 0);
}

int model_update(ModelData *m, unsigned forced) {
    const Params *p = &m->p;
    double *s = m->s;
    const double F_max = model_force_limit(p);
    int iter, changed_any = 0, released = 0, slipped = 0;
    for (iter = 0; iter < 10; iter++) {
        int changed = 0;
        Eval e;
        model_eval(m, s, &e);
        /* end stops: inelastic impact, the rod's momentum about the pivot is kept */
        if (!m->end_stop && ((forced & EV_STOP) || fabs(s[0]) >= p->stroke)) {
            int side = s[0] > 0.0 ? 1 : -1;
            ModelData at = *m;
            at.stuck = 1;
            at.end_stop = side;
            if (side * s[1] > 0.0 || (forced & EV_STOP) ||
                (s[1] == 0.0 && !released && leave_dir(&at, e.N_x) == 0)) {
                s[0] = side * p->stroke;
                s[3] += 0.75 * cos(s[2]) / p->L * s[1];
                if (m->slip) s[IX_CPL + 1] += s[1]; /* a slipping piston keeps its speed */
                s[1] = 0.0;
                m->stuck = 1;
                m->end_stop = side;
            } else { /* moving (or about to move) back inwards: stay just inside */
                s[0] = side * p->stroke * (1.0 - 1e-12);
            }
            changed = 1;
        } else if (m->stuck) {
            int d = leave_dir(m, e.N_x);
            if (d == 0 && (forced & EV_SLIDER)) d = e.N_x >= 0.0 ? 1 : -1;
            if (d != 0) {
                if (m->end_stop) d = -m->end_stop;
                m->stuck = 0;
                m->end_stop = 0;
                m->dir = d;
                released = 1; /* do not re-stick in this event iteration */
                changed = 1;
            }
        } else if (p->friction == FRICTION_STRIBECK && !released &&
                   ((forced & EV_SLIDER) || m->dir * s[1] <= 0.0)) {
            /* sliding velocity reached zero: stick, or slide on in the other direction */
            int d0 = m->dir;
            double v0 = s[1];
            s[1] = 0.0;
            if (fabs(e.N_x) < p->F_s) { /* held strictly inside the static band */
                m->stuck = 1;
                changed = 1;
            } else {
                m->dir = e.N_x > 0.0 ? 1 : -1;
                changed = (m->dir != d0 || v0 != 0.0);
            }
        }
        if (p->actuator == ACT_PNEUMATIC) {
            /* no force limit: the pressures are bounded by the flows */
        } else if (!m->force_limit && ((forced & EV_FORCE) || fabs(s[4]) >= F_max)) {
            int side = s[4] > 0.0 ? 1 : -1;
            s[4] = side * F_max;
            if (side * s[5] > 0.0) s[5] = 0.0;
            model_eval(m, s, &e);
            if (side * e.a_F > 0.0) m->force_limit = side;
            else s[4] = side * F_max * (1.0 - 1e-12);
            changed = 1;
        } else if (m->force_limit && ((forced & EV_FORCE) || m->force_limit * e.a_F <= 0.0)) {
            m->force_limit = 0;
            s[4] *= (1.0 - 1e-12);
            changed = 1;
        }
        if (p->F_hold > 0.0) { /* the magnetic coupling */
            model_eval(m, s, &e);
            if (!m->slip && ((forced & EV_COUPLING) || fabs(e.F_k) >= p->F_hold)) {
                m->slip = e.F_k >= 0.0 ? 1 : -1; /* the piston pulls away in F_k's direction */
                slipped = 1; /* do not re-couple in this event iteration */
                changed = 1;
            } else if (m->slip && !slipped
                       && ((forced & EV_COUPLING) || m->slip * s[IX_CPL + 1] <= 0.0)) {
                /* relative velocity zero: hold again, or slip on the other way */
                ModelData held = *m;
                int s0 = m->slip;
                double w0 = s[IX_CPL + 1];
                s[IX_CPL + 1] = 0.0;
                held.slip = 0;
                model_eval(&held, s, &e);
                if (fabs(e.F_k) < p->F_hold) m->slip = 0;
                else m->slip = e.F_k >= 0.0 ? 1 : -1;
                changed = (m->slip != s0 || w0 != 0.0);
            }
        }
        forced = 0;
        if (!changed) break;
        changed_any = 1;
    }
    return changed_any;
}

int model_active_states(const ModelData *m) {
    return m->p.actuator == ACT_PNEUMATIC ? NX_MECH + 4 : NX_MECH + 2;
}

const ModelData *model_effective(const ModelData *m, ModelData *tmp) {
    if (m->initialised) return m;
    *tmp = *m;
    model_init_modes(tmp);
    return tmp;
}
