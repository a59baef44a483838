//! Times [`Evaluator::fitness_batch`] at every lane width on one thread:
//! `cargo run -p tautline-control --release --example lanes_timing [candidates] [width|all] [box
//! SCENARIO KIND]`. Prints ns per candidate step (steps counted by the kernel).
//!
//! By default the candidates are RTDC gains within 5% of (5, 1, 1, 200) on `table2`: runs that
//! complete, the kernel's steady state. With `box table2 rc` (any scenario, `rtdc` or `rc`) they
//! are drawn uniformly from the tuner's box instead: most fail or end early (about 1000 steps per
//! candidate for `table2 rc`), so the per-candidate costs (a lane's refill) weigh in.

use std::time::Instant;
use tautline_control::{ControllerKind, EvalOptions, Evaluator, LaneWidth};

#[path = "support/usage.rs"]
mod usage;

const USAGE: &str =
    "usage: lanes_timing [CANDIDATES] [auto|scalar|avx2|avx512|all] [box SCENARIO rtdc|rc]";

fn main() {
    usage::run_or_usage(USAGE, run);
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = match args.get(1) {
        Some(a) => a
            .parse()
            .ok()
            .filter(|n| *n > 0)
            .ok_or_else(|| format!("candidates = {a:?}: a whole number >= 1"))?,
        None => 256,
    };
    if let Some(a) = args.get(3).filter(|a| *a != "box") {
        return Err(format!("third argument {a:?}: only \"box\" is known").into());
    }
    let boxed = args.get(3).is_some_and(|a| a == "box");
    let scenario = if boxed {
        args.get(4).map_or("table2", String::as_str)
    } else {
        "table2"
    };
    let only = match args.get(2).filter(|a| *a != "all") {
        // `auto` is the width this CPU runs by default.
        Some(a) => Some(LaneWidth::parse(a)?.resolved()?),
        None => None,
    };
    let sc = tautline_model::fixtures::load_scenario(scenario)?;
    let ev = Evaluator::new(&sc, EvalOptions::default())?;
    let mut ws = ev.workspace();
    let specs: Vec<_> = if boxed {
        let kind = ControllerKind::parse(args.get(5).map_or("rtdc", String::as_str))?;
        let hi: &[f64] = match kind {
            ControllerKind::Rtdc => &[100.0, 100.0, 100.0, 1000.0],
            ControllerKind::Rc => &[100.0, 100.0, 100.0, 100.0, 1.0],
        };
        let mut state = 12345u64;
        (0..n)
            .map(|_| {
                let gains: Vec<f64> = hi
                    .iter()
                    .map(|b| {
                        state = state
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        b * ((state >> 11) as f64 / (1u64 << 53) as f64)
                    })
                    .collect();
                kind.spec(&gains)
            })
            .collect::<Result<_, _>>()?
    } else {
        let centre = [5.0, 1.0, 1.0, 200.0];
        (0..n)
            .map(|j| {
                let f = 1.0 + 0.1 * ((j as f64 * 0.618_034).fract() - 0.5);
                ControllerKind::Rtdc.spec(&centre.map(|c| c * f))
            })
            .collect::<Result<_, _>>()?
    };
    let mut out = vec![0.0; n];
    let t = Instant::now();
    for s in &specs {
        std::hint::black_box(ev.fitness_of(&mut ws, s));
    }
    let scalar_driver = t.elapsed().as_secs_f64();
    for w in [LaneWidth::Scalar, LaneWidth::Avx2, LaneWidth::Avx512] {
        if only.is_some_and(|o| o != w) {
            continue;
        }
        if w.lanes().is_err() {
            println!("{:>8}: not available", w.name());
            continue;
        }
        let mut best = f64::MAX;
        let mut steps = 0;
        for _ in 0..7 {
            let t = Instant::now();
            let st = ev.fitness_batch(&mut ws, &specs, &mut out, w)?;
            best = best.min(t.elapsed().as_secs_f64());
            steps = st.candidate_steps;
        }
        println!(
            "{:>8}: {:.2} ns per candidate step ({} steps, {:.0} per candidate)",
            w.name(),
            best * 1e9 / steps as f64,
            steps,
            steps as f64 / n as f64
        );
    }
    if boxed {
        println!(
            "  driver: {:.2} us per candidate (fitness_of, one by one)",
            scalar_driver * 1e6 / n as f64
        );
    } else {
        // Every candidate completes its 10,000 steps.
        println!(
            "  driver: {:.2} ns per candidate step (fitness_of, one by one)",
            scalar_driver * 1e9 / (n as f64 * 10_000.0)
        );
    }
    Ok(())
}
