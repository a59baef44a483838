//! `cargo xtask reproduce`: runs `tautline_tune::reproduce` into a staging folder, then moves it into
//! place (an interrupted run leaves no half-written report), with a progress bar on a terminal and
//! optional comparison against (or blessing of) the golden summary in `fixtures/golden/`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use tautline_control::LaneWidth;
use tautline_tune::report::REPORT_TITLE;
use tautline_tune::reproduce::{Event, PAPER, ReproduceConfig, reproduce};

use crate::golden;

/// Options of `cargo xtask reproduce`.
#[derive(clap::Args)]
pub struct Args {
    /// Small population and few iterations: a smoke test of the whole pipeline (about a second).
    #[arg(long)]
    quick: bool,
    /// Output folder (default: target/reproduce in the workspace root, from any directory).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Seed of every tuning run, a whole number from 0 to 2^64 - 1 (default: each scenario's own
    /// seed). Not with --check or --bless: the golden summary is made with the scenarios' seeds.
    #[arg(
        long,
        allow_negative_numbers = true,
        value_parser = crate::flags::parse_seed,
        conflicts_with_all = ["check", "bless"]
    )]
    seed: Option<u64>,
    /// Worker threads, from 1 to 1024 (default: all cores).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::flags::parse_threads)]
    threads: Option<u64>,
    /// SIMD width of the tunings' bulk evaluation: auto, scalar, avx2 or avx512 (results do not
    /// depend on it; an unavailable width is an error).
    #[arg(long, default_value = "auto", value_parser = crate::flags::parse_lanes)]
    lanes: LaneWidth,
    /// Compare the results with fixtures/golden/ (tolerances in docs/math.md); fail on a mismatch.
    #[arg(long, conflicts_with = "bless")]
    check: bool,
    /// Write the results as the new golden summary in fixtures/golden/.
    #[arg(long)]
    bless: bool,
}

/// The file every output folder of this command carries, so that a later run knows the folder is
/// its own to replace.
const MARKER: &str = ".tautline-reproduce";

/// Whether `dir` is an earlier output of this command: it has the marker, or (outputs written
/// before the marker existed) a `report.md` with this command's title and a `summary.json` whose
/// `paper` is this project's. Two files of those names alone are not enough.
fn is_earlier_output(dir: &Path) -> bool {
    if dir.join(MARKER).is_file() {
        return true;
    }
    let report_ok =
        std::fs::read_to_string(dir.join("report.md")).is_ok_and(|t| t.starts_with(REPORT_TITLE));
    let summary_ok = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| {
            v["paper"].as_str().is_some_and(|p| p == PAPER) && v.get("timing").is_some()
        });
    report_ok && summary_ok
}

/// Refuses an `--out` that the final move would destroy: a file or a link, a path without a final
/// name (`.`, `..`, `/`, empty), or a non-empty folder that is not an earlier output
/// ([`is_earlier_output`]). `out` is normalised first ([`normalise`]).
fn check_out(out: &Path) -> anyhow::Result<()> {
    let named = out
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n != "." && n != "..");
    if !named {
        bail!(
            "--out {}: name a folder to create (for example out/reproduce), not the current, parent or root folder",
            out.display()
        );
    }
    let Ok(meta) = std::fs::symlink_metadata(out) else {
        return Ok(());
    };
    if !meta.is_dir() {
        bail!(
            "--out {}: a file (or link) of that name exists, and the output folder would replace it; choose another path",
            out.display()
        );
    }
    let empty = std::fs::read_dir(out)
        .with_context(|| format!("--out {}: reading the folder", out.display()))?
        .next()
        .is_none();
    if !(empty || is_earlier_output(out)) {
        bail!(
            "--out {}: the folder exists and is not an earlier output of `cargo xtask reproduce`; its contents would be replaced, so choose a new or empty folder",
            out.display()
        );
    }
    Ok(())
}

/// `out` without a trailing `/` or `/.` (so that `link/` is checked as the link and `foo/.` as
/// `foo`); `..` components stay, and a path ending in one has no final name.
fn normalise(out: &Path) -> PathBuf {
    out.components().collect()
}

/// Whether the process that made a staging folder `.<name>.partial-<pid>` is still running
/// (Linux: `/proc/<pid>`; where there is no `/proc` every such folder counts as a leftover).
fn staging_owner_alive(folder_name: &str, prefix: &str) -> bool {
    let Some(pid) = folder_name
        .strip_prefix(prefix)
        .and_then(|p| p.parse::<u32>().ok())
    else {
        return false;
    };
    pid != std::process::id()
        && Path::new("/proc").is_dir()
        && Path::new("/proc").join(pid.to_string()).exists()
}

