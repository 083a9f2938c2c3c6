/* fb_device.c: see fb_device.h; each function names the Python one it follows. */
#include "fb_device.h"

#include <math.h>
#include <openssl/rand.h>
#include <stdlib.h>
#include <string.h>

#include "fb_step.h"

int fb_device_init(fb_device *d, const fb_key *shared, uint32_t period_us, double u_max,
                   int watchdog_periods, int heartbeat_periods, int can_execute) {
    memset(d, 0, sizeof *d);
    d->shared = *shared;
    d->period_us = period_us;
    d->u_max = u_max;
    d->watchdog_periods = watchdog_periods;
    d->heartbeat_periods = heartbeat_periods;
    d->session_timeout = 1000;
    d->can_execute = can_execute;
    d->newest = -1;
    d->next_row = -1;
    d->mode = FB_MODE_HOST;
    d->ring = calloc(FB_DEVICE_HISTORY, sizeof *d->ring);
    if (d->ring == NULL) return -1;
    if (RAND_bytes(d->secret, sizeof d->secret) != 1) return -1;
    return 0;
}

static void free_job(fb_job *j) {
    free(j->words);
    j->words = NULL;
}

static void drop_assembly(fb_device *d) {
    free(d->asm_words);
    free(d->asm_have);
    d->asm_words = NULL;
    d->asm_have = NULL;
    d->asm_cap = 0;
    d->asm_id = 0;
}

void fb_device_free(fb_device *d) {
    drop_assembly(d);
    free_job(&d->pending);
    free_job(&d->job);
    free(d->ring);
    d->ring = NULL;
}

int fb_device_open(const fb_device *d) { return d->session != 0; }

int fb_device_executes(const fb_device *d) {
    return d->session != 0 && d->mode == FB_MODE_DEVICE;
}

uint32_t fb_device_ignored(const fb_device *d) {
    return d->counters.foreign + d->counters.refused_hellos + d->counters.stale;
}

/* Executor.halt: no more steps (the state is kept) */
static void halt(fb_device *d) {
    d->has_job = 0;
    d->next_row = -1;
}

void fb_device_safe_state(fb_device *d, uint32_t bits) {
    d->u = 0.0;
    d->status = (d->status | bits) & ~(uint32_t)FB_ST_ENABLED;
    halt(d);
}

/* ---- the executor (emulator/executor.py, link/job.py:JobAssembly) --------------------- */
static int job_running(const fb_device *d) { return d->has_job && d->next_row >= 0; }

/* Executor.data: a JOB_DATA chunk; whether it was fresh */
static int job_data(fb_device *d, uint32_t job_id, const unsigned char *p) {
    uint32_t offset = fb_u32(p), count = fb_u32(p + 4), i;
    size_t end;
    if (job_id <= d->job_id || (d->asm_words != NULL && job_id < d->asm_id)) return 0;
    if (d->asm_words == NULL || d->asm_id != job_id) {
        drop_assembly(d);
        d->asm_id = job_id;
        d->asm_cap = FB_JOB_WORDS;
        d->asm_words = calloc(d->asm_cap, sizeof *d->asm_words);
        d->asm_have = calloc(d->asm_cap, 1);
        if (d->asm_words == NULL || d->asm_have == NULL) {
            drop_assembly(d);
            return 1;
        }
    }
    if (count > FB_JOB_WORDS || offset > FB_MAX_JOB_WORDS - count) return 1; /* JobAssembly.add */
    end = (size_t)offset + count;
    if (end > d->asm_cap) {
        size_t grown = end > 2 * d->asm_cap ? end : 2 * d->asm_cap;
        double *w = realloc(d->asm_words, grown * sizeof *w);
        unsigned char *h;
        if (w == NULL) return 1;
        d->asm_words = w;
        h = realloc(d->asm_have, grown);
        if (h == NULL) return 1;
        d->asm_have = h;
        memset(d->asm_words + d->asm_cap, 0, (grown - d->asm_cap) * sizeof *w);
        memset(d->asm_have + d->asm_cap, 0, grown - d->asm_cap);
        d->asm_cap = grown;
    }
    for (i = 0; i < count; i++) {
        d->asm_words[offset + i] = fb_f64(p + 12 + 8 * i);
        d->asm_have[offset + i] = 1;
    }
    return 1;
}

