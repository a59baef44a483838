//! Times the collocation eigenvalue solve against the whole root computation for N = 16, 24, 32.
//!
//! `cargo run -p tautline-stability --release --example timing`
#![allow(missing_docs, reason = "an example binary")]
use tautline_stability::*;

#[path = "../tests/common/worked.rs"]
mod worked;
use worked::{RTDC, worked};

fn main() {
    let lp = worked(RTDC);
    let t = std::time::Instant::now();
    for _ in 0..200 {
        let _ = std::hint::black_box(lp.dde().unwrap());
    }
    println!("dde construction {:?}", t.elapsed() / 200);
    let t = std::time::Instant::now();
    let one = RootOptions {
        nodes: 8,
        max_roots: 1,
        ..RootOptions::default()
    };
    for _ in 0..200 {
        let _ = std::hint::black_box(spectral_abscissa(&lp, &one).unwrap());
    }
    println!("tuner constraint (N = 8, one root) {:?}", t.elapsed() / 200);
    let t = std::time::Instant::now();
    for _ in 0..2000 {
        let _ = std::hint::black_box(roots_right_of(&lp, -0.1));
    }
    println!(
        "argument-principle count right of -0.1: {:?} ({:?})",
        t.elapsed() / 2000,
        roots_right_of(&lp, -0.1)
    );
    let t = std::time::Instant::now();
    for _ in 0..200 {
        let _ = std::hint::black_box(abscissa_by_count(&lp, -0.1, 1e-6));
    }
    println!(
        "abscissa by bisection on the count (tol 1e-6): {:?} ({:?})",
        t.elapsed() / 200,
        abscissa_by_count(&lp, -0.1, 1e-6)
    );
    let dde = lp.dde().unwrap();
    for nodes in [8, 16, 24, 32] {
        let t = std::time::Instant::now();
        for _ in 0..20 {
            let _ = dde.collocation_eigenvalues(nodes).unwrap();
        }
        let te = t.elapsed() / 20;
        let opts = RootOptions {
            nodes,
            ..RootOptions::default()
        };
        let t = std::time::Instant::now();
        let mut a = 0.0;
        for _ in 0..20 {
            a = dde.rightmost_roots(&opts).unwrap().spectral_abscissa();
        }
        println!(
            "N={nodes}: eig {te:?}, total {:?}, abscissa {a}",
            t.elapsed() / 20
        );
    }
}
