//! `tautline sweep`: sweeps of tunings and Monte Carlo runs over scenario fields
//! ([`tautline_sweep`]): `plan` (cells and estimated cost), `run` (one shard into its part file,
//! resumable), `merge` (checks and tables), `slurm` (the sbatch scripts of a job array).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use serde_json::json;
use tautline_sweep::slurm::{self, SlurmOptions};
use tautline_sweep::{ShardId, Sweep, SweepError, partition};

use super::{CmdError, CmdResult, bad};

/// Options of `tautline sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// The number of cells, their estimated cost (simulated steps) and a sample of them.
    Plan {
        /// The sweep spec (JSON).
        spec: PathBuf,
        /// Also show the split into this many shards.
        #[arg(long, value_name = "N")]
        shards: Option<u64>,
        /// Print one JSON object (`cells`, `estimated_steps`, ...).
        #[arg(long)]
        json: bool,
    },
    /// Runs the cells of shard I of N, appending one durable record per cell to
    /// DIR/part-I-of-N.jsonl; cells already recorded there are skipped.
    Run {
        /// The sweep spec (JSON).
        spec: PathBuf,
        /// The shard, I/N (0 <= I < N).
        #[arg(long, value_name = "I/N")]
        shard: String,
        /// The out folder (shared by every shard).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Worker threads (default: every core; the results do not depend on it).
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
    },
    /// Checks the part files in DIR and writes sweep.csv, sweep.json, sweep.parquet and the
    /// spec's heatmaps there; exit 1 naming the missing cells when the set is incomplete.
    Merge {
        /// The out folder of the runs.
        dir: PathBuf,
    },
    /// Writes the sbatch scripts of a job array (one task per shard) and of its merge into DIR
    /// and prints the commands that submit them.
    Slurm {
        /// The sweep spec (JSON).
        spec: PathBuf,
        /// Shards (array tasks).
        #[arg(long, value_name = "N")]
        shards: u64,
        /// The out folder (on a file system every node sees).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Slurm partition.
        #[arg(long, value_name = "P")]
        partition: Option<String>,
        /// Time limit per task (Slurm's format, e.g. 01:00:00).
        #[arg(long, value_name = "T")]
        time: Option<String>,
        /// CPUs per task (the task's --threads).
        #[arg(long, value_name = "C")]
        cpus_per_task: Option<u32>,
        /// Memory per task (e.g. 2G).
        #[arg(long, value_name = "M")]
        mem: Option<String>,
    },
}

fn of(e: SweepError) -> CmdError {
    if e.is_bad_input() {
        CmdError::BadInput(anyhow!(e))
    } else {
        CmdError::Failed(anyhow!(e))
    }
}

fn io(e: std::io::Error) -> CmdError {
    CmdError::Failed(anyhow!(e).context("writing to stdout"))
}

fn load(spec: &Path) -> Result<Sweep, CmdError> {
    let sweep = load_unchecked(spec)?;
    sweep.check_cells().map_err(of)?;
    Ok(sweep)
}

/// The spec loaded and its settings checked, its cells not yet.
fn load_unchecked(spec: &Path) -> Result<Sweep, CmdError> {
    Sweep::load(spec).map_err(|e| match e {
        SweepError::Io { .. } => bad(anyhow!(e)),
        other => of(other),
    })
}

fn absolute(p: &Path) -> Result<PathBuf, CmdError> {
    std::path::absolute(p).map_err(|e| bad(anyhow!(e).context(format!("{}", p.display()))))
}

