/* pendhil's closed loop in virtual time: N periods per call, no Python in between.
 *
 * Per step k (t = k * ts), exactly the Python loop's order and arithmetic
 * (src/pendhil/cosim/session.py, loop.py, rig.py, control/blocks.py, control/estimator.py):
 *   disturbance inputs for [t, t + ts) when a change point is reached,
 *   read: y = sensors(outputs) (exact, quantiser with pre-drawn noise, or the wire's counts),
 *   estimate x^ (current-form observer) or the true state,
 *   the control block (state-PI / state-P, every anti-windup mode, rate limit, hold;
 *   or a controller FMU through its FMI 2.0 calls),
 *   write u through the delay line, tracking with the force-limited command,
 *   the end stop and the fall checks, then one fmi2DoStep of the plant with u held.
 * The state x is the first six outputs (pendhil.cosim.plant.STATES = OUTPUTS[:6]).
 * Sums are written left to right as the Python expressions are, and the library is built
 * without fused multiply-add (-ffp-contract=off): the same IEEE operations in the same
 * order give the same bits.
 */
#include "loop.h"

#include <math.h>

#define FLAG_SATURATED 1
#define FLAG_ANTIWINDUP 2
#define FLAG_HELD 4
#define FLAG_RATE_LIMITED 8

int64_t pl_layout_version(void) { return PL_LAYOUT_VERSION; }
int64_t pl_sizeof(void) { return (int64_t)sizeof(pl_loop); }

/* Python's round(v) (half to even, in the default rounding mode) as the float of the
 * int it returns: an int has no sign of zero, so -0.0 becomes +0.0 (x + 0.0) */
static double round_even(double v) { return nearbyint(v) + 0.0; }

/* ---- disturbance schedule: bisect_right(edges, t + tol) ---- */
static int64_t edges_upto(const pl_loop *s, double x) {
    int64_t i = 0;
    while (i < s->n_edges && s->edges[i] <= x) i++;
    return i;
}

static void disturb(pl_loop *s, double t) {
    double x = t + s->edge_tol;
    int64_t i = edges_upto(s, x);
    int64_t j = i - 1 < 0 ? 0 : i - 1;
    s->inputs[0] = s->rig_u;
    s->inputs[1] = s->dvalues[2 * j];
    s->inputs[2] = s->dvalues[2 * j + 1];
    s->next_change = i < s->n_edges ? s->edges[i] : INFINITY;
}

/* ---- sensors ---- */
static double quantise(pl_loop *s, double v, int c, const double *n) {
    if (s->sigma[c] > 0.0) v += n[c];
    if (s->q[c] > 0.0) v = s->q[c] * round_even(v / s->q[c]);
    return v;
}

static double wire(const pl_loop *s, double v, int c) {
    double r = round_even((v - s->w_offset[c]) / s->w_scale[c]);
    r = r < s->w_min[c] ? s->w_min[c] : r > s->w_max[c] ? s->w_max[c] : r;
    return r * s->w_mult[c];
}

/* ---- controller blocks (control/blocks.py) ---- */
static double ctrl_hold(pl_loop *s) {
    s->c_flags = FLAG_HELD;
    s->c_k += 1;
    if (s->on_fault_safe) s->c_u = s->u_safe;
    return s->c_u;
}

static double shape(pl_loop *s, double u_req) {
    int64_t flags = 0;
    double u = u_req, last = s->c_u;
    if (u > s->u_max) {
        u = s->u_max;
        flags = FLAG_SATURATED;
    } else if (u < s->u_min) {
        u = s->u_min;
        flags = FLAG_SATURATED;
    }
    if (u - last > s->du) {
        u = last + s->du;
        flags |= FLAG_RATE_LIMITED;
    } else if (last - u > s->du) {
        u = last - s->du;
        flags |= FLAG_RATE_LIMITED;
    }
    s->c_flags = flags;
    s->c_ureq = u_req;
    s->c_u = u;
    return u;
}

