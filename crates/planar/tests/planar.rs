//! The planar model against the reduced model (4): with the altitude held and the cable massless
//! and stiff (the straight cable), eq. (3)'s x channel is (4) with g = x / sqrt(x^2 + y^2).

mod common;

use tautline_control::{ControllerKind, EvalOptions, Evaluator, InputLimit, Rtdc};
use tautline_dynamics::{Recorder, Simulation, ZeroHistory};
use tautline_model::signal::{Signal, StageSeries};
use tautline_planar::{Channel, Model, PlanarSetup};

fn setup(model: Model, length_m: f64) -> PlanarSetup {
    common::cable_20m_on(model, common::tether_at(length_m))
}

#[test]
fn planar_with_the_altitude_held_is_the_reduced_model_with_the_emerging_g() {
    let s = setup(Model::Planar, 20.0);
    let ev = s.evaluator();
    let scenario = ev.scenario().clone();
    let h = scenario.time.step_s;
    let spec = ControllerKind::Rtdc.spec(&[5.0, 1.0, 1.0, 200.0]).unwrap();
    let p = match spec {
        tautline_control::ControllerSpec::Rtdc(p) => p,
        _ => unreachable!(),
    };
    let limit = InputLimit::from_bounds(scenario.input_bounds_m_s2());
    let ctrl = Channel(Rtdc::new(p, scenario.initial.setpoint_m, limit, h));
    let plant = s.planar_plant(true);
    let y0 = ev.initial_state();
    let mut rec = Recorder::<5, 2>::with_capacity(scenario.n_steps() + 1);
    let Simulation::Continuous(sim) = ev.simulation() else {
        panic!("continuous")
    };
    let mut ws = ev.workspace();
    let r = sim.run(
        &mut ws,
        &plant,
        &ctrl,
        [y0[0], y0[1], 0.0, 0.0, 0.0],
        &ZeroHistory,
        &mut rec,
    );
    assert_eq!(r.outcome, tautline_dynamics::Outcome::Completed);
    let hv = s.hover();
    assert!((hv.x_m - 16.0).abs() < 1e-12 && hv.y_m == 12.0);
    // g on the stage grid along the planar run: nodes, and the cubic Hermite midpoints.
    let g = |x: f64| (hv.x_m + x) / (hv.x_m + x).hypot(hv.y_m);
    let mut values = Vec::with_capacity(2 * rec.samples.len());
    for w in rec.samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        values.push(g(a.y[0]));
        values.push(g(0.5 * (a.y[0] + b.y[0]) + h * (a.y[1] - b.y[1]) / 8.0));
    }
    values.push(g(rec.samples.last().unwrap().y[0]));
    assert!(
        values.iter().all(|&v| v > 0.75 && v < 0.85),
        "g near cos(0.6435) = 0.8"
    );
    let mut params = scenario.params().clone();
    params.coupling = Signal {
        offset: 0.0,
        sines: vec![],
        table: Some(StageSeries::new(h, values).unwrap()),
    };
    let reduced = Evaluator::new(&params.check().unwrap(), EvalOptions::default()).unwrap();
    let mut ws = reduced.workspace();
    let tr = reduced.trajectory(&mut ws, &spec);
    assert_eq!(tr.points.len(), rec.samples.len());
    let worst = tr
        .points
        .iter()
        .zip(&rec.samples)
        .map(|(a, b)| (a.x_m - b.y[0]).abs().max((a.v_m_s - b.y[1]).abs()))
        .fold(0.0, f64::max);
    eprintln!("planar (altitude held) vs reduced with the emerging g: max deviation {worst:e}");
    assert!(worst < 1e-6, "planar vs reduced: {worst:e}");
    // Not a test that cannot fail: with the paper's prescribed g(t) the runs differ by far more.
    let paper = Evaluator::new(&scenario, EvalOptions::default()).unwrap();
    let tp = paper.trajectory(&mut paper.workspace(), &spec);
    let apart = tp
        .points
        .iter()
        .zip(&rec.samples)
        .map(|(a, b)| (a.x_m - b.y[0]).abs())
        .fold(0.0, f64::max);
    assert!(apart > 1e-2, "{apart}");
}

#[test]
fn the_planar_run_holds_its_altitude_and_reports_its_peaks() {
    let s = setup(Model::Planar, 20.0);
    let spec = ControllerKind::Rtdc.spec(&[5.0, 1.0, 1.0, 200.0]).unwrap();
    let r = s.run(&spec, true).unwrap();
    assert_eq!(r.trace.len(), s.evaluator().scenario().n_steps() + 1);
    // Assumption 3: the 20 rad/s lift loop keeps the altitude within centimetres.
    assert!(r.planar.max_altitude_excursion_m < 0.05, "{:?}", r.planar);
    assert!(r.planar.max_altitude_excursion_m > 0.0);
    assert!(r.planar.peak_tension_winch_n >= r.metrics.peak_tension_n - 1e-9);
    assert!(r.planar.peak_tension_uav_n <= r.planar.peak_tension_winch_n + 1e-9);
    let last = r.trace.last().unwrap();
    assert!((last.g - last.x_m / last.x_m.hypot(last.y_m)).abs() < 1e-15);
}

