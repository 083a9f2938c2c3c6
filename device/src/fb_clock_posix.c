/* fb_clock_posix.c: the clock and the scheduling of a POSIX system (Linux, PREEMPT_RT). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "fb_hal.h"

#define FB_PRIORITY 60 /* the device's SCHED_FIFO priority (the host's loop runs at 50) */

int64_t fb_clock_now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

void fb_clock_sleep_until(int64_t t_ns) {
    struct timespec ts;
    ts.tv_sec = (time_t)(t_ns / 1000000000);
    ts.tv_nsec = (long)(t_ns % 1000000000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

void fb_clock_realtime(char *what, size_t n) {
    struct sched_param sp;
    char sched[96], memory[96];
    const char *no = getenv("FATIGUE_BENCH_NO_REALTIME");
    if (no != NULL && *no != '\0' && strcmp(no, "0") != 0) {
        snprintf(what, n, "normal priority, memory not locked (not asked: "
                          "FATIGUE_BENCH_NO_REALTIME is set)");
        return;
    }
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = FB_PRIORITY;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0)
        snprintf(sched, sizeof sched, "SCHED_FIFO priority %d", FB_PRIORITY);
    else
        snprintf(sched, sizeof sched, "SCHED_FIFO not granted (%s): ordinary scheduling",
                 strerror(errno));
#if defined(__SANITIZE_ADDRESS__)
    /* AddressSanitizer reserves terabytes of shadow memory: never lock it */
    snprintf(memory, sizeof memory, "memory not locked (a sanitized build)");
#else
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0)
        snprintf(memory, sizeof memory, "memory locked");
    else
        snprintf(memory, sizeof memory, "memory not locked (%s)", strerror(errno));
#endif
    snprintf(what, n, "%s, %s", sched, memory);
}
