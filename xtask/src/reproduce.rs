//! `cargo xtask reproduce`: runs `tautline_reproduce::reproduce` into a staging folder, then moves it into
//! place (an interrupted run leaves no half-written report), with a progress bar on a terminal and
//! optional comparison against (or blessing of) the golden summary in `fixtures/golden/`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use tautline_control::LaneWidth;
use tautline_reproduce::report::REPORT_TITLE;
use tautline_reproduce::reproduce::{Event, PAPER, ReproduceConfig, Summary, reproduce};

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
    /// Write the results as the new golden summary in fixtures/golden/ (and the golden
    /// trajectories the control tests compare: the one way to bless a golden file).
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

/// The first line of [`MARKER`]; a staging folder's marker adds `pid <pid>` on the next line.
const MARKER_TEXT: &str = "written by `cargo xtask reproduce`; a later run replaces this folder";

/// The pid recorded in `dir`'s marker, if `dir` carries this command's marker with one.
fn marker_pid(dir: &Path) -> Option<u32> {
    let text = std::fs::read_to_string(dir.join(MARKER)).ok()?;
    let mut lines = text.lines();
    if lines.next()? != MARKER_TEXT {
        return None;
    }
    lines.next()?.strip_prefix("pid ")?.trim().parse().ok()
}

/// Writes this command's marker into `dir`, with this process's pid.
fn write_marker(dir: &Path) -> anyhow::Result<()> {
    let path = dir.join(MARKER);
    std::fs::write(
        &path,
        format!("{MARKER_TEXT}\npid {}\n", std::process::id()),
    )
    .with_context(|| format!("writing {}", path.display()))
}

/// Whether process `pid` is running (Linux: `/proc/<pid>`; where there is no `/proc`, no other
/// process counts as running). This process counts as gone: its own leftovers are its to remove.
fn process_alive(pid: u32) -> bool {
    pid != std::process::id()
        && Path::new("/proc").is_dir()
        && Path::new("/proc").join(pid.to_string()).exists()
}

/// Whether a `.<name>.partial-*` folder is a leftover of this command to remove: it carries this
/// command's marker with the pid of the run that made it, and that process is gone. Anything else
/// (a user's folder of that name, a running reproduction's staging folder) is left alone.
fn is_stale_staging(dir: &Path) -> bool {
    std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir())
        && marker_pid(dir).is_some_and(|pid| !process_alive(pid))
}

/// Whether a `.<name>.previous` folder is this command's backup of an earlier output: a folder
/// (not a link) that is an earlier output ([`is_earlier_output`]).
fn is_own_backup(dir: &Path) -> bool {
    std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir()) && is_earlier_output(dir)
}

/// The steps of the final move, where the fault-injection hook of the tests can stop it as a kill
/// would.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum MoveStep {
    /// The old output was renamed to `.<name>.previous` (two-rename path only).
    OldMovedAside,
    /// The new output is in place; the old one is still to be removed.
    NewInPlace,
}

#[cfg(test)]
thread_local! {
    /// The step after which [`fault_point`] fails, as if the process were killed there.
    static KILL_AFTER: std::cell::Cell<Option<MoveStep>> = const { std::cell::Cell::new(None) };
}

/// Fault-injection hook (tests only): stops the move after `step` when a test asks for it.
#[cfg_attr(not(test), inline(always))]
fn fault_point(step: MoveStep) -> anyhow::Result<()> {
    #[cfg(test)]
    if KILL_AFTER.with(|k| k.get()) == Some(step) {
        bail!("fault injected after {step:?}");
    }
    let _ = step;
    Ok(())
}

/// How the new output was moved into place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Swap {
    /// There was no old output: one rename.
    Fresh,
    /// One atomic exchange (Linux `renameat2(RENAME_EXCHANGE)`): `out` was never missing.
    Exchanged,
    /// Two renames (the platform or file system has no exchange): between them `out` was
    /// missing and the old output was in `.<name>.previous`, which the next run restores.
    TwoRenames,
}

/// Exchanges `a` and `b` atomically (both must exist). `Ok(false)` when the platform or the file
/// system cannot.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> anyhow::Result<bool> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    use rustix::io::Errno;
    match renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE) {
        Ok(()) => Ok(true),
        Err(Errno::INVAL | Errno::NOSYS | Errno::OPNOTSUPP) => Ok(false),
        Err(e) => Err(std::io::Error::from(e))
            .with_context(|| format!("exchanging {} and {}", a.display(), b.display())),
    }
}

