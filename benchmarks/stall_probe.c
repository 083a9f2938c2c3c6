/* stall_probe.c: how often this machine itself stalls a real-time loop.
 *
 * Every period of 1 ms on an absolute clock, at the C device's priority (SCHED_FIFO 60,
 * memory locked), it spins for 20 us, the time the device takes from its sample to its
 * command, and counts the periods whose 20 us took longer than 0.8 ms: what the device
 * would count as late commands with nothing of its own to do. It runs until SIGTERM or
 * SIGINT, then prints one line (benchmarks/device_timing.py runs it beside the device).
 *
 *   cc -std=c99 -O2 -o stall_probe benchmarks/stall_probe.c && ./stall_probe */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#define PERIOD_NS 1000000
#define WORK_NS 20000
#define LATE_NS (PERIOD_NS * 4 / 5)

static volatile sig_atomic_t stop_asked = 0;

static void on_stop(int sig) {
    (void)sig;
    stop_asked = 1;
}

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

int main(void) {
    struct sched_param sp;
    struct sigaction sa;
    int64_t t0, worst = 0, worst_wake = 0;
    long k, late = 0, late_wake = 0;
    const char *rt = "SCHED_FIFO 60, memory locked";
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = 60;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0 || mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        rt = "not real-time (refused)";
    printf("probing (%s)\n", rt);
    fflush(stdout);
    t0 = now_ns();
    for (k = 1; !stop_asked; k++) {
        int64_t due = t0 + k * (int64_t)PERIOD_NS, a, took;
        struct timespec ts;
        ts.tv_sec = (time_t)(due / 1000000000);
        ts.tv_nsec = (long)(due % 1000000000);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR && !stop_asked) {
        }
        a = now_ns();
        if (a - due > worst_wake) worst_wake = a - due;
        if (a - due > LATE_NS) late_wake++;
        while (now_ns() - a < WORK_NS) {
        }
        took = now_ns() - a;
        if (took > worst) worst = took;
        if (took > LATE_NS) late++;
    }
    printf("periods %ld stalled %ld worst_us %.0f woke_late %ld worst_wake_us %.0f\n", k - 1,
           late, worst / 1e3, late_wake, worst_wake / 1e3);
    return 0;
}