/* Executor.has: whether a chunk would add nothing */
static int job_has(const fb_device *d, uint32_t job_id, uint32_t offset, uint32_t count) {
    uint32_t i;
    if (job_id <= d->job_id) return 1;
    if (d->asm_words == NULL || d->asm_id != job_id || count > FB_JOB_WORDS) return 0;
    if ((size_t)offset + count > d->asm_cap) return 0;
    for (i = 0; i < count; i++)
        if (!d->asm_have[offset + i]) return 0;
    return 1;
}

/* JobAssembly.check: (state, detail); the job into *job when READY */
static void job_check(fb_device *d, const unsigned char *p, uint32_t *state, uint32_t *detail,
                      fb_job *job) {
    uint32_t total = fb_u32(p), crc = fb_u32(p + 4), n_rows = fb_u32(p + 8);
    uint32_t n_ref = fb_u32(p + 12), n_c = fb_u32(p + 16), n_p = fb_u32(p + 20);
    uint32_t n_st = fb_u32(p + 24), layout = fb_u32(p + 28), flags = fb_u32(p + 32), i;
    uint64_t want;
    *state = FB_REFUSED;
    if (layout != FB_LAYOUT_ID || n_c != C_SIZE || n_p != P_SIZE || n_st != S_SIZE ||
        n_ref != R_SIZE || (flags & ~(uint32_t)FB_TAKE_STATE)) {
        *detail = FB_BAD_LAYOUT;
        return;
    }
    want = (uint64_t)L_SIZE + n_c + n_p + n_st + (uint64_t)n_rows * n_ref;
    if (n_rows < 1 || n_rows > FB_MAX_ROWS || want != total) {
        *detail = FB_BAD_SIZES;
        return;
    }
    for (i = 0; i < total; i++) {
        if (i >= d->asm_cap || !d->asm_have[i]) {
            *state = FB_INCOMPLETE;
            *detail = i;
            return;
        }
    }
    if (fb_crc32_words(d->asm_words, total) != crc) {
        *detail = FB_BAD_CRC;
        return;
    }
    for (i = 0; i < total; i++) {
        if (!isfinite(d->asm_words[i])) {
            *detail = FB_NOT_FINITE;
            return;
        }
    }
    job->words = malloc((size_t)total * sizeof *job->words);
    if (job->words == NULL) {
        *detail = FB_BAD_SIZES; /* more than this device takes */
        return;
    }
    memcpy(job->words, d->asm_words, (size_t)total * sizeof *job->words);
    job->n_rows = n_rows;
    job->take_state = (flags & FB_TAKE_STATE) != 0;
    *state = FB_READY;
    *detail = 0;
}

/* Executor.commit: whether to answer; the JOB_READY payload */
static int job_commit(fb_device *d, uint32_t job_id, const unsigned char *p, uint32_t *state,
                      uint32_t *detail) {
    fb_job job = {NULL, 0, 0};
    if (job_id == d->job_id && d->has_job) {
        *state = FB_READY;
        *detail = 0;
        return 1;
    }
    if (job_id <= d->job_id) return 0;
    if (d->asm_words == NULL || d->asm_id != job_id) {
        *state = FB_INCOMPLETE;
        *detail = 0;
        return 1;
    }
    job_check(d, p, state, detail, &job);
    if (job.words != NULL) {
        if (!job.take_state && !d->has_state) {
            free_job(&job);
            *state = FB_REFUSED;
            *detail = FB_NO_STATE;
            return 1;
        }
        free_job(&d->pending);
        d->pending = job;
        d->pending_id = job_id;
        d->has_pending = 1;
    }
    return 1;
}

/* Executor.start */
static void job_start(fb_device *d, uint32_t job_id) {
    const double *w;
    if (!d->has_pending || d->pending_id != job_id || job_running(d)) return;
    free_job(&d->job);
    d->job = d->pending;
    d->pending.words = NULL;
    d->has_pending = 0;
    drop_assembly(d);
    w = d->job.words;
    if (d->job.take_state || !d->has_state) {
        memcpy(d->st, w + L_SIZE + C_SIZE + P_SIZE, sizeof d->st);
        d->has_state = 1;
    }
    d->has_job = 1;
    d->job_id = job_id;
    d->next_row = 0;
    memcpy(d->limits, w, sizeof d->limits);
}

