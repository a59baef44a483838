//! Shards, resume, merge and its checks on tiny sweeps (half-second horizons, populations of 4):
//! every N merges to the bytes of a 1-shard run; a killed run resumes; cut-off, duplicated and
//! conflicting records; missing cells; bad input.

use std::path::{Path, PathBuf};

use tautline_sweep::{ShardId, Sweep, SweepError, merge, partition, run_shard};

const TUNE_SPEC: &str = r#"{
  "name": "tiny-tune",
  "scenario": "cable-20m",
  "set": { "time.horizon_s": 0.5 },
  "job": { "tune": { "optimizer": "hho", "population": 4, "iterations": 2, "seed": 3 } },
  "axes": [
    { "path": "controller", "values": ["rtdc", "rc"] },
    { "path": "plant.delay_s", "values": [0.05, 0.1, 0.15] },
    { "path": "disturbance.components.0.offset", "range": { "start": 5.0, "stop": 9.0, "count": 2 } }
  ],
  "heatmaps": [ { "x": "plant.delay_s", "y": "disturbance.components.0.offset", "value": "best_fitness" } ]
}"#;

const MC_SPEC: &str = r#"{
  "name": "tiny-mc",
  "scenario": "unknown-delay",
  "set": { "time.horizon_s": 0.3, "guub.t_max_s": 0.3 },
  "job": { "robustness": { "params": { "rtdc": "6,1.1,0,400", "rc": "18,13,10,1.3,0" }, "samples": 3 } },
  "axes": [
    { "path": "controller", "values": ["rtdc", "rc"] },
    { "path": "cable.tension_max_n", "random": { "uniform": [120.0, 180.0], "count": 2, "seed": 9 } }
  ]
}"#;

/// Robust objectives as an axis (the `unknown-delay` realisations, 2 samples each).
const ROBUST_SPEC: &str = r#"{
  "name": "tiny-robust",
  "scenario": "unknown-delay",
  "set": { "time.horizon_s": 0.3, "guub.t_max_s": 0.3 },
  "job": { "tune": { "controller": "rc", "optimizer": "hho", "population": 4, "iterations": 1, "seed": 3, "samples": 2 } },
  "axes": [
    { "path": "objective", "values": ["nominal", "mean", "cvar:0.5"] }
  ]
}"#;

fn spec_file(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("spec.json");
    std::fs::write(&p, text).unwrap();
    p
}

fn outputs(dir: &Path) -> Vec<Vec<u8>> {
    ["sweep.csv", "sweep.json", "sweep.parquet"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect()
}

fn run_all(sweep: &Sweep, n: u64, out: &Path) {
    for i in 0..n {
        run_shard(sweep, ShardId::new(i, n).unwrap(), out, &mut |_| {}).unwrap();
    }
}

#[test]
fn every_shard_count_merges_to_the_one_shard_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    for text in [TUNE_SPEC, MC_SPEC, ROBUST_SPEC] {
        let sweep = Sweep::load(&spec_file(tmp.path(), text)).unwrap();
        sweep.check_cells().unwrap();
        let one = tmp.path().join(format!("{}-1", sweep.spec.name));
        run_all(&sweep, 1, &one);
        let r = merge(&one).unwrap();
        assert_eq!(r.cells, sweep.cells());
        let reference = outputs(&one);
        let csv = String::from_utf8(reference[0].clone()).unwrap();
        assert_eq!(csv.lines().count() as u64, sweep.cells() + 1);
        // Up to one shard per cell; more would run nothing and is refused, naming the count.
        let e = run_shard(
            &sweep,
            ShardId::new(0, sweep.cells() + 1).unwrap(),
            &one,
            &mut |_| {},
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("must be in [1, "), "{e}");
        let counts: Vec<u64> = [2, 3, 5]
            .into_iter()
            .filter(|&n| n < sweep.cells())
            .chain([sweep.cells()])
            .collect();
        for n in counts {
            let out = tmp.path().join(format!("{}-{n}", sweep.spec.name));
            run_all(&sweep, n, &out);
            merge(&out).unwrap();
            assert_eq!(
                outputs(&out),
                reference,
                "{} shards of {}",
                n,
                sweep.spec.name
            );
        }
    }
}

