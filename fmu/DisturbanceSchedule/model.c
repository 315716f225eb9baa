/* DisturbanceSchedule: pendhil.scenario.build.DisturbanceSchedule.at in C (see config.h).
 *
 * No state besides the time: each doStep to t + h sets the outputs to the table's row at
 * t + h (sampled at k.Ts when Ts > 0), so after fmi2ExitInitializationMode and after every
 * step the outputs are the schedule at the FMU's current time. A master that steps all
 * FMUs in parallel (Jacobi) hands the plant the value at t_k for [t_k, t_k+1], exactly as
 * pendhil's own loop sets it.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_model.h"

#define EDGE_TOLERANCE 1e-12 /* pendhil.scenario.build.EDGE_TOLERANCE */

void model_set_defaults(ModelData *m) {
    memset(m, 0, sizeof *m); /* no change point: both outputs 0 */
}

int model_load_resources(ModelData *m, const char *resource_dir, char *msg, size_t len) {
    (void)m; (void)resource_dir; (void)msg; (void)len;
    return 0; /* nothing beyond start_values.txt, which the glue has applied */
}

const char *model_check(const ModelData *m, char *buf, size_t len) {
    int i;
    if (m->n < 0 || m->n > N_EDGES) {
        snprintf(buf, len, "n = %d change points: must be 0..%d", m->n, N_EDGES);
        return buf;
    }
    if (!(isfinite(m->Ts) && m->Ts >= 0.0)) {
        snprintf(buf, len, "Ts must be >= 0 s (0: the communication time as it is), got %g",
                 m->Ts);
        return buf;
    }
    for (i = 0; i < m->n; i++) {
        if (!isfinite(m->t_edge[i]) || !isfinite(m->F_value[i]) || !isfinite(m->tau_value[i])) {
            snprintf(buf, len, "change point %d: t_edge, F_value and tau_value must be finite",
                     i + 1);
            return buf;
        }
        if (i > 0 && !(m->t_edge[i] > m->t_edge[i - 1])) {
            snprintf(buf, len, "t_edge must increase strictly: t_edge[%d] = %g after %g", i + 1,
                     m->t_edge[i], m->t_edge[i - 1]);
            return buf;
        }
    }
    return NULL;
}

/* the outputs at time t */
static void evaluate(ModelData *m, double t) {
    int i, row = -1;
    if (m->Ts > 0.0) t = nearbyint(t / m->Ts) * m->Ts;
    for (i = 0; i < m->n && m->t_edge[i] <= t + EDGE_TOLERANCE; i++) row = i;
    m->F_dist = row < 0 ? 0.0 : m->F_value[row];
    m->tau_dist = row < 0 ? 0.0 : m->tau_value[row];
}

void model_init_modes(ModelData *m) { evaluate(m, m->time); }

int model_do_step(ModelData *m, double h, char *msg, size_t len) {
    (void)msg; (void)len;
    m->time += h;
    evaluate(m, m->time);
    return 0;
}

/* ---- value access ------------------------------------------------------------------ */

static double *table(ModelData *m, unsigned vr) {
    if (vr >= vr_t_edge1 && vr < vr_t_edge1 + N_EDGES) return &m->t_edge[vr - vr_t_edge1];
    if (vr >= vr_F_value1 && vr < vr_F_value1 + N_EDGES) return &m->F_value[vr - vr_F_value1];
    if (vr >= vr_tau_value1 && vr < vr_tau_value1 + N_EDGES)
        return &m->tau_value[vr - vr_tau_value1];
    return vr == vr_Ts ? &m->Ts : NULL;
}

int model_get_real(const ModelData *m, unsigned vr, double *value) {
    const double *p = vr == vr_F_dist ? &m->F_dist : vr == vr_tau_dist ? &m->tau_dist
                      : table((ModelData *)m, vr);
    if (!p) return VR_UNKNOWN;
    *value = *p;
    return VR_OK;
}

int model_set_real(ModelData *m, unsigned vr, double value, int running) {
    double *p;
    if (vr == vr_F_dist || vr == vr_tau_dist) return VR_CALCULATED;
    p = table(m, vr);
    if (!p) return VR_UNKNOWN;
    if (running) return VR_FIXED;
    *p = value; /* checked by model_check at the end of initialisation */
    return VR_OK;
}

int model_get_integer(const ModelData *m, unsigned vr, int *value) {
    if (vr != vr_n) return VR_UNKNOWN;
    *value = m->n;
    return VR_OK;
}

int model_set_integer(ModelData *m, unsigned vr, int value, int running) {
    if (vr != vr_n) return VR_UNKNOWN;
    if (running) return VR_FIXED;
    m->n = value;
    return VR_OK;
}

int model_get_boolean(const ModelData *m, unsigned vr, int *value) {
    (void)m; (void)vr; (void)value;
    return VR_UNKNOWN;
}

int model_set_boolean(ModelData *m, unsigned vr, int value, int running) {
    (void)m; (void)vr; (void)value; (void)running;
    return VR_UNKNOWN;
}