#[test]
fn planar_cable_runs_the_same_controller_and_its_tensions_only_pull() {
    let s = setup(Model::PlanarCable, 20.0);
    let spec = ControllerKind::Rtdc.spec(&[5.0, 1.0, 1.0, 200.0]).unwrap();
    let r = s.run(&spec, true).unwrap();
    let hv = s.hover();
    eprintln!(
        "planar-cable hover {hv:?}; fitness {} outcome {:?}; {:?}",
        r.metrics.fitness, r.metrics.outcome, r.planar
    );
    assert!(
        hv.x_m < 16.0 && hv.x_m > 15.0,
        "the sagging cable hovers closer: {hv:?}"
    );
    assert!(
        r.trace
            .iter()
            .all(|p| p.tension_uav_n >= 0.0 && p.tension_winch_n >= 0.0)
    );
    assert!(r.planar.max_altitude_excursion_m < 0.5, "{:?}", r.planar);
    // The 1 m initial offset starts the 20 m cable as 21 segments (its winch segment in the
    // re-mesh window): the first shape has the winch and 21 nodes.
    assert_eq!(r.mesh.segments_start, 21);
    assert!(!r.shapes.is_empty() && r.shapes[0].nodes.len() == 22);
    let p = setup(Model::Planar, 20.0).run(&spec, false).unwrap();
    eprintln!("planar: fitness {} {:?}", p.metrics.fitness, p.planar);
}

#[test]
fn transmission_dead_time_grows_with_the_cable_length() {
    let (scenario, table) = (common::cable_20m(), common::table1_cable());
    let runs: Vec<_> = [20.0, 50.0]
        .iter()
        .map(|&l| tautline_planar::transmission(&scenario, table, common::tether_at(l)).unwrap())
        .collect();
    eprintln!("{runs:?}");
    for r in &runs {
        let axial = r.cable_length_m * (0.0125f64 / 1e5).sqrt();
        // The step travels as the axial wave: 10 % of the final change arrives with its front
        // (dispersed over a few segments, and doubled on reflection at the clamped end).
        assert!(
            (0.8..1.2).contains(&(r.dead_time_s / axial)),
            "{r:?} against the axial wave's {axial} s"
        );
        assert!((0.5..1.5).contains(&r.fopdt.gain), "{r:?}");
        // Not a first-order lag: the far end's tension overshoots to about twice the step (the
        // front doubles on reflection at the clamped end), falls below its start after it, and a
        // first-order fit is off by tens of per cent of the final change.
        let g = &r.ringing;
        assert!((1.7..2.5).contains(&g.peak_over_step), "{r:?}");
        assert!(g.low_after_front_over_step < 0.0, "{r:?}");
        assert!(r.fopdt.rms_error > 0.2 && r.fopdt.max_error > 1.0, "{r:?}");
        // Half-way comes after the 10 % front, within the front's dispersion.
        assert!(
            r.delay_50_s > r.dead_time_s && r.delay_50_s < 1.3 * r.dead_time_s,
            "{r:?}"
        );
        // The ringing is the axial fundamental loaded by the winch mass, not the bare quarter
        // wave: within 1 % of 2 pi L / (beta c) at 20 m, 10 % at 50 m (2.5 m segments and a
        // sagging cable), and longer than 4 L / c at both.
        let tol = if r.cable_length_m < 30.0 { 0.01 } else { 0.10 };
        assert!(
            (g.period_s / r.winch_loaded_period_s - 1.0).abs() < tol,
            "{r:?}"
        );
        assert!(g.period_s > 1.05 * r.quarter_wave_period_s, "{r:?}");
        // Under the winch's band (0.2-5 Hz, below the 12-26 Hz ringing) the cable moves as one
        // standing wave: the two ends' tensions are nearly in phase, and the correlation reads a
        // fraction of a millisecond, not the front's transit.
        assert!(
            r.xcorr_delay_s.is_finite() && r.xcorr_delay_s.abs() < 0.05 * r.dead_time_s,
            "{r:?}"
        );
        // The force on the UAV carries the half segment at the end: above the last segment's
        // tension, by less than 1 % at 20 segments.
        assert!(
            r.uav_force_n > r.mean_tension_n && r.uav_force_n < 1.01 * r.mean_tension_n,
            "{r:?}"
        );
    }
    assert!(runs[1].dead_time_s > runs[0].dead_time_s);
}