/// Runs the subcommand.
pub fn run(args: Args) -> CmdResult {
    match args.command {
        Command::Plan { spec, shards, json } => plan(&spec, shards, json),
        Command::Run {
            spec,
            shard,
            out,
            threads,
        } => run_shard(&spec, &shard, &out, threads),
        Command::Merge { dir } => merge(&dir),
        Command::Slurm {
            spec,
            shards,
            out,
            partition,
            time,
            cpus_per_task,
            mem,
        } => {
            if shards == 0 {
                return Err(bad(anyhow!("--shards 0: at least 1")));
            }
            if cpus_per_task == Some(0) {
                return Err(bad(anyhow!("--cpus-per-task 0: at least 1")));
            }
            for (flag, v) in [
                ("--partition", &partition),
                ("--time", &time),
                ("--mem", &mem),
            ] {
                if let Some(v) = v {
                    slurm::check_word(flag, v).map_err(|m| bad(anyhow!(m)))?;
                }
            }
            let sweep = load(&spec)?;
            sweep.check_shards("--shards", shards).map_err(of)?;
            super::output::check_out_dir(&out)?;
            let out = absolute(&out)?;
            tautline_sweep::run::claim_out_dir(&sweep, &out).map_err(of)?;
            let logs = out.join("logs");
            std::fs::create_dir_all(&logs).map_err(|e| {
                CmdError::Failed(anyhow!(e).context(format!("creating {}", logs.display())))
            })?;
            let exe = std::env::current_exe().map_err(|e| {
                CmdError::Failed(anyhow!(e).context("locating the tautline binary"))
            })?;
            let o = SlurmOptions {
                exe,
                spec: absolute(&spec)?,
                out: out.clone(),
                shards,
                partition,
                time,
                cpus_per_task,
                mem,
                job_name: format!("tautline-{}", sweep.spec.name),
            };
            let mut written = Vec::new();
            for (name, text) in [
                (slurm::ARRAY_SCRIPT, slurm::array_script(&o)),
                (slurm::MERGE_SCRIPT, slurm::merge_script(&o)),
            ] {
                let p = out.join(name);
                std::fs::write(&p, text).map_err(|e| {
                    CmdError::Failed(anyhow!(e).context(format!("writing {}", p.display())))
                })?;
                written.push(p);
            }
            let mut so = std::io::stdout().lock();
            for p in &written {
                writeln!(so, "wrote {}", p.display()).map_err(io)?;
            }
            writeln!(so, "submit with:").map_err(io)?;
            for c in slurm::submit_commands(&out) {
                writeln!(so, "  {c}").map_err(io)?;
            }
            Ok(())
        }
    }
}

fn plan(spec: &Path, shards: Option<u64>, as_json: bool) -> CmdResult {
    if shards == Some(0) {
        return Err(bad(anyhow!("--shards 0: at least 1")));
    }
    let sweep = load(spec)?;
    if let Some(s) = shards {
        sweep.check_shards("--shards", s).map_err(of)?;
    }
    let n = sweep.cells();
    let sample: Vec<serde_json::Value> = (0..n.min(5))
        .chain(if n > 5 { vec![n - 1] } else { vec![] })
        .map(|k| {
            let inputs: serde_json::Map<String, serde_json::Value> = sweep
                .inputs(k)
                .into_iter()
                .map(|(name, v)| (name, serde_json::from_str(&v.json()).unwrap_or_default()))
                .collect();
            json!({"cell": k, "inputs": inputs, "estimated_steps": sweep.costs[k as usize]})
        })
        .collect();
    let split = shards.map(|s| {
        let p = partition(&sweep.costs, s);
        json!({
            "shards": s,
            "cells": p.shards.iter().map(|c| c.len()).collect::<Vec<_>>(),
            "estimated_steps": p.loads,
            "imbalance": p.imbalance(),
        })
    });
    let value = json!({
        "name": sweep.spec.name,
        "spec_hash": sweep.hash,
        "cells": n,
        "estimated_steps": sweep.estimated_steps(),
        "axes": sweep.axes.iter().map(|a| json!({"path": a.path, "values": a.values.len()})).collect::<Vec<_>>(),
        "sample": sample,
        "partition": split,
    });
    let mut so = std::io::stdout().lock();
    if as_json {
        writeln!(so, "{value:#}").map_err(io)?;
        return Ok(());
    }
    writeln!(
        so,
        "sweep {}: {} cells, {} simulated steps estimated (spec hash {})",
        sweep.spec.name,
        n,
        sweep.estimated_steps(),
        &sweep.hash[..16]
    )
    .map_err(io)?;
    for a in &sweep.axes {
        let vals: Vec<String> = a.values.iter().take(8).map(|v| v.text()).collect();
        let more = if a.values.len() > 8 { ", ..." } else { "" };
        writeln!(
            so,
            "  axis {} ({}): {}{more}",
            a.path,
            a.values.len(),
            vals.join(", ")
        )
        .map_err(io)?;
    }
    for s in &sample {
        writeln!(
            so,
            "  cell {}: {} (est. {} steps)",
            s["cell"], s["inputs"], s["estimated_steps"]
        )
        .map_err(io)?;
    }
    if let Some(s) = split {
        writeln!(
            so,
            "  {} shards: cells {}, estimated steps {}; heaviest {:.1} % above the mean",
            s["shards"],
            s["cells"],
            s["estimated_steps"],
            100.0 * s["imbalance"].as_f64().unwrap_or(0.0)
        )
        .map_err(io)?;
    }
    Ok(())
}