static double statepi_step(pl_loop *s, const double *x) {
    const double *a = s->kp, *b = s->tki;
    double p = a[0] * x[0] + a[1] * x[1] + a[2] * x[2] + a[3] * x[3] + a[4] * x[4] + a[5] * x[5];
    double i = b[0] * x[0] + b[1] * x[1] + b[2] * x[2] + b[3] * x[3] + b[4] * x[4] + b[5] * x[5];
    double w, u_req, u;
    if (!isfinite(p + i)) return ctrl_hold(s);
    s->c_tracked = 0;
    w = s->c_w;
    u_req = p + w;
    if (s->du == INFINITY && s->u_min < u_req && u_req < s->u_max) {
        s->c_flags = 0;
        s->c_ureq = s->c_u = u = u_req;
        s->c_w = w + i;
        s->c_k += 1;
        return u;
    }
    u = shape(s, u_req);
    if (s->aw_mode == 0 || u == u_req) {
        s->c_w = w + i;
    } else if (s->aw_mode == 1) {
        if ((u_req > u && i > 0.0) || (u_req < u && i < 0.0))
            s->c_flags |= FLAG_ANTIWINDUP;
        else
            s->c_w = w + i;
    } else {
        s->c_w = w + i + s->tkb * (u - u_req);
        s->c_flags |= FLAG_ANTIWINDUP;
    }
    s->c_k += 1;
    return u;
}

static void statepi_track(pl_loop *s, double u_applied) {
    double delta;
    if (s->aw_mode != 3 || s->c_tracked || (s->c_flags & FLAG_HELD)) return;
    if (!isfinite(u_applied)) return;
    s->c_tracked = 1;
    delta = u_applied - s->c_u;
    if (delta != 0.0) s->c_w += s->tkb * delta;
    if (u_applied != s->c_ureq) s->c_flags |= FLAG_ANTIWINDUP;
}

static double statep_step(pl_loop *s, const double *x) {
    const double *a = s->kp; /* -K */
    double p = a[0] * x[0] + a[1] * x[1] + a[2] * x[2] + a[3] * x[3] + a[4] * x[4] + a[5] * x[5];
    double u;
    if (!isfinite(p)) return ctrl_hold(s);
    u = shape(s, p);
    s->c_k += 1;
    return u;
}

/* the controller FMU as a block (export/fmu_controller.py FmuBlock); 0 or PL_ERROR */
static int fmu_period(pl_loop *s, const double *x, int fault, double *u_out) {
    double in[7], out[3];
    int bools[3], ints[2], st;
    const unsigned int *vr = s->c_vr;
    int i;
    for (i = 0; i < 6; i++) in[i] = x[i];
    in[6] = s->c_uapplied;
    bools[0] = fault;
    bools[1] = (int)s->c_reset;
    bools[2] = (int)s->c_track;
    st = s->c_set_real(s->c_comp, vr, 7, in);
    if (st <= 1) st = s->c_set_bool(s->c_comp, vr + 7, 3, bools);
    if (st <= 1) st = s->c_do_step(s->c_comp, s->c_t, s->c_ts, 1);
    if (st > 1) {
        s->fmi_call = PL_CALL_CTRL;
        s->fmi_status = st;
        return PL_ERROR;
    }
    s->c_t += s->c_ts;
    s->c_get_real(s->c_comp, vr + 10, 3, out);
    s->c_get_int(s->c_comp, vr + 13, 2, ints);
    s->c_track = s->c_reset = 0;
    s->c_u = out[0];
    s->c_ureq = out[1];
    s->c_w = out[2];
    s->c_flags = ints[0];
    s->c_k += 1;
    *u_out = out[0];
    return 0;
}

static int fmu_step(pl_loop *s, const double *x, double *u) {
    int i;
    for (i = 0; i < 6; i++)
        if (!isfinite(x[i])) return fmu_period(s, s->c_x, 1, u);
    for (i = 0; i < 6; i++) s->c_x[i] = x[i];
    return fmu_period(s, x, 0, u);
}

static void fmu_track(pl_loop *s, double u_applied) {
    if (s->aw_mode != 3 || (s->c_flags & FLAG_HELD) || !isfinite(u_applied)) return;
    s->c_uapplied = u_applied;
    s->c_track = 1;
    if (u_applied != s->c_ureq) s->c_flags |= FLAG_ANTIWINDUP;
}