#[test]
fn the_merged_json_and_parquet_hold_every_cell_in_order() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(&spec_file(tmp.path(), TUNE_SPEC)).unwrap();
    let out = tmp.path().join("out");
    run_all(&sweep, 2, &out);
    let report = merge(&out).unwrap();
    assert!(
        report
            .files
            .iter()
            .any(|f| f.extension().is_some_and(|e| e == "svg"))
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(v["spec_hash"], sweep.hash.as_str());
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len() as u64, sweep.cells());
    for (k, c) in cells.iter().enumerate() {
        assert_eq!(c["cell"], k);
        assert!(c["results"]["best_fitness"].is_f64());
    }
    assert_eq!(cells[7]["inputs"]["controller"], "rc");
    assert_eq!(cells[7]["inputs"]["plant.delay_s"], 0.05);
    assert_eq!(cells[7]["inputs"]["disturbance.components.0.offset"], 9.0);

    let csv_text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let csv: Vec<&str> = csv_text.lines().collect();
    let fit_col = csv[0].split(',').position(|c| c == "best_fitness").unwrap();
    let f = std::fs::File::open(out.join("sweep.parquet")).unwrap();
    let reader = SerializedFileReader::new(f).unwrap();
    assert_eq!(
        reader.metadata().file_metadata().num_rows() as u64,
        sweep.cells()
    );
    let rows: Vec<_> = reader
        .get_row_iter(None)
        .unwrap()
        .map(|r| r.unwrap())
        .collect();
    for (k, row) in rows.iter().enumerate() {
        let get = |name: &str| {
            row.get_column_iter()
                .find(|(n, _)| n.as_str() == name)
                .map(|(_, f)| f.clone())
                .unwrap()
        };
        assert_eq!(get("cell"), Field::ULong(k as u64));
        // From the CSV's text with Rust's correctly rounded parser (serde_json's default float
        // parsing may miss by an ulp).
        let json_fit: f64 = csv[k + 1].split(',').nth(fit_col).unwrap().parse().unwrap();
        match get("best_fitness") {
            Field::Double(x) => assert_eq!(x.to_bits(), json_fit.to_bits()),
            other => panic!("best_fitness {other:?}"),
        }
        let ctl = cells[k]["inputs"]["controller"].as_str().unwrap();
        assert_eq!(get("controller"), Field::Str(ctl.to_owned()));
        // RTDC's gains are null in RC's rows and the reverse.
        let alpha = get("best.alpha");
        assert_eq!(matches!(alpha, Field::Null), ctl == "rc", "{alpha:?}");
    }
}