/* Executor.step: the command, the row run and a breach code */
static double job_step(fb_device *d, const double *meas, int32_t *row, int *code) {
    const double *w = d->job.words, *c = w + L_SIZE, *p_nom = c + C_SIZE;
    const double *rows = p_nom + P_SIZE + S_SIZE, *ref;
    int64_t r = d->next_row;
    double u, value;
    ref = rows + (size_t)(r >= 0 ? r : (int64_t)d->job.n_rows - 1) * R_SIZE;
    u = fb_controller_step(d->st, meas, ref, c, p_nom);
    *code = fb_breach(d->limits, meas, ref[R_y_d], d->st[S_mode] < 0.5, &value);
    if (r >= 0) d->next_row = r + 1 < (int64_t)d->job.n_rows ? r + 1 : -1;
    *row = (int32_t)r;
    return u;
}

void fb_device_execute(fb_device *d, const double *meas, uint32_t sensed_status, uint32_t *job,
                       int32_t *row) {
    int code;
    double u;
    if ((sensed_status & FB_ST_SUPPLY_LOW) && d->has_job) fb_device_safe_state(d, FB_ST_FAULT);
    *job = 0;
    *row = -1;
    if (!d->has_job || (d->status & FB_LATCHED)) return;
    u = job_step(d, meas, row, &code);
    *job = d->job_id;
    if (code) {
        fb_device_safe_state(d, FB_ST_FAULT | FB_ST_LIMIT);
        return;
    }
    d->u = u;
    d->status |= FB_ST_ENABLED;
}

/* ---- telemetry (executor.py:Telemetry) -------------------------------------------------- */
static size_t telemetry_frame(fb_device *d, uint64_t k0, unsigned char *out) {
    unsigned char *b;
    int i;
    if (k0 % FB_TELEMETRY_SAMPLES || k0 + FB_TELEMETRY_SAMPLES > d->tk ||
        (d->tk > FB_DEVICE_HISTORY && k0 < d->tk - FB_DEVICE_HISTORY))
        return 0;
    fb_write_header(out, FB_TELEMETRY, d->session, (uint32_t)k0);
    fb_put_u32(out + 12, FB_TELEMETRY_SAMPLES);
    fb_put_u32(out + 16, d->late);
    fb_put_u32(out + 20, fb_device_ignored(d));
    fb_put_u32(out + 24, 0);
    fb_put_u32(out + 28, 0);
    for (i = 0; i < FB_TELEMETRY_SAMPLES; i++) {
        const fb_sample *s = &d->ring[(k0 + (uint64_t)i) % FB_DEVICE_HISTORY];
        b = out + FB_HEADER_SIZE + FB_TELEMETRY_HEAD + i * FB_SAMPLE_SIZE;
        fb_put_u32(b, s->status);
        fb_put_u32(b + 4, s->job);
        fb_put_u32(b + 8, (uint32_t)s->row);
        fb_put_u32(b + 12, s->t_us);
        fb_put_f64(b + 16, s->y);
        fb_put_f64(b + 24, s->p_p);
        fb_put_f64(b + 32, s->p_n);
        fb_put_f64(b + 40, s->load);
        fb_put_f64(b + 48, s->u);
    }
    return fb_seal(&d->skey, out, FB_SIZE_TELEMETRY);
}

size_t fb_device_telemetry(fb_device *d, uint32_t status, uint32_t job, int32_t row,
                           uint64_t t_us, const double *meas, unsigned char *out) {
    fb_sample *s = &d->ring[d->tk % FB_DEVICE_HISTORY];
    s->status = status;
    s->job = job;
    s->row = row;
    s->t_us = (uint32_t)(t_us & 0xFFFFFFFFu);
    s->y = meas[M_y];
    s->p_p = meas[M_p_p];
    s->p_n = meas[M_p_n];
    s->load = meas[M_load];
    s->u = d->u;
    d->tk++;
    if (d->tk % FB_TELEMETRY_SAMPLES) return 0;
    return telemetry_frame(d, d->tk - FB_TELEMETRY_SAMPLES, out);
}