/* ---- estimator (control/estimator.py Estimator.update) ---- */
static const double *estimate(pl_loop *s, const double *y, int valid, double u_prev,
                              double *xnew) {
    int64_t i, j, n = 6, p = s->est_p;
    const double *xh = s->xhat;
    if (valid && !s->est_started && s->est_init_first) {
        s->est_started = 1;
        for (i = 0; i < n; i++) {
            /* C+ y: for C selecting states, one non-zero term per row (exact in any order) */
            double v = 0.0;
            for (j = 0; j < p; j++) v += s->cpinv[i * p + j] * y[j];
            s->xhat[i] = v;
        }
        return s->xhat;
    }
    if (valid) {
        s->est_started = 1;
        for (i = 0; i < n; i++) {
            double v = s->gam[i] * u_prev;
            const double *row = s->phi + i * n;
            for (j = 0; j < p; j++) v += s->m[i * p + j] * y[j];
            for (j = 0; j < n; j++) v += row[j] * xh[j];
            xnew[i] = v;
        }
    } else {
        for (i = 0; i < n; i++) {
            double v = s->bd[i] * u_prev;
            const double *row = s->ad + i * n;
            for (j = 0; j < n; j++) v += row[j] * xh[j];
            xnew[i] = v;
        }
    }
    for (i = 0; i < n; i++) s->xhat[i] = xnew[i];
    return s->xhat;
}

/* ---- the plant step (cosim/plant.py FmuPlant.step) ---- */
static int plant_step(pl_loop *s) {
    double send[3], out[PL_MAX_OUT];
    const double *src = s->inputs;
    int st, i;
    if (s->in_mapped) {
        for (i = 0; i < s->n_in; i++) {
            int64_t j = s->in_index[i];
            send[i] = (s->inputs[j] - s->in_offset[i]) / s->in_scale[i];
        }
        src = send;
    }
    st = s->set_real(s->comp, s->vr_in, (size_t)s->n_in, src);
    if (st > 1) {
        s->fmi_call = PL_CALL_SET_REAL;
        s->fmi_status = st;
        return PL_ERROR;
    }
    st = s->do_step(s->comp, s->t_fmu, s->ts, 1);
    if (st > 1) {
        s->fmi_call = PL_CALL_DO_STEP;
        s->fmi_status = st;
        return PL_ERROR;
    }
    s->t_fmu += s->ts;
    s->fmu_steps += 1;
    st = s->get_real(s->comp, s->vr_out, (size_t)s->n_out, out);
    if (st > 1) {
        s->fmi_call = PL_CALL_GET_REAL;
        s->fmi_status = st;
        return PL_ERROR;
    }
    if (s->out_mapped)
        for (i = 0; i < s->n_out; i++) s->last[i] = out[i] * s->out_scale[i] + s->out_offset[i];
    else
        for (i = 0; i < s->n_out; i++) s->last[i] = out[i];
    return 0;
}

/* the command the actuator delivers (cosim/rig.py FmuRig._applied) */
static double applied(const pl_loop *s) {
    double u = s->rig_u, m, F = s->last[s->iF];
    m = u < s->u_valve ? u : s->u_valve;    /* min(u_max, u) */
    u = m > -s->u_valve ? m : -s->u_valve;  /* max(-u_max, ·) */
    if (F >= s->f_max && u > s->u_force) return s->u_force;
    if (F <= -s->f_max && u < -s->u_force) return -s->u_force;
    return u;
}