/// Runs the reproduction.
pub fn run(args: Args) -> anyhow::Result<()> {
    // clap has checked the flags (bad values exit with code 2 before this runs).
    let threads = match args.threads {
        Some(n) => usize::try_from(n).context("--threads does not fit this machine's usize")?,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("building the thread pool")?;
    let mut cfg = ReproduceConfig::new(args.quick, threads);
    cfg.seed = args.seed;
    cfg.lanes = args.lanes;

    let out = normalise(
        &args
            .out
            .clone()
            .unwrap_or_else(|| crate::paths::default_out("reproduce")),
    );
    // Before any work: the output replaces `out` at the end, so `out` must be new, empty or an
    // earlier output (never a file or a folder of the user's).
    check_out(&out)?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    let name = out
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("reproduce");
    // Leftovers of interrupted runs go first (not the staging folder of a run still going).
    let prefix = format!(".{name}.partial-");
    if let Ok(entries) = std::fs::read_dir(parent) {
        for e in entries.flatten() {
            let file_name = e.file_name().to_string_lossy().into_owned();
            if file_name.starts_with(&prefix) && !staging_owner_alive(&file_name, &prefix) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
    let staging = parent.join(format!("{prefix}{}", std::process::id()));
    std::fs::create_dir(&staging).with_context(|| {
        format!(
            "--out {}: cannot create the staging folder {} beside it",
            out.display(),
            staging.display()
        )
    })?;

    let bar = ProgressBar::new(0);
    if std::io::stderr().is_terminal() {
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg:32} [{bar:30}] {pos}/{len} {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    let quiet = bar.is_hidden();
    let mut on_event = |e: Event<'_>| match e {
        Event::RunStarted(label, iters) => {
            bar.set_length(iters as u64);
            bar.set_position(0);
            bar.set_message(label.to_string());
        }
        Event::Iteration(i, _) => bar.set_position(i as u64),
        Event::RunFinished(label, best) => {
            if quiet {
                eprintln!("reproduce: {label}: best fitness {best:.6}");
            } else {
                bar.println(format!("{label}: best fitness {best:.6}"));
            }
        }
        Event::Stage(s) => bar.set_message(s.to_string()),
    };
    let result = pool.install(|| reproduce(&staging, &cfg, &mut on_event));
    bar.finish_and_clear();
    let summary = match result {
        Ok(s) => s,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e).context("reproduction failed");
        }
    };
    let golden_path = golden::path(args.quick);
    if args.bless {
        golden::bless(&summary, &golden_path)?;
        eprintln!("reproduce: blessed {}", golden_path.display());
    }
    let check = if args.check {
        Some(golden::check(&summary, &golden_path))
    } else {
        None
    };
    // Mark the folder as ours, and check `out` again: something may have appeared there while
    // the run went on.
    std::fs::write(
        staging.join(MARKER),
        "written by `cargo xtask reproduce`; a later run replaces this folder\n",
    )
    .with_context(|| format!("writing {}", staging.join(MARKER).display()))?;
    if let Err(e) = check_out(&out) {
        bail!(
            "{e}; the results of this run are kept in {} (until the next run with this --out)",
            staging.display()
        );
    }
    // Move into place: the old output is renamed aside first, so at every moment one complete
    // output exists under `out` or its backup.
    let backup = parent.join(format!(".{name}.previous"));
    if backup.exists() {
        std::fs::remove_dir_all(&backup)?;
    }
    if out.exists() {
        std::fs::rename(&out, &backup)
            .with_context(|| format!("moving the old {} aside", out.display()))?;
    }
    std::fs::rename(&staging, &out)
        .with_context(|| format!("moving {} to {}", staging.display(), out.display()))?;
    if backup.exists() {
        std::fs::remove_dir_all(&backup)
            .with_context(|| format!("removing {}", backup.display()))?;
    }
    println!(
        "reproduce: wrote {} (report.md, summary.json, figures/, data/, inputs/) in {:.1} s on {} thread{}",
        out.display(),
        summary.timing.total_wall_s,
        threads,
        if threads == 1 { "" } else { "s" }
    );
    for r in &summary.timing.runs {
        println!(
            "  {:32} {:8.2} s {:10} evaluations {:10.0} evaluations/s",
            r.label, r.wall_s, r.evaluations, r.evals_per_s
        );
    }
    if let Some(c) = check {
        let mismatches = c?;
        if mismatches.is_empty() {
            // `crates/model/../../fixtures/...` reads better resolved.
            let shown = golden_path
                .canonicalize()
                .unwrap_or_else(|_| golden_path.clone());
            println!("reproduce --check: matches {}", shown.display());
        } else {
            for m in &mismatches {
                eprintln!("mismatch: {m}");
            }
            bail!(
                "{} values differ from {}",
                mismatches.len(),
                golden_path.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{MARKER, PAPER, REPORT_TITLE, is_earlier_output, normalise, staging_owner_alive};
    use std::path::Path;

    #[test]
    fn only_this_command_s_folders_count_as_earlier_outputs() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(
            d.join("summary.json"),
            r#"{"paper": "someone else", "timing": {}}"#,
        )
        .unwrap();
        std::fs::write(d.join("report.md"), format!("{REPORT_TITLE}\n")).unwrap();
        assert!(!is_earlier_output(d), "another paper's summary");
        let ours = serde_json::json!({"paper": PAPER, "timing": {}});
        std::fs::write(d.join("summary.json"), ours.to_string()).unwrap();
        assert!(is_earlier_output(d), "an output from before the marker");
        std::fs::write(d.join("report.md"), "# notes\n").unwrap();
        assert!(!is_earlier_output(d), "a report of another title");
        std::fs::write(d.join(MARKER), "").unwrap();
        assert!(is_earlier_output(d), "the marker alone decides");
    }

    #[test]
    fn trailing_slashes_and_dots_are_dropped() {
        assert_eq!(normalise(Path::new("out/repro/")), Path::new("out/repro"));
        assert_eq!(normalise(Path::new("out/repro/.")), Path::new("out/repro"));
        assert_eq!(normalise(Path::new("out/..")).file_name(), None);
        assert_eq!(normalise(Path::new("")).file_name(), None);
    }

    #[test]
    fn a_staging_folder_of_a_running_process_is_kept() {
        let prefix = ".repro.partial-";
        // pid 1 always runs where there is a /proc; a pid past the kernel's limit never does.
        if Path::new("/proc/1").exists() {
            assert!(staging_owner_alive(".repro.partial-1", prefix));
        }
        assert!(!staging_owner_alive(".repro.partial-4294967295", prefix));
        assert!(!staging_owner_alive(".repro.partial-x", prefix));
        let own = format!("{prefix}{}", std::process::id());
        assert!(
            !staging_owner_alive(&own, prefix),
            "our own pid is a leftover"
        );
    }
}
