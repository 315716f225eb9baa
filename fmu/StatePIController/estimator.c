/* StatePIController: the linear observer of pendhil.control.Estimator (current form)
 *
 *   x_hat_k = Phi x_hat_{k-1} + Gam u_{k-1} + M y_k          (valid y_k)
 *   x_hat_k = Ad  x_hat_{k-1} + Bd  u_{k-1}                  (no valid y_k: prediction)
 *
 * with y = [x, theta, F] and u_{k-1} the block's previous output; the first valid y sets
 * x_hat = Cpinv y when init_from_first.  y is measured from the inputs by the sensor model
 * (estimator_measure): exact, the wire's quantiser (pendhil.cosim.rig.WireSensors: x and
 * theta to encoder counts, F = A_p (p_A - p_B) from two pressure counts, each saturated at
 * the DBC signal's raw range) or rounding to steps (QuantisingSensors without noise).  The sums run in Estimator.update's order (the
 * input term first, then M y, then the state terms, left to right), so the estimate is
 * bit-identical to the Python one.
 */
#include <math.h>

#include "estimator.h"

void estimator_reset(ModelData *m) {
    int i;
    for (i = 0; i < NS; i++) m->x_hat[i] = m->x_hat0[i];
    m->est_started = 0;
}

/* r.q with r = v/q rounded half to even (Python's round) and saturated at [lo, hi] */
static double counts(double v, double q, double lo, double hi) {
    double r = nearbyint(v / q);
    return (r < lo ? lo : r > hi ? hi : r) * q;
}

void estimator_measure(const ModelData *m, double y[NY]) {
    if (m->sensors == SENSORS_WIRE) { /* pendhil.cosim.rig.WireSensors */
        const double pa = counts(m->p_A, m->q_p, 0.0, m->p_count_max);
        const double pb = counts(m->p_B, m->q_p, 0.0, m->p_count_max);
        y[0] = counts(m->x[0], m->q_x, m->count_min, m->count_max);
        y[1] = counts(m->x[2], m->q_theta, m->count_min, m->count_max);
        y[2] = m->A_p * (pa - pb);
    } else if (m->sensors == SENSORS_STEPS) { /* QuantisingSensors without noise */
        const double v[NY] = {m->x[0], m->x[2], m->x[4]}, q[NY] = {m->q_x, m->q_theta, m->q_F};
        int c;
        for (c = 0; c < NY; c++) y[c] = q[c] > 0.0 ? q[c] * nearbyint(v[c] / q[c]) : v[c];
    } else {
        y[0] = m->x[0];
        y[1] = m->x[2];
        y[2] = m->x[4];
    }
}

void estimator_update(ModelData *m, int valid) {
    double y[NY];
    double y0, y1, y2;
    const double u = m->u_prev;
    const double *xh = m->x_hat;
    double next[NS];
    int i;
    estimator_measure(m, y);
    y0 = y[0];
    y1 = y[1];
    y2 = y[2];
    valid = valid && isfinite(y0 + y1 + y2);
    if (valid && !m->est_started && m->init_from_first) {
        m->est_started = 1;
        for (i = 0; i < NS; i++) {
            const double *c = &m->Cpinv[NY * i];
            next[i] = c[0] * y0 + c[1] * y1 + c[2] * y2;
        }
    } else if (valid) {
        m->est_started = 1;
        for (i = 0; i < NS; i++) {
            const double *a = &m->Phi[NS * i], *g = &m->M[NY * i];
            next[i] = m->Gam[i] * u + g[0] * y0 + g[1] * y1 + g[2] * y2 + a[0] * xh[0]
                      + a[1] * xh[1] + a[2] * xh[2] + a[3] * xh[3] + a[4] * xh[4]
                      + a[5] * xh[5];
        }
    } else {
        for (i = 0; i < NS; i++) {
            const double *a = &m->Ad[NS * i];
            next[i] = m->Bd[i] * u + a[0] * xh[0] + a[1] * xh[1] + a[2] * xh[2]
                      + a[3] * xh[3] + a[4] * xh[4] + a[5] * xh[5];
        }
    }
    for (i = 0; i < NS; i++) m->x_hat[i] = next[i];
}

/* the estimator's parameter arrays by value reference, NULL if vr is none of them */
double *estimator_param(ModelData *m, unsigned vr) {
    if (vr >= vr_Phi11 && vr < vr_Phi11 + NS * NS) return &m->Phi[vr - vr_Phi11];
    if (vr >= vr_Gam1 && vr < vr_Gam1 + NS) return &m->Gam[vr - vr_Gam1];
    if (vr >= vr_M11 && vr < vr_M11 + NS * NY) return &m->M[vr - vr_M11];
    if (vr >= vr_Ad11 && vr < vr_Ad11 + NS * NS) return &m->Ad[vr - vr_Ad11];
    if (vr >= vr_Bd1 && vr < vr_Bd1 + NS) return &m->Bd[vr - vr_Bd1];
    if (vr >= vr_Cpinv11 && vr < vr_Cpinv11 + NS * NY) return &m->Cpinv[vr - vr_Cpinv11];
    if (vr >= vr_x_hat0_1 && vr < vr_x_hat0_1 + NS) return &m->x_hat0[vr - vr_x_hat0_1];
    switch (vr) {
    case vr_q_x: return &m->q_x;
    case vr_q_theta: return &m->q_theta;
    case vr_q_F: return &m->q_F;
    case vr_q_p: return &m->q_p;
    case vr_A_p: return &m->A_p;
    case vr_count_min: return &m->count_min;
    case vr_count_max: return &m->count_max;
    case vr_p_count_max: return &m->p_count_max;
    default: break;
    }
    return NULL;
}