int64_t pl_run(pl_loop *s) {
    double xbuf[6];
    static const double nan6[6] = {NAN, NAN, NAN, NAN, NAN, NAN};
    while (s->row < s->cap) {
        int64_t k = s->k, r = s->row, c;
        double t = (double)k * s->ts;
        double y[3], u, u_applied;
        const double *o = s->last, *x = NULL;
        int valid, held, endstop = 0;
        if (!s->resume && t + s->edge_tol >= s->next_change) {
            disturb(s, t);
            if (s->stop_events) {
                s->resume = 1;
                return PL_DISTURB;
            }
        }
        s->resume = 0;
        /* read: the measured force is the acting force A_p (p_A - p_B) where the plant
         * has chamber pressures (A_p > 0), else its force output (FmuRig.read) */
        if (s->sensor_kind == 0) {
            y[0] = o[s->ix];
            y[1] = o[s->itheta];
            y[2] = s->A_p > 0.0 ? s->A_p * (o[s->ipA] - o[s->ipB]) : o[s->iF];
        } else if (s->sensor_kind == 1) {
            static const double quiet[3] = {0.0, 0.0, 0.0};
            const double *n = quiet; /* no sigma > 0: no noise drawn */
            if (s->noise && s->noise_pos < s->noise_rows) n = s->noise + 3 * s->noise_pos++;
            y[0] = quantise(s, o[s->ix], 0, n);
            y[1] = quantise(s, o[s->itheta], 1, n);
            y[2] = quantise(s, s->A_p > 0.0 ? s->A_p * (o[s->ipA] - o[s->ipB]) : o[s->iF],
                            2, n);
        } else {
            double pa = wire(s, o[s->ipA], 2), pb = wire(s, o[s->ipB], 3);
            y[0] = wire(s, o[s->ix], 0);
            y[1] = wire(s, o[s->itheta], 1);
            y[2] = s->A_p * (pa - pb);
        }
        valid = isfinite(y[0] + y[1] + y[2]);
        if (s->o_tm) {
            s->o_tm[r] = s->t_fmu;
            s->o_meas[3 * r] = y[0];
            s->o_meas[3 * r + 1] = y[1];
            s->o_meas[3 * r + 2] = y[2];
            s->o_valid[r] = valid;
        }
        /* estimate */
        if (s->est_kind) {
            x = estimate(s, y, valid, s->loop_u, xbuf);
            if (s->o_xraw)
                for (c = 0; c < 6; c++) s->o_xraw[6 * r + c] = x[c];
        } else if (s->full_state) {
            x = o;
        }
        /* control */
        if (s->ctrl_kind == 3) {
            int st = (valid && x) ? fmu_step(s, x, &u) : fmu_period(s, s->c_x, 1, &u);
            if (st) return PL_ERROR;
        } else if (valid && x) {
            u = s->ctrl_kind == 1 ? statepi_step(s, x) : statep_step(s, x);
        } else {
            u = ctrl_hold(s);
        }
        held = (s->c_flags & FLAG_HELD) != 0;
        if (held) s->held_ticks += 1;
        /* write (through the delay line) */
        if (s->delay > 0) {
            double old = s->queue[s->qpos];
            s->queue[s->qpos] = u;
            s->qpos = (s->qpos + 1) % s->delay;
            s->rig_u = old;
        } else {
            s->rig_u = u;
        }
        s->inputs[0] = s->rig_u;
        s->loop_u = u;
        if (s->track_force) {
            u_applied = applied(s);
            if (s->ctrl_kind == 1)
                statepi_track(s, u_applied);
            else if (s->ctrl_kind == 3)
                fmu_track(s, u_applied);
        } else {
            u_applied = u;
        }
        /* record */
        for (c = 0; c < s->n_out; c++) s->o_outputs[s->n_out * r + c] = o[c];
        s->o_u[r] = u;
        s->o_ureq[r] = s->c_ureq;
        s->o_w[r] = s->c_w;
        s->o_flags[r] = s->c_flags;
        if (s->o_xhat) {
            const double *xv = (held || !x) ? nan6 : x;
            for (c = 0; c < 6; c++) s->o_xhat[6 * r + c] = xv[c];
        }
        if (s->o_uapplied) s->o_uapplied[r] = u_applied;
        s->row = r + 1;
        s->k = k + 1;
        if (s->k_stop < 0 && fabs(o[s->ix]) >= s->stop_x) {
            s->k_stop = k;
            endstop = 1;
        }
        if (fabs(o[s->itheta]) > s->fall) return PL_FELL;
        if (k == s->n_steps) return PL_DONE;
        if (plant_step(s)) return PL_ERROR;
        if (endstop && s->stop_events) return PL_ENDSTOP;
    }
    return PL_CHUNK;
}