fn run_shard(spec: &Path, shard: &str, out: &Path, threads: Option<usize>) -> CmdResult {
    let id = ShardId::parse(shard).map_err(of)?;
    // The shard checks its own cells before it runs any (`tautline_sweep::run_shard`), not the
    // whole sweep's: `plan` checks them all once.
    let sweep = load_unchecked(spec)?;
    // A file or a dangling link is refused up front, naming the path, as every `--out` is.
    super::output::check_out_dir(out)?;
    let pool = super::worker_pool(threads)?;
    let mut done = 0usize;
    let report = pool
        .install(|| {
            tautline_sweep::run_shard(&sweep, id, out, &mut |r| {
                done += 1;
                eprintln!(
                    "shard {id}: cell {} recorded ({:.2} s) [{done} run now]",
                    r.cell, r.wall_s
                );
            })
        })
        .map_err(of)?;
    if let Some(t) = &report.truncated {
        eprintln!("shard {id}: a cut-off last record at {t} was removed (its cell runs again)");
    }
    let overhead = report.wall_s - report.cells_wall_s;
    let mut so = std::io::stdout().lock();
    writeln!(
        so,
        "shard {id}: {} cells ({} already recorded, {} run now) in {:.3} s; cells {:.3} s, overhead {:.3} s ({:.2} %); {}",
        report.cells,
        report.skipped,
        report.ran,
        report.wall_s,
        report.cells_wall_s,
        overhead,
        if report.cells_wall_s > 0.0 { 100.0 * overhead / report.cells_wall_s } else { 0.0 },
        report.part.display()
    )
    .map_err(io)?;
    Ok(())
}

fn merge(dir: &Path) -> CmdResult {
    let t0 = std::time::Instant::now();
    // The merged files replace the folder's earlier ones as one unit (`output::Staging`); a
    // folder that does not exist is the library's error to name.
    let staging = if dir.is_dir() {
        Some(super::output::Staging::new(dir)?)
    } else {
        None
    };
    let into = staging.as_ref().map_or(dir, |s| s.path());
    let mut report = match tautline_sweep::merge_into(dir, into) {
        Ok(r) => r,
        Err(e @ SweepError::Incomplete { .. }) => return Err(CmdError::Failed(anyhow!(e))),
        Err(e) => return Err(of(e)),
    };
    if let Some(staging) = staging {
        report.files = staging.commit(&report.files)?;
    }
    for t in &report.truncated {
        eprintln!("warning: {t}: a cut-off last record, ignored (not merged)");
    }
    let mut so = std::io::stdout().lock();
    writeln!(
        so,
        "merged {} cells from {} records in {} part files ({} identical duplicates, {} cut-off records ignored) in {:.3} s",
        report.cells,
        report.records,
        report.parts.len(),
        report.duplicates,
        report.truncated.len(),
        t0.elapsed().as_secs_f64()
    )
    .map_err(io)?;
    for f in &report.files {
        writeln!(so, "wrote {}", f.display()).map_err(io)?;
    }
    Ok(())
}
