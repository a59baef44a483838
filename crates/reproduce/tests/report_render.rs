//! `report::render` on a hand-built summary: no optimiser runs, every number of the tuning part is
//! chosen here, so the test knows what each section must print. The statics, the input rows and
//! the calibration are the fixtures' (cheap and deterministic); the metrics are simulated for the
//! hand-chosen gains.

use std::collections::BTreeMap;

use tautline_control::{ControllerKind, EvalOptions, Evaluator, LaneWidth, Metrics};
use tautline_model::fixtures;
use tautline_model::scenario::ScenarioParams;
use tautline_model::statics;
use tautline_reproduce::baseline::SimcPid;
use tautline_reproduce::entries::{DelayOnly, FrontSetup, PairedEntry};
use tautline_reproduce::entries::{
    PAPER, ReproduceConfig, RobustnessEntry, RunKey, RunTiming, SeedStudy, Spread, StudySetup,
    Summary, Timing, TunedEntry,
};
use tautline_reproduce::report::render;
use tautline_stability::CertificateBox;
use tautline_stability::FrozenGScan;
use tautline_stability::certificate::Certificate;
use tautline_tune::CostParts;
use tautline_tune::robust::{
    OracleSummary, Paired, SignTest, mcnemar_exact, nearest_rank_quantiles,
};

/// A hand-built unknown-delay entry with failure probability `p` (certified when `certified`).
fn robust_entry(p: f64, certified: bool) -> RobustnessEntry {
    RobustnessEntry {
        best_params: BTreeMap::new(),
        tuning: None,
        samples: 1000,
        failure_probability: p,
        failure_ci95: [0.5 * p, 1.5 * p],
        fitness_quantiles: nearest_rank_quantiles(&[0.5, 1.5, 2.5]),
        peak_tension_n_quantiles: nearest_rank_quantiles(&[90.0, 120.0]),
        settle_time_s_quantiles: nearest_rank_quantiles(&[1.0, f64::INFINITY]),
        worst_sample: None,
        certificate: Certificate {
            certified,
            margin: 0.1,
            worst_abscissa: Some(if certified { -0.3 } else { 0.02 }),
            at_tau_s: Some(0.2),
            at_g: Some(1.3),
            undecided: Vec::new(),
        },
        fitness_vs_tau: vec![[0.1, 1.0]],
        abscissa_vs_tau: vec![(0.0, Some(-1.0))],
        oracle: Some(OracleSummary {
            feasible: 990,
            infeasible: 10,
            undecided: 0,
            p_fail_feasible: p,
            p_fail_feasible_ci95: [0.5 * p, 1.5 * p],
            controller_caused: (990.0 * p).round() as u64,
            failures_infeasible: 10,
            failures_undecided: 0,
        }),
        settled_share: 0.25,
        completed_second_half_max_abs_error_m_quantiles: nearest_rank_quantiles(&[0.2, 0.4]),
        margin_1_s: 0.1,
        delay_only: Some(DelayOnly {
            delays: 151,
            failure_probability: 0.5 * p,
            settled_probability: 0.3,
        }),
        paired: BTreeMap::new(),
    }
}

/// The failures-first RC winner, paired against the `cable-20m` RC winner: 0 against 12 discordant
/// feasible draws, and a fitness sign test of 700 against 290.
fn paired_robust_entry() -> RobustnessEntry {
    let mut e = robust_entry(0.0, true);
    let fails = Paired {
        n: 990,
        only_a_fails: 0,
        only_b_fails: 12,
        both_fail: 0,
        p_value: mcnemar_exact(0, 12),
    };
    e.paired.insert(
        "cable-20m.rc.nominal".to_owned(),
        PairedEntry {
            all: fails,
            feasible: fails,
            fitness_feasible: SignTest {
                n: 990,
                a_better: 700,
                b_better: 290,
                ties: 0,
                p_value: mcnemar_exact(700, 290),
            },
        },
    );
    e
}

/// The metrics of `gains` on `table2` (from the scenario's x(0) or from rest).
fn metrics(kind: ControllerKind, gains: &[f64], from_rest: bool) -> Metrics {
    let sc = fixtures::load_scenario("table2").unwrap();
    let opts = EvalOptions {
        x0_m: from_rest.then_some(0.0),
        ..EvalOptions::default()
    };
    let ev = Evaluator::new(&sc, opts).unwrap();
    let mut ws = ev.workspace();
    ev.metrics(&mut ws, &kind.spec(gains).unwrap())
}

