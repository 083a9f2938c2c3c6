/* fb_main.c: the reference device's program: the UDP socket, the period on an absolute
 * clock, and the order of a period (docs/hardware-link.md, "Roles and timing"):
 *
 *   sense (the HAL) -> send the sensor frame -> wait for the command until 0.8 T
 *   -> the watchdog -> apply the command (the HAL) -> sleep to the next period
 *
 * or, device-executed: sense -> take what came -> the controller step on the job's row
 * and the job's limits -> telemetry -> apply. fb_device.c decides what to obey.
 *
 *   fbdevice --plant ARG [--listen HOST:PORT] [--watchdog-periods N]
 *            [--heartbeat-periods N] [--no-execute] [--allow-remote] [--insecure-no-key]
 *
 * The shared key comes from the file named by FATIGUE_BENCH_LINK_KEY_FILE or from
 * FATIGUE_BENCH_LINK_KEY (never the command line). */
#define _POSIX_C_SOURCE 200809L
#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <netdb.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include "fb_device.h"
#include "fb_hal.h"

#define IDLE_WAIT_MS 20 /* with no session, wait this long at most for a datagram */
/* the command is polled for this long after the sensor frame went out: a process woken by
 * a datagram's arrival can take hundreds of us to run on a virtual machine's idle CPU */
#define SPIN_NS 300000
/* device-executed: datagrams taken before the step, at most (the rest after the command) */
#define BEFORE_STEP 8
/* device-executed: datagrams taken after the command in any case (a job's chunks, commit) */
#define AFTER_STEP 32
#define EXIT_USAGE 2

static volatile sig_atomic_t stop_asked;

static void on_signal(int sig) { stop_asked = sig; }

typedef struct {
    const char *listen, *plant;
    int watchdog, heartbeat, execute, allow_remote, insecure_no_key;
} options;

static void usage(const char *why) {
    fprintf(stderr,
            "fbdevice: %s\n"
            "usage: fbdevice --plant ARG [--listen HOST:PORT] [--watchdog-periods N]\n"
            "                [--heartbeat-periods N] [--no-execute] [--allow-remote]\n"
            "                [--insecure-no-key]\n"
            "  --plant ARG   the hardware (the simulated HAL: the Unix socket of\n"
            "                `fatigue-bench emulate PROFILE --serve-plant PATH`)\n",
            why);
    exit(EXIT_USAGE);
}

static int positive(const char *flag, const char *v) {
    char *end;
    long n = strtol(v, &end, 10);
    char why[128];
    if (*v == '\0' || *end != '\0' || n < 1 || n > 1000000) {
        snprintf(why, sizeof why, "%s %s: expected a whole number of periods, 1 to 1000000",
                 flag, v);
        usage(why);
    }
    return (int)n;
}

static options parse(int argc, char **argv) {
    options o = {"127.0.0.1:8750", NULL, 20, 100, 1, 0, 0};
    int i;
    char why[160];
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        int more = i + 1 < argc;
        if (strcmp(a, "--listen") == 0 && more)
            o.listen = argv[++i];
        else if (strcmp(a, "--plant") == 0 && more)
            o.plant = argv[++i];
        else if (strcmp(a, "--watchdog-periods") == 0 && more)
            o.watchdog = positive(a, argv[++i]);
        else if (strcmp(a, "--heartbeat-periods") == 0 && more)
            o.heartbeat = positive(a, argv[++i]);
        else if (strcmp(a, "--no-execute") == 0)
            o.execute = 0;
        else if (strcmp(a, "--allow-remote") == 0)
            o.allow_remote = 1;
        else if (strcmp(a, "--insecure-no-key") == 0)
            o.insecure_no_key = 1;
        else {
            snprintf(why, sizeof why, "%s: not an option (or its value is missing)", a);
            usage(why);
        }
    }
    if (o.plant == NULL) usage("--plant is required");
    return o;
}

