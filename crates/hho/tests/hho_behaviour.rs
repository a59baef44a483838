//! HHO: evaluation counts, every case, the greedy dive rule, the energy schedule, quality.

use tautline_hho::hho::{
    DiveOutcome, HawkCase, Hho, HhoOptions, HhoParams, LevyScale, Schedule, UpdateMode, rules,
};
use tautline_hho::testfns::{Counting, Landscape, Sphere, TestFunction};
use tautline_hho::{Bounds, Error, Executor, FnObjective, Objective, Parallelism, Solver};

fn is_dive(c: HawkCase) -> bool {
    matches!(c, HawkCase::SoftDive(_) | HawkCase::HardDive(_))
}

#[test]
fn evaluation_counts_are_exact() {
    for (update, reuse) in [
        (UpdateMode::Snapshot, true),
        (UpdateMode::Snapshot, false),
        (UpdateMode::InPlace, true),
        (UpdateMode::InPlace, false),
    ] {
        let f = Counting::new(TestFunction::shifted(Landscape::Ackley, 5, 1).unwrap());
        let (n, t) = (40u64, 60u64);
        let p = HhoParams::new(n as usize, t as usize)
            .seed(17)
            .update(update)
            .reuse_dive_costs(reuse)
            .check()
            .unwrap();
        let out = Executor::new(&f, Hho::new(p))
            .parallelism(Parallelism::Rayon)
            .run()
            .unwrap();
        let s = *out.solver.stats();
        // Independent counter == solver counter == formula from the case counts.
        assert_eq!(f.count(), out.report.evals, "{update:?} reuse={reuse}");
        assert_eq!(out.report.evals, s.evals_expected(n));
        assert_eq!(s.evals_y, s.dives());
        assert_eq!(s.evals_z, s.dives() - s.y_accepted);
        assert_eq!(s.y_accepted + s.z_accepted + s.dive_rejected, s.dives());
        let cases =
            s.explore_random_hawk + s.explore_mean + s.soft_besiege + s.hard_besiege + s.dives();
        assert_eq!(cases, n * t);
        if reuse {
            assert_eq!(s.evals_reused, s.dives());
            assert_eq!(out.report.evals, n * (t + 1) + s.evals_z);
        } else {
            assert_eq!(s.evals_reused, 0);
            assert_eq!(out.report.evals, n * (t + 1) + s.evals_y + s.evals_z);
        }
        if update == UpdateMode::Snapshot {
            // init: 1 bulk call; per iteration: hawks + Y batch + Z batch (each only if non-empty).
            assert!(f.bulk_calls() <= 1 + 3 * t, "{}", f.bulk_calls());
        }
    }
}

#[test]
fn reusing_dive_costs_changes_counts_not_results() {
    let f = TestFunction::shifted(Landscape::Rastrigin, 4, 2).unwrap();
    let run = |reuse| {
        let p = HhoParams::new(30, 50)
            .seed(4)
            .reuse_dive_costs(reuse)
            .check()
            .unwrap();
        Executor::new(&f, Hho::new(p)).run().unwrap()
    };
    let (a, b) = (run(true), run(false));
    assert_eq!(a.report.best_cost.to_bits(), b.report.best_cost.to_bits());
    assert_eq!(a.report.best_position, b.report.best_position);
    assert_eq!(b.report.evals - a.report.evals, a.solver.stats().dives());
}

