/* fb_hal_sim.c: the HAL of the simulated bench, `fatigue-bench emulate PROFILE
 * --serve-plant PATH` on a Unix socket (fatigue_bench/device/plant_wire.py gives the
 * messages). The plant's physics stays in Python: this device never computes it. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "fb_hal.h"
#include "fb_wire.h"

struct fb_hal {
    int fd;
    int pending; /* sensor answers on the way (every WRITE is answered with the next) */
};

static int request(fb_hal *h, uint32_t op, uint32_t count, uint64_t k, double u) {
    unsigned char b[FB_PLANT_REQUEST_SIZE];
    fb_put_u32(b, op);
    fb_put_u32(b + 4, count);
    fb_put_u64(b + 8, k);
    fb_put_f64(b + 16, u);
    return send(h->fd, b, sizeof b, 0) == (ssize_t)sizeof b ? 0 : -1;
}

static int answer(fb_hal *h, unsigned char *b, size_t n) {
    return recv(h->fd, b, n, 0) == (ssize_t)n ? 0 : -1;
}

int fb_hal_open(const char *arg, fb_hal **hal, fb_hal_info *info, char *why, size_t n) {
    struct sockaddr_un sa;
    unsigned char b[FB_PLANT_INFO_SIZE];
    fb_hal *h;
    if (strlen(arg) >= sizeof sa.sun_path) {
        snprintf(why, n, "the plant's socket path %s is too long", arg);
        return -1;
    }
    h = calloc(1, sizeof *h);
    if (h == NULL) {
        snprintf(why, n, "out of memory");
        return -1;
    }
    h->fd = socket(AF_UNIX, SOCK_SEQPACKET, 0);
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    strcpy(sa.sun_path, arg);
    if (h->fd < 0 || connect(h->fd, (struct sockaddr *)&sa, sizeof sa) != 0) {
        snprintf(why, n,
                 "cannot reach the simulated plant at %s (%s): start it first with "
                 "`fatigue-bench emulate PROFILE --serve-plant %s`",
                 arg, strerror(errno), arg);
        if (h->fd >= 0) close(h->fd);
        free(h);
        return -1;
    }
    if (request(h, FB_PLANT_OP_INFO, 0, 0, 0.0) != 0 || answer(h, b, sizeof b) != 0) {
        snprintf(why, n, "the simulated plant at %s did not say its bench", arg);
        close(h->fd);
        free(h);
        return -1;
    }
    info->period_us = fb_u32(b);
    info->u_max = fb_f64(b + 8);
    *hal = h;
    return 0;
}

/* The plant answers every WRITE with the sensors of the period it leads to, at once: the
 * sample is waiting when the period starts (the server's wake-up is off the period's path). */
int fb_hal_read(fb_hal *h, uint64_t k, double *meas, uint32_t *status) {
    unsigned char b[FB_PLANT_READ_SIZE];
    int i;
    if (h->pending == 0) {
        if (request(h, FB_PLANT_OP_READ, 0, k, 0.0) != 0) return -1;
        h->pending = 1;
    }
    for (; h->pending > 0; h->pending--)
        if (answer(h, b, sizeof b) != 0) return -1;
    *status = fb_u32(b);
    for (i = 0; i < M_SIZE; i++) meas[i] = fb_f64(b + 8 + 8 * i);
    return 0;
}

int fb_hal_write(fb_hal *h, double u) {
    if (request(h, FB_PLANT_OP_WRITE, 1, 0, u) != 0) return -1;
    h->pending++;
    return 0;
}

void fb_hal_safe_state(fb_hal *h) { (void)h; /* the next write carries 0 V */ }

int fb_hal_idle(fb_hal *h, uint64_t periods) {
    unsigned char b[FB_PLANT_READ_SIZE];
    while (periods > 0) { /* not on a period's path: the answers are taken now */
        uint32_t n = periods > 100000 ? 100000 : (uint32_t)periods;
        if (request(h, FB_PLANT_OP_WRITE, n, 0, 0.0) != 0) return -1;
        h->pending++;
        for (; h->pending > 0; h->pending--)
            if (answer(h, b, sizeof b) != 0) return -1;
        periods -= n;
    }
    return 0;
}

void fb_hal_close(fb_hal *h) {
    close(h->fd);
    free(h);
}