/* the shared key from the environment (docs/hardware-link.md, "Security"); 0, or -1 */
static int read_key(fb_key *key) {
    const char *path = getenv("FATIGUE_BENCH_LINK_KEY_FILE");
    const char *text = getenv("FATIGUE_BENCH_LINK_KEY");
    unsigned char buf[FB_KEY_MAX + 2];
    size_t n = 0, start = 0;
    key->len = 0;
    if (path != NULL && *path != '\0') {
        FILE *f = fopen(path, "rb");
        if (f == NULL) {
            fprintf(stderr, "fbdevice: the link key file %s: %s\n", path, strerror(errno));
            return -1;
        }
        n = fread(buf, 1, sizeof buf, f);
        fclose(f);
        if (n > FB_KEY_MAX) {
            fprintf(stderr, "fbdevice: %s: a link key is at most %d bytes\n", path, FB_KEY_MAX);
            return -1;
        }
    } else if (text != NULL && *text != '\0') {
        n = strlen(text);
        if (n > FB_KEY_MAX) n = FB_KEY_MAX + 1;
        memcpy(buf, text, n < sizeof buf ? n : sizeof buf);
        if (n > FB_KEY_MAX) {
            fprintf(stderr, "fbdevice: FATIGUE_BENCH_LINK_KEY: at most %d bytes\n", FB_KEY_MAX);
            return -1;
        }
        path = "FATIGUE_BENCH_LINK_KEY";
    } else {
        return 0;
    }
    if (text == NULL || path != NULL) { /* a file's content, surrounding whitespace removed */
        while (start < n && isspace(buf[start])) start++;
        while (n > start && isspace(buf[n - 1])) n--;
    }
    if (n - start < 16) {
        fprintf(stderr, "fbdevice: %s: a link key is at least 16 bytes\n", path);
        return -1;
    }
    memcpy(key->key, buf + start, n - start);
    key->len = n - start;
    return 0;
}

static int is_loopback(const struct sockaddr_in *sa) {
    return (ntohl(sa->sin_addr.s_addr) >> 24) == 127;
}

static int open_socket(const options *o, int keyed, char *shown, size_t n) {
    char host[256];
    const char *colon = strrchr(o->listen, ':');
    struct addrinfo hints, *res = NULL;
    struct sockaddr_in bound;
    socklen_t len = sizeof bound;
    int fd;
    if (colon == NULL || colon == o->listen || (size_t)(colon - o->listen) >= sizeof host)
        usage("--listen: expected HOST:PORT, for example 127.0.0.1:8750");
    memcpy(host, o->listen, (size_t)(colon - o->listen));
    host[colon - o->listen] = '\0';
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    if (getaddrinfo(host, colon + 1, &hints, &res) != 0 || res == NULL)
        usage("--listen: not an address this machine can serve on");
    if (!is_loopback((struct sockaddr_in *)res->ai_addr)) {
        if (!o->allow_remote)
            usage("--listen: not a loopback address: anyone who reaches it could open a "
                  "session and drive the bench; give --allow-remote (with a key)");
        if (!keyed && !o->insecure_no_key)
            usage("--listen: serving beyond loopback needs a shared key (the file named by "
                  "FATIGUE_BENCH_LINK_KEY_FILE), or --insecure-no-key on a closed network");
        if (!keyed)
            fprintf(stderr, "fbdevice: warning: serving without a key: any machine that "
                            "reaches this address can open a session when none is open\n");
    }
    fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0 || bind(fd, res->ai_addr, res->ai_addrlen) != 0) {
        fprintf(stderr, "fbdevice: cannot listen on %s: %s\n", o->listen, strerror(errno));
        exit(EXIT_USAGE);
    }
    freeaddrinfo(res);
    getsockname(fd, (struct sockaddr *)&bound, &len);
    inet_ntop(AF_INET, &bound.sin_addr, host, sizeof host);
    snprintf(shown, n, "%s:%u", host, (unsigned)ntohs(bound.sin_port));
    return fd;
}

/* the address of a datagram's sender, as the device compares it */
static void as_addr(const struct sockaddr_in *sa, fb_addr *a) {
    memcpy(a->bytes, &sa->sin_family, sizeof sa->sin_family);
    memcpy(a->bytes + 2, &sa->sin_port, 2);
    memcpy(a->bytes + 4, &sa->sin_addr, 4);
    a->len = 8;
}

