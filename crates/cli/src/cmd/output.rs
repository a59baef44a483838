//! The `--out DIR` folder of every subcommand and stdout: one rule for all.
//!
//! - `--out` naming an existing file (or a link to one, or a dangling link) is bad input (exit 2),
//!   refused before anything runs.
//! - Files are never written in place: the library writers write into a fresh staging folder
//!   `DIR/.tautline-partial-<pid>-<n>` (created exclusively, so nothing in it is a link), and each
//!   finished file is then renamed onto `DIR/<name>`. A rename replaces the directory entry: a
//!   link already at `DIR/<name>` is replaced by the file, its target is never written. A failure
//!   (a full disk, a permission) leaves the earlier files as they were and removes the staging
//!   folder; a staging folder left by a killed run (its marker names a process that is gone) is
//!   removed by the next run into the same `--out`.
//! - stdout closed (not merely a closed pipe, which the writes report) is a failure (exit 1),
//!   found before anything runs: the writes would succeed into `/dev/null` and the output be
//!   lost ([`check_stdout_open`]).

use std::os::fd::AsFd as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, anyhow};

use super::CmdError;

/// Refuses an `--out` that exists and is not a directory (or a link to one): exit 2.
pub fn check_out_dir(dir: &Path) -> Result<(), CmdError> {
    let Ok(meta) = std::fs::symlink_metadata(dir) else {
        return Ok(()); // does not exist: created later
    };
    if meta.is_dir() || std::fs::metadata(dir).is_ok_and(|m| m.is_dir()) {
        return Ok(());
    }
    let what = if meta.file_type().is_symlink() {
        "is a link to something that is not a directory"
    } else {
        "exists and is not a directory"
    };
    Err(CmdError::BadInput(anyhow!(
        "--out {}: {what}",
        dir.display()
    )))
}

/// The name of a staging folder starts with this (then `<pid>-<n>`).
const PREFIX: &str = ".tautline-partial-";

/// The file in a staging folder that records the pid of the process that made it.
const MARKER: &str = ".tautline-staging";

/// Removes the staging folders in `dir` left by runs that were killed: folders (not links) named
/// [`PREFIX`]... whose [`MARKER`] names a process that is gone (Linux: no `/proc/<pid>`; without
/// `/proc` nothing is removed). Anything else of that name is left alone.
fn sweep(dir: &Path) {
    let proc_fs = Path::new("/proc");
    if !proc_fs.is_dir() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let ours = e.file_name().to_string_lossy().starts_with(PREFIX)
            && e.file_type().is_ok_and(|t| t.is_dir());
        if !ours {
            continue;
        }
        let pid = std::fs::read_to_string(path.join(MARKER))
            .ok()
            .and_then(|t| t.trim().strip_prefix("pid ")?.parse::<u32>().ok());
        if let Some(pid) = pid
            && pid != std::process::id()
            && !proc_fs.join(pid.to_string()).exists()
        {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

/// A staging folder inside `--out`; its files are renamed into `--out` by [`Staging::commit`].
/// Dropped without a commit, it removes itself (it is ours: created exclusively by this process).
#[derive(Debug)]
pub struct Staging {
    dir: PathBuf,
    path: PathBuf,
    done: bool,
}

impl Staging {
    /// Creates `dir` (if needed) and a fresh staging folder in it, marked with this process's
    /// pid; first removes the staging folders of earlier runs that were killed ([`sweep`]).
    pub fn new(dir: &Path) -> Result<Self, CmdError> {
        check_out_dir(dir)?;
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating {}", dir.display()))
            .map_err(CmdError::Failed)?;
        sweep(dir);
        let pid = std::process::id();
        for n in 0..100u32 {
            let path = dir.join(format!("{PREFIX}{pid}-{n}"));
            match std::fs::create_dir(&path) {
                Ok(()) => {
                    let staging = Self {
                        dir: dir.to_path_buf(),
                        path,
                        done: false,
                    };
                    std::fs::write(staging.path.join(MARKER), format!("pid {pid}\n"))
                        .with_context(|| format!("writing {}", staging.path.display()))
                        .map_err(CmdError::Failed)?;
                    return Ok(staging);
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(CmdError::Failed(
                        anyhow!(e).context(format!("creating {}", path.display())),
                    ));
                }
            }
        }
        Err(CmdError::Failed(anyhow!(
            "cannot create a staging folder in {}",
            dir.display()
        )))
    }

    /// The folder the writers write into.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Renames every written file (paths inside the staging folder, as the writers return them)
    /// onto its place in `--out` and removes the staging folder. Returns the final paths.
    pub fn commit(mut self, written: &[PathBuf]) -> Result<Vec<PathBuf>, CmdError> {
        let mut out = Vec::with_capacity(written.len());
        for p in written {
            let rel = p.strip_prefix(&self.path).map_err(|_| {
                CmdError::Failed(anyhow!(
                    "{} was written outside the staging folder",
                    p.display()
                ))
            })?;
            let dest = self.dir.join(rel);
            std::fs::rename(p, &dest)
                .with_context(|| format!("moving {} to {}", p.display(), dest.display()))
                .map_err(CmdError::Failed)?;
            out.push(dest);
        }
        self.done = true;
        std::fs::remove_dir_all(&self.path)
            .with_context(|| format!("removing {}", self.path.display()))
            .map_err(CmdError::Failed)?;
        Ok(out)
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.done {
            // Ours alone; remove_dir_all does not follow links.
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// Fails (exit 1) when stdout is closed: writes to it would be dropped without an error.
///
/// The standard library's start-up opens `/dev/null` (read-write) on a standard descriptor that
/// is closed, so that no file takes its number; on Linux a stdout that is the null device opened
/// read-write is taken to be that (a `> /dev/null` redirection opens it write-only and is
/// accepted; `1<> /dev/null` would be refused). A descriptor still closed (other platforms) is
/// refused too.
pub fn check_stdout_open() -> Result<(), CmdError> {
    let closed = || CmdError::Failed(anyhow!("stdout is closed: the output would be lost"));
    let fd = std::io::stdout();
    if fd.as_fd().try_clone_to_owned().is_err() {
        return Err(closed());
    }
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{FileType, OFlags, fcntl_getfl, fstat, major, minor};
        let null_rw = fstat(fd.as_fd()).is_ok_and(|st| {
            FileType::from_raw_mode(st.st_mode) == FileType::CharacterDevice
                && major(st.st_rdev) == 1
                && minor(st.st_rdev) == 3
        }) && fcntl_getfl(fd.as_fd())
            .is_ok_and(|f| f & OFlags::ACCMODE == OFlags::RDWR);
        if null_rw {
            return Err(closed());
        }
    }
    Ok(())
}