/// Runs iteration by iteration and checks every hawk's case against the rules of the paper.
#[test]
fn every_case_is_taken_and_obeys_its_rule() {
    let f = TestFunction::shifted(Landscape::Sphere, 3, 8).unwrap();
    let b = f.bounds().clone();
    let (n, t) = (200usize, 40usize);
    // The authors' unit Levy scale makes Z succeed often enough to see every outcome.
    let p = HhoParams::new(n, t)
        .seed(23)
        .levy_scale(LevyScale::AuthorsCode)
        .check()
        .unwrap();
    let mut h = Hho::new(p);
    h.init(&f, Parallelism::Sequential).unwrap();
    let mut seen = [0u32; 10];
    for it in 0..t {
        let (old_x, old_c, rabbit) = {
            let s = h.state().unwrap();
            (
                s.positions.to_vec(),
                s.costs.to_vec(),
                s.best_position.to_vec(),
            )
        };
        h.next_iter(&f, Parallelism::Sequential).unwrap();
        let s = h.state().unwrap();
        let e1 = 2.0 * (1.0 - it as f64 / t as f64);
        for i in 0..n {
            let (case, e) = (h.last_cases()[i], h.last_energies()[i]);
            assert!(e.abs() <= e1 + 1e-12, "Eq. (3): |E| <= E1");
            let xo = &old_x[3 * i..3 * i + 3];
            let xn = &s.positions[3 * i..3 * i + 3];
            let (co, cn) = (old_c[i], s.costs[i]);
            assert!(b.contains(xn));
            assert_eq!(
                cn.to_bits(),
                f.cost(xn).to_bits(),
                "cached cost must be the cost"
            );
            let k = match case {
                HawkCase::ExploreRandomHawk => 0,
                HawkCase::ExploreMean => 1,
                HawkCase::SoftBesiege => 2,
                HawkCase::HardBesiege => 3,
                HawkCase::SoftDive(DiveOutcome::Y) => 4,
                HawkCase::SoftDive(DiveOutcome::Z) => 5,
                HawkCase::SoftDive(DiveOutcome::Kept) => 6,
                HawkCase::HardDive(DiveOutcome::Y) => 7,
                HawkCase::HardDive(DiveOutcome::Z) => 8,
                HawkCase::HardDive(DiveOutcome::Kept) => 9,
            };
            seen[k] += 1;
            match case {
                HawkCase::ExploreRandomHawk | HawkCase::ExploreMean => assert!(e.abs() >= 1.0),
                HawkCase::SoftBesiege | HawkCase::SoftDive(_) => {
                    assert!((0.5..1.0).contains(&e.abs()))
                }
                HawkCase::HardBesiege | HawkCase::HardDive(_) => assert!(e.abs() < 0.5),
            }
            match case {
                HawkCase::HardBesiege => {
                    // Eq. (6), then clipped: no hidden randomness in this case.
                    let mut want = [0.0; 3];
                    rules::hard_besiege(xo, &rabbit, e, &mut want);
                    b.clip(&mut want);
                    assert_eq!(xn, &want[..]);
                }
                HawkCase::SoftDive(o) | HawkCase::HardDive(o) => match o {
                    DiveOutcome::Y | DiveOutcome::Z => assert!(cn < co, "greedy: {cn} < {co}"),
                    DiveOutcome::Kept => {
                        assert_eq!(xn, xo);
                        assert_eq!(cn.to_bits(), co.to_bits());
                    }
                },
                _ => {}
            }
        }
        // Best never gets worse and equals the best hawk ever seen.
        assert!(s.best_cost <= old_c.iter().copied().fold(f64::INFINITY, f64::min));
    }
    for (k, &c) in seen.iter().enumerate() {
        assert!(c > 0, "case {k} never taken: {seen:?}");
    }
}