typedef struct {
    int fd;
    fb_device *dev;
    struct sockaddr_in peer;
    unsigned char in[2048], out[FB_FRAME_MAX];
} link_io;

static void send_to(link_io *io, const unsigned char *b, size_t n, const struct sockaddr_in *to) {
    if (n > 0) sendto(io->fd, b, n, 0, (const struct sockaddr *)to, sizeof *to);
}

/* take one waiting datagram at sample k; whether there was one */
static int take_one(link_io *io, uint64_t k) {
    struct sockaddr_in from;
    socklen_t len = sizeof from;
    fb_addr a;
    ssize_t n = recvfrom(io->fd, io->in, sizeof io->in, MSG_DONTWAIT, (struct sockaddr *)&from,
                         &len);
    size_t reply;
    if (n < 0) return 0;
    memset(&a, 0, sizeof a);
    as_addr(&from, &a);
    reply = fb_device_receive(io->dev, io->in, (size_t)n, &a, k, io->out);
    if (fb_device_open(io->dev) && memcmp(&a, &io->dev->peer, sizeof a) == 0) io->peer = from;
    send_to(io, io->out, reply, &from);
    return 1;
}

/* take one waiting datagram unless it is a job's bulk (its chunks, its commit, whose CRC
 * runs over every word, and resends): those wait until the command is applied */
static int take_urgent(link_io *io, uint64_t k) {
    unsigned char head[FB_HEADER_SIZE];
    ssize_t n = recv(io->fd, head, sizeof head, MSG_DONTWAIT | MSG_PEEK);
    if (n == (ssize_t)sizeof head &&
        (head[3] == FB_JOB_DATA || head[3] == FB_JOB_COMMIT || head[3] == FB_RESEND))
        return 0;
    return n >= 0 && take_one(io, k);
}

static void drain(link_io *io, uint64_t k) {
    while (take_one(io, k)) {
    }
}

/* wait for a datagram until until_ns at most: pselect's timeout is in nanoseconds (poll's
 * whole milliseconds would sleep past a deadline within the period, by up to 1 ms) */
static int wait_readable(int fd, int64_t until_ns) {
    fd_set r;
    struct timespec ts;
    int64_t left = until_ns - fb_clock_now_ns();
    if (left <= 0) return 0;
    FD_ZERO(&r);
    FD_SET(fd, &r);
    ts.tv_sec = (time_t)(left / 1000000000);
    ts.tv_nsec = (long)(left % 1000000000);
    return pselect(fd + 1, &r, NULL, NULL, &ts, NULL) > 0;
}

/* until the period has its command (or a stop, or a disable), or until the deadline */
static void await_command(link_io *io, uint64_t k, int64_t deadline) {
    int64_t spin_until = fb_clock_now_ns() + SPIN_NS, now;
    while (!io->dev->got && !stop_asked) {
        if (take_one(io, k)) continue;
        now = fb_clock_now_ns();
        if (now >= deadline) return;
        if (now >= spin_until) wait_readable(io->fd, deadline);
    }
}

static int fail(fb_hal *hal, fb_device *d, const char *what) {
    fb_device_safe_state(d, FB_ST_FAULT);
    fb_hal_safe_state(hal);
    fprintf(stderr, "fbdevice: %s: the hardware stopped answering; safe state\n", what);
    return 1;
}

