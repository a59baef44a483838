//! The C reference loop `rtdc_loop.c`, written again in Rust the way the C is written: one
//! function, every constant a local, the delay line as two flat rings. It shows what the Rust
//! compiler does with exactly the C loop's shape, next to `Evaluator::fitness_of` (the generic
//! driver) and the C. Same arithmetic in the same order: it checks that its fitness equals the one
//! `fitness_of` wrote, bit for bit, then times itself as the C program does.
//!
//! Not part of the workspace build (std only, one file):
//!
//! ```text
//! cargo run -p tautline-control --release --example rtdc_reference -- /tmp/rtdc_setup.txt
//! rustc --edition 2024 -C opt-level=3 -o /tmp/rtdc_loop_rs crates/control/benches/c_reference/rtdc_loop.rs
//! /tmp/rtdc_loop_rs /tmp/rtdc_setup.txt 2000
//! ```
use std::collections::HashMap;
use std::time::Instant;

/// The setup file of the `rtdc_reference` example: named f64 bit patterns, four counts, the table.
struct S {
    f: HashMap<String, f64>,
    n_steps: usize,
    rt: usize,
    rm: usize,
    cap: usize,
    gd: Vec<f64>,
}
fn read(path: &str) -> S {
    let txt = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{path}: {e} (write it with the rtdc_reference example)"));
    let mut it = txt.split_whitespace();
    let mut s = S {
        f: HashMap::new(),
        n_steps: 0,
        rt: 0,
        rm: 0,
        cap: 0,
        gd: vec![],
    };
    while let Some(name) = it.next() {
        match name {
            "n_steps" => s.n_steps = it.next().unwrap().parse().unwrap(),
            "tau_steps" => s.rt = it.next().unwrap().parse().unwrap(),
            "tau_max_steps" => s.rm = it.next().unwrap().parse().unwrap(),
            "capacity" => s.cap = it.next().unwrap().parse().unwrap(),
            "table" => {
                let n: usize = it.next().unwrap().parse().unwrap();
                for _ in 0..2 * n {
                    s.gd.push(f64::from_bits(
                        u64::from_str_radix(it.next().unwrap(), 16).unwrap(),
                    ));
                }
            }
            _ => {
                let b = u64::from_str_radix(it.next().unwrap(), 16).unwrap();
                s.f.insert(name.to_string(), f64::from_bits(b));
            }
        }
    }
    s
}
#[inline(always)]
fn clampd(u: f64, lo: f64, hi: f64) -> f64 {
    if u < lo {
        lo
    } else if u > hi {
        hi
    } else {
        u
    }
}
#[inline(always)]
fn freeze(u: f64, du: f64, lo: f64, hi: f64) -> f64 {
    if (u >= hi && du > 0.0) || (u <= lo && du < 0.0) {
        0.0
    } else {
        du
    }
}
#[inline(always)]
fn accel(nc: f64, v: f64, g: f64, ud: f64, d: f64) -> f64 {
    ((nc * v) * v.abs() + g * ud) + d
}

#[derive(Clone, Copy)]
struct P {
    h: f64,
    neg_c: f64,
    lo: f64,
    hi: f64,
    sp: f64,
    x0: f64,
    v0: f64,
    k_e: f64,
    j_max: f64,
    k_error: f64,
    e_bound: f64,
    bound: f64,
    mw: [f64; 4],
    al: f64,
    be: f64,
    ga: f64,
    kk: f64,
    k_over_a: f64,
    a: f64,
    wt: f64,
    omwt: f64,
    e: f64,
    e2: f64,
    q: f64,
    f1: f64,
    f2x2: f64,
    f3: f64,
    q0: f64,
    f1_0: f64,
    f2x2_0: f64,
    f3_0: f64,
}

