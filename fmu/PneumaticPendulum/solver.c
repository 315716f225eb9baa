/* Internal solver of the co-simulation interface.
 *
 * cs_solver = 0 (default): Dormand-Prince 5(4); cs_solver = 1: the linearly implicit
 * Rosenbrock method of Shampine (1982, the 4(3) pair of Numerical Recipes' `stiff`) with a
 * forward-difference Jacobian, for stiff chambers (small dead volumes, wide-open edges).
 * Both with error control (rtol = cs_tolerance, atol = rtol x nominal) and
 * state-event location: when an event indicator changes sign in an accepted step, the root
 * is located on the cubic Hermite interpolant (Illinois method), the step is redone to the
 * event time, the mode switch is applied (model_update) and integration resumes.  Inputs
 * are held over the communication step; the modes are re-checked at its start, so an
 * input change that unsticks the slider or releases the force limit takes effect at once.
 */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* one Dormand-Prince step; f0 = f(y0); returns the scaled error norm, fills y1, f1 and
 * *hlamb, Hairer's estimate of h |lambda| (|f(y1) - f(y6)| / |y1 - y6| h, y6 the last
 * stage's point: Hairer & Wanner, Solving ODE II, IV.2; the stability boundary is 3.3) */
static double dopri_step(const ModelData *m, const double *y0, const double *f0, double h,
                         double *y1, double *f1, double *hlamb) {
    static const double a21 = 1.0 / 5, a31 = 3.0 / 40, a32 = 9.0 / 40, a41 = 44.0 / 45,
                        a42 = -56.0 / 15, a43 = 32.0 / 9, a51 = 19372.0 / 6561,
                        a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729,
                        a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                        a64 = 49.0 / 176, a65 = -5103.0 / 18656, b1 = 35.0 / 384,
                        b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784,
                        b6 = 11.0 / 84, e1 = 71.0 / 57600, e3 = -71.0 / 16695,
                        e4 = 71.0 / 1920, e5 = -17253.0 / 339200, e6 = 22.0 / 525,
                        e7 = -1.0 / 40;
    double k2[NX], k3[NX], k4[NX], k5[NX], k6[NX], yt[NX], err = 0.0, num = 0.0, den = 0.0;
    Eval e;
    int i;
    const double rtol = m->p.cs_tolerance;
    for (i = 0; i < NX; i++) yt[i] = y0[i] + h * a21 * f0[i];
    model_eval(m, yt, &e); memcpy(k2, e.dx, sizeof k2);
    for (i = 0; i < NX; i++) yt[i] = y0[i] + h * (a31 * f0[i] + a32 * k2[i]);
    model_eval(m, yt, &e); memcpy(k3, e.dx, sizeof k3);
    for (i = 0; i < NX; i++) yt[i] = y0[i] + h * (a41 * f0[i] + a42 * k2[i] + a43 * k3[i]);
    model_eval(m, yt, &e); memcpy(k4, e.dx, sizeof k4);
    for (i = 0; i < NX; i++)
        yt[i] = y0[i] + h * (a51 * f0[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
    model_eval(m, yt, &e); memcpy(k5, e.dx, sizeof k5);
    for (i = 0; i < NX; i++)
        yt[i] = y0[i] + h * (a61 * f0[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i]
                             + a65 * k5[i]);
    model_eval(m, yt, &e); memcpy(k6, e.dx, sizeof k6);
    for (i = 0; i < NX; i++)
        y1[i] = y0[i] + h * (b1 * f0[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i]);
    model_eval(m, y1, &e); memcpy(f1, e.dx, sizeof e.dx);
    if (hlamb) {
        for (i = 0; i < NX; i++) {
            num += (f1[i] - k6[i]) * (f1[i] - k6[i]);
            den += (y1[i] - yt[i]) * (y1[i] - yt[i]);
        }
        *hlamb = den > 0.0 ? h * sqrt(num / den) : 0.0;
    }
    for (i = 0; i < NX; i++) {
        double d = h * (e1 * f0[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i]
                        + e7 * f1[i]);
        double sc = rtol * model_nominals[i] + rtol * fmax(fabs(y0[i]), fabs(y1[i]));
        err += (d / sc) * (d / sc);
    }
    return sqrt(err / model_active_states(m)); /* inactive states add exactly 0 */
}

/* ---- Rosenbrock 4(3) (Shampine 1982; Press et al., Numerical Recipes, `stiff`) ------- */

typedef struct {
    int have;          /* J below belongs to y */
    double y[NX];
    double J[NX][NX];  /* d f / d y at y, forward differences */
} Jac;

static void jacobian(const ModelData *m, const double *y0, const double *f0, Jac *jc) {
    double yt[NX];
    Eval e;
    int i, j;
    if (jc->have && memcmp(jc->y, y0, sizeof jc->y) == 0) return;
    memcpy(yt, y0, sizeof yt);
    for (j = 0; j < NX; j++) {
        double d = 1.4901161193847656e-08 * fmax(fabs(y0[j]), model_nominals[j]);
        yt[j] = y0[j] + d;
        d = yt[j] - y0[j]; /* the increment actually represented */
        model_eval(m, yt, &e);
        for (i = 0; i < NX; i++) jc->J[i][j] = (e.dx[i] - f0[i]) / d;
        yt[j] = y0[j];
    }
    memcpy(jc->y, y0, sizeof jc->y);
    jc->have = 1;
}

/* LU decomposition with partial pivoting in place; 0 if singular */
static int lu_factor(double a[NX][NX], int piv[NX]) {
    int i, j, k;
    for (k = 0; k < NX; k++) {
        int p = k;
        double big = fabs(a[k][k]);
        for (i = k + 1; i < NX; i++)
            if (fabs(a[i][k]) > big) { big = fabs(a[i][k]); p = i; }
        if (!(big > 0.0)) return 0;
        piv[k] = p;
        if (p != k)
            for (j = 0; j < NX; j++) { double tmp = a[k][j]; a[k][j] = a[p][j]; a[p][j] = tmp; }
        for (i = k + 1; i < NX; i++) {
            double l = a[i][k] / a[k][k];
            a[i][k] = l;
            for (j = k + 1; j < NX; j++) a[i][j] -= l * a[k][j];
        }
    }
    return 1;
}

static void lu_solve(double a[NX][NX], const int piv[NX], double *b) {
    int i, j;
    for (i = 0; i < NX; i++) {
        double tmp = b[piv[i]];
        b[piv[i]] = b[i];
        b[i] = tmp;
        for (j = 0; j < i; j++) b[i] -= a[i][j] * b[j];
    }
    for (i = NX - 1; i >= 0; i--) {
        for (j = i + 1; j < NX; j++) b[i] -= a[i][j] * b[j];
        b[i] /= a[i][i];
    }
}

/* States the current mode holds: f_i = 0 at y0 and ∂f_i/∂y_j = 0 for every j not held
 * (the slider's x, x_dot while stuck; the other actuator's states; F, F_dot at the force
 * limit). Their stage increments are exactly 0; the pivoted LU solve would leave
 * round-off there (a stuck slider creeping by 1e-16 m), so they are zeroed. */
static void held_states(const Jac *jc, const double *f0, int held[NX]) {
    int i, j, changed = 1;
    for (i = 0; i < NX; i++) held[i] = 0;
    while (changed) {
        changed = 0;
        for (i = 0; i < NX; i++) {
            int free_dep = 0;
            if (held[i] || f0[i] != 0.0) continue;
            for (j = 0; j < NX && !free_dep; j++) free_dep = !held[j] && jc->J[i][j] != 0.0;
            if (!free_dep) { held[i] = 1; changed = 1; }
        }
    }
}

static void zero_held(const int held[NX], double *g) {
    int i;
    for (i = 0; i < NX; i++) if (held[i]) g[i] = 0.0;
}

/* one Rosenbrock step (inputs held: the system is autonomous over the step) */
static double ros_step(const ModelData *m, Jac *jc, const double *y0, const double *f0,
                       double h, double *y1, double *f1) {
    static const double gam = 0.5, a21 = 2.0, a31 = 48.0 / 25, a32 = 6.0 / 25, c21 = -8.0,
                        c31 = 372.0 / 25, c32 = 12.0 / 5, c41 = -112.0 / 125,
                        c42 = -54.0 / 125, c43 = -2.0 / 5, b1 = 19.0 / 9, b2 = 0.5,
                        b3 = 25.0 / 108, b4 = 125.0 / 108, e1 = 17.0 / 54, e2 = 7.0 / 36,
                        e3 = 0.0, e4 = 125.0 / 108;
    double a[NX][NX], g1[NX], g2[NX], g3[NX], g4[NX], yt[NX], err = 0.0;
    int piv[NX], held[NX], i, j;
    Eval e;
    const double rtol = m->p.cs_tolerance;
    jacobian(m, y0, f0, jc);
    held_states(jc, f0, held);
    for (i = 0; i < NX; i++) {
        for (j = 0; j < NX; j++) a[i][j] = -jc->J[i][j];
        a[i][i] += 1.0 / (gam * h);
    }
    if (!lu_factor(a, piv)) return INFINITY;
    for (i = 0; i < NX; i++) g1[i] = f0[i];
    lu_solve(a, piv, g1);
    zero_held(held, g1);
    for (i = 0; i < NX; i++) yt[i] = y0[i] + a21 * g1[i];
    model_eval(m, yt, &e);
    for (i = 0; i < NX; i++) g2[i] = e.dx[i] + c21 * g1[i] / h;
    lu_solve(a, piv, g2);
    zero_held(held, g2);
    for (i = 0; i < NX; i++) yt[i] = y0[i] + a31 * g1[i] + a32 * g2[i];
    model_eval(m, yt, &e);
    for (i = 0; i < NX; i++) g3[i] = e.dx[i] + (c31 * g1[i] + c32 * g2[i]) / h;
    lu_solve(a, piv, g3);
    zero_held(held, g3);
    for (i = 0; i < NX; i++) g4[i] = e.dx[i] + (c41 * g1[i] + c42 * g2[i] + c43 * g3[i]) / h;
    lu_solve(a, piv, g4);
    zero_held(held, g4);
    for (i = 0; i < NX; i++)
        y1[i] = y0[i] + b1 * g1[i] + b2 * g2[i] + b3 * g3[i] + b4 * g4[i];
    model_eval(m, y1, &e);
    memcpy(f1, e.dx, sizeof e.dx);
    for (i = 0; i < NX; i++) {
        double d = e1 * g1[i] + e2 * g2[i] + e3 * g3[i] + e4 * g4[i];
        double sc = rtol * model_nominals[i] + rtol * fmax(fabs(y0[i]), fabs(y1[i]));
        err += (d / sc) * (d / sc);
    }
    return sqrt(err / model_active_states(m));
}

/* the method this doStep uses: cs_solver, or for cs_solver = 2 the one chosen for it */
static int use_ros(const ModelData *m) {
    return m->p.cs_solver == CS_ROSENBROCK || (m->p.cs_solver == CS_AUTO && m->auto_ros);
}

/* one step of the selected method (*hlamb: Dormand-Prince's stiffness estimate, or 0) */
static double take_step_l(const ModelData *m, Jac *jc, const double *y0, const double *f0,
                          double h, double *y1, double *f1, double *hlamb) {
    if (hlamb) *hlamb = 0.0;
    if (use_ros(m)) return ros_step(m, jc, y0, f0, h, y1, f1);
    return dopri_step(m, y0, f0, h, y1, f1, hlamb);
}

static double take_step(const ModelData *m, Jac *jc, const double *y0, const double *f0,
                        double h, double *y1, double *f1) {
    return take_step_l(m, jc, y0, f0, h, y1, f1, NULL);
}

/* cs_solver = 2: more accepted Rosenbrock steps than this in one doStep hand it back */
#define AUTO_MAX_ROS_STEPS 10

/* the spectral radius of the Jacobian jc (power iteration on |J^k v|^(1/k): also for
 * complex pairs), over the states the mode does not hold; 0 if J is nilpotent there */
static double spectral_radius(const Jac *jc, const double *f0) {
    double v[NX], w[NX], prod = 1.0, nrm;
    int held[NX], i, j, k;
    const int K = 8; /* within a factor NX^(1/K) < 1.4: enough against a margin of 3.3 */
    held_states(jc, f0, held);
    for (i = 0; i < NX; i++) v[i] = held[i] ? 0.0 : 1.0 + 0.1 * i;
    for (k = 0; k < K; k++) {
        nrm = 0.0;
        for (i = 0; i < NX; i++) {
            w[i] = 0.0;
            if (!held[i])
                for (j = 0; j < NX; j++) if (!held[j]) w[i] += jc->J[i][j] * v[j];
            nrm = fmax(nrm, fabs(w[i]));
        }
        if (!(nrm > 0.0) || !isfinite(nrm)) return nrm > 0.0 ? INFINITY : 0.0;
        prod *= nrm;
        for (i = 0; i < NX; i++) v[i] = w[i] / nrm;
    }
    return pow(prod, 1.0 / K);
}

static void hermite(const double *y0, const double *f0, const double *y1, const double *f1,
                    double h, double th, double *y) {
    const double h00 = (1 + 2 * th) * (1 - th) * (1 - th), h10 = th * (1 - th) * (1 - th);
    const double h01 = th * th * (3 - 2 * th), h11 = th * th * (th - 1);
    int i;
    for (i = 0; i < NX; i++) y[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i];
}

/* earliest root in (0, 1] of an indicator that went from > 0 to <= 0; returns theta */
static double locate(const ModelData *m, int k, const double *y0, const double *f0,
                     const double *y1, const double *f1, double h, double z0, double z1) {
    double lo = 0.0, hi = 1.0, zlo = z0, zhi = z1, y[NX], z[NZ];
    int side = 0, it;
    for (it = 0; it < 60 && hi - lo > 1e-13; it++) {
        double th = (lo * zhi - hi * zlo) / (zhi - zlo);
        if (!(th > lo && th < hi)) th = 0.5 * (lo + hi);
        hermite(y0, f0, y1, f1, h, th, y);
        model_indicators(m, y, z);
        if (z[k] > 0.0) {
            lo = th; zlo = z[k];
            if (side == -1) zhi *= 0.5;
            side = -1;
        } else {
            hi = th; zhi = z[k];
            if (side == 1) zlo *= 0.5;
            side = 1;
        }
    }
    return hi;
}

/* Polish the event time with secant steps on full Dormand-Prince re-steps from y0 (the
 * Hermite root is only third-order accurate, which matters where the Stribeck curve makes
 * the velocity change fast).  Leaves y1, f1 at the returned step length, on the far side
 * of the root (z_k <= 0) when that was reached. */
static double refine(const ModelData *m, Jac *jc, int k, const double *y0, const double *f0,
                     double hs, double th, double *y1, double *f1) {
    double z[NZ], ha = th * hs, za, hb, zb, best_h = hs;
    int it, have_after = 0;
    double ya[NX], fa[NX];
    take_step(m, jc, y0, f0, ha, y1, f1);
    model_indicators(m, y1, z);
    za = z[k];
    if (za <= 0.0) { best_h = ha; have_after = 1; memcpy(ya, y1, sizeof ya); memcpy(fa, f1, sizeof fa); }
    hb = ha * (1.0 - 1e-7);
    take_step(m, jc, y0, f0, hb, y1, f1);
    model_indicators(m, y1, z);
    zb = z[k];
    for (it = 0; it < 6 && zb != za; it++) {
        double hn = hb - zb * (hb - ha) / (zb - za);
        if (!(hn > 0.0) || hn > hs) break;
        ha = hb; za = zb; hb = hn;
        take_step(m, jc, y0, f0, hb, y1, f1);
        model_indicators(m, y1, z);
        zb = z[k];
        if (zb <= 0.0 && (!have_after || hb < best_h)) {
            best_h = hb; have_after = 1;
            memcpy(ya, y1, sizeof ya); memcpy(fa, f1, sizeof fa);
        }
        if (fabs(hb - ha) < 1e-15 * fmax(1.0, hs)) break;
    }
    if (zb <= 0.0 && hb <= best_h) return hb; /* y1, f1 hold this step */
    if (have_after) { memcpy(y1, ya, sizeof ya); memcpy(f1, fa, sizeof fa); return best_h; }
    /* still a hair before the root: creep past it (bounded), else take hb (forced) */
    for (it = 0; it < 8 && zb > 0.0 && hb < hs; it++) {
        hb = fmin(hs, hb + fmax(1e-14, 1e-12 * hb) * (double)(1 << (2 * it)));
        take_step(m, jc, y0, f0, hb, y1, f1);
        model_indicators(m, y1, z);
        zb = z[k];
    }
    return hb;
}

int model_do_step(ModelData *m, double H, char *msg, size_t len) {
    const double t_end = m->time + H;
    double t = m->time, h = fmin(m->h_last, H);
    double y[NX], f[NX], y1[NX], f1[NX], z[NZ], z1[NZ];
    const double h_min = 1e-14 * fmax(1.0, fabs(t_end));
    Eval e;
    int steps = 0, i, stalls = 0, accepted = 0, stiff = 0;
    Jac jc;
    /* step-size exponent: 1/(order of the error estimate) */
    const double expo = use_ros(m) ? 0.25 : 0.2;
    double hlamb = 0.0; /* stays 0 unless cs_solver = 2 runs Dormand-Prince */

    jc.have = 0;
    model_update(m, 0); /* inputs may have changed the valid modes */
    memcpy(y, m->s, sizeof y);
    model_eval(m, y, &e);
    memcpy(f, e.dx, sizeof f);
    model_indicators(m, y, z);
    while (t_end - t > h_min) {
        double hs = fmin(h, t_end - t), err;
        int k = -1;
        double th_min = 2.0;
        if (++steps > 1000000) {
            snprintf(msg, len, "internal solver: too many steps at t=%g s", t);
            return -1;
        }
        err = take_step_l(m, &jc, y, f, hs, y1, f1,
                          m->p.cs_solver == CS_AUTO ? &hlamb : NULL);
        if (!(err <= 1.0)) {
            if (!isfinite(err)) err = 1e10;
            h = hs * fmax(0.1, 0.9 * pow(err, -expo));
            if (h < h_min) {
                snprintf(msg, len, "internal solver: step size underflow at t=%g s", t);
                return -1;
            }
            continue;
        }
        model_indicators(m, y1, z1);
        for (i = 0; i < NZ; i++) {
            if (z[i] > 0.0 && z1[i] <= 0.0) {
                double th = locate(m, i, y, f, y1, f1, hs, z[i], z1[i]);
                if (th < th_min) { th_min = th; k = i; }
            }
        }
        if (k >= 0) {
            double he = refine(m, &jc, k, y, f, hs, th_min, y1, f1);
            if (he <= h_min) {
                if (++stalls > 100) {
                    snprintf(msg, len, "internal solver: events chatter at t=%.17g s "
                             "(indicator %d)", t, k);
                    return -1;
                }
            } else {
                stalls = 0;
            }
            t += he;
            memcpy(m->s, y1, sizeof y);
            model_update(m, 1u << k);
            jc.have = 0; /* the modes changed: a new right-hand side */
            memcpy(y, m->s, sizeof y);
            model_eval(m, y, &e);
            memcpy(f, e.dx, sizeof f);
            model_indicators(m, y, z);
            continue;
        }
        t += hs;
        accepted++;
        if (hlamb > 3.25) stiff++; /* Dormand-Prince at its stability boundary */
        memcpy(y, y1, sizeof y);
        memcpy(f, f1, sizeof f);
        memcpy(z, z1, sizeof z);
        if (hs == h) /* adapt only if the step was not cut short by the step end */
            h = hs * fmin(5.0, fmax(0.2, 0.9 * pow(fmax(err, 1e-10), -expo)));
    }
    memcpy(m->s, y, sizeof y);
    m->time = t_end;
    m->h_last = fmax(h, 1e-9);
    if (m->p.cs_solver == CS_AUTO) {
        /* the next doStep's method: Rosenbrock once Dormand-Prince spent this one mostly
         * at its stability boundary (at least 3 such steps, two doSteps in a row: a stiff chamber, not a
         * transient); back to Dormand-Prince once its stability step 3.3/rho(J) would
         * allow the step Rosenbrock takes (the chambers are no longer stiff) */
        if (!m->auto_ros) {
            m->auto_stiff = (stiff >= 3 && 2 * stiff >= accepted) ? m->auto_stiff + 1 : 0;
            if (m->auto_stiff >= 2) m->auto_ros = 1;
        } else if (!jc.have || accepted > AUTO_MAX_ROS_STEPS) {
            /* no Jacobian (events all the way), or Rosenbrock stepping finely (accuracy,
             * not stability, limits the step): let Dormand-Prince try */
            m->auto_ros = 0;
        } else {
            double rho = spectral_radius(&jc, f);
            if (rho * fmin(m->h_last, H) < 3.3) m->auto_ros = 0;
        }
        if (!m->auto_ros && m->auto_stiff >= 2) m->auto_stiff = 0;
    }
    for (i = 0; i < NX; i++) {
        if (!isfinite(m->s[i])) {
            snprintf(msg, len, "internal solver: state %d became non-finite at t=%g s", i, t);
            return -1;
        }
    }
    if (m->slip && fabs(m->s[0] + m->s[IX_CPL]) > m->p.stroke) {
        /* the head stop of a decoupled piston is not modelled (docs/pneumatic-model.md) */
        snprintf(msg, len, "the decoupled piston reached the cylinder head at t=%g s "
                 "(x + coupling_offset = %g m, stroke +-%g m): not modelled", t,
                 m->s[0] + m->s[IX_CPL], m->p.stroke);
        return -1;
    }
    return 0;
}
