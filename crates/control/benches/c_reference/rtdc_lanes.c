/* The paper's RTDC loop on `table2` as hand-vectorised C: `rtdc_loop.c`'s loop (the same
 * operations in the same order: plant (4) with the signed drag and the delayed input, RTDC (8)/(12)
 * by ETDRK4 and RK4 weights, the window state, the cable clamp and the anti-windup freeze, the
 * Hermite data with the stiff-filter rate blend, the divergence test, the fitness and its early
 * stop) written once over a vector of W candidates with GCC's vector extensions, every candidate in
 * its own lane with its own constants (loaded from memory as vectors, as the lane kernel keeps
 * them). Simpler than the lane kernel where a C programmer would simplify: the W candidates run in
 * lockstep from t = 0 (one [g, d] read per stage for all lanes, no refill of a finished lane, the
 * loop ends when every lane has stopped or at the horizon), and the delay line is one ring of
 * vectors. It is the anchor the lane kernel is measured against (docs/performance.md s.3, "A
 * hand-vectorised C anchor").
 *
 *   cargo run -p tautline-control --release --example rtdc_reference -- /tmp/rtdc_setup.txt
 *   gcc -O2 -mavx2 -DW=4 -o /tmp/rtdc_v4 crates/control/benches/c_reference/rtdc_lanes.c -lm
 *   gcc -O2 -mavx2 -DW=8 -o /tmp/rtdc_v8 crates/control/benches/c_reference/rtdc_lanes.c -lm
 *   gcc -O2 -mavx512f -mavx512dq -mprefer-vector-width=512 -DW=8 -o /tmp/rtdc_v8z \
 *       crates/control/benches/c_reference/rtdc_lanes.c -lm
 *   taskset -c 0 /tmp/rtdc_v4 /tmp/rtdc_setup.txt 400
 *
 * With -mavx2, W = 8 is two 4-lane vectors side by side (GCC splits the 64-byte type), the lane
 * kernel's AVX2 grouping; with AVX-512, one 8-lane vector. No -ffp-contract: every multiply and add
 * is rounded as in the Rust paths, so each lane's fitness is checked equal, bit for bit, to
 * `Evaluator::fitness_of` before the program times itself.
 */
#ifndef W
#define W 4
#endif
#ifndef G
#define G 1
#endif
#if G != 1 && G != 2
#error "G (vectors side by side) is 1 or 2"
#endif
#include "rtdc_setup.h"


typedef double vd __attribute__((vector_size(8 * W)));
typedef long vl __attribute__((vector_size(8 * W)));

static inline __attribute__((always_inline)) vd vsplat(double x) { return x - (vd){0}; }
static inline vl lsplat(long x) { return x - (vl){0}; }
/* m ? a : b, m a lane mask (all ones or zero) */
static inline vd vsel(vl m, vd a, vd b) { return (vd)(((vl)a & m) | ((vl)b & ~m)); }
static inline vd vabs(vd x) { return (vd)((vl)x & lsplat(0x7fffffffffffffffL)); }
/* InputLimit::clamp: u < lo ? lo : (u > hi ? hi : u) */
static inline vd vclamp(vd u, vd lo, vd hi) { return vsel(u < lo, lo, vsel(u > hi, hi, u)); }
/* InputLimit::freeze */
static inline vd vfreeze(vd u, vd du, vd lo, vd hi) {
    vl stop = ((u >= hi) & (du > 0.0)) | ((u <= lo) & (du < 0.0));
    return vsel(stop, vsplat(0.0), du);
}
/* Eq. (4): ((-c v) |v| + g u(t - tau)) + d */
static inline vd vaccel(vd neg_c, vd v, vd g, vd ud, vd d) { return ((neg_c * v) * vabs(v) + g * ud) + d; }

/* One candidate's constants in every lane (lane j: candidate j's own copy). */
typedef struct {
    vd neg_c, lo, hi, sp, x0, v0, k_e, j_max, k_error, e_bound, bound, mw0, mw1, mw2, mw3;
    vd al, be, ga, mga, kk, k_over_a, rate, wt, one_minus_wt, e, e2, q, f1, f2x2, f3, q0, f1_0,
        f2x2_0, f3_0;
} Lanes;

static void lanes_of(const Setup *s, Lanes *L) {
#define SET(F, X) L->F = vsplat(X)
    SET(neg_c, s->neg_c); SET(lo, s->lo); SET(hi, s->hi); SET(sp, s->sp); SET(x0, s->x0);
    SET(v0, s->v0); SET(k_e, s->k_e); SET(j_max, s->j_max); SET(k_error, s->k_error);
    SET(e_bound, s->e_bound); SET(bound, s->bound); SET(mw0, s->mw[0]); SET(mw1, s->mw[1]);
    SET(mw2, s->mw[2]); SET(mw3, s->mw[3]); SET(al, s->alpha); SET(be, s->beta); SET(ga, s->gamma);
    SET(mga, -s->gamma); SET(kk, s->k); SET(k_over_a, s->k_over_a); SET(rate, s->rate);
    SET(wt, s->wt); SET(one_minus_wt, s->one_minus_wt); SET(e, s->e); SET(e2, s->e2); SET(q, s->q);
    SET(f1, s->f1); SET(f2x2, s->f2x2); SET(f3, s->f3); SET(q0, s->q0); SET(f1_0, s->f1_0);
    SET(f2x2_0, s->f2x2_0); SET(f3_0, s->f3_0);
#undef SET
}

