/* The set-up of the C reference loops (`rtdc_loop.c`, `rtdc_lanes.c`): the constants and the
 * [g, d] table that `cargo run -p tautline-control --release --example rtdc_reference -- FILE`
 * writes as f64 bit patterns, read back exactly. */
#ifndef TAUTLINE_RTDC_SETUP_H
#define TAUTLINE_RTDC_SETUP_H
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double bits(uint64_t b) {
    double x;
    memcpy(&x, &b, sizeof x);
    return x;
}

typedef struct {
    double h, neg_c, lo, hi, sp, x0, v0, k_e, j_max, k_error, e_bound, bound;
    double mw[4];
    double alpha, beta, gamma, k, k_over_a, rate, wt, one_minus_wt;
    double e, e2, q, f1, f2x2, f3, q0, f1_0, f2x2_0, f3_0;
    double fitness;
    long n_steps, tau_steps, tau_max_steps, capacity, table_len;
    double *gd; /* 2 per stage-grid point */
} Setup;

static int read_setup(const char *path, Setup *s) {
    FILE *f = fopen(path, "r");
    if (!f) {
        perror(path);
        return 0;
    }
    char name[64];
    while (fscanf(f, "%63s", name) == 1) {
        struct { const char *n; double *p; } fl[] = {
            {"h", &s->h}, {"neg_c", &s->neg_c}, {"lo", &s->lo}, {"hi", &s->hi},
            {"setpoint", &s->sp}, {"x0", &s->x0}, {"v0", &s->v0}, {"k_e", &s->k_e},
            {"j_max", &s->j_max}, {"k_error", &s->k_error}, {"e_bound", &s->e_bound},
            {"bound", &s->bound}, {"mw0", &s->mw[0]}, {"mw1", &s->mw[1]}, {"mw2", &s->mw[2]},
            {"mw3", &s->mw[3]}, {"alpha", &s->alpha}, {"beta", &s->beta}, {"gamma", &s->gamma},
            {"k", &s->k}, {"k_over_a", &s->k_over_a}, {"rate", &s->rate}, {"wt", &s->wt},
            {"one_minus_wt", &s->one_minus_wt}, {"e", &s->e}, {"e2", &s->e2}, {"q", &s->q},
            {"f1", &s->f1}, {"f2x2", &s->f2x2}, {"f3", &s->f3}, {"q0", &s->q0},
            {"f1_0", &s->f1_0}, {"f2x2_0", &s->f2x2_0}, {"f3_0", &s->f3_0},
            {"fitness", &s->fitness},
        };
        int done = 0;
        for (size_t i = 0; i < sizeof fl / sizeof fl[0]; i++) {
            if (strcmp(name, fl[i].n) == 0) {
                uint64_t b;
                if (fscanf(f, "%" SCNx64, &b) != 1) return 0;
                *fl[i].p = bits(b);
                done = 1;
                break;
            }
        }
        if (done) continue;
        long *ip = strcmp(name, "n_steps") == 0         ? &s->n_steps
                   : strcmp(name, "tau_steps") == 0     ? &s->tau_steps
                   : strcmp(name, "tau_max_steps") == 0 ? &s->tau_max_steps
                   : strcmp(name, "capacity") == 0      ? &s->capacity
                   : strcmp(name, "table") == 0         ? &s->table_len
                                                        : NULL;
        if (!ip || fscanf(f, "%ld", ip) != 1) {
            fprintf(stderr, "bad entry %s\n", name);
            return 0;
        }
        if (ip == &s->table_len) {
            s->gd = malloc(sizeof(double) * 2 * s->table_len);
            for (long r = 0; r < 2 * s->table_len; r++) {
                uint64_t b;
                if (fscanf(f, "%" SCNx64, &b) != 1) return 0;
                s->gd[r] = bits(b);
            }
        }
    }
    fclose(f);
    return s->gd != NULL;
}

#endif
