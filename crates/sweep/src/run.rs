//! Running cells and shards.
//!
//! Durability: a shard appends each cell's record to its part file with one `write` of the whole
//! line and then `fsync`s the file (`File::sync_data`) before the next cell starts; the part file
//! is created with its folder entry fsynced. A killed run leaves whole records and at most one
//! cut-off last line; a rerun reports that line, cuts it off (and fsyncs), and runs only the
//! cells without a record.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{Read as _, Seek as _, Write as _};
use std::path::{Path, PathBuf};
use std::time::Instant;

use tautline_tune::TuneError;
use tautline_tune::robust::{MaybeInfinite, Quantiles};

use crate::error::SweepError;
use crate::record::{Record, RecordValue};
use crate::spec::{CellJob, CellSetup, QUANTILE_SUFFIXES, Sweep, monte_carlo_job};
use crate::{SPEC_FILE, TOOL_VERSION, part_file_name};

/// Shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardId {
    /// Which (0-based).
    pub index: u64,
    /// Of how many.
    pub count: u64,
}

impl ShardId {
    /// Parses `I/N` (0 <= I < N).
    ///
    /// # Errors
    /// [`SweepError::Spec`] naming the text.
    pub fn parse(text: &str) -> Result<ShardId, SweepError> {
        let ctx = format!("--shard {text}");
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| SweepError::spec(&ctx, "expected I/N, e.g. 0/4"))?;
        let index: u64 = i.trim().parse().map_err(|_| {
            SweepError::spec(&ctx, format!("shard index {i:?} is not a whole number"))
        })?;
        let count: u64 = n.trim().parse().map_err(|_| {
            SweepError::spec(&ctx, format!("shard count {n:?} is not a whole number"))
        })?;
        ShardId::new(index, count).map_err(|m| SweepError::spec(ctx, m))
    }

    /// Checks `0 <= index < count`.
    ///
    /// # Errors
    /// A message naming the value.
    pub fn new(index: u64, count: u64) -> Result<ShardId, String> {
        if count == 0 {
            return Err("shard count N = 0: at least 1".to_owned());
        }
        if index >= count {
            return Err(format!(
                "shard index {index} is not below the shard count N = {count} (0 to {})",
                count - 1
            ));
        }
        Ok(ShardId { index, count })
    }
}

impl std::fmt::Display for ShardId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

fn quantile_results(out: &mut BTreeMap<String, RecordValue>, name: &str, q: &Option<Quantiles>) {
    let v = |x: Option<MaybeInfinite>| x.map_or(RecordValue::Null, |m| RecordValue::float(m.0));
    let values = [
        q.map(|q| q.p50),
        q.map(|q| q.p90),
        q.map(|q| q.p99),
        q.map(|q| q.max),
    ];
    for (suffix, x) in QUANTILE_SUFFIXES.iter().zip(values) {
        out.insert(format!("{name}_{suffix}"), v(x));
    }
}

