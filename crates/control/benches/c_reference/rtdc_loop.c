/* The paper's RTDC loop on `table2` as plain C: the computation of `Evaluator::fitness_of` for one
 * candidate, written the way a C programmer would, to measure what a plain C loop of this shape
 * costs on the machine it runs on (the single-simulation speed target, docs/performance.md, section 2).
 *
 * Same arithmetic in the same order as the Rust paths (crates/control/src/lanes.rs mirrors the
 * scalar driver operation for operation; this is its one-lane transcription): plant (4) with the
 * signed drag and the delayed input, RTDC (8)/(12) with the filter state stepped by ETDRK4 and
 * `I` by classic RK4 weights, the window W' = u - u(t - tau_max), the cable clamp and the
 * anti-windup freeze, the Hermite data with the stiff-filter rate blend, the divergence test, the
 * fitness sum and its early stop. The constants and the [g, d] table come from
 * `cargo run -p tautline-control --release --example rtdc_reference -- FILE` as f64 bit patterns;
 * the program checks that its fitness equals the Rust one bit for bit, then times itself.
 *
 *   gcc -O2 -o /tmp/rtdc_loop crates/control/benches/c_reference/rtdc_loop.c -lm
 *   /tmp/rtdc_loop /tmp/rtdc_setup.txt 2000
 *
 * Experiments that change the arithmetic (and so the last bits): add -DPLANT_REASSOCIATED (see
 * accel), -DU_REASSOC (the filter rate as K drive - (K + gamma) u, one multiply off u's chain), or
 * -march=native -ffp-contract=fast (gcc fuses multiply-adds).
 *
 * Timing experiments that compute a different loop (the check reports DIFFERENT): -DBREAK_V (every
 * stage's drag uses the step's start velocity) and -DBREAK_U (every stage's filter rate uses the
 * step's start u) cut the two recurrences through the stages; with both, what is left is close to
 * the loop's instruction throughput (docs/performance.md, section 2, "What limits it").
 */
#include "rtdc_setup.h"

static inline double clampd(double u, double lo, double hi) { return u < lo ? lo : (u > hi ? hi : u); }

/* InputLimit::freeze */
static inline double freeze(double u, double du, double lo, double hi) {
    return ((u >= hi && du > 0.0) || (u <= lo && du < 0.0)) ? 0.0 : du;
}

/* Eq. (4): ((-c v) |v| + g u(t - tau)) + d. With -DPLANT_REASSOCIATED, (-c v) |v| + (g u + d),
 * which takes one add off each stage's chain (an experiment: the results change in the last bits,
 * so the bit-for-bit check reports DIFFERENT). */
static inline double accel(double neg_c, double v, double g, double ud, double d) {
#ifdef PLANT_REASSOCIATED
    return (neg_c * v) * fabs(v) + (g * ud + d);
#else
    return ((neg_c * v) * fabs(v) + g * ud) + d;
#endif
}

/* Stage velocity in the drag term: the stage's own, or (-DBREAK_V) the step's start value. */
#ifdef BREAK_V
#define VSTAGE(VS) v
#else
#define VSTAGE(VS) (VS)
#endif

/* The filter rate before the freeze: u' = (-gamma) u + K (drive - u) as the Rust paths do it, or
 * reassociated (-DU_REASSOC), or with the step's start u (-DBREAK_U). */
#if defined(U_REASSOC)
#define DUEXPR(D, U) (kk * (D) - kg * (U))
#elif defined(BREAK_U)
#define DUEXPR(D, U) (mga * u + kk * ((D) - u))
#else
#define DUEXPR(D, U) (mga * (U) + kk * ((D) - (U)))
#endif