fn lines(p: &Path) -> Vec<String> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn a_killed_run_resumes_and_a_cut_off_record_is_reported_and_ignored() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(&spec_file(tmp.path(), TUNE_SPEC)).unwrap();
    let full = tmp.path().join("full");
    run_all(&sweep, 1, &full);
    merge(&full).unwrap();
    let reference = outputs(&full);
    let part = full.join("part-0-of-1.jsonl");
    let all = lines(&part);

    // A run killed while writing its 6th record: 5 whole records and half a line.
    let killed = tmp.path().join("killed");
    std::fs::create_dir_all(&killed).unwrap();
    std::fs::copy(full.join("sweep-spec.json"), killed.join("sweep-spec.json")).unwrap();
    let mut text: String = all[..5].iter().map(|l| format!("{l}\n")).collect();
    text.push_str(&all[5][..all[5].len() / 2]);
    std::fs::write(killed.join("part-0-of-1.jsonl"), &text).unwrap();

    // The merge reports the cut-off record, ignores it, and names the 7 missing cells.
    match merge(&killed) {
        Err(SweepError::Incomplete {
            missing, commands, ..
        }) => {
            assert_eq!(missing, (5..12).collect::<Vec<u64>>());
            assert!(commands.contains("--shard 0/1"), "{commands}");
        }
        other => panic!("{other:?}"),
    }
    // The rerun cuts the half line, skips the 5 recorded cells and runs the other 7.
    let mut ran = Vec::new();
    let r = run_shard(&sweep, ShardId::new(0, 1).unwrap(), &killed, &mut |rec| {
        ran.push(rec.cell)
    })
    .unwrap();
    assert_eq!((r.skipped, r.ran), (5, 7));
    assert_eq!(ran, (5..12).collect::<Vec<u64>>());
    let cut = r.truncated.unwrap();
    assert!(cut.contains("part-0-of-1.jsonl:6 ("), "{cut}");
    merge(&killed).unwrap();
    assert_eq!(outputs(&killed), reference);
    // A second rerun runs nothing.
    let r = run_shard(&sweep, ShardId::new(0, 1).unwrap(), &killed, &mut |_| {}).unwrap();
    assert_eq!((r.skipped, r.ran, r.truncated), (12, 0, None));

    // A cut-off last record after complete ones: reported, ignored, the merge is the same.
    let mut text = std::fs::read_to_string(&part).unwrap();
    text.push_str(&all[3][..40]);
    std::fs::write(&part, text).unwrap();
    let r = merge(&full).unwrap();
    assert_eq!(r.truncated.len(), 1);
    assert!(
        r.truncated[0].ends_with("part-0-of-1.jsonl:13"),
        "{:?}",
        r.truncated
    );
    assert_eq!(outputs(&full), reference);

    // A corrupt line that is not the last is an error naming the file and line.
    let mut l = all.clone();
    l[2] = l[2][..30].to_owned();
    std::fs::write(&part, l.join("\n") + "\n").unwrap();
    match merge(&full) {
        Err(SweepError::Corrupt { place, .. }) => assert!(place.ends_with("part-0-of-1.jsonl:3")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn duplicates_must_agree_bit_for_bit_and_conflicts_name_both_places() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(&spec_file(tmp.path(), TUNE_SPEC)).unwrap();
    let out = tmp.path().join("out");
    run_all(&sweep, 2, &out);
    merge(&out).unwrap();
    let reference = outputs(&out);
    let p0 = lines(&out.join("part-0-of-2.jsonl"));
    // The same record again in another part file: accepted, counted.
    let extra = out.join("part-0-of-1.jsonl");
    std::fs::write(&extra, format!("{}\n", p0[1])).unwrap();
    let r = merge(&out).unwrap();
    assert_eq!(r.duplicates, 1);
    assert_eq!(outputs(&out), reference);
    // The same cell with another best_cost, edited by hand: the record fails its checksum, and
    // the merge refuses it, naming its place, though it is the file's last line.
    let at = p0[1].find("\"best_cost\":").unwrap() + "\"best_cost\":".len();
    let end = at + p0[1][at..].find(',').unwrap();
    let changed = format!("{}1.5{}", &p0[1][..at], &p0[1][end..]);
    assert_ne!(changed, p0[1]);
    std::fs::write(&extra, format!("{changed}\n")).unwrap();
    match merge(&out) {
        Err(e @ SweepError::Corrupt { .. }) => {
            let m = e.to_string();
            assert!(m.contains("part-0-of-1.jsonl:1"), "{m}");
            assert!(m.contains("fails its checksum"), "{m}");
        }
        other => panic!("{other:?}"),
    }
    // Written as a record (another run's bits for the same cell, checked): an error naming
    // both file:line places.
    let mut other = tautline_sweep::record::Record::parse(&p0[1], &sweep.input_names()).unwrap();
    other.results.insert(
        "best_cost".to_owned(),
        tautline_sweep::record::RecordValue::Float(1.5),
    );
    std::fs::write(&extra, other.line()).unwrap();
    match merge(&out) {
        Err(e @ SweepError::Conflict { .. }) => {
            let m = e.to_string();
            assert!(m.contains("part-0-of-1.jsonl:1"), "{m}");
            assert!(m.contains("part-0-of-2.jsonl:2"), "{m}");
            assert!(m.contains("best_cost"), "{m}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_cells_are_named_with_the_commands_that_run_them() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(&spec_file(tmp.path(), TUNE_SPEC)).unwrap();
    let out = tmp.path().join("out");
    for i in [0, 2] {
        run_shard(&sweep, ShardId::new(i, 3).unwrap(), &out, &mut |_| {}).unwrap();
    }
    let p = partition(&sweep.costs, 3);
    match merge(&out) {
        Err(SweepError::Incomplete {
            missing, commands, ..
        }) => {
            assert_eq!(missing, p.shards[1]);
            assert_eq!(commands.lines().count(), 1);
            assert!(commands.contains("--shard 1/3"), "{commands}");
            assert!(commands.contains(&out.display().to_string()), "{commands}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_input_names_the_value() {
    let tmp = tempfile::tempdir().unwrap();
    let e = ShardId::parse("4/4").unwrap_err();
    assert!(
        e.is_bad_input() && e.to_string().contains("shard index 4"),
        "{e}"
    );
    let e = ShardId::parse("0/0").unwrap_err();
    assert!(e.to_string().contains("N = 0"), "{e}");
    assert!(ShardId::parse("x").is_err() && ShardId::parse("1/x").is_err());

    let text = TUNE_SPEC.replace(
        "disturbance.components.0.offset",
        "disturbance.components.0.ofset",
    );
    let e = Sweep::load(&spec_file(tmp.path(), &text)).unwrap_err();
    assert!(
        e.is_bad_input() && e.to_string().contains("\"ofset\""),
        "{e}"
    );
    let text = TUNE_SPEC.replace("\"plant.delay_s\"", "\"plant.delay_s.0\"");
    let e = Sweep::load(&spec_file(tmp.path(), &text)).unwrap_err();
    assert!(e.to_string().contains("plant.delay_s.0"), "{e}");
    let text = TUNE_SPEC.replace("\"heatmaps\"", "\"heatmap\"");
    let e = Sweep::load(&spec_file(tmp.path(), &text)).unwrap_err();
    assert!(e.is_bad_input() && e.to_string().contains("heatmap"), "{e}");
    // A delay above the controller's bound: the typed loader's check, naming the cell's field.
    let text = TUNE_SPEC.replace("0.05, 0.1, 0.15", "0.05, 0.1, 0.5");
    let e = Sweep::load(&spec_file(tmp.path(), &text)).unwrap_err();
    assert!(e.is_bad_input() && e.to_string().contains("0.5"), "{e}");

    // A Monte Carlo axis over a field the uncertainty section draws.
    let text = MC_SPEC.replace("cable.tension_max_n", "plant.delay_s");
    let e = Sweep::load(&spec_file(tmp.path(), &text)).unwrap_err();
    assert!(
        e.is_bad_input() && e.to_string().contains("draws this field"),
        "{e}"
    );
    let text = MC_SPEC.replace(
        "cable.tension_max_n",
        "disturbance.components.1.sines.0.phase_rad",
    );
    let e = Sweep::load(&spec_file(tmp.path(), &text)).unwrap_err();
    assert!(e.to_string().contains("sines[*].phase_rad"), "{e}");

    // An out folder holding another spec's parts.
    let sweep = Sweep::load(&spec_file(tmp.path(), TUNE_SPEC)).unwrap();
    let out = tmp.path().join("out");
    run_shard(&sweep, ShardId::new(0, 12).unwrap(), &out, &mut |_| {}).unwrap();
    let other = Sweep::load(&spec_file(
        tmp.path(),
        &TUNE_SPEC.replace("\"seed\": 3", "\"seed\": 4"),
    ))
    .unwrap();
    assert_ne!(other.hash, sweep.hash);
    let e = run_shard(&other, ShardId::new(0, 12).unwrap(), &out, &mut |_| {}).unwrap_err();
    assert!(e.is_bad_input(), "{e}");
    assert!(
        e.to_string().contains(&other.hash) && e.to_string().contains(&sweep.hash),
        "{e}"
    );
    // Also when only a part file (no sweep-spec.json) is left.
    std::fs::remove_file(out.join("sweep-spec.json")).unwrap();
    let e = run_shard(&other, ShardId::new(0, 12).unwrap(), &out, &mut |_| {}).unwrap_err();
    assert!(e.to_string().contains("part-0-of-12.jsonl"), "{e}");
}

#[test]
fn the_hash_ignores_layout_and_the_cells_are_the_axes_product() {
    let tmp = tempfile::tempdir().unwrap();
    let a = Sweep::load(&spec_file(tmp.path(), TUNE_SPEC)).unwrap();
    let compact: serde_json::Value = serde_json::from_str(TUNE_SPEC).unwrap();
    let b = Sweep::load(&spec_file(tmp.path(), &compact.to_string())).unwrap();
    assert_eq!(a.hash, b.hash);
    assert_eq!(a.cells(), 12);
    assert_eq!(a.choice(0), vec![0, 0, 0]);
    assert_eq!(a.choice(11), vec![1, 2, 1]);
    assert_eq!(a.choice(5), vec![0, 2, 1]);
    // Estimated cost: population (iterations + 1) runs of 500 steps.
    assert!(a.costs.iter().all(|&c| c == 4 * 3 * 500));
}

#[test]
fn a_robust_objective_needs_samples_and_an_uncertain_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    let no_samples = ROBUST_SPEC.replace(", \"samples\": 2", "");
    let err = Sweep::load(&spec_file(tmp.path(), &no_samples))
        .and_then(|s| s.check_cells())
        .unwrap_err()
        .to_string();
    assert!(err.contains("objective \"mean\" needs samples"), "{err}");
    let nominal_scenario = ROBUST_SPEC.replace("unknown-delay", "cable-20m");
    let err = Sweep::load(&spec_file(tmp.path(), &nominal_scenario))
        .and_then(|s| s.check_cells())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no uncertainty section for the robust objective"),
        "{err}"
    );
}

/// The full-scale robust tuning of the reproduction as a sweep: 6 cells, each a failures-first
/// tuning on feasible draws at one certified margin; the same job, shrunk, runs and records.
#[test]
fn the_unknown_delay_front_spec_plans_and_its_job_runs_small() {
    use tautline_sweep::spec::CellJob;
    use tautline_tune::robust_tuning::{Aggregate, Draws};
    let spec = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/sweeps/unknown-delay-front.json");
    let sweep = Sweep::load(&spec).unwrap();
    sweep.check_cells().unwrap();
    assert_eq!(sweep.cells(), 6);
    for k in 0..6 {
        match sweep.job_of(k).unwrap() {
            CellJob::Tune(job)
                if matches!(
                    job.params(),
                    tautline_tune::jobs::TuningParams {
                        robust: Some((Aggregate::Failures, 128)),
                        draws: Draws::Feasible,
                        population: 1000,
                        iterations: 100,
                        ..
                    }
                ) => {}
            other => panic!("cell {k}: {other:?}"),
        }
    }
    // The same job at a tiny scale through a shard run: a record with the winner.
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(&spec)
        .unwrap()
        .replace("\"population\": 1000", "\"population\": 4")
        .replace("\"iterations\": 100", "\"iterations\": 1")
        .replace("\"samples\": 128", "\"samples\": 2")
        .replace("\"values\": [0.0, 0.05, 0.1]", "\"values\": [0.1]")
        .replace("\"values\": [\"rtdc\", \"rc\"]", "\"values\": [\"rc\"]")
        .replace("\"scenario\": \"unknown-delay\",", "\"scenario\": \"unknown-delay\", \"set\": { \"time.horizon_s\": 0.3, \"guub.t_max_s\": 0.3 },");
    let small = Sweep::load(&spec_file(tmp.path(), &text)).unwrap();
    assert_eq!(small.cells(), 1);
    let out = tmp.path().join("out");
    run_all(&small, 1, &out);
    let rec = lines(&out.join("part-0-of-1.jsonl"));
    assert_eq!(rec.len(), 1);
    assert!(rec[0].contains("\"draws\":\"feasible\""), "{}", rec[0]);
    assert!(rec[0].contains("best_cost"), "{}", rec[0]);
}

/// A field the scenario's uncertainty draws cannot be set or swept in a job that draws samples:
/// every sample would overwrite it, and the results would not depend on the value. Refused at
/// load, naming the field and the uncertainty key; a nominal tuning may still sweep it.
#[test]
fn fields_the_uncertainty_draws_are_refused_where_samples_overwrite_them() {
    let tmp = tempfile::tempdir().unwrap();
    let set_drawn = MC_SPEC.replace(
        "\"set\": { \"time.horizon_s\": 0.3,",
        "\"set\": { \"plant.delay_s\": 0.1, \"time.horizon_s\": 0.3,",
    );
    let e = Sweep::load(&spec_file(tmp.path(), &set_drawn))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("set.plant.delay_s") && e.contains("\"plant.delay_s\""),
        "{e}"
    );
    let robust_axis = ROBUST_SPEC.replace(
        "{ \"path\": \"objective\", \"values\": [\"nominal\", \"mean\", \"cvar:0.5\"] }",
        "{ \"path\": \"objective\", \"values\": [\"nominal\", \"mean\"] }, { \"path\": \"plant.mass_kg\", \"values\": [1.3, 1.5] }",
    );
    let e = Sweep::load(&spec_file(tmp.path(), &robust_axis))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plant.mass_kg") && e.contains("every sample would overwrite"),
        "{e}"
    );
    let nominal_axis = robust_axis.replace("[\"nominal\", \"mean\"]", "[\"nominal\"]");
    Sweep::load(&spec_file(tmp.path(), &nominal_axis)).unwrap();
}

/// Two runs of different specs claiming one empty folder at the same moment: exactly one claims
/// it, the other gets `OtherSpec` (the spec file is created exclusively), 40 times over; two
/// runs of the same spec share it.
#[test]
fn one_empty_folder_is_claimed_by_one_spec() {
    use tautline_sweep::run::claim_out_dir;
    let tmp = tempfile::tempdir().unwrap();
    let a = Sweep::load(&spec_file(tmp.path(), TUNE_SPEC)).unwrap();
    let other = TUNE_SPEC.replace("\"seed\": 3", "\"seed\": 4");
    let b_dir = tmp.path().join("b");
    std::fs::create_dir(&b_dir).unwrap();
    let b = Sweep::load(&spec_file(&b_dir, &other)).unwrap();
    assert_ne!(a.hash, b.hash);
    for k in 0..40 {
        let out = tmp.path().join(format!("out-{k}"));
        let (ra, rb) = std::thread::scope(|s| {
            let ha = s.spawn(|| claim_out_dir(&a, &out));
            let hb = s.spawn(|| claim_out_dir(&b, &out));
            (ha.join().unwrap(), hb.join().unwrap())
        });
        let oks = [ra.is_ok(), rb.is_ok()].iter().filter(|o| **o).count();
        assert_eq!(oks, 1, "round {k}: {ra:?} {rb:?}");
        for r in [ra, rb] {
            if let Err(e) = r {
                assert!(matches!(e, SweepError::OtherSpec { .. }), "round {k}: {e}");
            }
        }
        let same = std::thread::scope(|s| {
            let h1 = s.spawn(|| claim_out_dir(&a, &tmp.path().join(format!("same-{k}"))));
            let h2 = s.spawn(|| claim_out_dir(&a, &tmp.path().join(format!("same-{k}"))));
            (h1.join().unwrap(), h2.join().unwrap())
        });
        assert!(same.0.is_ok() && same.1.is_ok(), "round {k}: {same:?}");
    }
}

/// A `samples` axis on a tuning job: planned and run with each cell's M when the objective is
/// robust (as the README and `TuneJob` say), refused naming the reason when it is nominal (the
/// axis would change nothing).
#[test]
fn a_samples_axis_on_a_robust_tuning_job_sets_each_cells_m() {
    use tautline_sweep::spec::CellJob;
    let tmp = tempfile::tempdir().unwrap();
    let text = r#"{
      "name": "tiny-m",
      "scenario": "unknown-delay",
      "set": { "time.horizon_s": 0.3, "guub.t_max_s": 0.3 },
      "job": { "tune": { "controller": "rc", "population": 4, "iterations": 1, "seed": 3, "objective": "mean" } },
      "axes": [ { "path": "samples", "values": [2, 3] } ]
    }"#;
    let sweep = Sweep::load(&spec_file(tmp.path(), text)).unwrap();
    sweep.check_cells().unwrap();
    for (k, m) in [(0, 2), (1, 3)] {
        match sweep.job_of(k).unwrap() {
            CellJob::Tune(job) => {
                assert_eq!(job.params().robust.map(|(_, got)| got), Some(m), "cell {k}")
            }
            other => panic!("cell {k}: {other:?}"),
        }
    }
    let nominal = text.replace(", \"objective\": \"mean\"", "");
    let err = Sweep::load(&spec_file(tmp.path(), &nominal))
        .and_then(|s| s.check_cells())
        .unwrap_err()
        .to_string();
    assert!(err.contains("nominal objective draws no samples"), "{err}");
}

#[test]
fn a_heatmap_value_that_no_cell_records_is_refused_at_plan() {
    // It passed plan and run and failed only at merge before.
    let tmp = tempfile::tempdir().unwrap();
    let text = TUNE_SPEC.replace("\"value\": \"best_fitness\"", "\"value\": \"best_fitnes\"");
    let e = Sweep::load(&spec_file(tmp.path(), &text)).unwrap_err();
    assert!(e.is_bad_input(), "{e}");
    let m = e.to_string();
    assert!(
        m.contains("heatmaps.0.value") && m.contains("\"best_fitnes\" is not a result"),
        "{m}"
    );
    // The results of both controllers are listed, and each one's gains are a valid value.
    assert!(m.contains("best.alpha") && m.contains("best.kp"), "{m}");
    for v in [
        "best.kp",
        "best.alpha",
        "spectral_abscissa_1_s",
        "plant.delay_s",
    ] {
        let text = TUNE_SPEC.replace(
            "\"value\": \"best_fitness\"",
            &format!("\"value\": \"{v}\""),
        );
        Sweep::load(&spec_file(tmp.path(), &text)).unwrap_or_else(|e| panic!("{v}: {e}"));
    }
    // A Monte Carlo sweep's results are its own: a tuning result is refused there.
    let mc = MC_SPEC.replace(
        "\n}",
        ",\n  \"heatmaps\": [ { \"x\": \"controller\", \"y\": \"cable.tension_max_n\", \"value\": \"best_cost\" } ]\n}",
    );
    let e = Sweep::load(&spec_file(tmp.path(), &mc)).unwrap_err();
    assert!(
        e.to_string().contains("\"best_cost\" is not a result"),
        "{e}"
    );
    let ok = mc.replace("best_cost", "fitness_p90");
    Sweep::load(&spec_file(tmp.path(), &ok)).unwrap();
}

#[test]
fn the_result_names_are_exactly_what_a_cell_records() {
    let tmp = tempfile::tempdir().unwrap();
    for text in [TUNE_SPEC, MC_SPEC] {
        let sweep = Sweep::load(&spec_file(tmp.path(), text)).unwrap();
        for k in [0, sweep.cells() - 1] {
            let setup = sweep.setup(k).unwrap();
            let got: Vec<String> = tautline_sweep::run_cell(&setup)
                .unwrap()
                .into_keys()
                .collect();
            assert_eq!(got, tautline_sweep::result_names(&setup.job), "cell {k}");
        }
    }
}

/// The temporary files a killed sweep leaves (`.<file>.tmp-<pid>` of an atomic write,
/// `.sweep-spec.json.claim-<pid>-<n>` of the folder's claim) are removed by the next run or
/// merge into the folder when their process is gone; a running process's and every other file
/// stay.
#[test]
fn a_killed_runs_temporary_files_are_removed_by_the_next_run_and_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(&spec_file(tmp.path(), TUNE_SPEC)).unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    // Above any pid_max (at most 2^22 on Linux): no such process.
    let gone = 4_000_000_000u32;
    let stale = [
        format!(".sweep-spec.json.tmp-{gone}"),
        format!(".sweep-spec.json.claim-{gone}-0"),
        format!(".sweep.csv.tmp-{gone}"),
    ];
    let kept = [
        format!(".other.json.tmp-{}", std::process::id()),
        ".notes.tmp-draft".to_owned(),
        format!("sweep-spec.json.tmp-{gone}"),
    ];
    for f in stale.iter().chain(&kept) {
        std::fs::write(out.join(f), "x").unwrap();
    }
    run_shard(&sweep, ShardId::new(0, 1).unwrap(), &out, &mut |_| {}).unwrap();
    for f in &stale {
        assert!(!out.join(f).exists(), "{f} left by the run");
    }
    for f in &kept {
        assert!(out.join(f).exists(), "{f} removed");
    }
    let late = format!(".sweep.parquet.tmp-{gone}");
    std::fs::write(out.join(&late), "x").unwrap();
    merge(&out).unwrap();
    assert!(!out.join(&late).exists(), "{late} left by the merge");
    assert!(out.join(&kept[0]).exists());
}

#[test]
fn the_cell_check_names_the_first_bad_cell_whatever_the_thread_count() {
    // Each value passes alone; the cells whose delay exceeds tau_max fail: 4, 5, 7, 8.
    let spec = r#"{
      "name": "bad-cells",
      "scenario": "cable-20m",
      "job": { "tune": { "controller": "rtdc", "population": 4, "iterations": 1 } },
      "axes": [
        { "path": "plant.delay_s", "values": [0.05, 0.15, 0.18] },
        { "path": "controller_knowledge.tau_max_s", "values": [0.2, 0.1, 0.12] }
      ]
    }"#;
    let tmp = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(&spec_file(tmp.path(), spec)).unwrap();
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let err = pool
            .install(|| sweep.check_cells())
            .unwrap_err()
            .to_string();
        assert!(err.contains("cell 4"), "{threads} threads: {err}");
        let err = pool
            .install(|| sweep.check_cells_in(&[8, 0, 7]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("cell 8"), "{threads} threads: {err}");
        assert!(
            pool.install(|| sweep.check_cells_in(&[0, 1, 2, 3, 6]))
                .is_ok()
        );
    }
}