/// Runs one cell in the current rayon pool and returns its results (tuning: the best gains
/// `best.<name>`, `best_cost`, `best_fitness`, `evaluations`, the winner's nominal linear
/// `stable` and `spectral_abscissa_1_s`; Monte Carlo: `failure_probability`, its Wilson interval,
/// quantiles of fitness, peak tension and settling time, the worst sample).
///
/// # Errors
/// [`SweepError::Cell`] when the tuning or Monte Carlo refuses its settings.
pub fn run_cell(setup: &CellSetup) -> Result<BTreeMap<String, RecordValue>, SweepError> {
    let cell = setup.index;
    let fail = |m: String| SweepError::Cell { cell, message: m };
    let sc = &setup.scenario;
    let mut out = BTreeMap::new();
    match &setup.job {
        CellJob::Tune(job) => {
            let rec = job
                .run(sc, &mut |_| {})
                .map_err(|e| fail(format!("tuning: {e}")))?;
            let (r, fitness) = (&rec.result, rec.fitness);
            let (stable, abscissa) = match &rec.stability {
                Ok(rep) => (
                    RecordValue::Bool(rep.stable),
                    RecordValue::float(rep.spectral_abscissa),
                ),
                Err(_) => (RecordValue::Null, RecordValue::Null),
            };
            for (k, v) in &r.best_params {
                out.insert(format!("best.{k}"), RecordValue::float(*v));
            }
            out.insert("best_cost".into(), RecordValue::float(r.best_cost));
            out.insert("best_fitness".into(), RecordValue::float(fitness));
            out.insert("evaluations".into(), RecordValue::UInt(r.evaluations));
            out.insert("stable".into(), stable);
            out.insert("spectral_abscissa_1_s".into(), abscissa);
        }
        CellJob::Robustness {
            spec,
            samples,
            seed,
        } => {
            let job = monte_carlo_job(sc, spec, *samples, *seed)
                .map_err(|e| fail(format!("Monte Carlo: {} {e}", e.setting)))?;
            let tally = job
                .run(|_| Ok::<(), TuneError>(()))
                .map_err(|e| fail(format!("Monte Carlo: {e}")))?;
            let rep = job.report(&tally, |_| String::new());
            out.insert(
                "failure_probability".into(),
                RecordValue::float(rep.failure_probability),
            );
            out.insert(
                "failure_ci95_lo".into(),
                RecordValue::float(rep.failure_ci95[0]),
            );
            out.insert(
                "failure_ci95_hi".into(),
                RecordValue::float(rep.failure_ci95[1]),
            );
            quantile_results(&mut out, "fitness", &rep.fitness_quantiles);
            quantile_results(&mut out, "peak_tension_n", &rep.peak_tension_n_quantiles);
            quantile_results(&mut out, "settle_time_s", &rep.settle_time_s_quantiles);
            let (wi, wf) = rep
                .worst_sample
                .map_or((RecordValue::Null, RecordValue::Null), |w| {
                    (RecordValue::UInt(w.index), RecordValue::float(w.fitness))
                });
            out.insert("worst_sample".into(), wi);
            out.insert("worst_fitness".into(), wf);
        }
    }
    Ok(out)
}

/// What a shard run did.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardReport {
    /// The part file.
    pub part: PathBuf,
    /// Cells of the shard.
    pub cells: u64,
    /// Cells already recorded (skipped).
    pub skipped: u64,
    /// Cells run now.
    pub ran: u64,
    /// A cut-off last record found and removed, as `file:line (bytes)`.
    pub truncated: Option<String>,
    /// Wall time of the whole run (s).
    pub wall_s: f64,
    /// Wall time inside the cells' own runs (s).
    pub cells_wall_s: f64,
}

fn fsync_dir(dir: &Path) -> Result<(), SweepError> {
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(SweepError::io(dir))
}

/// The pid a temporary file of a sweep names, if `name` is one: `.<file>.tmp-<pid>`
/// ([`write_atomic`]) or `.sweep-spec.json.claim-<pid>-<n>` (the spec file's claim).
fn temporary_pid(name: &str) -> Option<u32> {
    if !name.starts_with('.') {
        return None;
    }
    if let Some((_, pid)) = name.rsplit_once(".tmp-") {
        return pid.parse().ok();
    }
    let rest = name.strip_prefix(".sweep-spec.json.claim-")?;
    rest.split_once('-')?.0.parse().ok()
}

/// Removes the temporary files in `dir` that a killed sweep process left (those of
/// [`temporary_pid`] whose process is gone; Linux: no `/proc/<pid>`, and without `/proc`
/// nothing is removed). Files of running processes and every other file are left alone.
pub(crate) fn remove_stale_temporaries(dir: &Path) {
    let proc_fs = Path::new("/proc");
    if !proc_fs.is_dir() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(pid) = temporary_pid(&name)
            && pid != std::process::id()
            && !proc_fs.join(pid.to_string()).exists()
            && e.file_type().is_ok_and(|t| t.is_file())
        {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Writes `text` to `path` through a temporary file in the same folder, fsynced and renamed (the
/// temporary file removed if the write fails).
pub(crate) fn write_atomic(path: &Path, text: &[u8]) -> Result<(), SweepError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(text).and_then(|()| f.sync_all()))
        .map_err(SweepError::io(&tmp))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(SweepError::io(path)));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written?;
    fsync_dir(dir)
}

