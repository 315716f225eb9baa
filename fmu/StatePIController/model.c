/* StatePIController: pendhil.control.StatePI (src/pendhil/control/blocks.py) in C.
 *
 * The same arithmetic in the same order as the Python block, so that with IEEE doubles,
 * no fused multiply-add (-ffp-contract=off) and no -ffast-math every output is
 * bit-identical: the dot products are summed left to right, Ts.KI, Ts.Kb and the rate
 * step Ts.rate_limit are premultiplied, and the bumpless start sums exactly (fsum below,
 * as math.fsum).  One doStep (fmi2DoStep, fmi3DoStep) of Ts is one period of the block:
 *
 *   1. track:   if the `track` input is true and a step was taken before, the previous
 *               output is corrected with u_applied (StatePI.track; tracking mode only)
 *   2. reset:   if the `reset` input is true, StatePI.reset(w_reset)
 *   3. bumpless start (first step only, parameter `bumpless`): StatePI.initialize(x,
 *               u_applied), w chosen so that the first output equals u_applied
 *   4. step:    if the `fault` input is true, StatePI.hold(), else StatePI.step(x)
 *
 * Inputs: a non-finite one is refused by fmi2SetReal/fmi3SetFloat64 (Error, logged); a
 * finite one so large that Kp.x or Ts.KI.x overflows (1e308) holds the output like
 * StatePI.step and the step returns Warning with a logStatusWarning message naming the
 * state (it was held with status OK and nothing logged before).
 *
 * A designed controller's start values (gains, limits, observer) come from
 * resources/start_values.txt, which the glue applies at instantiation (fmu_resources.h).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "estimator.h"
#include "fmu_model.h"

void model_set_defaults(ModelData *m) {
    memset(m, 0, sizeof *m);
    /* zero gains: a designed controller's come from resources/start_values.txt */
    m->Ts = 0.001;
    m->u_min = -5.0;
    m->u_max = 5.0;
    m->rate_limit = 0.0; /* 0: no rate limit */
    m->Kb = 100.0;
    m->antiwindup = AW_CLAMPING;
    m->on_fault = FAULT_HOLD;
    m->init_from_first = 1;
    /* the wire's resolutions (drivers/pendulum.dbc): used only with sensors = 1 or 2 */
    m->q_x = 1e-5;
    m->q_theta = 0.00015707963267948965;
    m->q_p = 20.0;
    m->A_p = 1.8e-4;
    m->count_min = -32768.0;
    m->count_max = 32767.0;
    m->p_count_max = 65535.0;
}

/* nothing beyond start_values.txt, which the glue has applied */
int model_load_resources(ModelData *m, const char *resource_dir, char *msg, size_t len) {
    (void)m; (void)resource_dir; (void)msg; (void)len;
    return 0;
}

/* ---- checks and initialisation ---------------------------------------------------- */

