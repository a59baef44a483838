//! The oracle's verdicts over the first N realisations of a scenario (default unknown-delay,
//! 2000): how many draws any admissible input can survive. `cargo run --release -p tautline-tune
//! --example oracle_census -- [SCENARIO] [N]`.
use std::collections::BTreeMap;

use rayon::prelude::*;
use tautline_control::{EvalOptions, Evaluator, oracle};

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "unknown-delay".to_owned());
    let n: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(2000);
    let sc = tautline_model::fixtures::load_scenario(&name).expect("scenario");
    let seed = sc.tuning.seed;
    let t0 = std::time::Instant::now();
    let v: Vec<_> = (0..n)
        .into_par_iter()
        .map(|k| {
            let r = sc.sample(k, seed).expect("sample");
            let ev = Evaluator::new(&r, EvalOptions::default()).expect("evaluator");
            oracle(&ev).map(|o| format!("{:?}/{:?}", o.verdict, o.proof))
        })
        .collect();
    let mut counts = BTreeMap::new();
    for o in v {
        *counts
            .entry(o.unwrap_or_else(|| "none".to_owned()))
            .or_insert(0u64) += 1;
    }
    println!(
        "{name}: {n} samples of seed {seed} in {:.2} s",
        t0.elapsed().as_secs_f64()
    );
    for (k, c) in counts {
        println!("  {k}: {c} ({:.2} %)", 100.0 * c as f64 / n as f64);
    }
}