/* The fitness of one run. */
static double run(const Setup *s, double *ub, double *dub) {
    const long mask = s->capacity - 1, rt = s->tau_steps, rm = s->tau_max_steps;
    const double h = s->h, hh = 0.5 * h, s6 = h / 6.0, sp = s->sp, lo = s->lo, hi = s->hi;
    const double al = s->alpha, be = s->beta, ga = s->gamma, mga = -s->gamma, kk = s->k;
    const double a = s->rate, kg = kk - mga;
    (void)kg;
    double x = s->x0, v = s->v0, i = 0.0, u = 0.0, w = 0.0;
    double ud0 = 0.0, um0 = 0.0, sum = 0.0;
    double g0 = s->gd[0], d0 = s->gd[1];
    const double *mw = s->mw;
    ub[0] = clampd(0.0, lo, hi);
    dub[0] = 0.0;
    /* lambda = ((-v + alpha e) + beta I) - gamma W - u, u' = (-gamma) u + K lambda, frozen */
#define RHS(X, V, I, U, W, E, DU)                                                   \
    do {                                                                            \
        E = sp - (X);                                                               \
        double drive_ = ((al * E - (V)) + be * (I)) - ga * (W);                     \
        DU = freeze((U), DUEXPR(drive_, (U)), lo, hi);                              \
    } while (0)
#define HERMITE(J) \
    ((mw[0] * ub[(J) & mask] + mw[1] * ub[((J) + 1) & mask]) + (mw[2] * dub[(J) & mask] + mw[3] * dub[((J) + 1) & mask]))
    for (long n = 0; n < s->n_steps; n++) {
        const double *row = &s->gd[2 * (2 * n + 1)];
        const double gm = row[0], dm = row[1], g1 = row[2], d1 = row[3];
        /* stage 1 */
        double dv1 = accel(s->neg_c, v, g0, ud0, d0), e1, du1;
        RHS(x, v, i, u, w, e1, du1);
        double n1 = du1 + a * u;
        double dw1 = u - um0;
        if (s->wt == 1.0) {
            dub[n & mask] = du1;
        } else {
            double ee = sp - x;
            double slow = s->k_over_a * ((be * ee - (dv1 + al * v)) - ga * dw1);
            dub[n & mask] = freeze(u, s->wt * du1 + s->one_minus_wt * slow, lo, hi);
        }
        /* delayed reads: middle (Hermite) and end (node), zero before t = 0 */
        double udm = n < rt ? 0.0 : HERMITE(n - rt);
        double umm = n < rm ? 0.0 : HERMITE(n - rm);
        double node_t = ub[(n + 1 - rt) & mask], node_m = ub[(n + 1 - rm) & mask];
        double ude = n < rt ? 0.0 : node_t, ume = n < rm ? 0.0 : node_m;
        /* stages 2, 3 */
        double xa = x + hh * v, va = v + hh * dv1, ia = i + s->q0 * e1, ua = s->e2 * u + s->q * n1, wa = w + hh * dw1;
        double dv2 = accel(s->neg_c, VSTAGE(va), gm, udm, dm), e2, du2;
        RHS(xa, va, ia, ua, wa, e2, du2);
        double n2 = du2 + a * ua, dw2 = clampd(ua, lo, hi) - umm;
        double xb = x + hh * va, vb = v + hh * dv2, ib = i + s->q0 * e2, ubs = s->e2 * u + s->q * n2, wb = w + hh * dw2;
        double dv3 = accel(s->neg_c, VSTAGE(vb), gm, udm, dm), e3, du3;
        RHS(xb, vb, ib, ubs, wb, e3, du3);
        double n3 = du3 + a * ubs, dw3 = clampd(ubs, lo, hi) - umm;
        /* stage 4 */
        double xc = x + h * vb, vc = v + h * dv3, ic = ia + s->q0 * (2.0 * e3 - e1);
        double uc = s->e2 * ua + s->q * (2.0 * n3 - n1), wc = w + h * dw3;
        double dv4 = accel(s->neg_c, VSTAGE(vc), g1, ude, d1), e4, du4;
        RHS(xc, vc, ic, uc, wc, e4, du4);
        double n4 = du4 + a * uc, dw4 = clampd(uc, lo, hi) - ume;
        /* combination: RK4 for x, v, W; ETDRK4 for I (rate 0) and u */
        x = x + s6 * ((v + 2.0 * (va + vb)) + vc);
        v = v + s6 * ((dv1 + 2.0 * (dv2 + dv3)) + dv4);
        w = w + s6 * ((dw1 + 2.0 * (dw2 + dw3)) + dw4);
        i = ((i + s->f1_0 * e1) + s->f2x2_0 * (e2 + e3)) + s->f3_0 * e4;
        double un = ((s->e * u + s->f1 * n1) + s->f2x2 * (n2 + n3)) + s->f3 * n4;
        u = clampd(un, lo, hi);
        /* divergence, the delay line, the next start reads, the fitness */
        double quick = ((fabs(x) + fabs(v)) + (fabs(i) + fabs(u))) + (fabs(w) + fabs(u));
        double t1 = (double)(n + 1) * h;
        if (!(quick <= s->bound) || isnan(un)) {
            /* the driver's exact test, value by value (the sum is only the common case) */
            double vals[6] = {x, v, i, u, w, u};
            int bad = isnan(un);
            for (int j = 0; j < 6; j++) bad |= !(fabs(vals[j]) <= s->bound);
            if (bad) return s->j_max - s->k_error * t1;
        }
        ub[(n + 1) & mask] = u;
        dub[(n + 1) & mask] = 0.0;
        ud0 = n + 1 < rt ? 0.0 : node_t;
        um0 = n + 1 < rm ? 0.0 : node_m;
        double e = sp - x;
        if (!(fabs(e) <= s->e_bound)) return s->j_max - s->k_error * t1;
        sum = sum + ((s->k_e * t1) * e) * e;
        g0 = g1;
        d0 = d1;
    }
    return sum;
#undef RHS
#undef HERMITE
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    Setup s = {0};
    if (argc < 2 || !read_setup(argv[1], &s)) {
        fprintf(stderr, "usage: rtdc_loop SETUP_FILE [RUNS]\n");
        return 2;
    }
    int runs = argc > 2 ? atoi(argv[2]) : 2000;
    double *ub = calloc(s.capacity, sizeof(double)), *dub = calloc(s.capacity, sizeof(double));
    double f = run(&s, ub, dub);
    uint64_t fb, wb;
    memcpy(&fb, &f, 8);
    memcpy(&wb, &s.fitness, 8);
    printf("C fitness %.17e, Rust fitness_of %.17e: %s\n", f, s.fitness,
           fb == wb ? "equal bit for bit" : "DIFFERENT");
    double *t = malloc(sizeof(double) * runs);
    volatile double sink = 0.0;
    for (int r = 0; r < runs; r++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        sink += run(&s, ub, dub);
        clock_gettime(CLOCK_MONOTONIC, &b);
        t[r] = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
    }
    qsort(t, runs, sizeof(double), cmp);
    printf("best %.2f ns/step, median %.2f ns/step (%d runs of %ld steps)\n", t[0] * 1e9 / s.n_steps,
           t[runs / 2] * 1e9 / s.n_steps, runs, s.n_steps);
    return fb == wb ? 0 : 1;
}
