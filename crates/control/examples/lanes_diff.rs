//! Finds candidates whose lane-batched fitness differs from the scalar driver's (a debugging aid):
//! `cargo run -p tautline-control --release --example lanes_diff [scenario] [kind] [n] [width]`
//! (defaults `table2 rc 2000 auto`). Exits with 1 when a candidate differs, 2 on a bad argument.

use tautline_control::{ControllerKind, EvalOptions, Evaluator, LaneWidth};

#[path = "support/usage.rs"]
mod usage;

const USAGE: &str = "usage: lanes_diff [SCENARIO] [rtdc|rc] [CANDIDATES] [auto|scalar|avx2|avx512]";

fn main() {
    if usage::run_or_usage(USAGE, run).is_some_and(|differ| differ > 0) {
        std::process::exit(1);
    }
}

/// The number of candidates that differ.
fn run() -> Result<usize, Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let scenario = args.get(1).map_or("table2", String::as_str);
    let kind = ControllerKind::parse(args.get(2).map_or("rc", String::as_str))?;
    let n: usize = match args.get(3) {
        Some(a) => a.parse().map_err(|e| format!("candidates = {a:?}: {e}"))?,
        None => 2000,
    };
    let width = LaneWidth::parse(args.get(4).map_or("auto", String::as_str))?;
    let sc = tautline_model::fixtures::load_scenario(scenario)?;
    let ev = Evaluator::new(&sc, EvalOptions::default())?;
    let mut ws = ev.workspace();
    let hi: &[f64] = match kind {
        ControllerKind::Rtdc => &[100.0, 100.0, 100.0, 1000.0],
        ControllerKind::Rc => &[100.0, 100.0, 100.0, 100.0, 1.0],
    };
    let mut state = 12345u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let specs: Vec<_> = (0..n)
        .map(|_| kind.spec(&hi.iter().map(|b| b * next()).collect::<Vec<_>>()))
        .collect::<Result<_, _>>()?;
    let want: Vec<f64> = specs.iter().map(|s| ev.fitness_of(&mut ws, s)).collect();
    let mut got = vec![0.0; n];
    ev.fitness_batch(&mut ws, &specs, &mut got, width)?;
    let mut bad = 0;
    for j in 0..n {
        if got[j].to_bits() != want[j].to_bits() {
            bad += 1;
            if bad <= 10 {
                println!("{j}: {:?} batch {} scalar {}", specs[j], got[j], want[j]);
            }
        }
    }
    println!("{bad} of {n} differ");
    Ok(bad)
}