const char *model_check(const ModelData *m, char *buf, size_t len) {
    int i;
    for (i = 0; i < NS; i++) {
        if (!isfinite(m->Kp[i]) || !isfinite(m->KI[i])) {
            snprintf(buf, len, "gains Kp[%d]=%g, KI[%d]=%g must be finite", i + 1, m->Kp[i],
                     i + 1, m->KI[i]);
            return buf;
        }
    }
    if (!(isfinite(m->Ts) && m->Ts > 0.0))
        snprintf(buf, len, "Ts must be a positive number of seconds, got %g", m->Ts);
    else if (!(isfinite(m->u_min) && isfinite(m->u_max) && m->u_min < m->u_max))
        snprintf(buf, len, "output limits need u_min < u_max, got [%g, %g]", m->u_min,
                 m->u_max);
    else if (!(isfinite(m->rate_limit) && m->rate_limit >= 0.0))
        snprintf(buf, len, "rate_limit must be > 0 V/s or 0 (none), got %g", m->rate_limit);
    else if (m->antiwindup < AW_NONE || m->antiwindup > AW_TRACKING)
        snprintf(buf, len, "antiwindup must be 0 (none), 1 (clamping), 2 (back-calculation) "
                 "or 3 (tracking), got %d", m->antiwindup);
    else if (!(isfinite(m->Kb) && m->Kb > 0.0))
        snprintf(buf, len, "Kb must be > 0 1/s, got %g", m->Kb);
    else if (m->on_fault != FAULT_HOLD && m->on_fault != FAULT_SAFE)
        snprintf(buf, len, "on_fault must be 0 (hold) or 1 (safe), got %d", m->on_fault);
    else if (!(isfinite(m->u_safe) && m->u_min <= m->u_safe && m->u_safe <= m->u_max))
        snprintf(buf, len, "u_safe=%g must lie within [%g, %g]", m->u_safe, m->u_min, m->u_max);
    else if (!isfinite(m->w0) || !isfinite(m->w_reset))
        snprintf(buf, len, "w0=%g and w_reset=%g must be finite", m->w0, m->w_reset);
    else if (m->estimator != 0 && m->estimator != 1)
        snprintf(buf, len, "estimator must be 0 (the inputs are the states) or 1 (observer "
                 "on y = [x, theta, F]), got %d", m->estimator);
    else if (m->sensors < SENSORS_EXACT || m->sensors > SENSORS_STEPS)
        snprintf(buf, len, "sensors must be 0 (exact), 1 (wire) or 2 (steps), got %d",
                 m->sensors);
    else if (m->sensors != SENSORS_EXACT && !m->estimator)
        snprintf(buf, len, "sensors = %d measures y for the observer: it needs estimator = 1",
                 m->sensors);
    else if (m->sensors == SENSORS_WIRE
             && !(m->q_x > 0.0 && m->q_theta > 0.0 && m->q_p > 0.0 && isfinite(m->q_x)
                  && isfinite(m->q_theta) && isfinite(m->q_p) && isfinite(m->A_p)
                  && m->A_p > 0.0 && m->count_min < m->count_max && isfinite(m->count_min)
                  && isfinite(m->count_max) && m->p_count_max > 0.0
                  && isfinite(m->p_count_max)))
        snprintf(buf, len, "the wire sensor model needs q_x, q_theta, q_p, A_p > 0 and count "
                 "ranges count_min < count_max, p_count_max > 0, all finite");
    else if (m->sensors == SENSORS_STEPS
             && !(m->q_x >= 0.0 && m->q_theta >= 0.0 && m->q_F >= 0.0 && isfinite(m->q_x)
                  && isfinite(m->q_theta) && isfinite(m->q_F)))
        snprintf(buf, len, "the step sensor model needs q_x, q_theta, q_F >= 0 (0: none), "
                 "finite");
    else
        return NULL;
    return buf;
}

static void derive(ModelData *m) {
    int i;
    for (i = 0; i < NS; i++) m->tki[i] = m->Ts * m->KI[i];
    m->tkb = m->Ts * m->Kb;
    m->du = (m->rate_limit > 0.0) ? m->rate_limit * m->Ts : INFINITY;
}

void model_init_modes(ModelData *m) {
    derive(m);
    m->w = m->w0;
    m->u = m->u_req = m->u_safe;
    m->flags = 0;
    m->steps = 0;
    m->started = 0;
    m->u_prev = 0.0;
    estimator_reset(m);
}

/* ---- the block (StatePI) ------------------------------------------------------------ */

/* math.fsum: the correctly rounded sum of v[0..n-1] (Shewchuk's exact partials, then
 * round-half-even across the last two partials).  n <= NS. */
static double fsum(const double *v, int n) {
    double partials[NS + 1], hi, lo = 0.0, x, y, t;
    int np = 0, i, j, k;
    for (i = 0; i < n; i++) {
        x = v[i];
        for (j = 0, k = 0; j < np; j++) {
            y = partials[j];
            if (fabs(x) < fabs(y)) { t = x; x = y; y = t; }
            hi = x + y;
            lo = y - (hi - x);
            if (lo != 0.0) partials[k++] = lo;
            x = hi;
        }
        np = k;
        partials[np++] = x;
    }
    if (np == 0) return 0.0;
    hi = partials[--np];
    while (np > 0) {
        x = hi;
        y = partials[--np];
        hi = x + y;
        lo = y - (hi - x);
        if (lo != 0.0) break;
    }
    if (np > 0 && ((lo < 0.0 && partials[np - 1] < 0.0) || (lo > 0.0 && partials[np - 1] > 0.0))) {
        y = lo * 2.0;
        x = hi + y;
        if (y == x - hi) hi = x;
    }
    return hi;
}

static void hold(ModelData *m) {
    m->flags = FLAG_HELD;
    m->steps++;
    if (m->on_fault == FAULT_SAFE) m->u = m->u_safe;
}

/* output limits, then the rate limit; sets the flags and u, u_req */
static double shape(ModelData *m, double u_req) {
    int flags = 0;
    double u = u_req, last = m->u;
    if (u > m->u_max) {
        u = m->u_max;
        flags = FLAG_SATURATED;
    } else if (u < m->u_min) {
        u = m->u_min;
        flags = FLAG_SATURATED;
    }
    if (u - last > m->du) {
        u = last + m->du;
        flags |= FLAG_RATE_LIMITED;
    } else if (last - u > m->du) {
        u = last - m->du;
        flags |= FLAG_RATE_LIMITED;
    }
    m->flags = flags;
    m->u_req = u_req;
    m->u = u;
    return u;
}

