//! Property: any `uncertainty` section either is refused by `check()` with a named field, or
//! every realisation `sample(k, s)` succeeds and lies inside its ranges. Never a panic, never a
//! NaN in a realised number.

use proptest::prelude::*;
use tautline_model::fixtures::load_scenario;
use tautline_model::scenario::ScenarioParams;
use tautline_model::scenario::uncertainty::{
    Distribution, DrydenSpec, GustParams, Quantities, TruncatedNormal, UncertaintyParams,
};

fn num() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -0.5f64..2.5,
        1 => proptest::num::f64::ANY,
        1 => Just(0.0),
        1 => Just(0.001),
    ]
}

/// Any distribution (mostly refused), or one around the nominal value `nom` (mostly accepted,
/// up to the quantity's own limits: the delay's step and tau_max, g > 0, m > 0).
fn dist(nom: f64) -> impl Strategy<Value = Distribution> {
    let w = 0.6 * nom.abs() + 0.05;
    prop_oneof![
        1 => (num(), num()).prop_map(|(a, b)| Distribution::Uniform([a, b])),
        1 => (num(), num(), num(), num()).prop_map(|(mean, sd, lo, hi)| Distribution::Normal(
            TruncatedNormal { mean, sd, lo, hi }
        )),
        1 => proptest::collection::vec(num(), 0..4).prop_map(Distribution::List),
        3 => (0.0..w, 0.0..w).prop_map(move |(a, b)| Distribution::Uniform([nom - a, nom + b])),
        3 => (0.0..w, 0.0..w, 0.0..w, 0.0..1.0f64).prop_map(move |(a, b, sd, m)| {
            Distribution::Normal(TruncatedNormal {
                mean: nom - a + m * (a + b),
                sd,
                lo: nom - a,
                hi: nom + b,
            })
        }),
        2 => proptest::collection::vec(-w..w, 0..4).prop_map(move |v| {
            Distribution::List(std::iter::once(nom).chain(v.into_iter().map(|d| nom + d)).collect())
        }),
    ]
}

/// The nominal value of each of [`KEYS`] in cable-20m.
const NOMINAL: [f64; 9] = [0.1, 1.4, 0.8, 1.0, 1.0, 0.2, 7.0, 0.5, 0.0];

fn pick() -> impl Strategy<Value = (usize, Distribution)> {
    (0usize..KEYS.len()).prop_flat_map(|k| (Just(k), dist(NOMINAL[k])))
}

const KEYS: [&str; 9] = [
    "plant.delay_s",
    "plant.mass_kg",
    "plant.drag_coefficient",
    "initial.x0_m",
    "coupling.offset",
    "coupling.sines[*].amplitude",
    "disturbance.components[0].offset",
    "disturbance.components[1].sines[0].amplitude",
    "disturbance.components[0].sines[*].phase_rad",
];

fn base() -> ScenarioParams {
    let mut p = load_scenario("cable-20m").unwrap().params().clone();
    // A short horizon keeps each case cheap (a gust table of 2 N + 1 points).
    p.time.horizon_s = 0.5;
    p.guub.t_max_s = 0.5;
    let nominal = [
        p.plant.delay_s,
        p.plant.mass_kg,
        p.plant.drag_coefficient,
        p.initial.x0_m,
        p.coupling.offset,
        p.coupling.sines[0].amplitude,
        p.disturbance.components[0].offset,
        p.disturbance.components[1].sines[0].amplitude,
        p.disturbance.components[0].sines[0].phase_rad,
    ];
    assert_eq!(nominal, NOMINAL);
    p
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn checked_sections_always_realise_inside_their_ranges(
        picks in proptest::collection::vec(pick(), 0..5),
        gust in proptest::option::of(prop_oneof![
            (num(), num(), num()),
            (0.0..3.0f64, 1.0..200.0f64, 0.5..20.0f64),
        ]),
        seed in any::<u64>(),
        index in any::<u64>(),
    ) {
        let mut p = base();
        let mut qs: Vec<(String, Distribution)> = Vec::new();
        for (k, d) in picks {
            if qs.iter().all(|(key, _)| key != KEYS[k]) {
                qs.push((KEYS[k].to_owned(), d));
            }
        }
        p.uncertainty = Some(UncertaintyParams {
            samples: None,
            quantities: Quantities(qs.clone()),
            gust: gust.map(|(s, l, v)| GustParams::Dryden(DrydenSpec {
                sigma_m_s: Some(s),
                length_m: Some(l),
                airspeed_m_s: v,
                altitude_m: None,
                intensity: None,
                mapping: None,
                knot_step_s: None,
            })),
        });
        let Ok(s) = p.check() else { return Ok(()) };
        for k in [index, index.wrapping_add(1)] {
            let r = s.sample(k, seed).expect("a checked section realises");
            prop_assert!(r.uncertainty().is_none());
            for q in s.uncertainty().unwrap().quantities() {
                let (lo, hi) = q.distribution.support();
                let v = match q.key.as_str() {
                    "plant.delay_s" => r.plant.delay_s,
                    "plant.mass_kg" => r.plant.mass_kg,
                    "plant.drag_coefficient" => r.plant.drag_coefficient,
                    "initial.x0_m" => r.initial.x0_m,
                    "coupling.offset" => r.coupling.offset,
                    "disturbance.components[0].offset" => r.disturbance.components[0].offset,
                    _ => continue,
                };
                prop_assert!(v.is_finite() && lo <= v && v <= hi, "{}: {v} not in [{lo}, {hi}]", q.key);
            }
            prop_assert!(r.g_lo() > 0.0);
            if let Some(g) = r.disturbance.component("gust") {
                let tab = g.table.as_ref().unwrap();
                prop_assert_eq!(tab.as_slice().len(), 2 * r.n_steps() + 1);
                prop_assert!(tab.as_slice().iter().all(|v| v.is_finite()));
            }
            prop_assert!(r.plant.delay_s <= r.controller_knowledge.tau_max_s);
        }
    }
}
