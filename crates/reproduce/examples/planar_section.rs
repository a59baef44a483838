//! The reproduction's "Beyond the reduced model" on the winners of a golden summary, without
//! re-tuning: reads `best_params` of `tuning.<scenario>.<controller>` and
//! `robustness.unknown-delay.<controller>.<objective>` from a `fixtures/golden/reproduce-*.json`
//! (default: the paper-scale one) and runs the section as `cargo xtask reproduce` does.
//!
//! ```sh
//! cargo run --release -p tautline-tune --example planar_section [-- GOLDEN.json [OUT_DIR]]
//! ```
//!
//! Prints one row per model, length and winner, then the transmission runs; writes the figure into
//! `OUT_DIR` (default: a temporary folder).

use std::path::PathBuf;

use tautline_control::ControllerKind;
use tautline_model::fixtures;
use tautline_model::format::significant;
use tautline_reproduce::entries::{
    MODELS, PlanarConfig, PlanarWinner, length_key, scenario_segment,
};
use tautline_reproduce::planar_study::run;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let golden = args.first().map_or_else(
        || {
            fixtures::fixtures_dir()
                .join("golden")
                .join("reproduce-paper.json")
        },
        PathBuf::from,
    );
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&golden)?)?;
    let gains = |p: &serde_json::Value, kind: ControllerKind| -> Option<Vec<f64>> {
        kind.param_names()
            .iter()
            .map(|n| p.get(*n).and_then(serde_json::Value::as_f64))
            .collect()
    };
    let mut winners = Vec::new();
    for name in tautline_reproduce::entries::SCENARIOS {
        let sc = fixtures::load_scenario(name)?;
        for kind in ControllerKind::ALL {
            let p = &v["tuning"][format!("{name}.{}", kind.name())]["best_params"];
            if let Some(x) = gains(p, kind) {
                winners.push(PlanarWinner {
                    key: scenario_segment(name, None),
                    scenario: sc.clone(),
                    controller: kind,
                    params: x,
                });
            }
        }
    }
    let nominal = fixtures::load_scenario("unknown-delay")?.nominal();
    for objective in ["mean", "worst"] {
        for kind in ControllerKind::ALL {
            let p = &v["robustness"]["unknown-delay"][kind.name()][objective]["best_params"];
            if let Some(x) = gains(p, kind) {
                winners.push(PlanarWinner {
                    key: scenario_segment("unknown-delay", Some(objective)),
                    scenario: nominal.clone(),
                    controller: kind,
                    params: x,
                });
            }
        }
    }
    let tmp = tempfile::tempdir()?;
    let out = args
        .get(1)
        .map_or_else(|| tmp.path().to_owned(), PathBuf::from);
    std::fs::create_dir_all(&out)?;
    let config = PlanarConfig::reproduction();
    let st = run(&winners, &config, &out, &out)?;
    println!("winners from {}", golden.display());
    println!(
        "model         L   scenario             ctrl  reduced   fitness   outcome      T_winch  T_uav   alt_exc   sag0   sag_end(t)  |e|end"
    );
    for m in MODELS {
        for &l in &config.lengths_m {
            for w in &winners {
                let Some(e) = st.results.get(m, l, &w.key, w.controller) else {
                    continue;
                };
                println!(
                    "{:<13} {:>3} {:<20} {:<5} {:>9} {:>9} {:<12} {:>7} {:>7} {:>8} {:>6} {:>6}({}) {:>6}",
                    m.name(),
                    length_key(l),
                    w.key,
                    w.controller.name(),
                    significant(e.reduced_fitness, 4),
                    significant(e.fitness, 4),
                    format!("{:?}", e.outcome),
                    significant(e.peak_tension_winch_n + 0.0, 4),
                    significant(e.peak_tension_uav_n + 0.0, 4),
                    significant(e.max_altitude_excursion_m, 3),
                    significant(e.sag_m, 3),
                    significant(e.sag_end_m, 3),
                    significant(e.sag_end_t_s, 3),
                    significant(e.final_abs_error_m, 3),
                );
            }
        }
    }
    for r in &st.results.transmission {
        println!(
            "transmission {:>4} m: dead time {} s, FOPDT {} s (T {} s, gain {})",
            length_key(r.cable_length_m),
            significant(r.dead_time_s, 4),
            significant(r.fopdt.dead_time_s, 4),
            significant(r.fopdt.time_constant_s, 3),
            significant(r.fopdt.gain, 3)
        );
    }
    println!(
        "wall: runs {:.2} s, transmission {:.2} s",
        st.setup.runs_wall_s, st.setup.transmission_wall_s
    );
    Ok(())
}
