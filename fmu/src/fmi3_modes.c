/* FMI 3.0 glue, the same file for every model: model exchange, co-simulation and the
 * functions this glue does not provide (each an fmi3Error with a message). */
#include <math.h>
#include <string.h>

#include "fmi3_instance.h"

#if HAS_MODEL_EXCHANGE
#define ME3(stmt) stmt
#else
#define ME3(stmt) return fail3(c, "%s", "not a model-exchange FMU")
#endif

/* ---- Model Exchange --------------------------------------------------------------- */

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c_, fmi3Boolean *needUpdate,
                                    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextTimeDefined,
                                    fmi3Float64 *nextTime) {
    Instance3 *c = (Instance3 *)c_;
    int changed = 0;
    char buf[256];
    (void)buf;
    if (bad3(c, "fmi3UpdateDiscreteStates", S3_EVENT)) return fmi3Error;
    ME3(changed = model_event_update(&c->m));
    if (needUpdate) *needUpdate = fmi3False;
    if (terminate) *terminate = fmi3False;
    if (nominalsChanged) *nominalsChanged = fmi3False;
    if (valuesChanged) *valuesChanged = changed ? fmi3True : fmi3False;
    if (nextTimeDefined) *nextTimeDefined = fmi3False;
    if (nextTime) *nextTime = 0.0;
    if (changed && (c->log_mask & log_bit3("logEvents"))) {
        ME3(model_describe_modes(&c->m, buf, sizeof buf));
        log3(c, fmi3OK, "logEvents", "%s", buf);
    }
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c_) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3EnterContinuousTimeMode", S3_EVENT)) return fmi3Error;
    c->phase = S3_CONT;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c_, fmi3Boolean noSetPrior,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminate) {
    Instance3 *c = (Instance3 *)c_;
    (void)noSetPrior;
    if (bad3(c, "fmi3CompletedIntegratorStep", S3_CONT)) return fmi3Error;
    if (enterEventMode) *enterEventMode = fmi3False;
    if (terminate) *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c_, fmi3Float64 time) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3SetTime", S3_EVENT | S3_CONT)) return fmi3Error;
    if (!isfinite(time)) return fail3(c, "fmi3SetTime: %s", "time not finite");
    c->m.time = time;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c_, const fmi3Float64 x[], size_t nx) {
    Instance3 *c = (Instance3 *)c_;
    size_t i;
    if (bad3(c, "fmi3SetContinuousStates", S3_EVENT | S3_CONT)) return fmi3Error;
    if (nx != NX || !x) return fail3(c, "fmi3SetContinuousStates: %s", "wrong number");
    for (i = 0; i < nx; i++)
        if (!isfinite(x[i])) return fail3(c, "fmi3SetContinuousStates: %s", "not finite");
    ME3(memcpy(c->m.s, x, sizeof c->m.s));
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c_, fmi3Float64 der[], size_t nx) {
    Instance3 *c = (Instance3 *)c_;
    size_t i;
    if (bad3(c, "fmi3GetContinuousStateDerivatives", S3_INIT | RUNNING3 | S3_TERMINATED))
        return fmi3Error;
    if (nx != NX || !der) return fail3(c, "fmi3GetContinuousStateDerivatives: %s", "wrong number");
    ME3(model_get_derivatives(&c->m, der));
    for (i = 0; i < nx; i++)
        if (!isfinite(der[i])) {
            der[i] = 0.0;
            return fail3(c, "fmi3GetContinuousStateDerivatives: %s", "not finite");
        }
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c_, fmi3Float64 z[], size_t nz) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3GetEventIndicators", S3_INIT | RUNNING3 | S3_TERMINATED)) return fmi3Error;
    if (nz != NZ || (nz && !z)) return fail3(c, "fmi3GetEventIndicators: %s", "wrong number");
    ME3(model_get_indicators(&c->m, z));
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c_, fmi3Float64 x[], size_t nx) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3GetContinuousStates", S3_INIT | RUNNING3 | S3_TERMINATED)) return fmi3Error;
    if (nx != NX || !x) return fail3(c, "fmi3GetContinuousStates: %s", "wrong number");
    ME3(memcpy(x, c->m.s, sizeof c->m.s));
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c_, fmi3Float64 nominals[],
                                             size_t nx) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3GetNominalsOfContinuousStates", ANY3 & ~S3_ERROR)) return fmi3Error;
    if (nx != NX || !nominals) return fail3(c, "fmi3GetNominals: %s", "wrong number");
    ME3(memcpy(nominals, model_nominals, sizeof model_nominals));
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c_, size_t *n) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3GetNumberOfEventIndicators", ANY3 & ~S3_ERROR) || !n) return fmi3Error;
    *n = c->model_exchange ? NZ : 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c_, size_t *n) {
    Instance3 *c = (Instance3 *)c_;
    if (bad3(c, "fmi3GetNumberOfContinuousStates", ANY3 & ~S3_ERROR) || !n) return fmi3Error;
    *n = c->model_exchange ? NX : 0;
    return fmi3OK;
}