/// A tuned entry with hand-chosen numbers: final cost `cost`, a stable loop at abscissa
/// `abscissa`, stable for frozen g in [0.8, 1.2].
fn entry(
    kind: ControllerKind,
    names: &[&str],
    gains: &[f64],
    cost: f64,
    abscissa: f64,
) -> TunedEntry {
    let m = metrics(kind, gains, false);
    let rest = metrics(kind, gains, true);
    TunedEntry {
        fitness_at_iteration: [("1", 10.0 * cost), ("50", 2.0 * cost), ("100", cost)]
            .into_iter()
            .map(|(k, v)| (k.to_owned(), v))
            .collect(),
        best_params: names
            .iter()
            .zip(gains)
            .map(|(n, v)| ((*n).to_owned(), *v))
            .collect(),
        best_cost: cost,
        cost_parts: CostParts {
            fitness: cost,
            guub_penalty: 0.0,
            guub_weight: 0.0,
            spectral_abscissa: Some(abscissa),
            constraint_violated: false,
            cost,
        },
        evaluations: 100_100,
        wall_s: 1.5,
        evals_per_s: 66_733.3,
        population: 1000,
        iterations: 100,
        seed: 617,
        stability_constraint: false,
        stable: abscissa < 0.0,
        spectral_abscissa: abscissa,
        rightmost_roots: vec![[abscissa, 2.5]],
        delay_margin_s: Some(0.25),
        tau_s: 0.1,
        crossing_below_s: None,
        crossing_above_s: Some(0.25),
        guub: None,
        fitness_from_rest: rest.fitness,
        metrics: m,
        metrics_from_rest: rest,
        frozen_g: FrozenGScan {
            abscissa: vec![[0.8, abscissa], [1.0, abscissa], [1.2, abscissa]],
            stable_everywhere: abscissa < 0.0,
            stable_range: (abscissa < 0.0).then_some([0.8, 1.2]),
        },
        equivalent_pid: None,
        equivalent_pid_taylor: None,
    }
}

fn summary(rtdc_cost: f64, rc_cost: f64) -> (Summary, Vec<ScenarioParams>) {
    let paper = fixtures::load_paper_values().unwrap();
    let table1 = fixtures::load_default_table1().unwrap();
    let setup = fixtures::load_statics_setup(&fixtures::default_statics_setup_path()).unwrap();
    let statics = statics::analyse(&table1, &setup, paper.untethered_max_drag.value).unwrap();
    let scenarios = vec![fixtures::load_scenario("table2").unwrap().params().clone()];
    let refs: Vec<&ScenarioParams> = scenarios.iter().collect();
    let choices = fixtures::load_choices().unwrap();
    let mut tuning = BTreeMap::new();
    tuning.insert(
        RunKey::new("table2", ControllerKind::Rtdc),
        entry(
            ControllerKind::Rtdc,
            &["alpha", "beta", "gamma", "k"],
            &[5.0, 1.0, 1.0, 200.0],
            rtdc_cost,
            -0.75,
        ),
    );
    tuning.insert(
        RunKey::new("table2", ControllerKind::Rc),
        entry(
            ControllerKind::Rc,
            &["kp", "ki", "kd", "k1", "k2"],
            &[1.0, 0.3, 1.0, 2.0, 0.01],
            rc_cost,
            -0.5,
        ),
    );
    let ratio = rc_cost / rtdc_cost;
    let per_iter = |c: f64| -> BTreeMap<String, Vec<f64>> {
        [("1", 10.0 * c), ("50", 2.0 * c), ("100", c)]
            .into_iter()
            .map(|(k, v)| (k.to_owned(), vec![v, v]))
            .collect()
    };
    let spread = |c: f64| -> BTreeMap<String, Spread> {
        [("1", 10.0 * c), ("50", 2.0 * c), ("100", c)]
            .into_iter()
            .map(|(k, v)| (k.to_owned(), Spread::of(&[v, v]).unwrap()))
            .collect()
    };
    let s = Summary {
        paper: PAPER,
        config: ReproduceConfig {
            table2_seeds: 2,
            ..ReproduceConfig::new(false, 2)
        },
        statics,
        tuning,
        optimizers: BTreeMap::new(),
        guub_feasibility: BTreeMap::new(),
        inputs: choices.resolve(&refs).unwrap(),
        calibration: choices.calibration.clone(),
        table2_seeds: SeedStudy {
            scenario: "table2".to_owned(),
            seeds: vec![617, 618],
            population: 1000,
            iterations: 100,
            fitness: [("rtdc", per_iter(rtdc_cost)), ("rc", per_iter(rc_cost))]
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v))
                .collect(),
            spread: [("rtdc", spread(rtdc_cost)), ("rc", spread(rc_cost))]
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v))
                .collect(),
            ratio_rc_over_rtdc: vec![ratio, ratio],
            ratio_spread: Spread::of(&[ratio, ratio]),
        },
        penalty: BTreeMap::new(),
        robustness: [
            ("cable-20m", "rtdc", "nominal", robust_entry(0.61, false)),
            ("cable-20m", "rc", "nominal", robust_entry(0.183, false)),
            ("unknown-delay", "rtdc", "mean", robust_entry(0.271, true)),
            ("unknown-delay", "rc", "worst", robust_entry(0.0937, true)),
            ("unknown-delay", "rc", "failures", paired_robust_entry()),
        ]
        .into_iter()
        .fold(BTreeMap::new(), |mut m, (s, c, o, e)| {
            m.entry(s.to_owned())
                .or_insert_with(BTreeMap::new)
                .entry(c.to_owned())
                .or_insert_with(BTreeMap::new)
                .insert(o.to_owned(), e);
            m
        }),
        robustness_setup: StudySetup {
            scenario: "unknown-delay".to_owned(),
            region: CertificateBox {
                tau_s: [0.05, 0.2],
                g: [0.7, 1.3],
                margin: 0.1,
            },
            mc_samples: 1000,
            seed: 617,
            objective_samples: 16,
            population: 200,
            iterations: 30,
            front: FrontSetup {
                margins_1_s: vec![0.0, 0.05, 0.1],
                samples: 128,
                draws: "feasible",
                scanned: 130,
                population: 150,
                iterations: 25,
            },
            baseline: SimcPid::from_model(1.0, 0.2),
            linear_gust: None,
        },
        planar: Default::default(),
        planar_setup: None,
        timing: Timing {
            total_wall_s: 12.5,
            threads: 2,
            lanes: LaneWidth::Scalar.name(),
            runs: vec![RunTiming {
                label: "table2.rtdc.hho".to_owned(),
                wall_s: 1.5,
                evaluations: 100_100,
                evals_per_s: 66_733.3,
            }],
        },
    };
    (s, scenarios)
}