/// Exchanges `a` and `b` atomically: not available here.
#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> anyhow::Result<bool> {
    Ok(false)
}

/// Moves `staging` onto `out`, replacing an earlier output: atomically where the platform allows
/// ([`Swap::Exchanged`]), else by two renames through `backup` ([`Swap::TwoRenames`]). The old
/// output is removed afterwards. `try_exchange: false` forces the two renames (tests).
fn move_into_place(
    staging: &Path,
    out: &Path,
    backup: &Path,
    try_exchange: bool,
) -> anyhow::Result<Swap> {
    if !out.exists() {
        std::fs::rename(staging, out)
            .with_context(|| format!("moving {} to {}", staging.display(), out.display()))?;
        fault_point(MoveStep::NewInPlace)?;
        return Ok(Swap::Fresh);
    }
    if try_exchange && exchange(staging, out)? {
        // `staging` now holds the old output (an earlier output of ours, checked before).
        fault_point(MoveStep::NewInPlace)?;
        std::fs::remove_dir_all(staging)
            .with_context(|| format!("removing the old output, now {}", staging.display()))?;
        return Ok(Swap::Exchanged);
    }
    if backup.exists() {
        if !is_own_backup(backup) {
            bail!(
                "{} exists and is not a backup of this command's; move it away and run again (the results of this run are in {})",
                backup.display(),
                staging.display()
            );
        }
        std::fs::remove_dir_all(backup)
            .with_context(|| format!("removing {}", backup.display()))?;
    }
    std::fs::rename(out, backup)
        .with_context(|| format!("moving the old {} aside", out.display()))?;
    fault_point(MoveStep::OldMovedAside)?;
    std::fs::rename(staging, out)
        .with_context(|| format!("moving {} to {}", staging.display(), out.display()))?;
    fault_point(MoveStep::NewInPlace)?;
    std::fs::remove_dir_all(backup).with_context(|| format!("removing {}", backup.display()))?;
    Ok(Swap::TwoRenames)
}

/// Before a run: an earlier run killed between the two renames of [`move_into_place`] left `out`
/// missing and the old output in `backup`; put it back. A backup beside an existing `out` is the
/// leftover of a kill after the second rename: remove it. Only a backup that is an earlier output
/// of this command is touched. Returns what was done, to be said.
fn recover(out: &Path, backup: &Path) -> anyhow::Result<Option<String>> {
    if !is_own_backup(backup) {
        return Ok(None);
    }
    if std::fs::symlink_metadata(out).is_err() {
        std::fs::rename(backup, out).with_context(|| {
            format!(
                "restoring the previous output {} to {}",
                backup.display(),
                out.display()
            )
        })?;
        return Ok(Some(format!(
            "an earlier run was interrupted while moving its output into place: restored the previous output {} from {}",
            out.display(),
            backup.display()
        )));
    }
    std::fs::remove_dir_all(backup).with_context(|| format!("removing {}", backup.display()))?;
    Ok(Some(format!(
        "removed {}, the previous output left by an interrupted run after its new output was in place",
        backup.display()
    )))
}

