//! The `uncertainty` section: nominal files unchanged, realisations valid and keyed by
//! `(seed, index, quantity)`, degenerate ranges giving the nominal scenario bit for bit, the
//! Dryden gust through the whole pipeline, and every bad input refused naming its field.

use std::path::Path;

use tautline_model::fixtures::{self, load_scenario, parse_json};
use tautline_model::scenario::uncertainty::{GUST_COMPONENT, Target};
use tautline_model::scenario::{Scenario, ScenarioParams};
use tautline_model::{FixtureError, SignalTable};

fn params(name: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(fixtures::resolve_scenario(name)).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn load(v: &serde_json::Value) -> Result<Scenario, FixtureError> {
    let p: ScenarioParams = parse_json(&v.to_string(), Path::new("test.json"))?;
    p.check().map_err(|error| FixtureError::Invalid {
        path: "test.json".into(),
        error,
    })
}

/// cable-20m with the given `uncertainty` section.
fn with_uncertainty(u: serde_json::Value) -> serde_json::Value {
    let mut v = params("cable-20m");
    v["uncertainty"] = u;
    v
}

#[test]
fn files_without_the_section_are_nominal_and_sample_to_themselves() {
    for name in ["cable-20m", "table2"] {
        let s = load_scenario(name).unwrap();
        assert!(s.uncertainty().is_none() && s.uncertainty.is_none());
        assert_eq!(s.sample(7, 617).unwrap(), s);
        assert_eq!(s.nominal(), s);
        // No table anywhere: the signals are the files' offsets and sines.
        assert!(s.disturbance_signal().table.is_none() && s.coupling.table.is_none());
        // Writing the parameters back gives no `uncertainty` key (the files stay as they are).
        let back = serde_json::to_value(s.params()).unwrap();
        assert!(back.get("uncertainty").is_none());
    }
}

#[test]
fn the_unknown_delay_fixture_realises_inside_its_ranges() {
    let s = load_scenario("unknown-delay").unwrap();
    let u = s.uncertainty().unwrap();
    assert_eq!(u.samples(), Some(16));
    // 4 scalars + one phase for each of the two components' single sine.
    assert_eq!(u.quantities().len(), 6);
    let g = u.gust().unwrap();
    // The intensity from the mean wind (see the_gust_intensity_follows_the_mean_wind_or_its_name).
    assert_eq!(g.airspeed_m_s, 6.3258);
    assert!((g.sigma_m_s - 0.91466).abs() < 1e-4 && (g.length_m - 116.06).abs() < 0.01);
    // The nominal scenario is cable-20m's numbers.
    let c20 = load_scenario("cable-20m").unwrap();
    assert_eq!(s.plant, c20.plant);
    assert_eq!(s.coupling, c20.coupling);
    assert_eq!(s.disturbance, c20.disturbance);

    let n_points = 2 * s.n_steps() + 1;
    let mut delays = Vec::new();
    for k in 0..16 {
        let r = s.sample(k, 617).unwrap();
        assert!(r.uncertainty().is_none() && r.uncertainty.is_none());
        assert!(
            (0.05..=0.2).contains(&r.plant.delay_s),
            "{}",
            r.plant.delay_s
        );
        assert!(r.plant.delay_s <= r.controller_knowledge.tau_max_s);
        assert!((1.26..=1.54).contains(&r.plant.mass_kg));
        assert!((0.64..=0.96).contains(&r.plant.drag_coefficient));
        assert!((0.9..=1.1).contains(&r.coupling.offset));
        assert!(r.g_lo() >= 0.7 - 1e-15);
        for comp in &r.disturbance.components[..2] {
            let ph = comp.sines[0].phase_rad;
            assert!((0.0..std::f64::consts::TAU).contains(&ph), "{ph}");
        }
        // Untouched numbers stay nominal.
        assert_eq!(r.coupling.sines, c20.coupling.sines);
        assert_eq!(r.disturbance.components[0].offset, 7.0);
        assert_eq!(r.initial, c20.initial);
        // The gust is the third component, tabulated on the stage grid.
        let gust = r.disturbance.component(GUST_COMPONENT).unwrap();
        let tab = gust.table.as_ref().unwrap();
        assert_eq!(tab.as_slice().len(), n_points);
        assert_eq!(tab.step_s(), r.time.step_s);
        assert!(tab.as_slice().iter().all(|v| v.is_finite()));
        delays.push(r.plant.delay_s);
    }
    // Drawn delays are on the step grid (whole milliseconds here: the lane kernel's delays),
    // and sixteen draws over 151 grid points are not all equal.
    for d in &delays {
        let k = (d / 0.001).round();
        assert_eq!(*d, k * 0.001, "{d} is not a multiple of the step");
    }
    delays.sort_by(f64::total_cmp);
    delays.dedup();
    assert!(delays.len() > 8, "{delays:?}");
}

#[test]
fn sample_k_is_the_same_whatever_was_drawn_before() {
    let s = load_scenario("unknown-delay").unwrap();
    let alone = s.sample(7, 617).unwrap();
    let mut after = None;
    for k in 0..=7 {
        after = Some(s.sample(k, 617).unwrap());
    }
    assert_eq!(after.unwrap(), alone);
    // In reverse order, from another clone, in another thread.
    let s2 = s.clone();
    let threaded = std::thread::spawn(move || {
        let mut last = None;
        for k in (0..=7).rev() {
            last = Some(s2.sample(k, 617).unwrap());
        }
        last.unwrap()
    })
    .join()
    .unwrap();
    assert_eq!(threaded.disturbance, s.sample(0, 617).unwrap().disturbance);
    assert_ne!(alone.plant.delay_s, s.sample(8, 617).unwrap().plant.delay_s);
    assert_ne!(alone.plant.delay_s, s.sample(7, 618).unwrap().plant.delay_s);
}

#[test]
fn a_quantity_draws_the_same_whatever_else_the_file_lists() {
    // Keyed by path: reordering the keys, dropping others, or adding a gust leaves a quantity's
    // draw unchanged; writing `[0]` for `[*]` (one sine) too.
    let full = load_scenario("unknown-delay").unwrap();
    let only_delay = load(&with_uncertainty(serde_json::json!({
        "quantities": {
            "disturbance.components[1].sines[0].phase_rad": {"uniform": [0.0, std::f64::consts::TAU]},
            "plant.delay_s": {"uniform": [0.05, 0.2]}
        }
    })))
    .unwrap();
    for k in [0, 3, 11] {
        let a = full.sample(k, 5).unwrap();
        let b = only_delay.sample(k, 5).unwrap();
        assert_eq!(a.plant.delay_s, b.plant.delay_s);
        assert_eq!(
            a.disturbance.components[1].sines[0].phase_rad,
            b.disturbance.components[1].sines[0].phase_rad
        );
        assert_eq!(b.plant.mass_kg, 1.4);
        assert!(b.disturbance.component(GUST_COMPONENT).is_none());
    }
}

#[test]
fn degenerate_ranges_realise_the_nominal_scenario_bit_for_bit() {
    let tau: f64 = 0.1;
    let s = load(&with_uncertainty(serde_json::json!({
        "samples": 3,
        "quantities": {
            "plant.delay_s": {"uniform": [tau, tau]},
            "plant.mass_kg": {"normal": {"mean": 1.4, "sd": 0.0, "lo": 1.0, "hi": 2.0}},
            "plant.drag_coefficient": {"list": [0.8]},
            "initial.x0_m": {"uniform": [1.0, 1.0]},
            "coupling.offset": {"uniform": [1.0, 1.0]},
            "coupling.sines[*].amplitude": {"list": [0.2]},
            "disturbance.components[0].offset": {"uniform": [7.0, 7.0]},
            "disturbance.components[0].sines[0].amplitude": {"uniform": [1.0, 1.0]},
            "disturbance.components[1].sines[*].phase_rad": {"uniform": [0.0, 0.0]}
        }
    })))
    .unwrap();
    assert_eq!(s.uncertainty().unwrap().quantities().len(), 9);
    let nominal = load_scenario("cable-20m").unwrap();
    assert_eq!(s.nominal(), nominal);
    for (k, seed) in [(0, 0), (1, 617), (u64::MAX, u64::MAX)] {
        let r = s.sample(k, seed).unwrap();
        assert_eq!(r, nominal, "sample {k} seed {seed}");
        assert_eq!(r.plant.delay_s.to_bits(), tau.to_bits());
        // The tabulated signals are the same bits as the nominal ones.
        let (h, n) = (r.time.step_s, r.n_steps());
        assert_eq!(
            r.disturbance_signal().tabulate(h, n),
            nominal.disturbance_signal().tabulate(h, n)
        );
    }
}

/// The realised gust's acceleration at t = 0 and t = 1 s (stage points 0 and 2000, h / 2 = 0.5 ms
/// apart) in samples `0..m` of seed 99.
fn gust_at_0_and_1_s(s: &Scenario, m: usize) -> (Vec<f64>, Vec<f64>) {
    (0..m as u64)
        .map(|idx| {
            let r = s.sample(idx, 99).unwrap();
            let d = r.disturbance.component(GUST_COMPONENT).unwrap();
            let tab = d.table.as_ref().unwrap().as_slice();
            (tab[0], tab[2000])
        })
        .unzip()
}

#[test]
fn the_realised_gust_has_the_dryden_variance_across_samples() {
    // Only a gust (no other uncertainty), linearised: its acceleration is k u_g with k = 2 c V. Across
    // M = 3000 independent samples, the value at a fixed stage point is N(0, (k sigma)^2)
    // (stationary start), so its sample variance has relative sd sqrt(2 / M) = 2.6 %: bound
    // 5 sd = 13 %. Two points 1 s apart are correlated by exp(-V / L) (Dryden's R(1 s) /
    // sigma^2): the sample correlation has sd (1 - r^2) / sqrt(M) = 0.002; bound 5 sd.
    let s = load(&with_uncertainty(serde_json::json!({
        "gust": {"dryden": {"sigma_m_s": 1.2, "length_m": 30.0, "airspeed_m_s": 6.0, "mapping": "linear"}}
    })))
    .unwrap();
    let k = 2.0 * s.plant.c_per_m() * 6.0;
    let want = (k * 1.2_f64).powi(2);
    let m = 3000;
    let (a, b) = gust_at_0_and_1_s(&s, m);
    let var = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
    let bound = 5.0 * (2.0 / m as f64).sqrt();
    for (x, at) in [(&a, "t = 0"), (&b, "t = 1 s")] {
        let rel = var(x) / want - 1.0;
        eprintln!("{at}: variance / (2 c V sigma)^2 - 1 = {rel:.4} (bound {bound:.4})");
        assert!(
            rel.abs() < bound,
            "{at}: variance off by {rel} (bound {bound})"
        );
    }
    let r_want = (-6.0_f64 / 30.0).exp();
    let r =
        a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() / m as f64 / (var(&a) * var(&b)).sqrt();
    let r_bound = 5.0 * (1.0 - r_want * r_want) / (m as f64).sqrt();
    eprintln!("corr(t = 0, t = 1 s) = {r:.4}, exp(-V / L) = {r_want:.4} (bound {r_bound:.4})");
    assert!((r - r_want).abs() < r_bound, "corr {r} vs {r_want}");
}

/// The quadratic mapping across samples: `a = c (2 W u + u^2)` for `W + u > 0` (here
/// `W / sigma = 5`, so `W + u < 0` has probability 3e-7 and is left out of the closed forms).
/// With `u ~ N(0, sigma^2)`: mean `c sigma^2`, variance `c^2 (4 W^2 sigma^2 + 2 sigma^4)`, and two
/// points with gust correlation `rho` are correlated by
/// `(4 W^2 sigma^2 rho + 2 sigma^4 rho^2) / (4 W^2 sigma^2 + 2 sigma^4)`. Bounds: 5 sd of the
/// sample mean (`sd / sqrt(M)`), of the variance (the fourth moment of a nearly Gaussian
/// variable: `sqrt(2 / M)` relative, widened by 1.5 for the `u^2` part's excess kurtosis) and of
/// the correlation (`(1 - r^2) / sqrt(M)`).
#[test]
fn the_quadratic_gust_has_its_closed_form_moments_across_samples() {
    let (sigma, w, l) = (1.2_f64, 6.0_f64, 30.0_f64);
    let s = load(&with_uncertainty(serde_json::json!({
        "gust": {"dryden": {"sigma_m_s": sigma, "length_m": l, "airspeed_m_s": w}}
    })))
    .unwrap();
    let c = s.plant.c_per_m();
    let m = 3000;
    let (a, b) = gust_at_0_and_1_s(&s, m);
    let (s2, s4) = (sigma * sigma, sigma.powi(4));
    let mean_want = c * s2;
    let var_want = c * c * (4.0 * w * w * s2 + 2.0 * s4);
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let var = |x: &[f64]| {
        let mu = mean(x);
        x.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / x.len() as f64
    };
    for (x, at) in [(&a, "t = 0"), (&b, "t = 1 s")] {
        let mb = 5.0 * var_want.sqrt() / (m as f64).sqrt();
        assert!(
            (mean(x) - mean_want).abs() < mb,
            "{at}: mean {} vs {mean_want}",
            mean(x)
        );
        let rel = var(x) / var_want - 1.0;
        let vb = 1.5 * 5.0 * (2.0 / m as f64).sqrt();
        eprintln!(
            "{at}: mean {:.5} vs {mean_want:.5}; variance rel {rel:.4} (bound {vb:.4})",
            mean(x)
        );
        assert!(rel.abs() < vb, "{at}: variance off by {rel}");
    }
    let rho = (-w / l).exp();
    let r_want = (4.0 * w * w * s2 * rho + 2.0 * s4 * rho * rho) / (4.0 * w * w * s2 + 2.0 * s4);
    let (ma, mb) = (mean(&a), mean(&b));
    let cov = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - ma) * (y - mb))
        .sum::<f64>()
        / m as f64;
    let r = cov / (var(&a) * var(&b)).sqrt();
    let r_bound = 5.0 * (1.0 - r_want * r_want) / (m as f64).sqrt();
    eprintln!("corr {r:.4} vs {r_want:.4} (bound {r_bound:.4})");
    assert!((r - r_want).abs() < r_bound, "corr {r} vs {r_want}");
}

