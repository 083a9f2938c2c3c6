/* fb_wire.c: see fb_wire.h. */
#include "fb_wire.h"

#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <string.h>

void fb_put_u16(unsigned char *b, uint16_t v) {
    b[0] = (unsigned char)(v & 0xFF);
    b[1] = (unsigned char)(v >> 8);
}

void fb_put_u32(unsigned char *b, uint32_t v) {
    int i;
    for (i = 0; i < 4; i++) b[i] = (unsigned char)((v >> (8 * i)) & 0xFF);
}

void fb_put_u64(unsigned char *b, uint64_t v) {
    int i;
    for (i = 0; i < 8; i++) b[i] = (unsigned char)((v >> (8 * i)) & 0xFF);
}

void fb_put_f64(unsigned char *b, double v) {
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    fb_put_u64(b, bits);
}

void fb_put_f32(unsigned char *b, float v) {
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    fb_put_u32(b, bits);
}

uint16_t fb_u16(const unsigned char *b) { return (uint16_t)(b[0] | (b[1] << 8)); }

uint32_t fb_u32(const unsigned char *b) {
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) |
           ((uint32_t)b[3] << 24);
}

uint64_t fb_u64(const unsigned char *b) {
    return (uint64_t)fb_u32(b) | ((uint64_t)fb_u32(b + 4) << 32);
}

double fb_f64(const unsigned char *b) {
    uint64_t bits = fb_u64(b);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

size_t fb_body_size(int kind) {
    switch (kind) {
    case FB_SENSOR: return FB_SIZE_SENSOR;
    case FB_COMMAND: return FB_SIZE_COMMAND;
    case FB_HELLO: return FB_SIZE_HELLO;
    case FB_WELCOME: return FB_SIZE_WELCOME;
    case FB_BYE: return FB_SIZE_BYE;
    case FB_JOB_DATA: return FB_SIZE_JOB_DATA;
    case FB_JOB_COMMIT: return FB_SIZE_JOB_COMMIT;
    case FB_JOB_READY: return FB_SIZE_JOB_READY;
    case FB_TELEMETRY: return FB_SIZE_TELEMETRY;
    case FB_RESEND: return FB_SIZE_RESEND;
    case FB_CHALLENGE: return FB_SIZE_CHALLENGE;
    case FB_HEARTBEAT: return FB_SIZE_HEARTBEAT;
    default: return 0;
    }
}

int fb_read_header(const unsigned char *b, size_t n, fb_header *h) {
    if (n < FB_HEADER_SIZE) return 0;
    h->magic = fb_u16(b);
    h->version = b[2];
    h->kind = b[3];
    h->session = fb_u32(b + 4);
    h->seq = fb_u32(b + 8);
    return 1;
}

size_t fb_write_header(unsigned char *b, int kind, uint32_t session, uint32_t seq) {
    fb_put_u16(b, FB_MAGIC);
    b[2] = FB_VERSION;
    b[3] = (unsigned char)kind;
    fb_put_u32(b + 4, session);
    fb_put_u32(b + 8, seq);
    return FB_HEADER_SIZE;
}

void fb_hmac(const unsigned char *key, size_t keylen, const unsigned char *data, size_t n,
             unsigned char out[32]) {
    unsigned int len = 32;
    HMAC(EVP_sha256(), key, (int)keylen, data, n, out, &len);
}

size_t fb_seal(const fb_key *key, unsigned char *b, size_t n) {
    unsigned char mac[32];
    if (key->len == 0) return n;
    fb_hmac(key->key, key->len, b, n, mac);
    memcpy(b + n, mac, FB_MAC_SIZE);
    return n + FB_MAC_SIZE;
}

int fb_check(const fb_key *key, const unsigned char *b, size_t n, fb_header *h) {
    size_t body;
    unsigned char mac[32];
    unsigned diff = 0;
    int i;
    if (!fb_read_header(b, n, h)) return 0;
    if (h->magic != FB_MAGIC || h->version != FB_VERSION) return 0;
    body = fb_body_size(h->kind);
    if (body == 0 || n != body + (key->len ? FB_MAC_SIZE : 0)) return 0;
    if (key->len == 0) return 1;
    fb_hmac(key->key, key->len, b, body, mac);
    for (i = 0; i < FB_MAC_SIZE; i++) diff |= (unsigned)(mac[i] ^ b[body + i]); /* constant time */
#ifdef FB_BREAK_MAC /* a deliberately broken device, for the conformance suite's own tests */
    diff = 0;
#endif
    return diff == 0;
}

void fb_session_key(const fb_key *shared, uint64_t nonce, uint64_t cookie, uint32_t session,
                    fb_key *out) {
    unsigned char data[sizeof FB_SESSION_LABEL - 1 + 20];
    size_t label = sizeof FB_SESSION_LABEL - 1;
    memcpy(data, FB_SESSION_LABEL, label);
    fb_put_u64(data + label, nonce);
    fb_put_u64(data + label + 8, cookie);
    fb_put_u32(data + label + 16, session);
    fb_hmac(shared->key, shared->len, data, sizeof data, out->key);
    out->len = 32;
}

static uint32_t crc_table[256];
static int crc_ready;

static void crc_init(void) {
    uint32_t n, c;
    int k;
    for (n = 0; n < 256; n++) {
        c = n;
        for (k = 0; k < 8; k++) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        crc_table[n] = c;
    }
    crc_ready = 1;
}

uint32_t fb_crc32_words(const double *w, size_t n) {
    uint32_t c = 0xFFFFFFFFu;
    unsigned char b[8];
    size_t i;
    int j;
    if (!crc_ready) crc_init();
    for (i = 0; i < n; i++) {
        fb_put_f64(b, w[i]);
        for (j = 0; j < 8; j++) c = crc_table[(c ^ b[j]) & 0xFF] ^ (c >> 8);
    }
    return c ^ 0xFFFFFFFFu;
}