/* ---- Co-Simulation ---------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance c_) {
    return fail3((Instance3 *)c_, "fmi3EnterStepMode: %s", "no event mode (hasEventMode false)");
}

fmi3Status fmi3DoStep(fmi3Instance c_, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminate,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance3 *c = (Instance3 *)c_;
    char msg[256];
    int rc;
    (void)noSetPrior;
    if (bad3(c, "fmi3DoStep", S3_STEP)) return fmi3Error;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminate) *terminate = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = c->m.time;
    if (!(h > 0.0) || !isfinite(h)) {
        c->phase = S3_ERROR; /* every refused step locks, like a failed one */
        log3(c, fmi3Error, "logStatusError", "fmi3DoStep: step size %g must be > 0", h);
        return fmi3Error;
    }
    if (fabs(t - c->m.time) > 1e-9 * fmax(1.0, fabs(t))) {
        c->phase = S3_ERROR; /* every refused step locks, like a failed one */
        log3(c, fmi3Error, "logStatusError",
             "fmi3DoStep: communication point %.17g differs from the FMU time %.17g", t,
             c->m.time);
        return fmi3Error;
    }
    if (c->stop_defined && t + h > c->stop_time + 1e-9 * fmax(1.0, fabs(c->stop_time))) {
        c->phase = S3_ERROR; /* every refused step locks, like a failed one */
        log3(c, fmi3Error, "logStatusError",
             "fmi3DoStep: the step to %.17g s passes the stop time %.17g s", t + h,
             c->stop_time);
        return fmi3Error;
    }
    c->m.time = t;
    rc = model_do_step(&c->m, h, msg, sizeof msg);
    if (rc < 0) {
        c->phase = S3_ERROR;
        return fail3(c, "fmi3DoStep: %s", msg);
    }
    if (lastSuccessfulTime) *lastSuccessfulTime = c->m.time;
    if (rc > 0) { /* the step was taken, but something in it deserves a warning */
        log3(c, fmi3Warning, "logStatusWarning", "fmi3DoStep: %s", msg);
        return fmi3Warning;
    }
    return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c_, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    return fail3((Instance3 *)c_, "fmi3GetOutputDerivatives: %s", "not provided");
}

/* ---- not provided ----------------------------------------------------------------- */

#define NOT_PROVIDED(call) return fail3((Instance3 *)c_, "%s: not provided", call)

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c_) { NOT_PROVIDED("fmi3EvaluateDiscreteStates"); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c_) { NOT_PROVIDED("fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c_) { NOT_PROVIDED("fmi3ExitConfigurationMode"); }

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c_, fmi3ValueReference vr,
                                               size_t *n) {
    (void)vr; (void)n;
    NOT_PROVIDED("fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c_, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t n) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)n;
    NOT_PROVIDED("fmi3GetVariableDependencies");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c_, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    NOT_PROVIDED("fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c_, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    NOT_PROVIDED("fmi3GetAdjointDerivative");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c_, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)intervals; (void)q;
    NOT_PROVIDED("fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c_, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions; (void)q;
    NOT_PROVIDED("fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c_, const fmi3ValueReference vr[], size_t n,
                               fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    NOT_PROVIDED("fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c_, const fmi3ValueReference vr[], size_t n,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c_, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 intervals[]) {
    (void)vr; (void)n; (void)intervals;
    NOT_PROVIDED("fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c_, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c_, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    NOT_PROVIDED("fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c_, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3SetShiftFraction");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c_, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    NOT_PROVIDED("fmi3ActivateModelPartition");
}