/* one period of StatePI.step; 1 if the sums overflowed and the output is held, else 0 */
static int step(ModelData *m, const double *x) {
    const double *a = m->Kp, *b = m->tki;
    const double p = a[0] * x[0] + a[1] * x[1] + a[2] * x[2] + a[3] * x[3] + a[4] * x[4]
                     + a[5] * x[5];
    const double i = b[0] * x[0] + b[1] * x[1] + b[2] * x[2] + b[3] * x[3] + b[4] * x[4]
                     + b[5] * x[5];
    double w, u_req, u;
    if (!isfinite(p + i)) { /* an overflow of either sum holds */
        hold(m);
        return 1;
    }
    w = m->w;
    u_req = p + w;
    if (m->du == INFINITY && m->u_min < u_req && u_req < m->u_max) {
        m->flags = 0;
        m->u_req = m->u = u_req;
        m->w = w + i;
        m->steps++;
        return 0;
    }
    u = shape(m, u_req);
    if (m->antiwindup == AW_NONE || u == u_req) {
        m->w = w + i;
    } else if (m->antiwindup == AW_CLAMPING) { /* integrate only towards the inside */
        if ((u_req > u && i > 0.0) || (u_req < u && i < 0.0)) m->flags |= FLAG_ANTIWINDUP;
        else m->w = w + i;
    } else { /* back-calculation (tracking corrects again in track) */
        m->w = w + i + m->tkb * (u - u_req);
        m->flags |= FLAG_ANTIWINDUP;
    }
    m->steps++;
    return 0;
}

static void track(ModelData *m, double u_applied) {
    double delta;
    if (m->antiwindup != AW_TRACKING || (m->flags & FLAG_HELD)) return;
    delta = u_applied - m->u;
    if (delta != 0.0) m->w += m->tkb * delta;
    if (u_applied != m->u_req) m->flags |= FLAG_ANTIWINDUP;
}

/* bumpless start: w so that the first output for x equals u_now; 0, or -1 if not finite */
static int initialize(ModelData *m, const double *x, double u_now) {
    double prod[NS], p, w;
    int i;
    for (i = 0; i < NS; i++) prod[i] = m->Kp[i] * (x[i] - 0.0);
    p = fsum(prod, NS);
    w = u_now - p;
    if (!isfinite(w)) return -1;
    m->w = w;
    m->u = m->u_req = u_now;
    m->flags = 0;
    return 0;
}

int model_do_step(ModelData *m, double h, char *msg, size_t len) {
    int overflow = 0;
    if (fabs(h - m->Ts) > 1e-9 * m->Ts) {
        snprintf(msg, len, "communication step %.17g s differs from the controller period "
                 "Ts = %.17g s: one doStep is one period of the discrete block", h, m->Ts);
        return -1;
    }
    if (m->track && m->started) track(m, m->u_applied);
    if (m->reset) {
        m->w = m->w_reset;
        m->u = m->u_req = m->u_safe;
        m->flags = 0;
    }
    if (m->estimator) {
        estimator_update(m, !m->fault);
    } else {
        int i;
        for (i = 0; i < NS; i++) m->x_hat[i] = m->x[i];
    }
    if (m->bumpless && !m->started && initialize(m, m->x_hat, m->u_applied) != 0) {
        snprintf(msg, len, "bumpless start needs a finite state and u_applied");
        return -1;
    }
    if (m->fault) hold(m);
    else overflow = step(m, m->x_hat);
    m->u_prev = m->u;
    m->started = 1;
    m->time += h;
    if (overflow) { /* absurd inputs (or an estimate driven by them): said, not silent */
        snprintf(msg, len, "Kp.x or Ts.KI.x overflows for the %s [%g, %g, %g, %g, %g, %g]: "
                 "the output is held at u = %g (flags: held)",
                 m->estimator ? "estimate x_hat" : "input state x", m->x_hat[0], m->x_hat[1],
                 m->x_hat[2], m->x_hat[3], m->x_hat[4], m->x_hat[5], m->u);
        return 1;
    }
    return 0;
}

/* ---- value access ------------------------------------------------------------------ */