/// Removes the `.<name>.partial-*` folders in `parent` that [`is_stale_staging`] allows.
fn sweep_staging(parent: &Path, prefix: &str) {
    if let Ok(entries) = std::fs::read_dir(parent) {
        for e in entries.flatten() {
            let file_name = e.file_name().to_string_lossy().into_owned();
            if file_name.starts_with(prefix) && is_stale_staging(&e.path()) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

/// The worker pool and the reproduction's configuration from the flags; also the pool's size.
fn pool_and_config(args: &Args) -> anyhow::Result<(rayon::ThreadPool, ReproduceConfig, usize)> {
    // clap has checked the flags (bad values exit with code 2 before this runs).
    let requested = match args.threads {
        Some(n) => usize::try_from(n).context("--threads does not fit the platform's usize")?,
        None => tautline_tune::pool::cores(),
    };
    let cores = tautline_tune::pool::cores();
    if let Some(note) = tautline_tune::pool::capped_note(requested, cores) {
        eprintln!("reproduce: {note}");
    }
    let threads = tautline_tune::pool::pool_threads(requested, cores);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("building the thread pool")?;
    let mut cfg = ReproduceConfig::new(args.quick, threads);
    cfg.threads_requested = requested;
    cfg.seed = args.seed;
    cfg.lanes = args.lanes;
    Ok((pool, cfg, threads))
}

/// Where the output goes: `out`, the `backup` of the two-rename move beside it, and the
/// `staging` folder the run writes into.
struct Target {
    out: PathBuf,
    backup: PathBuf,
    staging: PathBuf,
}

/// Prepares the output folder before any work: repairs an interrupted move, refuses an `out`
/// that is not ours to replace, removes stale staging folders and creates this run's, marked.
fn prepare_output(args: &Args) -> anyhow::Result<Target> {
    let out = normalise(
        &args
            .out
            .clone()
            .unwrap_or_else(|| crate::paths::default_out("reproduce")),
    );
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = out
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("reproduce")
        .to_owned();
    let backup = parent.join(format!(".{name}.previous"));
    // An interrupted move of an earlier run is repaired first, and said (for a path with a final
    // name: the others are refused next).
    if out.file_name().is_some()
        && let Some(what) = recover(&out, &backup)?
    {
        eprintln!("reproduce: {what}");
    }
    // Before any work: the output replaces `out` at the end, so `out` must be new, empty or an
    // earlier output (never a file or a folder of the user's).
    check_out(&out)?;
    std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    // Leftovers of interrupted runs go first: only staging folders with this command's marker
    // whose process is gone.
    let prefix = format!(".{name}.partial-");
    sweep_staging(parent, &prefix);
    let staging = parent.join(format!("{prefix}{}", std::process::id()));
    std::fs::create_dir(&staging).with_context(|| {
        format!(
            "--out {}: cannot create the staging folder {} beside it",
            out.display(),
            staging.display()
        )
    })?;
    write_marker(&staging)?;
    Ok(Target {
        out,
        backup,
        staging,
    })
}

/// Runs the reproduction into `staging` on `pool`, with a progress bar on a terminal (else one
/// line per finished tuning run on stderr).
fn reproduce_with_progress(
    pool: &rayon::ThreadPool,
    staging: &Path,
    cfg: &ReproduceConfig,
) -> Result<Summary, tautline_tune::TuneError> {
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
    let result = pool.install(|| reproduce(staging, cfg, &mut on_event));
    bar.finish_and_clear();
    result
}

/// Marks the staging folder again, checks `out` again and moves the results into place.
fn place_results(target: &Target) -> anyhow::Result<()> {
    let Target {
        out,
        backup,
        staging,
    } = target;
    // The folder is marked as ours (the pipeline may have rewritten it); check `out` again:
    // something may have appeared there while the run went on.
    write_marker(staging)?;
    if let Err(e) = check_out(out) {
        bail!(
            "{e}; the results of this run are kept in {} (until the next run with this --out)",
            staging.display()
        );
    }
    let swap = move_into_place(staging, out, backup, true).with_context(|| {
        if marker_pid(staging) == Some(std::process::id()) {
            format!(
                "moving the results into {}: the results of this run are kept in {} (until the next run with this --out)",
                out.display(),
                staging.display()
            )
        } else {
            format!(
                "moving the results into {}; the next run with this --out repairs an interrupted move",
                out.display()
            )
        }
    })?;
    if swap == Swap::TwoRenames {
        eprintln!(
            "reproduce: this file system cannot exchange folders atomically; {} was replaced by two renames",
            out.display()
        );
    }
    Ok(())
}

/// Prints where the results went and each tuning run's time.
fn print_summary(
    stdout: &mut impl std::io::Write,
    out: &Path,
    summary: &Summary,
    threads: usize,
) -> anyhow::Result<()> {
    writeln!(
        stdout,
        "reproduce: wrote {} (report.md, summary.json, figures/, data/, inputs/) in {:.1} s on {} thread{}",
        out.display(),
        summary.timing.total_wall_s,
        threads,
        if threads == 1 { "" } else { "s" }
    )
    .context("writing to stdout")?;
    for r in &summary.timing.runs {
        writeln!(
            stdout,
            "  {:32} {:8.2} s {:10} evaluations {:10.0} evaluations/s",
            r.label, r.wall_s, r.evaluations, r.evals_per_s
        )
        .context("writing to stdout")?;
    }
    Ok(())
}

/// The outcome of `--check`: a match is printed, mismatches are listed on stderr and fail.
fn report_check(
    stdout: &mut impl std::io::Write,
    check: anyhow::Result<Vec<String>>,
    golden_path: &Path,
) -> anyhow::Result<()> {
    let mismatches = check?;
    if mismatches.is_empty() {
        // `crates/model/../../fixtures/...` reads better resolved.
        let shown = golden_path
            .canonicalize()
            .unwrap_or_else(|_| golden_path.to_owned());
        writeln!(stdout, "reproduce --check: matches {}", shown.display())
            .context("writing to stdout")?;
        return Ok(());
    }
    for m in &mismatches {
        eprintln!("mismatch: {m}");
    }
    bail!(
        "{} values differ from {}",
        mismatches.len(),
        golden_path.display()
    );
}

/// Runs the reproduction.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (pool, cfg, threads) = pool_and_config(&args)?;
    let target = prepare_output(&args)?;
    let summary = match reproduce_with_progress(&pool, &target.staging, &cfg) {
        Ok(s) => s,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&target.staging);
            return Err(e).context("reproduction failed");
        }
    };
    let golden_path = golden::path(args.quick);
    if args.bless {
        golden::bless(&summary, &golden_path)?;
        eprintln!("reproduce: blessed {}", golden_path.display());
        for path in golden::bless_trajectories()? {
            eprintln!("reproduce: blessed {}", path.display());
        }
    }
    let check = if args.check {
        Some(golden::check(&summary, &golden_path))
    } else {
        None
    };
    place_results(&target)?;
    let mut stdout = std::io::stdout().lock();
    print_summary(&mut stdout, &target.out, &summary, threads)?;
    if let Some(c) = check {
        report_check(&mut stdout, c, &golden_path)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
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

    /// A folder with a file `name` holding `text`.
    fn folder_with(dir: &Path, name: &str, text: &str) {
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(dir.join(name), text).unwrap();
    }

    /// An earlier output: the marker (as written by a run) and a report.
    fn output(dir: &Path, report: &str) {
        folder_with(dir, "report.md", report);
        write_marker(dir).unwrap();
    }

    fn report_of(dir: &Path) -> String {
        std::fs::read_to_string(dir.join("report.md")).unwrap()
    }

    #[test]
    fn only_marked_staging_folders_of_finished_processes_are_stale() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        // A user's folder that happens to carry the name: no marker, kept.
        let user = d.join(".repro.partial-4294967295");
        folder_with(&user, "thesis.tex", "mine");
        assert!(!is_stale_staging(&user));
        // A marker of another program (or an older format without the pid): kept.
        std::fs::write(user.join(MARKER), "something else\npid 4294967295\n").unwrap();
        assert!(!is_stale_staging(&user));
        std::fs::write(user.join(MARKER), format!("{MARKER_TEXT}\n")).unwrap();
        assert!(!is_stale_staging(&user));
        // Ours, made by a process that is gone: stale.
        let gone = d.join(".repro.partial-12");
        folder_with(&gone, MARKER, &format!("{MARKER_TEXT}\npid 4294967295\n"));
        assert!(is_stale_staging(&gone));
        // Ours, of a process that runs (pid 1 always does where there is a /proc): kept.
        if Path::new("/proc/1").exists() {
            let live = d.join(".repro.partial-1");
            folder_with(&live, MARKER, &format!("{MARKER_TEXT}\npid 1\n"));
            assert!(!is_stale_staging(&live));
        }
        // Our own pid counts as gone (its leftovers are ours).
        let own = d.join(".repro.partial-own");
        std::fs::create_dir(&own).unwrap();
        write_marker(&own).unwrap();
        assert!(is_stale_staging(&own));
        sweep_staging(d, ".repro.partial-");
        assert!(user.join("thesis.tex").is_file(), "the user's folder stays");
        assert!(!gone.exists() && !own.exists());
    }

    #[test]
    fn a_backup_that_is_not_ours_is_never_touched() {
        let tmp = tempfile::tempdir().unwrap();
        let (out, backup) = (tmp.path().join("fresh"), tmp.path().join(".fresh.previous"));
        folder_with(&backup, "thesis.tex", "mine");
        assert_eq!(recover(&out, &backup).unwrap(), None);
        assert!(!out.exists());
        output(&out, "old");
        assert_eq!(recover(&out, &backup).unwrap(), None);
        let staging = tmp.path().join(".fresh.partial-1");
        output(&staging, "new");
        // The two-rename path refuses to delete the user's backup-named folder.
        let e = move_into_place(&staging, &out, &backup, false).unwrap_err();
        assert!(e.to_string().contains("not a backup"), "{e}");
        assert_eq!(
            std::fs::read_to_string(backup.join("thesis.tex")).unwrap(),
            "mine"
        );
        assert_eq!(report_of(&out), "old");
        assert_eq!(report_of(&staging), "new");
    }

    #[test]
    fn the_exchange_replaces_the_output_in_one_step() {
        let tmp = tempfile::tempdir().unwrap();
        let (out, backup) = (tmp.path().join("o"), tmp.path().join(".o.previous"));
        let staging = tmp.path().join(".o.partial-1");
        output(&out, "old");
        output(&staging, "new");
        // Killed right after the exchange: `out` is the new output, the old one waits in the
        // staging folder, swept by the next run (its marker's pid is this process's, "gone").
        KILL_AFTER.with(|k| k.set(Some(MoveStep::NewInPlace)));
        let r = move_into_place(&staging, &out, &backup, true);
        KILL_AFTER.with(|k| k.set(None));
        assert!(r.unwrap_err().to_string().contains("fault injected"));
        assert_eq!(report_of(&out), "new", "`out` is never missing");
        let exchanged = staging.exists();
        if exchanged {
            // Exchanged: the old output is in the staging folder.
            assert_eq!(report_of(&staging), "old");
            sweep_staging(tmp.path(), ".o.partial-");
            assert!(!staging.exists());
        } else {
            // No exchange on this file system: two renames, the old output in the backup.
            assert_eq!(report_of(&backup), "old");
            recover(&out, &backup).unwrap();
        }
        // Uninterrupted: one step, nothing left beside.
        output(&staging, "newer");
        let swap = move_into_place(&staging, &out, &backup, true).unwrap();
        assert_eq!(report_of(&out), "newer");
        assert!(!staging.exists() && !backup.exists());
        let want = if exchanged {
            Swap::Exchanged
        } else {
            Swap::TwoRenames
        };
        assert_eq!(swap, want);
        // Linux file systems in common use (ext4, xfs, btrfs, tmpfs, overlayfs) exchange.
        assert!(
            exchanged || !cfg!(target_os = "linux"),
            "no RENAME_EXCHANGE here"
        );
    }

    #[test]
    fn a_kill_between_the_two_renames_is_repaired_by_the_next_run() {
        let tmp = tempfile::tempdir().unwrap();
        let (out, backup) = (tmp.path().join("o"), tmp.path().join(".o.previous"));
        let staging = tmp.path().join(".o.partial-1");
        output(&out, "old");
        output(&staging, "new");
        KILL_AFTER.with(|k| k.set(Some(MoveStep::OldMovedAside)));
        let e = move_into_place(&staging, &out, &backup, false).unwrap_err();
        KILL_AFTER.with(|k| k.set(None));
        assert!(e.to_string().contains("fault injected"), "{e}");
        assert!(!out.exists(), "the kill left `out` missing");
        assert_eq!(report_of(&backup), "old");
        // The next run puts the previous output back, and says so.
        let said = recover(&out, &backup).unwrap().unwrap();
        assert!(said.contains("restored the previous output"), "{said}");
        assert_eq!(report_of(&out), "old");
        assert!(!backup.exists());
        // Killed after the second rename: the new output is in place, the backup is removed.
        KILL_AFTER.with(|k| k.set(Some(MoveStep::NewInPlace)));
        move_into_place(&staging, &out, &backup, false).unwrap_err();
        KILL_AFTER.with(|k| k.set(None));
        assert_eq!(report_of(&out), "new");
        let said = recover(&out, &backup).unwrap().unwrap();
        assert!(said.contains("removed"), "{said}");
        assert!(!backup.exists());
        assert_eq!(report_of(&out), "new");
    }
}
