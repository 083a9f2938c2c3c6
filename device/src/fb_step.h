/* fb_step.h: the controller step and the safety check, as fatigue_bench/control/step.py
 * and fatigue_bench/link/limits.py compute them, bit for bit (build with
 * -ffp-contract=off and without -ffast-math: every operation in the Python order). */
#ifndef FB_STEP_H
#define FB_STEP_H

#include "fb_layout.h"

/* One control period: the command u (V) for the sensed signals meas (M_SIZE words),
 * the reference row ref (R_SIZE), the constants c (C_SIZE) and the nominal bench model
 * p_nom (P_SIZE); st (S_SIZE) is the controller's state, updated. */
double fb_controller_step(double *st, const double *meas, const double *ref, const double *c,
                          const double *p_nom);

/* The first safety limit the sensed signals break (FB_STOP_*), or 0; *value its value.
 * limits: L_SIZE words (the job's head); position_mode: whether position control acts. */
int fb_breach(const double *limits, const double *meas, double y_d, int position_mode,
              double *value);

/* A controller that has not yet seen a sample (control/step.py:new_state). */
void fb_new_state(double *st);

#endif