/* One vector's runs: the state of W candidates and their delay line. */
typedef struct {
    vd x, v, i, u, w, ud0, um0, sum, fit;
    vl live;
    vd *ub, *dub;
} Group;

static void start(const Setup *s, const Lanes *L, Group *q) {
    q->x = L->x0, q->v = L->v0, q->i = q->u = q->w = vsplat(0.0);
    q->ud0 = q->um0 = q->sum = q->fit = vsplat(0.0);
    q->live = lsplat(-1);
    q->ub[0] = vclamp(vsplat(0.0), L->lo, L->hi);
    q->dub[0] = vsplat(0.0);
    (void)s;
}

/* Step n of one group from g0, d0 (the step's start) to g1, d1 (its end), gm, dm the middle. */
static inline __attribute__((always_inline)) void step(const Setup *s, const Lanes *L, Group *q,
                                                       long n, vd g0, vd d0, vd gm, vd dm, vd g1,
                                                       vd d1) {
    const long mask = s->capacity - 1, rt = s->tau_steps, rm = s->tau_max_steps;
    const double h = s->h, hh = 0.5 * h, s6 = h / 6.0;
    vd x = q->x, v = q->v, i = q->i, u = q->u, w = q->w, *ub = q->ub, *dub = q->dub;
#define RHS(X, V, I, U, WW, E, DU)                                                  \
    do {                                                                            \
        E = L->sp - (X);                                                            \
        vd drive_ = ((L->al * E - (V)) + L->be * (I)) - L->ga * (WW);               \
        DU = vfreeze((U), L->mga * (U) + L->kk * (drive_ - (U)), L->lo, L->hi);     \
    } while (0)
#define HERMITE(J)                                                                  \
    ((L->mw0 * ub[(J) & mask] + L->mw1 * ub[((J) + 1) & mask]) +                    \
     (L->mw2 * dub[(J) & mask] + L->mw3 * dub[((J) + 1) & mask]))
    vd dv1 = vaccel(L->neg_c, v, g0, q->ud0, d0), e1, du1;
    RHS(x, v, i, u, w, e1, du1);
    vd n1 = du1 + L->rate * u;
    vd dw1 = u - q->um0;
    if (s->wt == 1.0) {
        dub[n & mask] = du1;
    } else {
        vd ee = L->sp - x;
        vd slow = L->k_over_a * ((L->be * ee - (dv1 + L->al * v)) - L->ga * dw1);
        dub[n & mask] = vfreeze(u, L->wt * du1 + L->one_minus_wt * slow, L->lo, L->hi);
    }
    vd udm = n < rt ? vsplat(0.0) : HERMITE(n - rt);
    vd umm = n < rm ? vsplat(0.0) : HERMITE(n - rm);
    vd node_t = ub[(n + 1 - rt) & mask], node_m = ub[(n + 1 - rm) & mask];
    vd ude = n < rt ? vsplat(0.0) : node_t, ume = n < rm ? vsplat(0.0) : node_m;
    vd xa = x + hh * v, va = v + hh * dv1, ia = i + L->q0 * e1, ua = L->e2 * u + L->q * n1;
    vd wa = w + hh * dw1;
    vd dv2 = vaccel(L->neg_c, va, gm, udm, dm), e2, du2;
    RHS(xa, va, ia, ua, wa, e2, du2);
    vd n2 = du2 + L->rate * ua, dw2 = vclamp(ua, L->lo, L->hi) - umm;
    vd xb = x + hh * va, vb = v + hh * dv2, ib = i + L->q0 * e2, ubs = L->e2 * u + L->q * n2;
    vd wb = w + hh * dw2;
    vd dv3 = vaccel(L->neg_c, vb, gm, udm, dm), e3, du3;
    RHS(xb, vb, ib, ubs, wb, e3, du3);
    vd n3 = du3 + L->rate * ubs, dw3 = vclamp(ubs, L->lo, L->hi) - umm;
    vd xc = x + h * vb, vc = v + h * dv3, ic = ia + L->q0 * (2.0 * e3 - e1);
    vd uc = L->e2 * ua + L->q * (2.0 * n3 - n1), wc = w + h * dw3;
    vd dv4 = vaccel(L->neg_c, vc, g1, ude, d1), e4, du4;
    RHS(xc, vc, ic, uc, wc, e4, du4);
    vd n4 = du4 + L->rate * uc, dw4 = vclamp(uc, L->lo, L->hi) - ume;
    x = x + s6 * ((v + 2.0 * (va + vb)) + vc);
    v = v + s6 * ((dv1 + 2.0 * (dv2 + dv3)) + dv4);
    w = w + s6 * ((dw1 + 2.0 * (dw2 + dw3)) + dw4);
    i = ((i + L->f1_0 * e1) + L->f2x2_0 * (e2 + e3)) + L->f3_0 * e4;
    vd un = ((L->e * u + L->f1 * n1) + L->f2x2 * (n2 + n3)) + L->f3 * n4;
    u = vclamp(un, L->lo, L->hi);
    /* divergence (each value, as the driver's exact test) and the error bound: a lane that
     * fails scores j_max - k_error t and stops counting */
    double t1 = (double)(n + 1) * h;
    vl ok = (vabs(x) <= L->bound) & (vabs(v) <= L->bound) & (vabs(i) <= L->bound) &
            (vabs(u) <= L->bound) & (vabs(w) <= L->bound) & (un == un);
    vd e = L->sp - x;
    ok &= vabs(e) <= L->e_bound;
    vl failed = q->live & ~ok;
    q->fit = vsel(failed, L->j_max - L->k_error * t1, q->fit);
    q->live &= ok;
    q->sum = vsel(q->live, q->sum + ((L->k_e * t1) * e) * e, q->sum);
    ub[(n + 1) & mask] = u;
    dub[(n + 1) & mask] = vsplat(0.0);
    q->ud0 = n + 1 < rt ? vsplat(0.0) : node_t;
    q->um0 = n + 1 < rm ? vsplat(0.0) : node_m;
    q->x = x, q->v = v, q->i = i, q->u = u, q->w = w;
#undef RHS
#undef HERMITE
}