/// The spec hash a part file's first record carries, if it has one.
fn first_hash(path: &Path) -> Option<String> {
    let mut text = String::new();
    std::fs::File::open(path)
        .ok()?
        .take(4096)
        .read_to_string(&mut text)
        .ok()?;
    let key = "\"spec_hash\":\"";
    let start = text.find(key)? + key.len();
    let end = text[start..].find('"')? + start;
    Some(text[start..end].to_owned())
}

/// Checks that `dir` holds no other spec's parts and records this sweep's resolved spec there.
///
/// # Errors
/// [`SweepError::OtherSpec`] naming the file and both hashes; I/O errors.
pub fn claim_out_dir(sweep: &Sweep, dir: &Path) -> Result<(), SweepError> {
    std::fs::create_dir_all(dir).map_err(SweepError::io(dir))?;
    remove_stale_temporaries(dir);
    let spec_file = dir.join(SPEC_FILE);
    let claimed = spec_file.exists();
    if claimed {
        let text = std::fs::read_to_string(&spec_file).map_err(SweepError::io(&spec_file))?;
        let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        let found = v["spec_hash"].as_str().unwrap_or("(none)").to_owned();
        if found != sweep.hash {
            return Err(SweepError::OtherSpec {
                path: spec_file,
                found,
                expected: sweep.hash.clone(),
            });
        }
    }
    for entry in std::fs::read_dir(dir).map_err(SweepError::io(dir))? {
        let p = entry.map_err(SweepError::io(dir))?.path();
        // A folder no sweep claimed: a non-empty part file there is somebody else's (a sweep
        // writes its spec file before its first part).
        if !claimed && is_part_file(&p) && std::fs::metadata(&p).is_ok_and(|m| m.len() > 0) {
            return Err(SweepError::NotOurs { path: p });
        }
        if let Some(found) = is_part_file(&p).then(|| first_hash(&p)).flatten()
            && found != sweep.hash
        {
            return Err(SweepError::OtherSpec {
                path: p,
                found,
                expected: sweep.hash.clone(),
            });
        }
    }
    if !claimed {
        let text = serde_json::to_string_pretty(&sweep.resolved_json()).unwrap_or_default();
        claim_spec_file(sweep, &spec_file, text.as_bytes())?;
    }
    Ok(())
}

/// Writes the spec file only if none exists, atomically: the text goes to a temporary file that
/// is then hard-linked to the spec file's name, which fails if another run claimed the folder
/// first. Then the other run's hash decides: the same spec shares the folder, another is
/// [`SweepError::OtherSpec`]. Two runs of different specs started in one empty folder cannot both
/// claim it.
fn claim_spec_file(sweep: &Sweep, spec_file: &Path, text: &[u8]) -> Result<(), SweepError> {
    let dir = spec_file.parent().unwrap_or(Path::new("."));
    // Unique per claim, so that two claims of one process (threads) never share it.
    static CLAIMS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = CLAIMS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".sweep-spec.json.claim-{}-{n}", std::process::id()));
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(text).and_then(|()| f.sync_all()))
        .map_err(SweepError::io(&tmp));
    let linked = written.and_then(|()| match std::fs::hard_link(&tmp, spec_file) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(SweepError::io(spec_file)(e)),
    });
    let _ = std::fs::remove_file(&tmp);
    if linked? {
        return fsync_dir(dir);
    }
    let other = std::fs::read_to_string(spec_file).map_err(SweepError::io(spec_file))?;
    let v: serde_json::Value = serde_json::from_str(&other).unwrap_or_default();
    let found = v["spec_hash"].as_str().unwrap_or("(none)").to_owned();
    if found == sweep.hash {
        Ok(())
    } else {
        Err(SweepError::OtherSpec {
            path: spec_file.to_path_buf(),
            found,
            expected: sweep.hash.clone(),
        })
    }
}

