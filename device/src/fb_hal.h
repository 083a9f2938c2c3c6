/* fb_hal.h: the device's hardware, in a few functions. A lab ports only these: the
 * sensors, the valve command, the safe state and the clock (docs/porting.md says what
 * each must guarantee). fb_hal_sim.c drives the simulated plant of
 * `fatigue-bench emulate PROFILE --serve-plant PATH`; fb_clock_posix.c is the clock of
 * a POSIX system. */
#ifndef FB_HAL_H
#define FB_HAL_H

#include <stddef.h>
#include <stdint.h>

#include "fb_layout.h"

typedef struct fb_hal fb_hal; /* the port's own */

typedef struct {
    uint32_t period_us; /* the sample period the bench is run at */
    double u_max;       /* the valve's command range, +-u_max (V) */
} fb_hal_info;

/* Open the hardware named by arg (the port decides what it means); 0 on success, else
 * -1 with why (a sentence) in why[0:n]. */
int fb_hal_open(const char *arg, fb_hal **hal, fb_hal_info *info, char *why, size_t n);
/* The sensors at sample k: position (m), chamber P and N pressures (Pa absolute), load
 * (N, NaN without a load cell) into meas[M_SIZE]; *status the bits the hardware
 * reports itself (FB_ST_SUPPLY_LOW). 0, or -1 when the hardware cannot be read. */
int fb_hal_read(fb_hal *hal, uint64_t k, double *meas, uint32_t *status);
/* Apply the valve command u (V, within +-u_max; the N valve receives -u) for the coming
 * period. 0, or -1 when the hardware cannot be written. */
int fb_hal_write(fb_hal *hal, double u);
/* Both valves at 0 V now, whatever else fails (it must not fail). */
void fb_hal_safe_state(fb_hal *hal);
/* periods have passed in the safe state without the device sampling (no session open):
 * a real bench does nothing; the simulated one runs its plant on. */
int fb_hal_idle(fb_hal *hal, uint64_t periods);
void fb_hal_close(fb_hal *hal);

/* The clock: a monotonic time in ns, and a sleep to an absolute time of it. */
int64_t fb_clock_now_ns(void);
void fb_clock_sleep_until(int64_t t_ns);
/* Real-time scheduling and locked memory where the system grants them: what was granted,
 * said in words into what[0:n]. */
void fb_clock_realtime(char *what, size_t n);

#endif