/// The quadratic push is exactly 0 without a gust, follows the sign of the relative wind, and the
/// linear mapping is the drag slope times `u_g`; `sigma = 0` realises the nominal disturbance bit
/// for bit.
#[test]
fn the_push_follows_the_relative_wind() {
    use tautline_model::DrydenParams;
    use tautline_model::drag::DragForm;
    use tautline_model::scenario::uncertainty::{Gust, GustMapping};
    let (c, w) = (0.174929, 6.3258);
    let g = |mapping| Gust {
        dryden: DrydenParams {
            sigma_m_s: 1.0,
            length_m: 116.0,
            airspeed_m_s: w,
        },
        mapping,
        intensity: None,
        knot_stride: 1,
    };
    let q = g(GustMapping::Quadratic);
    assert_eq!(q.accel(DragForm::Signed, c, 0.0), 0.0);
    for u in [-12.0, -6.4, -6.3, -3.3, -1.0, 0.5, 4.0] {
        let total = c * w * w + q.accel(DragForm::Signed, c, u);
        assert_eq!(total.signum(), (w + u).signum(), "u = {u}: push {total}");
        assert!((total - c * (w + u) * (w + u).abs()).abs() < 1e-12);
    }
    let lin = g(GustMapping::Linear);
    assert_eq!(lin.accel(DragForm::Signed, c, -3.3), 2.0 * c * w * -3.3);
    // The linear push 7 + 2 c W u turns negative where the relative wind still blows downwind.
    assert!(c * w * w + lin.accel(DragForm::Signed, c, -3.5) < 0.0 && w - 3.5 > 0.0);

    let with_gust = load(&with_uncertainty(serde_json::json!({
        "gust": {"dryden": {"sigma_m_s": 0.0, "length_m": 30.0, "airspeed_m_s": 6.0}}
    })))
    .unwrap();
    let r = with_gust.sample(3, 617).unwrap();
    let none = with_gust.nominal();
    let h = r.time.step_s;
    let n = r.n_steps();
    let d_r = SignalTable::new(&r.disturbance_signal(), h, n);
    let d_n = SignalTable::new(&none.disturbance_signal(), h, n);
    for (a, b) in d_r.as_slice().iter().zip(d_n.as_slice()) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
}