/// True for a `part-I-of-N.jsonl` file name.
pub fn is_part_file(p: &Path) -> bool {
    p.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with("part-") && n.ends_with(".jsonl"))
}

/// Runs shard `shard` of `sweep` into `dir` (see the module docs); `progress` sees each record
/// as it is made durable. Cells run in the current rayon pool, one after the other.
///
/// # Errors
/// Bad input ([`SweepError::OtherSpec`]), a corrupt part file, I/O errors, a cell that fails.
pub fn run_shard(
    sweep: &Sweep,
    shard: ShardId,
    dir: &Path,
    progress: &mut dyn FnMut(&Record),
) -> Result<ShardReport, SweepError> {
    let t0 = Instant::now();
    sweep.check_shards("--shard", shard.count)?;
    claim_out_dir(sweep, dir)?;
    let part = dir.join(part_file_name(shard.index, shard.count));
    let existed = part.exists();
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .append(true)
        .create(true)
        .open(&part)
        .map_err(SweepError::io(&part))?;
    if !existed {
        fsync_dir(dir)?;
    }
    let mut text = String::new();
    file.read_to_string(&mut text)
        .map_err(SweepError::io(&part))?;
    // Whole lines are records; a last line without its `\n` (or that does not parse) is cut.
    let names = sweep.input_names();
    let mut done = BTreeSet::new();
    let mut keep = 0usize;
    let mut truncated = None;
    let mut line_no = 0usize;
    let mut offset = 0usize;
    while offset < text.len() {
        line_no += 1;
        let end = text[offset..].find('\n').map(|e| offset + e);
        let line = &text[offset..end.unwrap_or(text.len())];
        let is_last = end.is_none_or(|e| e + 1 >= text.len());
        match (end, Record::parse(line, &names)) {
            (Some(e), Ok(r)) => {
                if r.spec_hash != sweep.hash {
                    return Err(SweepError::OtherSpec {
                        path: part.clone(),
                        found: r.spec_hash,
                        expected: sweep.hash.clone(),
                    });
                }
                done.insert(r.cell);
                keep = e + 1;
                offset = e + 1;
            }
            (_, Err(e)) if !is_last || e.edited => {
                return Err(SweepError::Corrupt {
                    place: format!("{}:{line_no}", part.display()),
                    message: e.message,
                });
            }
            _ => {
                truncated = Some(format!(
                    "{}:{line_no} ({} bytes)",
                    part.display(),
                    text.len() - offset
                ));
                break;
            }
        }
    }
    if keep < text.len() {
        file.set_len(keep as u64)
            .and_then(|()| file.sync_all())
            .map_err(SweepError::io(&part))?;
        file.seek(std::io::SeekFrom::End(0))
            .map_err(SweepError::io(&part))?;
    }
    let p = crate::partition(&sweep.costs, shard.count);
    let mine = &p.shards[shard.index as usize];
    // This shard's cells, all checked before the first runs (the other shards check theirs).
    sweep.check_cells_in(mine)?;
    let mut report = ShardReport {
        part: part.clone(),
        cells: mine.len() as u64,
        skipped: 0,
        ran: 0,
        truncated,
        wall_s: 0.0,
        cells_wall_s: 0.0,
    };
    for &k in mine {
        if done.contains(&k) {
            report.skipped += 1;
            continue;
        }
        let setup = sweep.setup(k)?;
        let t = Instant::now();
        let results = run_cell(&setup)?;
        let wall_s = t.elapsed().as_secs_f64();
        report.cells_wall_s += wall_s;
        let rec = Record {
            spec_hash: sweep.hash.clone(),
            cell: k,
            shard: [shard.index, shard.count],
            inputs: sweep.inputs(k),
            results,
            wall_s,
            tool_version: TOOL_VERSION.to_owned(),
        };
        file.write_all(rec.line().as_bytes())
            .and_then(|()| file.sync_data())
            .map_err(SweepError::io(&part))?;
        report.ran += 1;
        progress(&rec);
    }
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(report)
}