#[test]
fn both_spellings_of_a_path_are_one_field_for_the_spec_checks() {
    let tmp = tempfile::tempdir().unwrap();
    let base = r#"{
      "name": "spellings",
      "scenario": "cable-20m",
      SET
      "job": { "tune": { "controller": "rtdc", "population": 4, "iterations": 1 } },
      "axes": [ AXES ]
    }"#;
    let with = |set: &str, axes: &str| base.replace("SET", set).replace("AXES", axes);
    // The bracket spelling edits the field the dot spelling does.
    let ok = with(
        "",
        r#"{ "path": "disturbance.components[0].offset", "values": [3.0, 5.0] }"#,
    );
    let sweep = Sweep::load(&spec_file(tmp.path(), &ok)).unwrap();
    sweep.check_cells().unwrap();
    let sc = sweep.scenario_of(1).unwrap();
    assert_eq!(sc.params().disturbance.components[0].offset, 5.0);
    // Two axes, or an axis and a `set` edit, over one field in two spellings: refused.
    let two = with(
        "",
        r#"{ "path": "disturbance.components[0].offset", "values": [3.0] },
           { "path": "disturbance.components.0.offset", "values": [4.0] }"#,
    );
    let err = Sweep::load(&spec_file(tmp.path(), &two))
        .unwrap_err()
        .to_string();
    assert!(err.contains("a second axis over the same path"), "{err}");
    let set = with(
        r#""set": { "disturbance.components.0.offset": 3.0 },"#,
        r#"{ "path": "disturbance.components[0].offset", "values": [4.0] }"#,
    );
    let err = Sweep::load(&spec_file(tmp.path(), &set))
        .unwrap_err()
        .to_string();
    assert!(err.contains("also in `set`"), "{err}");
}