static double *real_ref(ModelData *m, unsigned vr, int *kind) {
    /* kind: 0 input, 1 tunable parameter, 2 fixed parameter, 3 output */
    if (vr < vr_u_applied) { *kind = 0; return &m->x[vr]; }
    if (vr == vr_u_applied) { *kind = 0; return &m->u_applied; }
    if (vr == vr_p_A) { *kind = 0; return &m->p_A; }
    if (vr == vr_p_B) { *kind = 0; return &m->p_B; }
    if (vr >= vr_Kp1 && vr < vr_Kp1 + NS) { *kind = 1; return &m->Kp[vr - vr_Kp1]; }
    if (vr >= vr_KI1 && vr < vr_KI1 + NS) { *kind = 1; return &m->KI[vr - vr_KI1]; }
    if (vr >= vr_x_hat1 && vr < vr_x_hat1 + NS) { *kind = 3; return &m->x_hat[vr - vr_x_hat1]; }
    if (estimator_param(m, vr)) { *kind = 2; return estimator_param(m, vr); }
    switch (vr) {
    case vr_u: *kind = 3; return &m->u;
    case vr_u_req: *kind = 3; return &m->u_req;
    case vr_w: *kind = 3; return &m->w;
    case vr_Kb: *kind = 1; return &m->Kb;
    case vr_w_reset: *kind = 1; return &m->w_reset;
    case vr_Ts: *kind = 2; return &m->Ts;
    case vr_u_min: *kind = 2; return &m->u_min;
    case vr_u_max: *kind = 2; return &m->u_max;
    case vr_rate_limit: *kind = 2; return &m->rate_limit;
    case vr_u_safe: *kind = 2; return &m->u_safe;
    case vr_w0: *kind = 2; return &m->w0;
    default: return NULL;
    }
}

int model_get_real(const ModelData *m, unsigned vr, double *value) {
    int kind;
    const double *p = real_ref((ModelData *)m, vr, &kind);
    if (!p) return VR_UNKNOWN;
    *value = *p;
    return VR_OK;
}

int model_set_real(ModelData *m, unsigned vr, double value, int running) {
    int kind;
    double *p = real_ref(m, vr, &kind);
    if (!p) return VR_UNKNOWN;
    if (kind == 3) return VR_CALCULATED;
    if (running && kind == 2) return VR_FIXED;
    if (!isfinite(value) && (kind == 0 || running)) return VR_NOT_FINITE;
    /* a tuned Kb is checked as model_check checks it at initialisation */
    if (running && vr == vr_Kb && !(value > 0.0)) return VR_OUT_OF_RANGE;
    *p = value;
    if (running && kind == 1) derive(m); /* a tuned gain acts from the next step */
    return VR_OK;
}

int model_get_integer(const ModelData *m, unsigned vr, int *value) {
    switch (vr) {
    case vr_flags: *value = m->flags; return VR_OK;
    case vr_steps: *value = m->steps; return VR_OK;
    case vr_antiwindup: *value = m->antiwindup; return VR_OK;
    case vr_on_fault: *value = m->on_fault; return VR_OK;
    case vr_estimator: *value = m->estimator; return VR_OK;
    case vr_sensors: *value = m->sensors; return VR_OK;
    default: return VR_UNKNOWN;
    }
}

int model_set_integer(ModelData *m, unsigned vr, int value, int running) {
    int *p = vr == vr_antiwindup ? &m->antiwindup
             : vr == vr_on_fault ? &m->on_fault
             : vr == vr_estimator ? &m->estimator
             : vr == vr_sensors ? &m->sensors : NULL;
    if (vr == vr_flags || vr == vr_steps) return VR_CALCULATED;
    if (!p) return VR_UNKNOWN;
    if (running) return VR_FIXED;
    *p = value;
    return VR_OK;
}

int model_get_boolean(const ModelData *m, unsigned vr, int *value) {
    switch (vr) {
    case vr_fault: *value = m->fault; return VR_OK;
    case vr_reset: *value = m->reset; return VR_OK;
    case vr_track: *value = m->track; return VR_OK;
    case vr_bumpless: *value = m->bumpless; return VR_OK;
    case vr_init_from_first: *value = m->init_from_first; return VR_OK;
    default: return VR_UNKNOWN;
    }
}

int model_set_boolean(ModelData *m, unsigned vr, int value, int running) {
    switch (vr) {
    case vr_fault: m->fault = value; return VR_OK;
    case vr_reset: m->reset = value; return VR_OK;
    case vr_track: m->track = value; return VR_OK;
    case vr_bumpless:
        if (running) return VR_FIXED;
        m->bumpless = value;
        return VR_OK;
    case vr_init_from_first:
        if (running) return VR_FIXED;
        m->init_from_first = value;
        return VR_OK;
    default: return VR_UNKNOWN;
    }
}
