//! Golden trajectories in `fixtures/golden/` ([`tautline_control::golden`]): RTDC and RC on
//! `table2`, every 100th node, and the fitness. Tolerance: 1e-9 m (and 1e-9 relative) on x, v, u
//! and the fitness; the runs are deterministic, so only a change of the numerics (or of libm's
//! sin) can move them. Regenerate deliberately with `cargo xtask reproduce --quick --bless`.

mod common;

use common::*;
use tautline_control::golden::{golden_csv, golden_specs, golden_trajectory};

const TOL: f64 = 1e-9;

/// The golden file's numbers: the fitness and the rows.
fn parse(text: &str) -> (f64, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let head = lines.next().expect("a comment line");
    let fitness = head
        .rsplit("fitness ")
        .next()
        .and_then(|f| f.trim().parse().ok())
        .expect("the fitness in the comment line");
    assert_eq!(lines.next(), Some("t_s,x_m,v_m_s,u_cmd_m_s2"));
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect();
    (fitness, rows)
}

fn check(stem: &str) {
    let s = table2();
    let [rtdc_run, rc_run] = golden_specs().unwrap();
    let (_, spec) = [rtdc_run, rc_run]
        .into_iter()
        .find(|(n, _)| *n == stem)
        .expect("a golden run of that name");
    let tr = golden_trajectory(&s, &spec).unwrap();
    let path = tautline_model::fixtures::fixtures_dir()
        .join("golden")
        .join(format!("{stem}.csv"));
    let gold = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let close = |a: f64, b: f64| (a - b).abs() <= TOL * (1.0 + b.abs());
    let (gold_fit, rows) = parse(&gold);
    let (fit, ours) = parse(&golden_csv(&spec, &tr));
    assert!(close(fit, gold_fit), "{stem}: fitness {fit} vs {gold_fit}");
    assert_eq!(rows.len(), ours.len(), "{stem}: row count");
    for (g, o) in rows.iter().zip(&ours) {
        assert_eq!(g[0], o[0]);
        for (gv, ov) in g[1..].iter().zip(&o[1..]) {
            assert!(
                close(*ov, *gv),
                "{stem} at t = {}: {ov} vs golden {gv}",
                o[0]
            );
        }
    }
}

#[test]
fn rtdc_table2_matches_golden() {
    check("table2_rtdc");
}

#[test]
fn rc_table2_matches_golden() {
    check("table2_rc");
}

/// The golden gains are the hand-found ones the other tests use.
#[test]
fn golden_gains_are_the_tests_gains() {
    assert_eq!(tautline_control::golden::GOLDEN_RTDC, RTDC_OK);
    assert_eq!(tautline_control::golden::GOLDEN_RC, RC_OK);
}