/* Long because it is the device's one real-time loop, in the order of a period. */
static int serve(link_io *io, fb_hal *hal, int64_t period_ns) {
    fb_device *d = io->dev;
    double meas[M_SIZE];
    uint64_t k = 0;
    int64_t t0 = fb_clock_now_ns();
    while (!stop_asked) {
        uint32_t sensed = 0, job, st;
        int32_t row;
        int64_t sampled;
        size_t n;
        if (!fb_device_open(d)) { /* no session: wait for a datagram without spinning */
            uint64_t now_k;
            wait_readable(io->fd, fb_clock_now_ns() + IDLE_WAIT_MS * 1000000LL);
            now_k = (uint64_t)((fb_clock_now_ns() - t0) / period_ns);
            if (now_k > k) {
                if (fb_hal_idle(hal, now_k - k) != 0) return fail(hal, d, "idle");
                for (; k < now_k; k++) fb_device_end_period(d);
            }
            drain(io, k);
            continue;
        }
        if (fb_hal_read(hal, k, meas, &sensed) != 0) return fail(hal, d, "read");
        sampled = fb_clock_now_ns();
        if (fb_device_executes(d)) {
            /* a few datagrams before the step (a stop, the heartbeat); a job's upload
             * waits until the command is applied, so that it never makes one late (its
             * chunks are the device's own to check, so a forged one costs no time here) */
            for (n = 0; n < BEFORE_STEP && take_urgent(io, k); n++) {
            }
            fb_device_execute(d, meas, sensed, &job, &row);
            st = d->status | sensed;
            n = fb_device_telemetry(d, st, job, row, (uint64_t)(sampled - t0) / 1000, meas,
                                    io->out);
            if (fb_device_open(d)) send_to(io, io->out, n, &io->peer); /* a BYE may have come */
            fb_device_end_period(d);
            if (fb_hal_write(hal, d->u) != 0) return fail(hal, d, "write");
            /* the step's command was due 0.8 T after the sample: an overrun is late */
            if (fb_clock_now_ns() - sampled > period_ns * 4 / 5) d->late++;
            /* then the rest: a few datagrams in any case (a device behind its clock must
             * not starve a job's upload), more while the period lasts */
            for (n = 0; (n < AFTER_STEP || fb_clock_now_ns() < t0 + (int64_t)(k + 1) * period_ns)
                        && take_one(io, k);
                 n++) {
            }
        } else {
            n = fb_device_sensor(d, k, sensed, (uint64_t)(sampled - t0) / 1000, meas, io->out);
            send_to(io, io->out, n, &io->peer);
            await_command(io, k, t0 + (int64_t)k * period_ns + period_ns * 4 / 5);
            fb_device_end_period(d);
            if (fb_hal_write(hal, d->u) != 0) return fail(hal, d, "write");
        }
        k++;
        fb_clock_sleep_until(t0 + (int64_t)k * period_ns);
    }
    return 0;
}

int main(int argc, char **argv) {
    options o = parse(argc, argv);
    fb_key key;
    fb_hal *hal;
    fb_hal_info info;
    static fb_device dev;
    static link_io io;
    char why[512], shown[300], rt[256];
    struct sigaction sa;
    int rc;
    if (read_key(&key) != 0) return EXIT_USAGE;
    if (fb_hal_open(o.plant, &hal, &info, why, sizeof why) != 0) {
        fprintf(stderr, "fbdevice: %s\n", why);
        return EXIT_USAGE;
    }
    if (fb_device_init(&dev, &key, info.period_us, info.u_max, o.watchdog, o.heartbeat,
                       o.execute) != 0) {
        fprintf(stderr, "fbdevice: out of memory, or no random source\n");
        return 1;
    }
    io.fd = open_socket(&o, key.len > 0, shown, sizeof shown);
    io.dev = &dev;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sa.sa_flags = SA_RESTART; /* the HAL's calls go on; the loop sees the stop */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    printf("listening on %s\n", shown);
    fb_clock_realtime(rt, sizeof rt);
    printf("real time: %s\n", rt);
    printf("period %u us, valve +-%g V, %s, %s\n", (unsigned)info.period_us, info.u_max,
           key.len ? "keyed" : "unkeyed",
           o.execute ? "runs the controller step (device-executed sessions)"
                     : "host-executed sessions only");
    fflush(stdout);
    rc = serve(&io, hal, (int64_t)info.period_us * 1000);
    fb_device_safe_state(&dev, 0);
    fb_hal_safe_state(hal);
    fb_hal_write(hal, 0.0);
    printf("stopped; %u late commands\n", (unsigned)dev.late);
    fflush(stdout);
    fb_hal_close(hal);
    fb_device_free(&dev);
    close(io.fd);
    return rc;
}
