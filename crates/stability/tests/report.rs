//! The JSON contract of `StabilityReport` and the SVG outputs.

mod common;

use common::worked::{RC, RTDC, paper_settings, worked};
use tautline_stability::{
    C64, LinearLoop, RootOptions, analyse, plot_roots, plot_stability_map, stability_map,
};

fn rtdc() -> LinearLoop {
    worked(RTDC)
}

#[test]
fn json_keys_are_the_contract() {
    let s = paper_settings(0.2).check().unwrap();
    let r = analyse(&rtdc(), &RootOptions::default(), Some(&s)).unwrap();
    let v = serde_json::to_value(&r).unwrap();
    for key in [
        "rightmost_roots",
        "spectral_abscissa",
        "stable",
        "delay_margin_s",
        "crossing_frequency_rad_s",
        "crossing_below_s",
        "crossing_above_s",
        "guub",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let first = &v["rightmost_roots"][0];
    assert_eq!(first.as_array().unwrap().len(), 2);
    assert_eq!(first[0].as_f64().unwrap(), r.spectral_abscissa);
    assert_eq!(v["stable"].as_bool(), Some(true));
    let g = &v["guub"];
    for key in ["penalty", "theta1", "theta2", "margins"] {
        assert!(g.get(key).is_some(), "missing guub.{key}");
    }
    let m = g["margins"].as_array().unwrap();
    assert_eq!(m.len(), 4);
    for (c, name) in m.iter().zip(["(14)", "(15)", "(16)", "(17)"]) {
        assert_eq!(c["name"], name);
        assert!(c["margin"].is_number() && c["holds"].is_boolean());
    }
    // RC: guub is null
    let rc = worked(RC);
    let v = serde_json::to_value(analyse(&rc, &RootOptions::default(), Some(&s)).unwrap()).unwrap();
    assert!(v["guub"].is_null());
}

#[test]
fn figures_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let lp = rtdc();
    let r = analyse(&lp, &RootOptions::default(), None).unwrap();
    let roots: Vec<C64> = r
        .rightmost_roots
        .iter()
        .map(|z| C64::new(z[0], z[1]))
        .collect();
    let p = dir.path().join("roots.svg");
    plot_roots(&p, &roots, "roots").unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("<svg") && text.len() > 1000);

    let opts = RootOptions {
        nodes: 16,
        ..RootOptions::default()
    };
    let map = stability_map(&lp, &opts, 0.6, 2.0, 7, 5).unwrap();
    assert_eq!(map.abscissa.len(), 5);
    assert!(map.abscissa.iter().all(|row| row.len() == 7));
    // the map agrees with the delay margin: at gain factor 1 (not on the grid exactly) the sign
    // flips between tau = 0.3 and 0.4 (delay margin 0.356 s)
    let near = stability_map(&lp, &opts, 0.4, 1.0 + 1e-9, 5, 2).unwrap();
    let row = &near.abscissa[1];
    assert!(row[3].unwrap() < 0.0 && row[4].unwrap() > 0.0, "{row:?}");
    let p = dir.path().join("map.svg");
    plot_stability_map(&p, &map, Some((0.1, 1.0)), "map").unwrap();
    assert!(std::fs::read_to_string(&p).unwrap().contains("<svg"));
    assert!(stability_map(&lp, &opts, -1.0, 2.0, 7, 5).is_err());
}