size_t fb_device_sensor(fb_device *d, uint64_t k, uint32_t sensed_status, uint64_t t_us,
                        const double *meas, unsigned char *out) {
    fb_write_header(out, FB_SENSOR, d->session, (uint32_t)k);
    fb_put_u32(out + 12, d->status | sensed_status);
    fb_put_u32(out + 16, d->late);
    fb_put_u32(out + 20, fb_device_ignored(d));
    fb_put_u64(out + 24, t_us);
    fb_put_f64(out + 32, meas[M_y]);
    fb_put_f64(out + 40, meas[M_p_p]);
    fb_put_f64(out + 48, meas[M_p_n]);
    fb_put_f32(out + 56, (float)meas[M_load]);
    return fb_seal(&d->skey, out, FB_SIZE_SENSOR);
}

/* ---- what the host says (device.py) ------------------------------------------------------ */
static void close_session(fb_device *d) {
    d->session = 0;
    d->peer.len = 0;
    d->skey.len = 0;
    fb_device_safe_state(d, 0);
}

/* DeviceSession._obey_stop: an emergency stop, a bad command or a disable: obeyed */
static int obey_stop(fb_device *d, uint32_t flags, double u_v) {
    if (flags & FB_FL_ESTOP) {
        fb_device_safe_state(d, FB_ST_ESTOP);
    } else if (!(isfinite(u_v) && fabs(u_v) <= d->u_max)) {
        d->counters.bad_commands++;
        fb_device_safe_state(d, FB_ST_FAULT | FB_ST_BAD_COMMAND);
    } else if (!(flags & FB_FL_ENABLE)) {
        fb_device_safe_state(d, 0);
        d->status &= ~(uint32_t)FB_LATCHED;
    } else {
        return 0;
    }
    return 1;
}

/* DeviceSession._command */
static void command(fb_device *d, uint32_t seq, uint32_t flags, double u_v, uint64_t k) {
    int enabling = (flags & FB_FL_ENABLE) && !(flags & FB_FL_ESTOP);
    int64_t s = (int64_t)seq, now = (int64_t)(uint32_t)k;
    if (enabling && s == now && d->newest == now) {
        d->counters.duplicates++;
        return;
    }
    if (s <= d->newest || s > now) {
        d->counters.stale++;
        return;
    }
    if (enabling && s != now) {
        d->counters.stale++;
        return;
    }
    d->newest = s;
    d->got = 1;
    d->silent = 0;
    if (!obey_stop(d, flags, u_v)) {
        if (d->status & FB_LATCHED) return;
        d->u = u_v;
        d->status |= FB_ST_ENABLED;
    }
}

/* DeviceSession._heartbeat */
static void heartbeat(fb_device *d, uint32_t seq, const unsigned char *p) {
    uint32_t flags = fb_u32(p), job = fb_u32(p + 4);
    int64_t seen = fb_u32(p + 8), now = (int64_t)(uint32_t)d->tk;
    int running;
#ifdef FB_BREAK_HEARTBEAT /* deliberately broken (the conformance suite's tests): replays held */
    d->newest = -1;
#endif
    if ((int64_t)seq <= d->newest) {
        d->counters.stale++;
        return;
    }
    running = (flags & FB_FL_RUN) && (flags & FB_FL_ENABLE) && !(flags & FB_FL_ESTOP);
#ifdef FB_BREAK_HEARTBEAT
    seen = now;
#endif
    if (running && !(now - d->heartbeat_periods <= seen && seen <= now)) {
        d->counters.stale++;
        return;
    }
    d->newest = seq;
    d->got = 1;
    d->silent = 0;
    if (obey_stop(d, running ? FB_FL_ENABLE : flags, 0.0)) return;
    if (running && !(d->status & FB_LATCHED)) job_start(d, job);
}

/* DeviceSession._stale_at_sight: would change nothing, from its header alone */
static int stale_at_sight(const fb_device *d, const unsigned char *b, size_t n) {
    fb_header h;
    if (n < FB_HEADER_SIZE + 8 || !fb_read_header(b, n, &h)) return 0;
    if (h.magic != FB_MAGIC || h.version != FB_VERSION || h.session != d->session) return 0;
    if (h.kind == FB_COMMAND && d->mode == FB_MODE_HOST) return (int64_t)h.seq < d->newest;
#ifndef FB_BREAK_HEARTBEAT
    if (h.kind == FB_HEARTBEAT && d->mode == FB_MODE_DEVICE) return (int64_t)h.seq <= d->newest;
#endif
    if (h.kind == FB_JOB_DATA) return job_has(d, h.seq, fb_u32(b + 12), fb_u32(b + 16));
    return 0;
}