/// The intensity: the low-altitude model from the mean wind by the log profile, or a named one;
/// bad values named.
#[test]
fn the_gust_intensity_follows_the_mean_wind_or_its_name() {
    use tautline_model::scenario::uncertainty::{GustIntensity, low_altitude_dryden};
    let s = load_scenario("unknown-delay").unwrap();
    let g = s.uncertainty().unwrap().gust_model().unwrap();
    let (i, w20) = g.intensity.unwrap();
    assert_eq!(i, GustIntensity::FromMeanWind);
    // W20 = W ln(20 / 0.15) / ln(65.62 / 0.15) = 5.0899 m/s; sigma_u 0.9147 m/s, L_u 116.06 m.
    assert!((w20 - 5.0899).abs() < 1e-4, "{w20}");
    assert!(
        (g.dryden.sigma_m_s - 0.91466).abs() < 1e-4,
        "{}",
        g.dryden.sigma_m_s
    );
    assert!(
        (g.dryden.length_m - 116.06).abs() < 0.01,
        "{}",
        g.dryden.length_m
    );
    // MIL-HDBK-1797 moderate at 20 m: W20 = 30 kn gives 2.77 m/s (`unknown-delay-linear`'s).
    let (sm, lm) = low_altitude_dryden(GustIntensity::Moderate.w20_m_s(6.0, 20.0), 20.0);
    assert!(
        (sm - 2.77).abs() < 0.01 && (lm - 116.06).abs() < 0.01,
        "{sm} {lm}"
    );
    let named = load(&with_uncertainty(serde_json::json!({
        "gust": {"dryden": {"airspeed_m_s": 6.0, "altitude_m": 20.0, "intensity": "severe"}}
    })))
    .unwrap();
    let gs = named.uncertainty().unwrap().gust().unwrap().sigma_m_s;
    assert!((gs - 1.5 * 2.77).abs() < 0.02, "{gs}");
    for (section, field) in [
        (
            serde_json::json!({"gust": {"dryden": {"airspeed_m_s": 6.0, "altitude_m": 20.0, "intensity": "gale"}}}),
            "intensity",
        ),
        (
            serde_json::json!({"gust": {"dryden": {"airspeed_m_s": 6.0, "altitude_m": 20.0, "mapping": "cubic"}}}),
            "mapping",
        ),
        (
            serde_json::json!({"gust": {"dryden": {"airspeed_m_s": 0.0, "altitude_m": 20.0}}}),
            "uncertainty.gust.dryden.airspeed_m_s",
        ),
        (
            serde_json::json!({"gust": {"dryden": {"airspeed_m_s": -1.0, "altitude_m": 20.0}}}),
            "uncertainty.gust.dryden.airspeed_m_s",
        ),
        (
            serde_json::json!({"gust": {"dryden": {"airspeed_m_s": 6.0, "altitude_m": 1000.0}}}),
            "uncertainty.gust.dryden.altitude_m",
        ),
        (
            serde_json::json!({"gust": {"dryden": {"airspeed_m_s": 6.0}}}),
            "uncertainty.gust.dryden.altitude_m",
        ),
        (
            serde_json::json!({"gust": {"dryden": {"airspeed_m_s": 6.0, "sigma_m_s": 1.0, "length_m": 9.0, "intensity": "light"}}}),
            "uncertainty.gust.dryden.intensity",
        ),
    ] {
        let e = load(&with_uncertainty(section.clone()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{section}: {e}");
    }
}

#[test]
fn the_gust_enters_the_disturbance_on_and_off_the_stage_grid() {
    let s = load_scenario("unknown-delay").unwrap();
    let r = s.sample(2, 617).unwrap();
    let (h, n) = (r.time.step_s, r.n_steps());
    let d = r.disturbance_signal();
    let gust = d.table.clone().unwrap();
    let smooth = tautline_model::Signal {
        table: None,
        ..d.clone()
    };
    let tab = SignalTable::new(&d, h, n);
    // On the grid: the smooth part plus the stored gust point, exactly.
    for i in [0usize, 1, 2, 777, 2 * n] {
        let t = i as f64 * 0.5 * h;
        assert_eq!(tab.as_slice()[i], smooth.value(t) + gust.as_slice()[i]);
    }
    // Off the grid: linear between the neighbouring stage points (to rounding, 1e-12 m/s^2).
    let i = 1234usize;
    for frac in [0.25, 0.5, 0.9] {
        let t = (i as f64 + frac) * 0.5 * h;
        let lin = gust.as_slice()[i] + frac * (gust.as_slice()[i + 1] - gust.as_slice()[i]);
        assert!((d.value(t) - (smooth.value(t) + lin)).abs() < 1e-12);
    }
    // Held past the end.
    assert_eq!(gust.value(1e9), *gust.as_slice().last().unwrap());
    // The disturbance's bounds include the gust's extremes.
    assert!(d.upper_bound() >= tab.as_slice().iter().copied().fold(f64::MIN, f64::max));
    assert!(d.lower_bound() <= tab.as_slice().iter().copied().fold(f64::MAX, f64::min));
}

#[test]
fn the_section_round_trips_through_json() {
    let s = load_scenario("unknown-delay").unwrap();
    let text = serde_json::to_string(s.params()).unwrap();
    let back: ScenarioParams = parse_json(&text, Path::new("x.json")).unwrap();
    assert_eq!(&back, s.params());
    let q = s.uncertainty().unwrap().quantity(Target::DelayS).unwrap();
    assert_eq!(q.key, "plant.delay_s");
}

/// A bad section: an `Invalid` or `Parse` error naming `field` whose text contains `needle`.
fn refused(u: serde_json::Value, field: &str, needle: &str) {
    let err = load(&with_uncertainty(u)).unwrap_err();
    let text = err.to_string();
    assert_eq!(err.field(), Some(field), "{text}");
    assert!(text.contains(needle), "{text:?} lacks {needle:?}");
}

#[test]
fn bad_sections_are_refused_naming_the_field_and_the_value() {
    use serde_json::json;
    let q = |key: &str, d: serde_json::Value| json!({ "quantities": { key: d } });
    refused(
        q("plant.mass_kg", json!({"uniform": [1.5, 1.3]})),
        "uncertainty.quantities.plant.mass_kg.uniform",
        "[1.5, 1.3] must satisfy lo <= hi",
    );
    refused(
        q(
            "plant.mass_kg",
            json!({"normal": {"mean": 1.4, "sd": -0.1, "lo": 1.0, "hi": 2.0}}),
        ),
        "uncertainty.quantities.plant.mass_kg.normal.sd",
        "-0.1 must be >= 0",
    );
    refused(
        q(
            "plant.mass_kg",
            json!({"normal": {"mean": 3.0, "sd": 0.1, "lo": 1.0, "hi": 2.0}}),
        ),
        "uncertainty.quantities.plant.mass_kg.normal.mean",
        "3 must lie in [lo, hi]",
    );
    refused(
        q("plant.delay_s", json!({"uniform": [0.05, 0.3]})),
        "uncertainty.quantities.plant.delay_s",
        "hi = 0.3 must be <= controller_knowledge.tau_max_s = 0.2",
    );
    refused(
        q("plant.delay_s", json!({"uniform": [0.0005, 0.2]})),
        "uncertainty.quantities.plant.delay_s",
        "lo = 0.0005 must be at least one step",
    );
    // A delay range strictly between two steps: drawn delays are moved to the grid.
    let mut off = params("cable-20m");
    off["plant"]["delay_s"] = json!(0.1004);
    off["uncertainty"] = q("plant.delay_s", json!({"uniform": [0.1002, 0.1008]}));
    let err = load(&off).unwrap_err();
    assert_eq!(err.field(), Some("uncertainty.quantities.plant.delay_s"));
    assert!(
        err.to_string()
            .contains("[0.1002, 0.1008] must contain a multiple of time.step_s"),
        "{err}"
    );
    // A point off the grid is kept (nothing is drawn), as is a list.
    off["uncertainty"] = q("plant.delay_s", json!({"uniform": [0.1004, 0.1004]}));
    assert_eq!(
        load(&off).unwrap().sample(3, 1).unwrap().plant.delay_s,
        0.1004
    );
    off["uncertainty"] = q("plant.delay_s", json!({"list": [0.1004]}));
    assert_eq!(
        load(&off).unwrap().sample(3, 1).unwrap().plant.delay_s,
        0.1004
    );
    refused(
        q("coupling.offset", json!({"uniform": [0.1, 1.1]})),
        "uncertainty.quantities.coupling.offset",
        "least g_lo = -0.1",
    );
    refused(
        q("coupling.sines[0].amplitude", json!({"list": [0.2, -1.5]})),
        "uncertainty.quantities.coupling.sines[0].amplitude",
        "Assumption 5",
    );
    refused(
        q("plant.mass_kg", json!({"uniform": [-1.0, 2.0]})),
        "uncertainty.quantities.plant.mass_kg",
        "lo = -1 must be > 0",
    );
    refused(
        q("plant.mass_kg", json!({"uniform": [2.0, 3.0]})),
        "uncertainty.quantities.plant.mass_kg",
        "must contain the nominal value plant.mass_kg = 1.4",
    );
    refused(
        q("plant.area_m2", json!({"uniform": [0.4, 0.6]})),
        "uncertainty.quantities.plant.area_m2",
        "\"plant.area_m2\" is not an uncertain quantity",
    );
    refused(
        q(
            "disturbance.components[5].offset",
            json!({"uniform": [6.0, 8.0]}),
        ),
        "uncertainty.quantities.disturbance.components[5].offset",
        "names component 5; the scenario has 2",
    );
    refused(
        q(
            "coupling.sines[3].amplitude",
            json!({"uniform": [0.1, 0.3]}),
        ),
        "uncertainty.quantities.coupling.sines[3].amplitude",
        "names sine 3; the signal has 1",
    );
    refused(
        q("initial.x0_m", json!({"list": []})),
        "uncertainty.quantities.initial.x0_m.list",
        "[] must not be empty",
    );
    refused(
        json!({"samples": 0}),
        "uncertainty.samples",
        "0 must be in [1, 1000000]",
    );
    refused(
        json!({"gust": {"dryden": {"sigma_m_s": -1.0, "length_m": 100.0, "airspeed_m_s": 6.0}}}),
        "uncertainty.gust.dryden.sigma_m_s",
        "-1 must be >= 0",
    );
    refused(
        json!({"gust": {"dryden": {"sigma_m_s": 1.0, "length_m": 0.0, "airspeed_m_s": 6.0}}}),
        "uncertainty.gust.dryden.length_m",
        "0 must be > 0",
    );
    refused(
        json!({"gust": {"dryden": {"sigma_m_s": 1e271, "length_m": 2.4, "airspeed_m_s": 6.0}}}),
        "uncertainty.gust.dryden.sigma_m_s",
        "1e271 must be at most 100 (a physical bound of the gust model)",
    );
    refused(
        json!({"gust": {"dryden": {"sigma_m_s": 1.0, "length_m": 100.0, "airspeed_m_s": 400.0}}}),
        "uncertainty.gust.dryden.airspeed_m_s",
        "400 must be at most 343 (a physical bound of the gust model)",
    );
    refused(
        json!({"quantities": {
            "disturbance.components[0].sines[*].phase_rad": {"uniform": [0.0, 1.0]},
            "disturbance.components[0].sines[0].phase_rad": {"uniform": [0.0, 2.0]}
        }}),
        "uncertainty.quantities.disturbance.components[0].sines[0].phase_rad",
        "which \"disturbance.components[0].sines[*].phase_rad\" sets already",
    );

    // Parse errors name the field too: an unknown distribution, an unknown field, a key twice.
    refused(
        q("plant.mass_kg", json!({"beta": [1.0, 2.0]})),
        "uncertainty.quantities.plant.mass_kg",
        "unknown variant `beta`, expected one of `uniform`, `normal`, `list`",
    );
    refused(
        json!({"quantities": {}, "seed": 3}),
        "uncertainty.seed",
        "unknown field `seed`",
    );
    refused(
        json!({"gust": {"von_karman": {}}}),
        "uncertainty.gust",
        "unknown variant `von_karman`",
    );
    let mut v = params("cable-20m");
    v["uncertainty"] = json!({});
    let text = v.to_string().replace(
        "\"uncertainty\":{}",
        "\"uncertainty\":{\"quantities\":{\"plant.mass_kg\":{\"list\":[1.4]},\"plant.mass_kg\":{\"list\":[1.5]}}}",
    );
    let err = parse_json::<ScenarioParams>(&text, Path::new("t.json")).unwrap_err();
    assert!(
        err.to_string()
            .contains("the quantity \"plant.mass_kg\" is given twice"),
        "{err}"
    );
}

#[test]
fn a_gust_on_a_horizon_past_its_table_limit_is_refused_before_allocating() {
    let mut v = with_uncertainty(serde_json::json!({
        "gust": {"dryden": {"sigma_m_s": 1.0, "length_m": 100.0, "airspeed_m_s": 6.0}}
    }));
    // 2^24 + 1 steps of 1 ms.
    v["time"]["horizon_s"] = serde_json::json!(16_777.217);
    v["guub"]["t_max_s"] = serde_json::json!(16_777.217);
    let err = load(&v).unwrap_err();
    assert_eq!(err.field(), Some("uncertainty.gust"), "{err}");
    assert!(err.to_string().contains("16777217 steps"), "{err}");
    v["time"]["horizon_s"] = serde_json::json!(16_777.216);
    assert!(load(&v).is_ok());
}

#[test]
fn a_gust_needs_its_component_name_free() {
    let mut v = with_uncertainty(serde_json::json!({
        "gust": {"dryden": {"sigma_m_s": 1.0, "length_m": 100.0, "airspeed_m_s": 6.0}}
    }));
    v["disturbance"]["components"][1]["name"] = serde_json::json!("gust");
    let err = load(&v).unwrap_err();
    assert_eq!(err.field(), Some("uncertainty.gust"), "{err}");
}

/// The gust's knot spacing: absent, the most whole half-steps within 10 ms (and the horizon), at
/// least one, so every grid that was valid stays valid; given, a whole number of half-steps
/// within the horizon, else exit-2 material naming the field and the value.
#[test]
fn the_knot_spacing_defaults_to_the_grid_and_is_checked_when_given() {
    let gust = |knot: Option<f64>| {
        let mut d = serde_json::json!({"airspeed_m_s": 6.0, "sigma_m_s": 1.0, "length_m": 100.0});
        if let Some(k) = knot {
            d["knot_step_s"] = serde_json::json!(k);
        }
        serde_json::json!({"gust": {"dryden": d}})
    };
    let stride = |v: &serde_json::Value| {
        load(v)
            .unwrap()
            .uncertainty()
            .unwrap()
            .gust_model()
            .unwrap()
            .knot_stride
    };
    // cable-20m's 1 ms step: 20 half-steps in 10 ms.
    assert_eq!(stride(&with_uncertainty(gust(None))), 20);
    assert_eq!(stride(&with_uncertainty(gust(Some(0.0005)))), 1);
    assert_eq!(stride(&with_uncertainty(gust(Some(0.05)))), 100);
    // Steps the default does not divide, or coarser than it: still valid, a whole stride.
    for (step, delay, tau_max, want) in [
        (0.003, 0.099, 0.198, 6usize),
        (0.0015, 0.099, 0.198, 13),
        (0.05, 0.1, 0.2, 1),
    ] {
        let mut v = with_uncertainty(gust(None));
        v["time"]["step_s"] = serde_json::json!(step);
        v["time"]["horizon_s"] = serde_json::json!(9.0);
        v["plant"]["delay_s"] = serde_json::json!(delay);
        v["controller_knowledge"]["tau_max_s"] = serde_json::json!(tau_max);
        assert_eq!(stride(&v), want, "step {step}");
    }
    for bad in [0.0007, 0.0, -0.01, 11.0] {
        let e = load(&with_uncertainty(gust(Some(bad))))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("uncertainty.gust.dryden.knot_step_s"),
            "{bad}: {e}"
        );
    }
}

/// The initial state against the simulation's divergence bound, when the file is checked: a
/// nominal `initial.x0_m` or `v0_m_s` past 1e9, or a drawn `initial.x0_m` range reaching past it,
/// is refused naming the field and the value (no command starts and fails later).
#[test]
fn the_initial_state_is_held_to_the_divergence_bound_at_the_check() {
    use tautline_model::scenario::INITIAL_STATE_BOUND;
    assert_eq!(INITIAL_STATE_BOUND, 1e9);
    for (field, v) in [("x0_m", 2e9), ("v0_m_s", -1.5e9)] {
        let mut p = params("cable-20m");
        p["initial"][field] = serde_json::json!(v);
        let e = load(&p).unwrap_err().to_string();
        assert!(
            e.contains(&format!("initial.{field}")) && e.contains("1000000000"),
            "{e}"
        );
    }
    let drawn = |lo: f64, hi: f64| {
        load(&with_uncertainty(serde_json::json!({
            "quantities": { "initial.x0_m": {"uniform": [lo, hi]} }
        })))
    };
    assert!(drawn(-1e9, 1e9).is_ok());
    for (lo, hi) in [(0.0, 2e9), (-3e9, 1.0)] {
        let e = drawn(lo, hi).unwrap_err().to_string();
        assert!(
            e.contains("initial.x0_m") && e.contains("1000000000"),
            "[{lo}, {hi}]: {e}"
        );
    }
}
