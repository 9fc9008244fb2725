/* The functions of the closed loop's C, declared once: step.c, advance.c and driver.c define
 * them; driver.c and the FMU wrapper call them. Sizes and offsets come from the generated
 * layout.h (tarek/codegen/emit.py), never from numbers written here. */
#ifndef TAREK_LOOP_H
#define TAREK_LOOP_H

#include "workspace.h"
#include "layout.h"

/* scratch doubles tarek_advance_steps needs: the RK4 step's q and v */
#define TAREK_ADVANCE_SCRATCH_SIZE (2 * TAREK_N)

/* One pipeline step: control(t, q_meas, v_meas, x, p, reference) -> (tau, x_next, record), with
 * reference, x and record laid out as TAREK_REFERENCE_*, TAREK_STATE_* and TAREK_RECORD_*. */
int tarek_control_step(tarek_workspace *ws, double t, const double *q_meas, const double *v_meas,
                       const double *x, const double *p, const double *reference,
                       double *tau, double *x_next, double *record);

/* `steps` RK4 plant steps from plant step `first_step` holding tau: q, v in place.
 * segment: in/out index of the segment in force (the search starts there).
 * buf: TAREK_ADVANCE_SCRATCH_SIZE doubles. Returns 0 on success. */
int tarek_advance_steps(tarek_workspace *ws, const tarek_plant_segments *segs, double *q, double *v,
                        const double *tau, long long first_step, int steps, int *segment, double *buf);

#endif
