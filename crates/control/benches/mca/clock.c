/* The core clock under vector load: does a block of 256- or 512-bit FMAs lower the frequency
 * (an AVX "license") enough to explain the lane kernel's gap to llvm-mca's throughput?
 *
 *   gcc -O2 -o /tmp/clock crates/control/benches/mca/clock.c && /tmp/clock
 *
 * Each iteration is a chain of 40 dependent `imul`s (3 cycles each: 120 cycles), alone or with 150
 * independent FMAs beside it (75 cycles of work on two FMA ports, so the chain still sets the
 * time). Iterations per second times 120 is the clock. (A chain of `add $1` does not work on
 * Golden Cove: its renamer folds the immediates, and the "clock" comes out at 20 GHz.)
 */
#include <stdint.h>
#include <stdio.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

#define M1 "imul %0, %0\n\t"
#define M10 M1 M1 M1 M1 M1 M1 M1 M1 M1 M1
#define CHAIN M10 M10 M10 M10
#define FY(d) "vfmadd231pd %%ymm1, %%ymm2, %%ymm" #d "\n\t"
#define FZ(d) "vfmadd231pd %%zmm1, %%zmm2, %%zmm" #d "\n\t"
#define Y10 FY(3) FY(4) FY(5) FY(6) FY(7) FY(8) FY(9) FY(10) FY(11) FY(12)
#define Z10 FZ(3) FZ(4) FZ(5) FZ(6) FZ(7) FZ(8) FZ(9) FZ(10) FZ(11) FZ(12)
#define Y150 Y10 Y10 Y10 Y10 Y10 Y10 Y10 Y10 Y10 Y10 Y10 Y10 Y10 Y10 Y10
#define Z150 Z10 Z10 Z10 Z10 Z10 Z10 Z10 Z10 Z10 Z10 Z10 Z10 Z10 Z10 Z10
#define CLOBBER "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9", "xmm10", "xmm11", "xmm12"

int main(void) {
    uint64_t x = 3;
    const long n = 20000000;
    double best[3] = {1e9, 1e9, 1e9};
    for (int r = 0; r < 5; r++) {
        double t = now();
        for (long i = 0; i < n; i++) __asm__ volatile(CHAIN : "+r"(x));
        t = now() - t;
        if (t < best[0]) best[0] = t;
        t = now();
        for (long i = 0; i < n; i++) __asm__ volatile(CHAIN Y150 : "+r"(x)::CLOBBER);
        t = now() - t;
        if (t < best[1]) best[1] = t;
        t = now();
        for (long i = 0; i < n; i++) __asm__ volatile(CHAIN Z150 : "+r"(x)::CLOBBER);
        t = now() - t;
        if (t < best[2]) best[2] = t;
    }
    const char *name[3] = {"imul chain alone", "with 150 ymm FMAs", "with 150 zmm FMAs"};
    for (int k = 0; k < 3; k++) printf("%-18s %.2f GHz\n", name[k], 120.0 * n / best[k] / 1e9);
    return (int)(x & 1);
}
