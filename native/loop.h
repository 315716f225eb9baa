/* pendhil's closed loop in virtual time, N periods per call (see loop.c).
 *
 * One struct, pl_loop, holds the configuration, the state and the output arrays of one
 * run; src/pendhil/cosim/native.py mirrors it field for field as a ctypes.Structure, so
 * the order and the types below (double, int64_t, pointers only: no padding) are a
 * contract: change both together (pl_layout_version guards it).
 */
#ifndef PENDHIL_LOOP_H
#define PENDHIL_LOOP_H

#include <stddef.h>
#include <stdint.h>

#define PL_LAYOUT_VERSION 3
#define PL_MAX_OUT 32 /* outputs read per step at most */

/* pl_run's return values (why the call stopped) */
#define PL_CHUNK 0   /* the output arrays are full (cap rows written) */
#define PL_DONE 1    /* the last step (k == n_steps) was ticked */
#define PL_FELL 2    /* |theta| > fall at step k (ticked, not stepped) */
#define PL_ERROR 3   /* an FMI call failed (fmi_call, fmi_status say which) */
#define PL_DISTURB 4 /* stop_events: a disturbance change applied before the tick of step k */
#define PL_ENDSTOP 5 /* stop_events: the slider reached the end stop at step k_stop */

/* which FMI call failed (fmi_call) */
#define PL_CALL_SET_REAL 1
#define PL_CALL_DO_STEP 2
#define PL_CALL_GET_REAL 3
#define PL_CALL_CTRL 4

typedef int (*pl_set_real)(void *, const unsigned int *, size_t, const double *);
typedef int (*pl_get_real)(void *, const unsigned int *, size_t, double *);
typedef int (*pl_set_int)(void *, const unsigned int *, size_t, const int *);
typedef int (*pl_get_int)(void *, const unsigned int *, size_t, int *);
typedef int (*pl_do_step)(void *, double, double, int);

