//! Throughput of this core's vector ports, outside the workspace (it needs `unsafe` intrinsics,
//! which the workspace denies):
//!
//! `rustc -O -C target-cpu=x86-64-v3 crates/control/benches/mca/ports.rs -o /tmp/ports && /tmp/ports`
//!
//! (x86-64-v3, the AVX2 kernel's target: with AVX-512 available LLVM writes a blend as a mask
//! move and a masked blend instead of `vblendvpd`.)
//!
//! Twelve independent accumulators per loop, so latency never limits: the figures are
//! instructions per cycle at the clock given (default 3.4 GHz, from the 2-cycle dependent add of
//! docs/performance.md, section 0; pass another in GHz as the first argument). `vblendvpd` shows whether a
//! variable blend is one uop (up to 3 per cycle) or several (1 per cycle or less).

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    macro_rules! kernel {
        ($name:ident, |$a:ident, $k:ident, $m:ident, $c:ident| $op:expr) => {
            #[target_feature(enable = "avx2")]
            #[allow(unused_variables, reason = "each kernel's expression uses only some of the macro's bindings")]
            pub unsafe fn $name(n: u64) -> f64 {
                // Opaque to the compiler, so no operation folds away.
                let $m = _mm256_castsi256_pd(_mm256_set1_epi64x(std::hint::black_box(-1)));
                let $c = _mm256_set1_pd(std::hint::black_box(0.5));
                let m_neg = _mm256_sub_pd(_mm256_setzero_pd(), $c);
                let _ = m_neg;
                let mut acc = [_mm256_set1_pd(1.0); 12];
                for _ in 0..n {
                    for $k in 0..12 {
                        let $a = acc[$k];
                        acc[$k] = $op;
                    }
                }
                let mut out = [0.0; 4];
                let mut s = 0.0;
                for v in acc {
                    _mm256_storeu_pd(out.as_mut_ptr(), v);
                    s += out[0];
                }
                s
            }
        };
    }

    kernel!(adds, |a, k, m, c| _mm256_add_pd(a, c));
    kernel!(muls, |a, k, m, c| _mm256_mul_pd(a, c));
    kernel!(mixed, |a, k, m, c| if k % 2 == 0 {
        _mm256_mul_pd(a, c)
    } else {
        _mm256_add_pd(a, c)
    });
    // The sign of the accumulator picks the other sign's constant: not foldable, not idempotent.
    kernel!(blends, |a, k, m, c| _mm256_blendv_pd(
        _mm256_sub_pd(_mm256_setzero_pd(), c),
        c,
        a
    ));
    kernel!(minmax, |a, k, m, c| _mm256_min_pd(a, c));
}

fn main() {
    #[cfg(target_arch = "x86_64")]
    {
        use std::time::Instant;
        let ghz: f64 = std::env::args()
            .nth(1)
            .and_then(|a| a.parse().ok())
            .unwrap_or(3.4);
        if !is_x86_feature_detected!("avx2") {
            println!("no AVX2");
            return;
        }
        let n = 20_000_000u64;
        let kernels: [(&str, unsafe fn(u64) -> f64); 5] = [
            ("vaddpd", x86::adds),
            ("vmulpd", x86::muls),
            ("vmulpd+vaddpd", x86::mixed),
            ("vblendvpd", x86::blends),
            ("vminpd", x86::minmax),
        ];
        for (name, f) in kernels {
            let mut best = f64::MAX;
            for _ in 0..5 {
                let t = Instant::now();
                // SAFETY: AVX2 was detected above.
                std::hint::black_box(unsafe { f(n) });
                best = best.min(t.elapsed().as_secs_f64());
            }
            let ops = 12.0 * n as f64;
            println!(
                "{name:>14}: {:.2} per cycle at {ghz} GHz ({:.3} ns each)",
                ops / best / (ghz * 1e9),
                best * 1e9 / ops
            );
        }
    }
}
