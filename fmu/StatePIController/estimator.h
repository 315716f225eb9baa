/* StatePIController: the linear observer inside the FMU (estimator.c). */
#ifndef PENDHIL_ESTIMATOR_H
#define PENDHIL_ESTIMATOR_H

#include "fmu_model.h"

/* x_hat to x_hat0, waiting for the first valid measurement */
void estimator_reset(ModelData *m);
/* the measured y = [x, theta, F] from the inputs, by the sensor model (sensors) */
void estimator_measure(const ModelData *m, double y[NY]);
/* one update from y = (x[0], x[2], x[4]) and u_prev; valid: the measurement is usable */
void estimator_update(ModelData *m, int valid);
/* the observer's parameter arrays by value reference, NULL if vr is none of them */
double *estimator_param(ModelData *m, unsigned vr);

#endif
