//! Same seed => bit-identical results for any Parallelism and any rayon thread count.

use tautline_hho::de::{De, DeParams, DeStrategy};
use tautline_hho::hho::{Hho, HhoParams, LevyScale, UpdateMode};
use tautline_hho::pso::{Pso, PsoParams};
use tautline_hho::random_search::{RandomSearch, RandomSearchParams};
use tautline_hho::testfns::{Landscape, TestFunction};
use tautline_hho::{Executor, IterLog, Objective, Parallelism, Solver};

/// Bit patterns of everything an IterLog records.
fn fingerprint(h: &IterLog) -> Vec<u64> {
    let mut v = Vec::new();
    for r in &h.records {
        v.push(r.iter as u64);
        v.push(r.evals);
        v.push(r.best_cost.to_bits());
        v.extend(r.best_position.iter().map(|x| x.to_bits()));
        v.extend(r.position_mean.iter().map(|x| x.to_bits()));
        v.extend(r.position_std.iter().map(|x| x.to_bits()));
        v.push(r.cost_mean.map_or(u64::MAX, f64::to_bits));
    }
    v
}

fn run<S: Solver + Send>(
    f: &(dyn Objective + Sync),
    make: impl Fn() -> S + Sync,
    par: Parallelism,
    threads: usize,
) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut h = IterLog::default();
        Executor::new(f, make())
            .parallelism(par)
            .observer(&mut h)
            .run()
            .expect("run");
        fingerprint(&h)
    })
}

fn check_all<S: Solver + Send>(f: &(dyn Objective + Sync), make: impl Fn() -> S + Sync) {
    let reference = run(f, &make, Parallelism::Sequential, 1);
    assert!(reference.len() > 100);
    for threads in [1, 2, 16] {
        assert_eq!(
            run(f, &make, Parallelism::Rayon, threads),
            reference,
            "{threads} threads"
        );
        assert_eq!(run(f, &make, Parallelism::Sequential, threads), reference);
    }
}

fn shifted_rastrigin() -> TestFunction {
    TestFunction::shifted(Landscape::Rastrigin, 6, 11).expect("fn")
}

#[test]
fn hho_snapshot_is_thread_count_independent() {
    let f = shifted_rastrigin();
    for levy in [LevyScale::Paper, LevyScale::AuthorsCode] {
        check_all(&f, || {
            Hho::new(
                HhoParams::new(64, 40)
                    .seed(5)
                    .levy_scale(levy)
                    .check()
                    .unwrap(),
            )
        });
    }
    // Unclipped dives and no cost reuse too.
    check_all(&f, || {
        Hho::new(
            HhoParams::new(64, 40)
                .seed(5)
                .clip_dives(false)
                .reuse_dive_costs(false)
                .check()
                .unwrap(),
        )
    });
}

#[test]
fn hho_in_place_is_thread_count_independent() {
    let f = shifted_rastrigin();
    check_all(&f, || {
        Hho::new(
            HhoParams::new(48, 30)
                .seed(9)
                .update(UpdateMode::InPlace)
                .check()
                .unwrap(),
        )
    });
}

#[test]
fn other_solvers_are_thread_count_independent() {
    let f = shifted_rastrigin();
    check_all(&f, || {
        De::new(DeParams::new(40, 40).seed(3).check().unwrap())
    });
    check_all(&f, || {
        De::new(
            DeParams::new(40, 40)
                .seed(3)
                .strategy(DeStrategy::Best1Bin)
                .check()
                .unwrap(),
        )
    });
    check_all(&f, || {
        Pso::new(PsoParams::new(40, 40).seed(3).check().unwrap())
    });
    check_all(&f, || {
        RandomSearch::new(RandomSearchParams::new(40, 40).seed(3).check().unwrap())
    });
}

#[test]
fn different_seeds_differ() {
    let f = shifted_rastrigin();
    let a = run(
        &f,
        || Hho::new(HhoParams::new(32, 20).seed(1).check().unwrap()),
        Parallelism::Rayon,
        2,
    );
    let b = run(
        &f,
        || Hho::new(HhoParams::new(32, 20).seed(2).check().unwrap()),
        Parallelism::Rayon,
        2,
    );
    assert_ne!(a, b);
}