#[inline(never)]
fn run(
    p: &P,
    n_steps: usize,
    rt: usize,
    rm: usize,
    gd: &[f64],
    ub: &mut [f64],
    dub: &mut [f64],
) -> f64 {
    let mask = ub.len() - 1;
    assert!(dub.len() == ub.len() && gd.len() >= 2 * (2 * n_steps + 1));
    let h = p.h;
    let hh = 0.5 * h;
    let s6 = h / 6.0;
    let (sp, lo, hi) = (p.sp, p.lo, p.hi);
    let (al, be, ga, mga, kk, a) = (p.al, p.be, p.ga, -p.ga, p.kk, p.a);
    let (mut x, mut v, mut i, mut u, mut w) = (p.x0, p.v0, 0.0f64, 0.0f64, 0.0f64);
    let (mut ud0, mut um0, mut sum) = (0.0f64, 0.0f64, 0.0f64);
    let (mut g0, mut d0) = (gd[0], gd[1]);
    let mw = p.mw;
    ub[0] = clampd(0.0, lo, hi);
    dub[0] = 0.0;
    macro_rules! rhs {
        ($x:expr, $v:expr, $i:expr, $u:expr, $w:expr) => {{
            let e = sp - $x;
            let drive = ((al * e - $v) + be * $i) - ga * $w;
            (e, freeze($u, mga * $u + kk * (drive - $u), lo, hi))
        }};
    }
    macro_rules! herm {
        ($j:expr) => {{
            let j = $j;
            (mw[0] * ub[j & mask] + mw[1] * ub[(j + 1) & mask])
                + (mw[2] * dub[j & mask] + mw[3] * dub[(j + 1) & mask])
        }};
    }
    for n in 0..n_steps {
        let row = &gd[2 * (2 * n + 1)..2 * (2 * n + 1) + 4];
        let (gm, dm, g1, d1) = (row[0], row[1], row[2], row[3]);
        let dv1 = accel(p.neg_c, v, g0, ud0, d0);
        let (e1, du1) = rhs!(x, v, i, u, w);
        let n1 = du1 + a * u;
        let dw1 = u - um0;
        if p.wt == 1.0 {
            dub[n & mask] = du1;
        } else {
            let ee = sp - x;
            let slow = p.k_over_a * ((be * ee - (dv1 + al * v)) - ga * dw1);
            dub[n & mask] = freeze(u, p.wt * du1 + p.omwt * slow, lo, hi);
        }
        let udm = if n < rt { 0.0 } else { herm!(n - rt) };
        let umm = if n < rm { 0.0 } else { herm!(n - rm) };
        let node_t = ub[(n + 1).wrapping_sub(rt) & mask];
        let node_m = ub[(n + 1).wrapping_sub(rm) & mask];
        let ude = if n < rt { 0.0 } else { node_t };
        let ume = if n < rm { 0.0 } else { node_m };
        let (xa, va, ia, ua, wa) = (
            x + hh * v,
            v + hh * dv1,
            i + p.q0 * e1,
            p.e2 * u + p.q * n1,
            w + hh * dw1,
        );
        let dv2 = accel(p.neg_c, va, gm, udm, dm);
        let (e2, du2) = rhs!(xa, va, ia, ua, wa);
        let n2 = du2 + a * ua;
        let dw2 = clampd(ua, lo, hi) - umm;
        let (xb, vb, ib, ubs, wb) = (
            x + hh * va,
            v + hh * dv2,
            i + p.q0 * e2,
            p.e2 * u + p.q * n2,
            w + hh * dw2,
        );
        let dv3 = accel(p.neg_c, vb, gm, udm, dm);
        let (e3, du3) = rhs!(xb, vb, ib, ubs, wb);
        let n3 = du3 + a * ubs;
        let dw3 = clampd(ubs, lo, hi) - umm;
        let (xc, vc, ic) = (x + h * vb, v + h * dv3, ia + p.q0 * (2.0 * e3 - e1));
        let uc = p.e2 * ua + p.q * (2.0 * n3 - n1);
        let wc = w + h * dw3;
        let dv4 = accel(p.neg_c, vc, g1, ude, d1);
        let (e4, du4) = rhs!(xc, vc, ic, uc, wc);
        let n4 = du4 + a * uc;
        let dw4 = clampd(uc, lo, hi) - ume;
        x = x + s6 * ((v + 2.0 * (va + vb)) + vc);
        v = v + s6 * ((dv1 + 2.0 * (dv2 + dv3)) + dv4);
        w = w + s6 * ((dw1 + 2.0 * (dw2 + dw3)) + dw4);
        i = ((i + p.f1_0 * e1) + p.f2x2_0 * (e2 + e3)) + p.f3_0 * e4;
        let un = ((p.e * u + p.f1 * n1) + p.f2x2 * (n2 + n3)) + p.f3 * n4;
        u = clampd(un, lo, hi);
        let quick = ((x.abs() + v.abs()) + (i.abs() + u.abs())) + (w.abs() + u.abs());
        let t1 = (n + 1) as f64 * h;
        if !(quick <= p.bound) || un.is_nan() {
            let mut bad = un.is_nan();
            for val in [x, v, i, u, w, u] {
                bad |= !(val.abs() <= p.bound);
            }
            if bad {
                return p.j_max - p.k_error * t1;
            }
        }
        ub[(n + 1) & mask] = u;
        dub[(n + 1) & mask] = 0.0;
        ud0 = if n + 1 < rt { 0.0 } else { node_t };
        um0 = if n + 1 < rm { 0.0 } else { node_m };
        let e = sp - x;
        if !(e.abs() <= p.e_bound) {
            return p.j_max - p.k_error * t1;
        }
        sum = sum + ((p.k_e * t1) * e) * e;
        g0 = g1;
        d0 = d1;
    }
    sum
}
fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: rtdc_loop_rs SETUP_FILE [RUNS]");
    let s = read(&path);
    let runs: usize = std::env::args()
        .nth(2)
        .map(|a| a.parse().unwrap())
        .unwrap_or(2000);
    let g = |k: &str| *s.f.get(k).unwrap_or_else(|| panic!("{k}"));
    let p = P {
        h: g("h"),
        neg_c: g("neg_c"),
        lo: g("lo"),
        hi: g("hi"),
        sp: g("setpoint"),
        x0: g("x0"),
        v0: g("v0"),
        k_e: g("k_e"),
        j_max: g("j_max"),
        k_error: g("k_error"),
        e_bound: g("e_bound"),
        bound: g("bound"),
        mw: [g("mw0"), g("mw1"), g("mw2"), g("mw3")],
        al: g("alpha"),
        be: g("beta"),
        ga: g("gamma"),
        kk: g("k"),
        k_over_a: g("k_over_a"),
        a: g("rate"),
        wt: g("wt"),
        omwt: g("one_minus_wt"),
        e: g("e"),
        e2: g("e2"),
        q: g("q"),
        f1: g("f1"),
        f2x2: g("f2x2"),
        f3: g("f3"),
        q0: g("q0"),
        f1_0: g("f1_0"),
        f2x2_0: g("f2x2_0"),
        f3_0: g("f3_0"),
    };
    let mut ub = vec![0.0; s.cap];
    let mut dub = vec![0.0; s.cap];
    let f = run(&p, s.n_steps, s.rt, s.rm, &s.gd, &mut ub, &mut dub);
    let same = f.to_bits() == g("fitness").to_bits();
    println!(
        "Rust (C shape) fitness {f:.17e}, Rust fitness_of {:.17e}: {}",
        g("fitness"),
        if same {
            "equal bit for bit"
        } else {
            "DIFFERENT"
        }
    );
    let mut t = vec![];
    let mut sink = 0.0;
    for _ in 0..runs {
        let a = Instant::now();
        sink += std::hint::black_box(run(
            std::hint::black_box(&p),
            s.n_steps,
            s.rt,
            s.rm,
            &s.gd,
            &mut ub,
            &mut dub,
        ));
        t.push(a.elapsed().as_secs_f64());
    }
    t.sort_by(f64::total_cmp);
    println!(
        "best {:.2} ns/step, median {:.2} ns/step ({runs} runs of {} steps; checksum {sink:e})",
        t[0] * 1e9 / s.n_steps as f64,
        t[runs / 2] * 1e9 / s.n_steps as f64,
        s.n_steps
    );
    std::process::exit(if same { 0 } else { 1 });
}