typedef struct pl_loop {
    /* ---- the plant FMU (FMI 2.0 CS, an instance initialised by fmpy) ---- */
    void *comp;
    pl_set_real set_real;
    pl_do_step do_step;
    pl_get_real get_real;
    const unsigned int *vr_in; /* n_in value references of the sent inputs */
    const int64_t *in_index;   /* per sent input: its index in inputs[] (u, F_dist, tau_dist) */
    const double *in_scale;    /* per sent input: sent = (inputs[j] - offset) / scale */
    const double *in_offset;
    const unsigned int *vr_out; /* n_out value references (OUTPUTS), resolved by name */
    const double *out_scale;    /* per output: loop = fmu * scale + offset */
    const double *out_offset;
    int64_t n_in;
    int64_t in_mapped;  /* 0: inputs sent as they are (n_in == 3) */
    int64_t out_mapped; /* 0: outputs are the loop's values */
    double inputs[3];   /* u, F_dist, tau_dist held over the next step */
    int64_t n_out;      /* outputs read per step (pendhil.cosim.plant.OUTPUTS) */
    int64_t ix, itheta, iF, ipA, ipB; /* where x, theta, F, p_A, p_B are among them */
    double last[PL_MAX_OUT]; /* the outputs after the last step (loop units) */
    double t_fmu;       /* the FMU's time: the sum of the steps taken */
    int64_t fmu_steps;
    int64_t fmi_call;   /* after PL_ERROR: which call (PL_CALL_*) */
    int64_t fmi_status; /* and its fmi2Status */

    /* ---- timing ---- */
    double ts;
    int64_t k;       /* the next step to tick (t = k * ts) */
    int64_t n_steps; /* the last step: the run ticks k = 0 … n_steps */
    double fall;     /* |theta| beyond which the run stops (inf: never) */
    double stop_x;   /* |x| at the end stop */
    int64_t k_stop;  /* first step at the end stop (-1: none yet) */
    int64_t stop_events; /* 1: return PL_DISTURB / PL_ENDSTOP (a recorder interleaves events) */
    int64_t resume;      /* internal: the disturbance of step k is applied already */

    /* ---- sensors ---- */
    int64_t sensor_kind;  /* 0 exact outputs, 1 quantiser (+ noise), 2 the wire's counts */
    double q[3];          /* quantiser: steps of x, theta, F (0: none) */
    double sigma[3];      /* quantiser: noise standard deviations (0: none) */
    const double *noise;  /* quantiser: rows of 3 noise values (sigma * N(0,1)), one per read */
    int64_t noise_rows;
    int64_t noise_pos;
    double w_offset[4];   /* wire: x, theta, p_A, p_B: raw = round((v - offset) / scale) */
    double w_scale[4];
    double w_min[4];      /* saturated at the raw range */
    double w_max[4];
    double w_mult[4];     /* value = raw * mult */
    double A_p;           /* F = A_p (p_A - p_B) from the pressures; 0: the F output */
    int64_t full_state;   /* the controller gets the true state (no estimator) */

    /* ---- estimator (current-form linear observer, 6 states, p <= 3 outputs) ---- */
    int64_t est_kind;     /* 0 none, 1 linear */
    int64_t est_p;
    int64_t est_started;
    int64_t est_init_first;
    double phi[36], gam[6], m[18], ad[36], bd[6], cpinv[18];
    double xhat[6];

    /* ---- controller ---- */
    int64_t ctrl_kind;    /* 1 state-PI, 2 state-P, 3 a controller FMU */
    int64_t aw_mode;      /* 0 none, 1 clamping, 2 back-calculation, 3 tracking */
    int64_t on_fault_safe;
    int64_t c_flags, c_k, c_tracked;
    double kp[6], tki[6];
    double tkb, du, u_min, u_max, u_safe;
    double c_u, c_ureq, c_w;
    /* the controller FMU (ctrl_kind 3): inputs x…F_dot, u_applied; fault, reset, track */
    void *c_comp;
    pl_set_real c_set_real;
    pl_set_int c_set_bool;
    pl_do_step c_do_step;
    pl_get_real c_get_real;
    pl_get_int c_get_int;
    const unsigned int *c_vr; /* 7 real inputs, 3 booleans, 3 real outputs, 2 integer outputs */
    double c_t;          /* the controller FMU's time and step */
    double c_ts;
    double c_x[6];        /* the last finite state handed to the FMU */
    double c_uapplied;
    int64_t c_track, c_reset;

    /* ---- the loop around them ---- */
    double loop_u;        /* the last command written (the estimator's u_{k-1}) */
    double rig_u;         /* the command at the valve (after the delay line) */
    int64_t held_ticks;
    int64_t track_force;  /* the rig reports the force-limited command (tracking) */
    double f_max, u_force, u_valve;
    int64_t delay;        /* whole periods between the command and the valve */
    double *queue;        /* delay line of `delay` commands */
    int64_t qpos;

    /* ---- disturbance schedule (piecewise constant) ---- */
    const double *edges;  /* change points, ascending */
    const double *dvalues; /* per edge: F_dist, tau_dist */
    int64_t n_edges;
    double next_change;
    double edge_tol;

    /* ---- output arrays: rows row … cap-1 are written ---- */
    int64_t row, cap;
    double *o_outputs;    /* cap x n_out */
    double *o_u, *o_ureq, *o_w;
    int64_t *o_flags;
    double *o_xhat;       /* cap x 6 (the state the controller used, NaN when held) or NULL */
    /* for a recorder (NULL: not kept) */
    double *o_tm;         /* measurement sample time */
    double *o_meas;       /* cap x 3: y = x, theta, F */
    int64_t *o_valid;
    double *o_xraw;       /* cap x 6: the estimator's output (unchecked) */
    double *o_uapplied;
} pl_loop;

int64_t pl_layout_version(void);
int64_t pl_sizeof(void);
int64_t pl_run(pl_loop *s);

#endif
