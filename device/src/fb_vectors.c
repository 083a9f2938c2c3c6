/* fb_vectors.c: check this build's controller step against the Python one, on the
 * vectors `python -m fatigue_bench.device.vectors OUT.bin` writes: every command and every
 * state word must be the same to the last bit. Build it with the device's flags, for the
 * target it will run on (docs/porting.md).
 *
 *   fb_vectors VECTORS.bin     exit 0: all equal; 1: a difference (the first is printed) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fb_step.h"
#include "fb_wire.h"

#define ROW (S_SIZE + M_SIZE + R_SIZE + 1 + S_SIZE)

static int read_words(FILE *f, double *w, size_t n) {
    unsigned char b[8];
    size_t i;
    for (i = 0; i < n; i++) {
        if (fread(b, 1, 8, f) != 8) return -1;
        w[i] = fb_f64(b);
    }
    return 0;
}

static int same(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

int main(int argc, char **argv) {
    unsigned char head[16];
    double c[C_SIZE], p[P_SIZE], row[ROW], st[S_SIZE];
    uint32_t blocks, n, b, i;
    unsigned long total = 0;
    int j;
    FILE *f;
    if (argc != 2) {
        fprintf(stderr, "usage: fb_vectors VECTORS.bin\n");
        return 2;
    }
    f = fopen(argv[1], "rb");
    if (f == NULL || fread(head, 1, 16, f) != 16 || memcmp(head, "FBVEC1\0\0", 8) != 0) {
        fprintf(stderr, "fb_vectors: %s is not a vectors file\n", argv[1]);
        return 2;
    }
    if (fb_u32(head + 8) != FB_LAYOUT_ID) {
        fprintf(stderr, "fb_vectors: the vectors are of layout %u, this step is of %u\n",
                (unsigned)fb_u32(head + 8), (unsigned)FB_LAYOUT_ID);
        return 1;
    }
    blocks = fb_u32(head + 12);
    for (b = 0; b < blocks; b++) {
        if (fread(head, 1, 8, f) != 8 || read_words(f, c, C_SIZE) || read_words(f, p, P_SIZE)) {
            fprintf(stderr, "fb_vectors: %s is cut short\n", argv[1]);
            return 2;
        }
        n = fb_u32(head);
        for (i = 0; i < n; i++) {
            const double *meas = row + S_SIZE, *ref = meas + M_SIZE, *u = ref + R_SIZE;
            const double *after = u + 1;
            double got;
            if (read_words(f, row, ROW)) {
                fprintf(stderr, "fb_vectors: %s is cut short\n", argv[1]);
                return 2;
            }
            memcpy(st, row, sizeof st);
            got = fb_controller_step(st, meas, ref, c, p);
            if (!same(got, *u)) {
                printf("block %u sample %u: command %.17g, the Python step's %.17g\n",
                       (unsigned)b, (unsigned)i, got, *u);
                return 1;
            }
            for (j = 0; j < S_SIZE; j++) {
                if (!same(st[j], after[j])) {
                    printf("block %u sample %u: state word %d %.17g, the Python step's %.17g\n",
                           (unsigned)b, (unsigned)i, j, st[j], after[j]);
                    return 1;
                }
            }
            total++;
        }
    }
    printf("%lu samples in %u blocks: every command and state word bit-identical\n", total,
           (unsigned)blocks);
    fclose(f);
    return 0;
}
