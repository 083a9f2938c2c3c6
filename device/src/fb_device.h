/* fb_device.h: the device's side of the link as plain logic (docs/hardware-link.md):
 * which host it obeys and what, the watchdog, the safe state, device-executed jobs and
 * their telemetry. It knows nothing of sockets or clocks: fb_main.c feeds it datagrams
 * and periods, the HAL gives it the sensors. (It is fatigue_bench/emulator/device.py
 * and executor.py, in C.) */
#ifndef FB_DEVICE_H
#define FB_DEVICE_H

#include <stddef.h>
#include <stdint.h>

#include "fb_layout.h"
#include "fb_wire.h"

#define FB_LATCHED (FB_ST_ESTOP | FB_ST_WATCHDOG | FB_ST_FAULT | FB_ST_BAD_COMMAND | FB_ST_LIMIT)
#define FB_COOKIE_PERIODS 1000    /* a cookie is valid in its epoch and the next */
#define FB_RESENDS_PER_PERIOD 16  /* RESENDs answered in one period at most */
#define FB_USED_COOKIES 64        /* cookies remembered as used (two epochs' worth) */
#define FB_FRAME_MAX 1400         /* the largest frame, keyed */
#ifndef FB_DEVICE_HISTORY         /* telemetry samples kept for resends (-D to shorten) */
#define FB_DEVICE_HISTORY FB_HISTORY
#endif

/* A peer's address, as the network stack gives it (compared byte for byte). */
typedef struct {
    unsigned char bytes[32];
    size_t len;
} fb_addr;

typedef struct {
    uint32_t foreign;        /* datagrams not of the session (or not a valid frame) */
    uint32_t refused_hellos; /* a HELLO from another host while a session lives */
    uint32_t stale;          /* frames of the session that were not fresh */
    uint32_t duplicates;     /* commands for a sample already answered */
    uint32_t bad_commands;   /* not finite, or beyond u_max */
} fb_counters;

/* A job: its words, and the parts they hold. */
typedef struct {
    double *words;
    uint32_t n_rows;
    int take_state;
} fb_job;

typedef struct {
    uint32_t status, job;
    int32_t row;
    uint32_t t_us;
    double y, p_p, p_n, load, u;
} fb_sample;

typedef struct {
    /* configuration */
    fb_key shared;
    double u_max;
    uint32_t period_us;
    int watchdog_periods, session_timeout, heartbeat_periods, can_execute;
    unsigned char secret[32]; /* drawn at start: the cookies' */
    /* the session */
    int mode;
    uint32_t session;
    fb_addr peer;
    fb_key skey;
    uint64_t nonce, cookie;
    unsigned char welcome[FB_FRAME_MAX];
    size_t welcome_len;
    uint64_t used_cookie[FB_USED_COOKIES];
    int64_t used_epoch[FB_USED_COOKIES];
    int n_used;
    /* what it does */
    uint32_t status, late;
    double u;
    fb_counters counters;
    int quiet, silent, got, resends;
    int64_t newest;
    /* the executor: the job being assembled, committed, running */
    uint32_t asm_id;
    double *asm_words;
    unsigned char *asm_have;
    size_t asm_cap;
    uint32_t pending_id;
    fb_job pending, job;
    int has_pending, has_job, has_state;
    uint32_t job_id;
    int64_t next_row;
    double st[S_SIZE];
    double limits[L_SIZE];
    /* telemetry: the last FB_DEVICE_HISTORY samples */
    fb_sample *ring;
    uint64_t tk;
} fb_device;

/* A device with no session; 0, or -1 when memory or the random source fails. */
int fb_device_init(fb_device *d, const fb_key *shared, uint32_t period_us, double u_max,
                   int watchdog_periods, int heartbeat_periods, int can_execute);
void fb_device_free(fb_device *d);
/* Take one datagram from addr during sample k; the size of the reply written to out
 * (FB_FRAME_MAX bytes), 0 for none. */
size_t fb_device_receive(fb_device *d, const unsigned char *data, size_t n, const fb_addr *addr,
                         uint64_t k, unsigned char *out);
/* A device-executed period on the sensed signals: sets d->u (the safe state on a breached
 * limit or a low supply); the job and row run (job 0: none; row -1: holding). */
void fb_device_execute(fb_device *d, const double *meas, uint32_t sensed_status, uint32_t *job,
                       int32_t *row);
/* After the period's wait for its command: the watchdog and the session's life. */
void fb_device_end_period(fb_device *d);
/* The safe state, with status bits to set. */
void fb_device_safe_state(fb_device *d, uint32_t bits);
/* The sensor frame of sample k into out; its size. */
size_t fb_device_sensor(fb_device *d, uint64_t k, uint32_t sensed_status, uint64_t t_us,
                        const double *meas, unsigned char *out);
/* Keep one telemetry sample; the size of a TELEMETRY frame written to out when a frame's
 * worth is complete, else 0. */
size_t fb_device_telemetry(fb_device *d, uint32_t status, uint32_t job, int32_t row,
                           uint64_t t_us, const double *meas, unsigned char *out);
/* Whether a session is open, and whether it is device-executed. */
int fb_device_open(const fb_device *d);
int fb_device_executes(const fb_device *d);
uint32_t fb_device_ignored(const fb_device *d);

#endif