fn rendered(rtdc_cost: f64, rc_cost: f64) -> String {
    let (s, scenarios) = summary(rtdc_cost, rc_cost);
    let refs: Vec<&ScenarioParams> = scenarios.iter().collect();
    render(&s, &fixtures::load_paper_values().unwrap(), &refs)
}

#[test]
fn every_section_is_rendered_in_order() {
    let md = rendered(0.0123, 0.0456);
    let headings = [
        "## Findings",
        "## Inputs and choices",
        "## Section 2: static wind resistance (Figures 2-4)",
        "## Section 4: tuning (Table 2, Figures 5-6)",
        "## The tuned loops (Figures 7-9, root plots)",
        "## Theorem 1: the GUUB conditions (14)-(17)",
        "## Is HHO the right tool? (same evaluation budget)",
        "## Under the unknown delay",
        "## Beyond the reduced model",
        "## Timing",
    ];
    let mut at = 0;
    for h in headings {
        let i = md[at..]
            .find(h)
            .unwrap_or_else(|| panic!("{h:?} missing or out of order"));
        at += i + h.len();
    }
    assert!(
        md.starts_with(tautline_reproduce::report::REPORT_TITLE),
        "title first"
    );
}

#[test]
fn the_hand_built_numbers_are_the_ones_printed() {
    let md = rendered(0.0123, 0.0456);
    // Table 2's final costs and the iteration-1 ones, beside the paper's.
    for v in ["0.0123", "0.0456", "0.123", "0.456"] {
        assert!(md.contains(v), "{v} not in the report");
    }
    // The winners' gains, the abscissae, the seeds and the timing.
    for v in ["200", "-0.75", "-0.5", "617", "12.5"] {
        assert!(md.contains(v), "{v} not in the report");
    }
    // Under the unknown delay: the failure probabilities, the certificate's witness, the pick.
    for v in [
        "61 %",
        "18.3 %",
        "27.1 %",
        "9.37 %",
        "abscissa 0.02 1/s at tau = 0.2 s",
    ] {
        assert!(md.contains(v), "{v} not in the report");
    }
    // The oracle leads, and the verdict is the paired test's.
    assert!(md.contains("(990 feasible)"), "the oracle's share");
    assert!(
        md.contains(
            "RC `unknown-delay failures` beats RC `cable-20m nominal` on failures: 0 feasible draws \
             only RC `unknown-delay failures` fails, 12 only RC `cable-20m nominal` (p = 0.00049)"
        ),
        "the paired failure verdict"
    );
    assert!(
        md.contains("RC `unknown-delay failures` regulates better than RC `cable-20m nominal`"),
        "the paired fitness verdict"
    );
    // The SIMC rule's gains and the front's row.
    assert!(md.contains("Kp = 3.125, Ki = 0.9766, Kd = 2.5"));
    assert!(md.contains("| RC | 0.1 | 0 % (0 %) |"), "the front");
    // The ratio RC / RTDC of the two seeds.
    let ratio = tautline_model::format::significant(0.0456 / 0.0123, 3);
    assert!(md.contains(&ratio), "ratio {ratio} not in the report");
}