static size_t in_session(fb_device *d, const fb_header *h, const unsigned char *b, uint64_t k,
                         unsigned char *out) {
    const unsigned char *p = b + FB_HEADER_SIZE;
    int executes = d->mode == FB_MODE_DEVICE;
    if (h->kind == FB_BYE) {
        close_session(d);
    } else if (h->kind == FB_COMMAND && !executes) {
        command(d, h->seq, fb_u32(p), fb_f64(p + 4), k);
    } else if (executes && h->kind == FB_HEARTBEAT) {
        heartbeat(d, h->seq, p);
    } else if (executes && h->kind == FB_JOB_DATA) {
        if (job_data(d, h->seq, p))
            d->silent = 0;
        else
            d->counters.stale++;
    } else if (executes && h->kind == FB_JOB_COMMIT) {
        uint32_t state, detail;
        if (!job_commit(d, h->seq, p, &state, &detail)) {
            d->counters.stale++;
            return 0;
        }
        fb_write_header(out, FB_JOB_READY, d->session, h->seq);
        fb_put_u32(out + 12, state);
        fb_put_u32(out + 16, detail);
        return fb_seal(&d->skey, out, FB_SIZE_JOB_READY);
    } else if (executes && h->kind == FB_RESEND && d->resends < FB_RESENDS_PER_PERIOD) {
        d->resends++;
        return telemetry_frame(d, h->seq, out);
    } else {
        d->counters.foreign++;
    }
    return 0;
}

/* ---- the handshake ------------------------------------------------------------------------ */
static uint64_t cookie_for(const fb_device *d, const fb_addr *a, uint64_t nonce, int64_t epoch) {
    unsigned char data[16 + sizeof a->bytes], mac[32];
    fb_put_u64(data, nonce);
    fb_put_u64(data + 8, (uint64_t)epoch);
    memcpy(data + 16, a->bytes, a->len);
    fb_hmac(d->secret, sizeof d->secret, data, 16 + a->len, mac);
    return fb_u64(mac);
}

static int same_addr(const fb_addr *a, const fb_addr *b) {
    return a->len == b->len && memcmp(a->bytes, b->bytes, a->len) == 0;
}

static int cookie_used(const fb_device *d, uint64_t cookie) {
    int i;
    for (i = 0; i < d->n_used; i++)
        if (d->used_cookie[i] == cookie) return 1;
    return 0;
}

/* forget the cookies of epochs before the last; remember this one (0: no room) */
static int use_cookie(fb_device *d, uint64_t cookie, int64_t epoch) {
    int i, n = 0;
    for (i = 0; i < d->n_used; i++) {
        if (d->used_epoch[i] >= epoch - 1) {
            d->used_cookie[n] = d->used_cookie[i];
            d->used_epoch[n] = d->used_epoch[i];
            n++;
        }
    }
    d->n_used = n;
    if (n == FB_USED_COOKIES) return 0;
    d->used_cookie[n] = cookie;
    d->used_epoch[n] = epoch;
    d->n_used = n + 1;
    return 1;
}

static uint32_t new_session_id(void) {
    unsigned char b[4];
    uint32_t id = 0;
    while (id == 0) {
        if (RAND_bytes(b, sizeof b) != 1) continue;
        id = fb_u32(b);
    }
    return id;
}

