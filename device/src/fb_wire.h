/* fb_wire.h: the link's frames on the wire (little-endian, header | payload | mac), the
 * MAC (HMAC-SHA256, OpenSSL's libcrypto) and the CRC-32 of a job's words. */
#ifndef FB_WIRE_H
#define FB_WIRE_H

#include <stddef.h>
#include <stdint.h>

#include "fb_layout.h"

#define FB_KEY_MAX 256 /* the longest shared key read (bytes) */

typedef struct {
    unsigned char key[FB_KEY_MAX];
    size_t len; /* 0: an unkeyed link */
} fb_key;

typedef struct {
    uint16_t magic;
    uint8_t version, kind;
    uint32_t session, seq;
} fb_header;

void fb_put_u16(unsigned char *b, uint16_t v);
void fb_put_u32(unsigned char *b, uint32_t v);
void fb_put_u64(unsigned char *b, uint64_t v);
void fb_put_f64(unsigned char *b, double v);
void fb_put_f32(unsigned char *b, float v);
uint16_t fb_u16(const unsigned char *b);
uint32_t fb_u32(const unsigned char *b);
uint64_t fb_u64(const unsigned char *b);
double fb_f64(const unsigned char *b);

/* The unkeyed size of a frame of kind (0 for a kind this link does not have). */
size_t fb_body_size(int kind);
/* The header at the start of b (n bytes); 0 when shorter than a header. */
int fb_read_header(const unsigned char *b, size_t n, fb_header *h);
/* Write a header; returns FB_HEADER_SIZE. */
size_t fb_write_header(unsigned char *b, int kind, uint32_t session, uint32_t seq);
/* Append the MAC after b[0:n] on a keyed link; the frame's size. */
size_t fb_seal(const fb_key *key, unsigned char *b, size_t n);
/* Whether b[0:n] is a whole frame of this protocol (magic, version, a known kind and
 * that kind's size) whose MAC holds under key; its header in h. */
int fb_check(const fb_key *key, const unsigned char *b, size_t n, fb_header *h);
/* HMAC-SHA256 of data with key, 32 bytes into out. */
void fb_hmac(const unsigned char *key, size_t keylen, const unsigned char *data, size_t n,
             unsigned char out[32]);
/* The session key: HMAC(shared key, label | nonce | cookie | session). */
void fb_session_key(const fb_key *shared, uint64_t nonce, uint64_t cookie, uint32_t session,
                    fb_key *out);
/* zlib's CRC-32 of the little-endian float64 words w[0:n]. */
uint32_t fb_crc32_words(const double *w, size_t n);

#endif