static int any_live(const Group *q) {
    long any = 0;
    for (int j = 0; j < W; j++) any |= q->live[j];
    return any != 0;
}

/* The fitness of G x W runs, one per lane, into out[0..G W]: G groups side by side, each step of
 * every group in one loop iteration (the lane kernel's "vectors side by side"). */
static void run(const Setup *s, const Lanes *L, Group *q, double *out) {
    for (int k = 0; k < G; k++) start(s, L, &q[k]);
    vd g0 = vsplat(s->gd[0]), d0 = vsplat(s->gd[1]);
    for (long n = 0; n < s->n_steps; n++) {
        const double *row = &s->gd[2 * (2 * n + 1)];
        const vd gm = vsplat(row[0]), dm = vsplat(row[1]), g1 = vsplat(row[2]), d1 = vsplat(row[3]);
        step(s, L, &q[0], n, g0, d0, gm, dm, g1, d1);
#if G > 1
        step(s, L, &q[1], n, g0, d0, gm, dm, g1, d1);
#endif
        g0 = g1;
        d0 = d1;
        /* the early stop: every lane done */
        int any = 0;
        for (int k = 0; k < G; k++) any |= any_live(&q[k]);
        if (!any) break;
    }
    for (int k = 0; k < G; k++)
        for (int j = 0; j < W; j++) out[k * W + j] = q[k].live[j] ? q[k].sum[j] : q[k].fit[j];
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    Setup s = {0};
    if (argc < 2 || !read_setup(argv[1], &s)) {
        fprintf(stderr, "usage: rtdc_lanes SETUP_FILE [RUNS]\n");
        return 2;
    }
    int runs = argc > 2 ? atoi(argv[2]) : 400;
    Lanes L;
    lanes_of(&s, &L);
    Group q[G];
    for (int k = 0; k < G; k++) {
        q[k].ub = aligned_alloc(64, s.capacity * sizeof(vd));
        q[k].dub = aligned_alloc(64, s.capacity * sizeof(vd));
        memset(q[k].ub, 0, s.capacity * sizeof(vd));
        memset(q[k].dub, 0, s.capacity * sizeof(vd));
    }
    double f[G * W];
    run(&s, &L, q, f);
    int same = 1;
    for (int j = 0; j < G * W; j++) {
        uint64_t fb, wb;
        memcpy(&fb, &f[j], 8);
        memcpy(&wb, &s.fitness, 8);
        same &= fb == wb;
    }
    printf("G = %d x W = %d lanes: fitness %.17e, Rust fitness_of %.17e: %s\n", G, W, f[0], s.fitness,
           same ? "every lane equal bit for bit" : "DIFFERENT");
    double *t = malloc(sizeof(double) * runs);
    volatile double sink = 0.0;
    for (int r = 0; r < runs; r++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        run(&s, &L, q, f);
        clock_gettime(CLOCK_MONOTONIC, &b);
        sink += f[0];
        t[r] = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
    }
    qsort(t, runs, sizeof(double), cmp);
    double per = 1e9 / ((double)s.n_steps * G * W);
    printf("best %.2f ns per candidate-step, median %.2f (%d runs of %ld steps x %d lanes)\n",
           t[0] * per, t[runs / 2] * per, runs, s.n_steps, G * W);
    return same ? 0 : 1;
}
