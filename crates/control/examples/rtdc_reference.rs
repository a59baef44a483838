//! Writes the paper's RTDC loop on `table2` (gains (5, 1, 1, 200), as `fitness/single`) as plain
//! numbers for the C reference loop `benches/c_reference/rtdc_loop.c`, together with the fitness
//! `Evaluator::fitness_of` gives, and times `fitness_of` the way the C program times itself.
//!
//! ```text
//! cargo run -p tautline-control --release --example rtdc_reference -- /tmp/rtdc_setup.txt
//! gcc -O2 -o /tmp/rtdc_loop crates/control/benches/c_reference/rtdc_loop.c -lm
//! /tmp/rtdc_loop /tmp/rtdc_setup.txt 2000
//! ```
//!
//! Every float is written as the hexadecimal bits of the f64, so the C loop starts from the same
//! numbers; it then checks that its fitness equals the one written here bit for bit.

use std::fmt::Write as _;
use std::time::Instant;

use tautline_control::{ControllerKind, EvalOptions, Evaluator, exact_rate_weight};
use tautline_dynamics::EtdCoefficients;
use tautline_model::drag::DragForm;

#[path = "support/usage.rs"]
mod usage;

const USAGE: &str = "usage: rtdc_reference [SETUP_FILE] [RUNS]";

fn main() {
    usage::run_or_usage(USAGE, run);
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "/tmp/rtdc_setup.txt".to_string());
    let runs: usize = match std::env::args().nth(2) {
        Some(a) => a
            .parse()
            .ok()
            .filter(|n| *n > 0)
            .ok_or_else(|| format!("runs = {a:?}: a whole number >= 1"))?,
        None => 2000,
    };
    let sc = tautline_model::fixtures::load_scenario("table2")?;
    let ev = Evaluator::new(&sc, EvalOptions::default())?;
    let mut ws = ev.workspace();
    let gains = [5.0, 1.0, 1.0, 200.0];
    let spec = ControllerKind::Rtdc.spec(&gains)?;
    let plan = ev
        .lane_plan()
        .ok_or("table2 no longer has the regular step shape the C loop assumes")?;
    let (c_per_m, drag) = ev.plant().drag_parts();
    if drag != DragForm::Signed {
        return Err(
            format!("table2's drag form is {drag:?}; the C loop has the signed drag").into(),
        );
    }
    let limit = ev.limit();
    let m = ev.metrics_setup();
    let (alpha, beta, gamma, k) = (gains[0], gains[1], gains[2], gains[3]);
    let a = gamma + k;
    let ec = EtdCoefficients::new(a, plan.h_s);
    let plain = EtdCoefficients::plain(plan.h_s);
    let fitness = ev.fitness_of(&mut ws, &spec);
    let y0 = ev.initial_state();

    let mut out = String::new();
    let mut put = |name: &str, x: f64| {
        let _ = writeln!(out, "{name} {:016x}", x.to_bits());
    };
    put("h", plan.h_s);
    put("neg_c", -c_per_m);
    put("lo", limit.lo());
    put("hi", limit.hi());
    put("setpoint", m.setpoint_m);
    put("x0", y0[0]);
    put("v0", y0[1]);
    put("k_e", m.fitness.k_e);
    put("j_max", m.fitness.j_max);
    put("k_error", m.fitness.k_error);
    put("e_bound", m.fitness.e_bound_m);
    put("bound", plan.divergence_bound);
    for (j, w) in plan.mid_weights.iter().enumerate() {
        put(&format!("mw{j}"), *w);
    }
    put("alpha", alpha);
    put("beta", beta);
    put("gamma", gamma);
    put("k", k);
    put("k_over_a", k / a);
    put("rate", a);
    let wt = exact_rate_weight(a, plan.h_s);
    put("wt", wt);
    put("one_minus_wt", 1.0 - wt);
    for (name, x) in [
        ("e", ec.e),
        ("e2", ec.e2),
        ("q", ec.q),
        ("f1", ec.f1),
        ("f2x2", ec.f2x2),
        ("f3", ec.f3),
        ("q0", plain.q),
        ("f1_0", plain.f1),
        ("f2x2_0", plain.f2x2),
        ("f3_0", plain.f3),
    ] {
        put(name, x);
    }
    put("fitness", fitness);
    let _ = writeln!(out, "n_steps {}", plan.n_steps);
    let _ = writeln!(out, "tau_steps {}", plan.tau_steps);
    let _ = writeln!(out, "tau_max_steps {}", plan.tau_max_steps);
    let _ = writeln!(out, "capacity {}", plan.capacity);
    let table = ev.plant().stage_table();
    let _ = writeln!(out, "table {}", table.len());
    for r in table {
        let _ = writeln!(out, "{:016x} {:016x}", r[0].to_bits(), r[1].to_bits());
    }
    std::fs::write(&path, out).map_err(|e| format!("writing {path}: {e}"))?;

    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t = Instant::now();
        std::hint::black_box(ev.fitness_of(&mut ws, std::hint::black_box(&spec)));
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let per = |t: f64| t * 1e9 / plan.n_steps as f64;
    println!(
        "wrote {path}; fitness_of = {fitness:.17e}; best {:.2} ns/step, median {:.2} ns/step ({runs} runs)",
        per(times[0]),
        per(times[runs / 2])
    );
    Ok(())
}
