/* FMI 2.0 glue, the same file for every model: the model-exchange and co-simulation
 * functions (the common ones are in fmi2.c). */
#include <math.h>
#include <string.h>

#include "fmi2_instance.h"

/* ---- Model Exchange --------------------------------------------------------------- */

#if HAS_MODEL_EXCHANGE
#define ME_CALL(stmt) stmt
#else /* co-simulation only: no instance ever reaches ST_EVENT / ST_CONT */
#define ME_CALL(stmt) return fail(c, "%s", "not a model-exchange FMU")
#endif

fmi2Status fmi2EnterEventMode(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2EnterEventMode", ST_EVENT | ST_CONT)) return fmi2Error;
    c->phase = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c_, fmi2EventInfo *info) {
    Instance *c = (Instance *)c_;
    int changed = 0;
    char buf[256];
    (void)buf;
    if (bad(c, "fmi2NewDiscreteStates", ST_EVENT)) return fmi2Error;
    if (!info) return fail(c, "fmi2NewDiscreteStates: %s", "NULL argument");
    ME_CALL(changed = model_event_update(&c->m));
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    if (changed && (c->log_mask & log_bit("logEvents"))) {
        ME_CALL(model_describe_modes(&c->m, buf, sizeof buf));
        logmsg(c, fmi2OK, "logEvents", "%s", buf);
    }
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2EnterContinuousTimeMode", ST_EVENT)) return fmi2Error;
    c->phase = ST_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c_, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    Instance *c = (Instance *)c_;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (bad(c, "fmi2CompletedIntegratorStep", ST_CONT)) return fmi2Error;
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c_, fmi2Real time) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2SetTime", ST_EVENT | ST_CONT)) return fmi2Error;
    if (!isfinite(time)) return fail(c, "fmi2SetTime: %s", "time not finite");
    c->m.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c_, const fmi2Real x[], size_t nx) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2SetContinuousStates", ST_EVENT | ST_CONT)) return fmi2Error;
    if (nx != NX || !x) return fail(c, "fmi2SetContinuousStates: %s", "wrong number of states");
    for (i = 0; i < nx; i++)
        if (!isfinite(x[i])) return fail(c, "fmi2SetContinuousStates: %s", "state not finite");
    ME_CALL(memcpy(c->m.s, x, sizeof c->m.s));
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c_, fmi2Real derivatives[], size_t nx) {
    Instance *c = (Instance *)c_;
    size_t i;
    if (bad(c, "fmi2GetDerivatives", ST_INIT | RUNNING | ST_TERMINATED)) return fmi2Error;
    if (nx != NX || !derivatives)
        return fail(c, "fmi2GetDerivatives: %s", "wrong number of states");
    ME_CALL(model_get_derivatives(&c->m, derivatives));
    for (i = 0; i < nx; i++) {
        if (!isfinite(derivatives[i])) {
            derivatives[i] = 0.0;
            return fail(c, "fmi2GetDerivatives: %s", "not finite");
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c_, fmi2Real z[], size_t ni) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2GetEventIndicators", ST_INIT | RUNNING | ST_TERMINATED)) return fmi2Error;
    if (ni != NZ || !z) return fail(c, "fmi2GetEventIndicators: %s", "wrong number");
    ME_CALL(model_get_indicators(&c->m, z));
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c_, fmi2Real x[], size_t nx) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2GetContinuousStates", ST_INIT | RUNNING | ST_TERMINATED)) return fmi2Error;
    if (nx != NX || !x) return fail(c, "fmi2GetContinuousStates: %s", "wrong number of states");
    ME_CALL(memcpy(x, c->m.s, sizeof c->m.s));
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c_, fmi2Real x_nominal[],
                                             size_t nx) {
    Instance *c = (Instance *)c_;
    if (bad(c, "fmi2GetNominalsOfContinuousStates", ANY & ~ST_ERROR)) return fmi2Error;
    if (nx != NX || !x_nominal) return fail(c, "fmi2GetNominals: %s", "wrong number of states");
    ME_CALL(memcpy(x_nominal, model_nominals, sizeof model_nominals));
    return fmi2OK;
}

/* ---- Co-Simulation ---------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c_, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((Instance *)c_, "fmi2SetRealInputDerivatives: %s", "inputs are held constant");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c_, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((Instance *)c_, "fmi2GetRealOutputDerivatives: %s", "not provided");
}

fmi2Status fmi2DoStep(fmi2Component c_, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *c = (Instance *)c_;
    char msg[256];
    int rc;
    (void)noSetPrior;
    if (bad(c, "fmi2DoStep", ST_STEP)) return fmi2Error;
    if (!(h > 0.0) || !isfinite(h)) {
        c->phase = ST_ERROR; /* every refused step locks, like a failed one */
        logmsg(c, fmi2Error, "logStatusError", "fmi2DoStep: step size %g must be > 0", h);
        return fmi2Error;
    }
    if (fabs(t - c->m.time) > 1e-9 * fmax(1.0, fabs(t))) {
        c->phase = ST_ERROR; /* every refused step locks, like a failed one */
        logmsg(c, fmi2Error, "logStatusError",
               "fmi2DoStep: communication point %.17g differs from the FMU time %.17g", t,
               c->m.time);
        return fmi2Error;
    }
    if (c->stop_defined && t + h > c->stop_time + 1e-9 * fmax(1.0, fabs(c->stop_time))) {
        c->phase = ST_ERROR; /* every refused step locks, like a failed one */
        logmsg(c, fmi2Error, "logStatusError",
               "fmi2DoStep: the step to %.17g s passes the stop time %.17g s of "
               "fmi2SetupExperiment", t + h, c->stop_time);
        return fmi2Error;
    }
    c->m.time = t;
    rc = model_do_step(&c->m, h, msg, sizeof msg);
    if (rc < 0) {
        c->phase = ST_ERROR;
        return fail(c, "fmi2DoStep: %s", msg);
    }
    if (rc > 0) { /* the step was taken, but something in it deserves a warning */
        logmsg(c, fmi2Warning, "logStatusWarning", "fmi2DoStep: %s", msg);
        return fmi2Warning;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c_) {
    return fail((Instance *)c_, "fmi2CancelStep: %s", "doStep is synchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return fail((Instance *)c_, "fmi2GetStatus: %s", "doStep is synchronous");
}

fmi2Status fmi2GetRealStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = (Instance *)c_;
    if (!c) return fmi2Error;
    if (s == fmi2LastSuccessfulTime && value) {
        *value = c->m.time;
        return fmi2OK;
    }
    return fail(c, "fmi2GetRealStatus: %s", "only fmi2LastSuccessfulTime");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return fail((Instance *)c_, "fmi2GetIntegerStatus: %s", "no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s; (void)value;
    return fail((Instance *)c_, "fmi2GetBooleanStatus: %s", "no boolean status");
}

fmi2Status fmi2GetStringStatus(fmi2Component c_, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return fail((Instance *)c_, "fmi2GetStringStatus: %s", "no string status");
}