#[test]
fn energy_schedule_controls_the_phases() {
    let f = Sphere::new(4, -10.0, 10.0).unwrap();
    let (n, t) = (2000usize, 8usize);
    let mut h = Hho::new(HhoParams::new(n, t).seed(3).check().unwrap());
    h.init(&f, Parallelism::Rayon).unwrap();
    for it in 0..t {
        h.next_iter(&f, Parallelism::Rayon).unwrap();
        let e1 = 2.0 * (1.0 - it as f64 / t as f64);
        let cases = h.last_cases();
        let explore = cases
            .iter()
            .filter(|c| matches!(c, HawkCase::ExploreRandomHawk | HawkCase::ExploreMean))
            .count() as f64
            / n as f64;
        // P(|E| >= 1) = max(0, 1 - 1/E1) for E0 ~ U(-1, 1).
        let p = (1.0 - 1.0 / e1).max(0.0);
        assert!((explore - p).abs() < 0.04, "iter {it}: {explore} vs {p}");
        let dives = cases.iter().filter(|&&c| is_dive(c)).count() as f64 / n as f64;
        assert!(
            (dives - (1.0 - p) / 2.0).abs() < 0.04,
            "iter {it}: dives {dives}"
        );
        if e1 <= 0.5 {
            assert!(
                cases
                    .iter()
                    .all(|c| matches!(c, HawkCase::HardBesiege | HawkCase::HardDive(_)))
            );
        }
    }
}

#[test]
fn converges_fast_at_the_origin_and_works_when_shifted() {
    // A flipped sign or a wrong case split in any operator breaks these bounds (measured
    // medians are far below them: see docs/math.md chapter 5).
    for seed in 0..4 {
        let f = TestFunction::new(Landscape::Sphere, 10).unwrap();
        let p = HhoParams::new(30, 200).seed(seed).check().unwrap();
        let r = Executor::new(&f, Hho::new(p)).run().unwrap().report;
        assert!(r.best_cost < 1e-30, "sphere seed {seed}: {}", r.best_cost);

        let f = TestFunction::new(Landscape::Rastrigin, 10).unwrap();
        let p = HhoParams::new(30, 200).seed(seed).check().unwrap();
        let r = Executor::new(&f, Hho::new(p)).run().unwrap().report;
        assert!(
            r.best_cost < 1e-10,
            "rastrigin seed {seed}: {}",
            r.best_cost
        );

        // Shifted: only the Levy term of Z moves a hawk off the two orthant directions of
        // Eqs. (6), (7), (12) (see docs), so the authors' unit Levy scale is needed here.
        let f = TestFunction::shifted(Landscape::Sphere, 10, 77).unwrap();
        let p = HhoParams::new(30, 200)
            .seed(seed)
            .levy_scale(LevyScale::AuthorsCode)
            .check()
            .unwrap();
        let r = Executor::new(&f, Hho::new(p)).run().unwrap().report;
        assert!(
            r.best_cost < 200.0,
            "shifted sphere seed {seed}: {}",
            r.best_cost
        );
        let p = HhoParams::new(30, 200)
            .seed(seed)
            .levy_scale(LevyScale::AuthorsCode)
            .update(UpdateMode::InPlace)
            .check()
            .unwrap();
        let r = Executor::new(&f, Hho::new(p)).run().unwrap().report;
        assert!(
            r.best_cost < 200.0,
            "in-place shifted sphere seed {seed}: {}",
            r.best_cost
        );
    }
}

/// The structural weakness, pinned: on the same problem moved off the origin the published
/// HHO (Levy scale 0.01) loses tens of orders of magnitude (the hard besiege and all Y moves
/// step along +-(1,..,1) from the rabbit, Eqs. (6), (7), (12)).
#[test]
fn origin_bias_is_real() {
    let mut gap = 0.0;
    let (origin, shifted) = (
        TestFunction::new(Landscape::Sphere, 10).unwrap(),
        TestFunction::shifted(Landscape::Sphere, 10, 77).unwrap(),
    );
    for seed in 0..3 {
        let p = HhoParams::new(30, 200).seed(seed).check().unwrap();
        let at0 = Executor::new(&origin, Hho::new(p.clone()));
        let moved = Executor::new(&shifted, Hho::new(p));
        gap += moved.run().unwrap().report.best_cost.log10()
            - at0.run().unwrap().report.best_cost.log10();
    }
    assert!(gap / 3.0 > 20.0, "mean log10 gap {}", gap / 3.0);
}