#[test]
fn the_report_follows_the_summary() {
    // Swapping which controller wins changes the report; the same summary renders the same text.
    let a = rendered(0.0123, 0.0456);
    let b = rendered(0.0456, 0.0123);
    assert_ne!(a, b);
    assert_eq!(
        a,
        rendered(0.0123, 0.0456),
        "render is a function of its inputs"
    );
}

#[test]
fn the_planar_section_prints_its_numbers() {
    use tautline_planar::Model;
    use tautline_reproduce::entries::{PlanarConfig, PlanarWinner};
    use tautline_reproduce::planar_study::run;
    let (mut s, scenarios) = summary(0.0123, 0.0456);
    let refs: Vec<&ScenarioParams> = scenarios.iter().collect();
    let paper = fixtures::load_paper_values().unwrap();
    let md = render(&s, &paper, &refs);
    assert!(md.contains("## Beyond the reduced model\n\nNot run."));

    let dir = tempfile::tempdir().unwrap();
    let w = PlanarWinner {
        key: "cable-20m".to_owned(),
        scenario: fixtures::load_scenario("cable-20m").unwrap(),
        controller: ControllerKind::Rtdc,
        params: vec![5.0, 1.0, 1.0, 200.0],
    };
    let config = PlanarConfig {
        lengths_m: vec![20.0],
        transmission_lengths_m: vec![50.0],
        segments: Some(6),
    };
    let st = run(&[w], &config, dir.path(), dir.path()).unwrap();
    s.planar = st.results;
    s.planar_setup = Some(st.setup);
    let md = render(&s, &paper, &refs);
    let sig = |v: f64| tautline_model::format::significant(v, 3);
    let e = s
        .planar
        .get(Model::PlanarCable, 20.0, "cable-20m", ControllerKind::Rtdc)
        .unwrap();
    let tr = &s.planar.transmission[0];
    for v in [
        sig(e.peak_tension_winch_n),
        sig(e.sag_m),
        sig(tr.dead_time_s),
        sig(tr.fopdt.dead_time_s),
        "### Cable length 20 m".to_owned(),
        "tautline transmission --scenario cable-20m --cable-length 50 --json --segments 6"
            .to_owned(),
        "![planar-transmission-delay](figures/planar-transmission-delay.svg)".to_owned(),
        "*RTDC on the richer models.*".to_owned(),
        // The response's readings, and the section's conclusions among the Findings.
        sig(tr.delay_50_s),
        sig(tr.ringing.peak_over_step),
        sig(tr.winch_loaded_period_s),
        "**Beyond the reduced model, the cable's delay:** at 50 m".to_owned(),
        "**Beyond the reduced model, the closed loop:** at 20 m 1 of 1 winners".to_owned(),
        "makes the straight cable's g = x / L = 0.8 at 20 m".to_owned(),
    ] {
        assert!(md.contains(&v), "{v} not in the report");
    }
    // The figure of the planar-cable runs at the longest length: the one run, written and
    // embedded, its data beside.
    let f = s
        .planar_setup
        .as_ref()
        .unwrap()
        .runs_figure
        .as_ref()
        .unwrap();
    assert_eq!(
        (f.stem.as_str(), f.cable_length_m, f.runs.clone()),
        (
            "planar-cable-runs-20m",
            20.0,
            vec!["cable-20m RTDC".to_owned()]
        )
    );
    assert!(md.contains("![planar-cable-runs-20m](figures/planar-cable-runs-20m.svg)"));
    for file in [
        "planar-cable-runs-20m.svg",
        "planar-cable-runs-20m.csv",
        "planar-cable-runs-20m-shapes.csv",
    ] {
        assert!(dir.path().join(file).is_file(), "{file} not written");
    }
    let findings = &md[..md.find("## Inputs and choices").unwrap()];
    assert!(findings.contains("**Beyond the reduced model, the cable's delay:**"));
}
