//! `tautline stability ... --delay-range LO,HI [--g-range LO,HI] [--margin RATE]`: the
//! `certificate` JSON contract, the verdicts on the `cable-20m` winners, the text, and exit code 2
//! naming the flag and the value on bad input.

mod common;

use common::{assert_fails, assert_ok, json_of, loop_args};

const RC_WINNER: &str =
    "18.530155413587387,13.892182343699655,10.353577929973191,1.350455085859656,0";
const RTDC_WINNER: &str = "6.002221064213644,1.127680525167323,0,413.70846574351214";

fn run(controller: &str, params: &str, extra: &[&str]) -> std::process::Output {
    common::run(&loop_args(
        "stability",
        "cable-20m",
        controller,
        params,
        extra,
    ))
}

fn json(controller: &str, params: &str, extra: &[&str]) -> serde_json::Value {
    json_of(&loop_args(
        "stability",
        "cable-20m",
        controller,
        params,
        &[extra, &["--json"]].concat(),
    ))
}

#[test]
fn the_certificate_has_exactly_the_contract_keys() {
    let v = json(
        "rc",
        RC_WINNER,
        &["--delay-range", "0.05,0.1", "--margin", "0"],
    );
    let c = v["certificate"].as_object().expect("certificate");
    let mut keys: Vec<&str> = c.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "at_g",
            "at_tau_s",
            "certified",
            "margin",
            "undecided",
            "worst_abscissa"
        ]
    );
    // Stable up to 0.103 s at g = 1: certified, nothing undecided.
    assert_eq!(c["certified"].as_bool(), Some(true));
    assert_eq!(c["margin"].as_f64(), Some(0.0));
    assert!(c["undecided"].as_array().unwrap().is_empty());
    let worst = c["worst_abscissa"].as_f64().unwrap();
    assert!(worst < 0.0, "{worst}");
    let t = c["at_tau_s"].as_f64().unwrap();
    assert!((0.05..=0.1).contains(&t), "{t}");
    // Without --g-range the box holds the scenario's g0 alone.
    assert_eq!(c["at_g"].as_f64(), Some(1.0));
    assert_eq!(
        v["certificate_evidence"]["no_crossing_proven"].as_bool(),
        Some(true)
    );
    // The rest of the report is unchanged.
    assert!(v["spectral_abscissa"].is_number());
}

#[test]
fn the_winners_are_not_certified_over_the_unknown_delay_box_and_the_margin_defaults_to_the_scenarios()
 {
    for (controller, params) in [("rc", RC_WINNER), ("rtdc", RTDC_WINNER)] {
        let v = json(controller, params, &["--delay-range", "0.05,0.2"]);
        let c = &v["certificate"];
        assert_eq!(c["certified"].as_bool(), Some(false), "{controller}");
        // cable-20m requires a decay rate of 0.1 1/s.
        assert_eq!(c["margin"].as_f64(), Some(0.1));
        assert!(c["worst_abscissa"].as_f64().unwrap() > 0.0);
        assert_eq!(c["at_tau_s"].as_f64(), Some(0.2));
        // A sure no: a witness, nothing undecided.
        assert!(c["undecided"].as_array().unwrap().is_empty());
        assert!(v["certificate_evidence"]["witness"].is_object());
    }
    // Without --delay-range there is no certificate.
    let v = json("rc", RC_WINNER, &[]);
    assert!(v.get("certificate").is_none());
}

#[test]
fn a_g_range_is_searched_and_the_text_says_what_is_sampled() {
    let search = [
        "--delay-range",
        "0.05,0.15",
        "--g-range",
        "0.8,1.2",
        "--margin",
        "0.02",
    ];
    let v = json("rtdc", "1,0.2,1,2", &search);
    let c = &v["certificate"];
    assert_eq!(c["certified"].as_bool(), Some(true), "{c}");
    let g = c["at_g"].as_f64().unwrap();
    assert!((0.8..=1.2).contains(&g), "{g}");
    let out = run("rtdc", "1,0.2,1,2", &search);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("certificate: tau in [0.05, 0.15] s, frozen g in [0.8, 1.2], decay rate >= 0.02 1/s: CERTIFIED"), "{text}");
    assert!(text.contains("not a proven maximum"), "{text}");
}

#[test]
fn bad_ranges_exit_2_naming_the_flag_and_the_value() {
    let cases: [(&str, &str, &[&str], &str); 10] = [
        (
            "rc",
            RC_WINNER,
            &["--delay-range", "0.2,0.1"],
            "--delay-range 0.2,0.1",
        ),
        (
            "rc",
            RC_WINNER,
            &["--delay-range", "-0.1,0.1"],
            "--delay-range -0.1,0.1",
        ),
        (
            "rc",
            RC_WINNER,
            &["--delay-range", "0.1,inf"],
            "--delay-range 0.1,inf",
        ),
        (
            "rc",
            RC_WINNER,
            &["--delay-range", "0.1"],
            "--delay-range 0.1",
        ),
        ("rc", RC_WINNER, &["--delay-range", "a,0.1"], "`a`"),
        // RTDC is designed for tau <= tau_max = 0.2 s.
        (
            "rtdc",
            RTDC_WINNER,
            &["--delay-range", "0.1,0.3"],
            "tau_max",
        ),
        (
            "rc",
            RC_WINNER,
            &["--delay-range", "0.05,0.1", "--g-range", "0,1"],
            "--g-range 0,1",
        ),
        (
            "rc",
            RC_WINNER,
            &["--delay-range", "0.05,0.1", "--g-range", "1.2,0.8"],
            "--g-range 1.2,0.8",
        ),
        (
            "rc",
            RC_WINNER,
            &["--delay-range", "0.05,0.1", "--margin", "-1"],
            "--margin -1",
        ),
        // --g-range needs --delay-range (clap's usage error, exit 2).
        ("rc", RC_WINNER, &["--g-range", "0.8,1.2"], "--delay-range"),
    ];
    for (controller, params, extra, needle) in cases {
        let o = run(controller, params, extra);
        assert_fails(&o, 2, &[needle], &format!("{extra:?}"));
        assert!(o.stdout.is_empty(), "{extra:?} printed a report");
    }
    // RC has no window: a delay beyond tau_max is fine.
    let o = run("rc", RC_WINNER, &["--delay-range", "0.05,0.3", "--json"]);
    assert_ok(&o, "rc beyond tau_max");
}