#[test]
fn nonfinite_costs_are_ranked_worst() {
    // NaN on half the box, +inf on a quarter: the optimum (0.5, ..) lies in the finite part.
    let f = FnObjective::new(Bounds::uniform(3, -1.0, 1.0).unwrap(), |x: &[f64]| {
        if x[0] < 0.0 {
            f64::NAN
        } else if x[1] < -0.5 {
            f64::INFINITY
        } else {
            x.iter().map(|v| (v - 0.5) * (v - 0.5)).sum()
        }
    });
    let p = HhoParams::new(20, 60).seed(2).check().unwrap();
    let r = Executor::new(&f, Hho::new(p)).run().unwrap().report;
    assert!(
        r.best_cost.is_finite() && r.best_cost < 1e-3,
        "{}",
        r.best_cost
    );
    // Everything NaN: no panic, the NaN is reported (not hidden).
    let g = FnObjective::new(Bounds::uniform(2, -1.0, 1.0).unwrap(), |_: &[f64]| f64::NAN);
    let p = HhoParams::new(5, 5).seed(2).check().unwrap();
    let r = Executor::new(&g, Hho::new(p)).run().unwrap().report;
    assert!(r.best_cost.is_nan());
    assert!(g.bounds().contains(&r.best_position));
}

#[test]
fn unclipped_dives_may_leave_the_box_but_hawks_do_not() {
    struct Spy(Bounds, std::sync::atomic::AtomicU64);
    impl Objective for Spy {
        fn bounds(&self) -> &Bounds {
            &self.0
        }
        fn cost(&self, x: &[f64]) -> f64 {
            if !self.0.contains(x) {
                self.1.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            x.iter().map(|v| (v - 0.9) * (v - 0.9)).sum()
        }
    }
    let run = |clip| {
        let f = Spy(Bounds::uniform(3, -1.0, 1.0).unwrap(), Default::default());
        let p = HhoParams::new(30, 50)
            .seed(6)
            .clip_dives(clip)
            .check()
            .unwrap();
        let r = Executor::new(&f, Hho::new(p)).run().unwrap().report;
        assert!(f.0.contains(&r.best_position));
        f.1.load(std::sync::atomic::Ordering::Relaxed)
    };
    assert_eq!(
        run(true),
        0,
        "clipped: every evaluated point is inside the box"
    );
    assert!(
        run(false) > 0,
        "unclipped: some Y/Z outside the box are evaluated"
    );
}

#[test]
fn dimension_mismatch_is_an_error() {
    struct Bad(Bounds);
    impl Objective for Bad {
        fn bounds(&self) -> &Bounds {
            &self.0
        }
        fn dim(&self) -> usize {
            3
        }
        fn cost(&self, _: &[f64]) -> f64 {
            0.0
        }
    }
    let f = Bad(Bounds::uniform(2, 0.0, 1.0).unwrap());
    let p = HhoParams::new(5, 5).seed(0).check().unwrap();
    let e = Executor::new(&f, Hho::new(p)).run().unwrap_err();
    assert_eq!(
        e,
        Error::DimensionMismatch {
            dim: 3,
            bounds_dim: 2
        }
    );
    assert_eq!(
        e.to_string(),
        "objective: dim() = 3 but bounds have dimension 2"
    );
    let mut h = Hho::new(HhoParams::new(5, 5).seed(0).check().unwrap());
    assert_eq!(
        h.next_iter(&f, Parallelism::Sequential).unwrap_err(),
        Error::NotInitialised
    );
}

/// The authors' schedule (`HHO.m`: evaluate at the top of each of the T iterations, so the T-th
/// move is never evaluated): exactly `N T` hawk evaluations plus the dives' `Y` and `Z`.
#[test]
fn authors_schedule_counts_n_t_hawk_evaluations() {
    for update in [UpdateMode::Snapshot, UpdateMode::InPlace] {
        let f = Counting::new(TestFunction::shifted(Landscape::Ackley, 5, 1).unwrap());
        let (n, t) = (40u64, 60u64);
        let p = HhoParams::new(n as usize, t as usize)
            .seed(17)
            .options(HhoOptions::authors_code())
            .update(update)
            .check()
            .unwrap();
        let out = Executor::new(&f, Hho::new(p)).run().unwrap();
        let s = *out.solver.stats();
        assert_eq!(out.report.iterations, t as usize);
        assert_eq!(s.unevaluated_moves, 1);
        assert_eq!(s.evals_reused, 0);
        assert_eq!(f.count(), out.report.evals, "{update:?}");
        assert_eq!(
            out.report.evals,
            n * t + s.evals_y + s.evals_z,
            "{update:?}"
        );
        assert_eq!(out.report.evals, s.evals_expected(n));
        // Every one of the T moves was made (the last one's dives were evaluated too).
        let cases =
            s.explore_random_hawk + s.explore_mean + s.soft_besiege + s.hard_besiege + s.dives();
        assert_eq!(cases, n * t);
    }
}

/// The control flow of the authors' schedule on a tiny problem: every point it evaluates, in
/// order, is what the crate's default schedule evaluates (same seed, same options otherwise)
/// up to the default's final evaluation of the T-th move; its best and its state are the
/// default's after T - 1 iterations, i.e. the best of the N T evaluations at the tops.
#[test]
fn authors_schedule_follows_the_authors_control_flow() {
    use std::sync::Mutex;
    let b = Bounds::new(vec![-3.0, -2.0], vec![4.0, 5.0]).unwrap();
    let shifted =
        |x: &[f64]| (x[0] - 1.3).powi(2) + 2.0 * (x[1] + 0.7).powi(2) + (3.0 * x[0]).sin();
    for update in [UpdateMode::Snapshot, UpdateMode::InPlace] {
        for t in [1usize, 2, 5] {
            let n = 6usize;
            let run = |opts: HhoOptions, iters: Option<usize>| {
                let log = Mutex::new(Vec::<Vec<f64>>::new());
                let f = FnObjective::new(b.clone(), |x: &[f64]| {
                    log.lock().unwrap().push(x.to_vec());
                    shifted(x)
                });
                let p = HhoParams::new(n, t).seed(5).options(opts).update(update);
                let mut ex = Executor::new(&f, Hho::new(p.check().unwrap()));
                if let Some(k) = iters {
                    ex = ex.max_iters(k);
                }
                let out = ex.run().unwrap();
                let pos = out.solver.state().unwrap().positions.to_vec();
                drop(f);
                (out, pos, log.into_inner().unwrap())
            };
            let code = HhoOptions::authors_code();
            let eval_each = HhoOptions {
                schedule: Schedule::EvaluateEachMove,
                ..code
            };
            let (a, a_pos, a_log) = run(code, None);
            let (d, _, d_log) = run(eval_each, None);
            // Same points in the same order; the default evaluates the T-th move's N hawks more.
            assert_eq!(d_log.len(), a_log.len() + n, "{update:?} T = {t}");
            assert_eq!(&d_log[..a_log.len()], &a_log[..], "{update:?} T = {t}");
            assert_eq!(d.report.evals, a.report.evals + n as u64);
            // The authors' best is the best of the hawks evaluated at the top of an iteration:
            // the default schedule's state after T - 1 iterations.
            let (p, p_pos, _) = run(eval_each, Some(t - 1));
            assert_eq!(a.report.best_cost.to_bits(), p.report.best_cost.to_bits());
            assert_eq!(a.report.best_position, p.report.best_position);
            assert_eq!(a_pos, p_pos, "state = last evaluated population");
            // Evaluating the last move too can only find a better or equal best.
            assert!(a.report.best_cost >= d.report.best_cost);
        }
    }
}