static size_t hello(fb_device *d, const unsigned char *b, const fb_addr *addr, uint64_t k,
                    unsigned char *out) {
    const unsigned char *p = b + FB_HEADER_SIZE;
    uint32_t mode = fb_u32(p + 4);
    uint64_t nonce = fb_u64(p + 12), cookie = fb_u64(p + 20);
    int64_t epoch = (int64_t)(k / FB_COOKIE_PERIODS);
    int busy = fb_device_open(d) && !same_addr(addr, &d->peer), fresh;
    if (fb_device_open(d) && !busy && nonce == d->nonce && cookie == d->cookie) {
        memcpy(out, d->welcome, d->welcome_len); /* the host did not get the WELCOME */
        return d->welcome_len;
    }
    if (busy) d->counters.refused_hellos++;
    fresh = cookie != 0 && !cookie_used(d, cookie) &&
            (cookie == cookie_for(d, addr, nonce, epoch) ||
             cookie == cookie_for(d, addr, nonce, epoch - 1));
#ifdef FB_BREAK_COOKIE /* deliberately broken (the conformance suite's tests): any cookie */
    fresh = cookie != 0;
#endif
    if (busy || !fresh || !use_cookie(d, cookie, epoch)) {
        fb_write_header(out, FB_CHALLENGE, 0, 0);
        fb_put_u32(out + 12, busy ? FB_CH_BUSY : 0);
        fb_put_u32(out + 16, d->period_us);
        fb_put_u32(out + 20, 0);
        fb_put_u64(out + 24, nonce);
        fb_put_u64(out + 32, busy ? 0 : cookie_for(d, addr, nonce, epoch));
        return fb_seal(&d->shared, out, FB_SIZE_CHALLENGE);
    }
    /* a new session (or its host started again from the same address): safe state first */
    d->session = new_session_id();
    d->peer = *addr;
    d->nonce = nonce;
    d->cookie = cookie;
    if (d->shared.len)
        fb_session_key(&d->shared, nonce, cookie, d->session, &d->skey);
    else
        d->skey.len = 0;
    d->quiet = d->silent = 0;
    d->newest = -1;
    fb_device_safe_state(d, 0);
    d->mode = d->can_execute && mode == FB_MODE_DEVICE ? FB_MODE_DEVICE : FB_MODE_HOST;
    drop_assembly(d);
    free_job(&d->pending);
    free_job(&d->job);
    d->has_pending = d->has_job = d->has_state = 0;
    d->job_id = 0;
    d->tk = 0;
    fb_write_header(d->welcome, FB_WELCOME, d->session, 0);
    fb_put_u32(d->welcome + 12, d->period_us);
    fb_put_u32(d->welcome + 16, d->can_execute ? FB_CAP_EXECUTE : 0);
    fb_put_u32(d->welcome + 20, 0);
    fb_put_u64(d->welcome + 24, nonce);
    fb_put_u64(d->welcome + 32, cookie);
    d->welcome_len = fb_seal(&d->shared, d->welcome, FB_SIZE_WELCOME);
    memcpy(out, d->welcome, d->welcome_len);
    return d->welcome_len;
}

size_t fb_device_receive(fb_device *d, const unsigned char *data, size_t n, const fb_addr *addr,
                         uint64_t k, unsigned char *out) {
    fb_header h;
    int from_host = fb_device_open(d) && same_addr(addr, &d->peer);
#ifdef FB_BREAK_ADDRESS /* deliberately broken (the conformance suite's tests): any address */
    from_host = fb_device_open(d);
#endif
    if (from_host && stale_at_sight(d, data, n)) {
        d->counters.stale++; /* dropped before its MAC is even checked */
        return 0;
    }
    if (from_host && fb_check(&d->skey, data, n, &h) && h.session == d->session &&
        h.kind != FB_HELLO)
        return in_session(d, &h, data, k, out);
    if (!fb_check(&d->shared, data, n, &h)) {
        d->counters.foreign++;
        return 0;
    }
    if (h.kind == FB_HELLO) return hello(d, data, addr, k, out);
    d->counters.foreign++;
    return 0;
}

void fb_device_end_period(fb_device *d) {
    int limit;
    d->resends = 0;
    if (!fb_device_open(d)) return;
    if (d->got) {
        d->quiet = 0;
    } else {
        d->quiet++;
        if (d->mode == FB_MODE_HOST) d->late++;
    }
    d->got = 0;
    limit = d->mode == FB_MODE_DEVICE ? d->heartbeat_periods : d->watchdog_periods;
#ifdef FB_BREAK_WATCHDOG /* deliberately broken (the conformance suite's tests): none */
    if (d->mode == FB_MODE_HOST) limit = 1 << 30;
#endif
    if (d->quiet >= limit) fb_device_safe_state(d, FB_ST_WATCHDOG);
    d->silent++;
    if (d->silent >= d->session_timeout) close_session(d);
}
