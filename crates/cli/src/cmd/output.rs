//! The `--out DIR` folder of every subcommand and stdout: one rule for all.
//!
//! - `--out` naming an existing file (or a link to one, or a dangling link) is bad input (exit 2),
//!   refused before anything runs.
//! - Files are never written in place: the library writers write into a fresh staging folder
//!   beside `DIR`, `.<DIR's name>.tautline-partial-<pid>-<n>` (created exclusively, so nothing in
//!   it is a link), which then becomes `DIR`'s content in one step ([`Staging::commit`]: the
//!   user's files linked in, the folders exchanged). A reader sees one run's outputs, never a mix
//!   of two runs', whenever a run is killed or several run at once (their commits take turns
//!   under a lock). A link already at `DIR/<name>` is replaced by the file, its target never
//!   written; files in `DIR` that no run wrote stay (`DIR/.tautline-outputs` lists the last
//!   run's outputs, which the next run replaces). A failure (a full disk, a folder that is not
//!   writable) leaves `DIR` as it was and removes the staging folder; one left by a killed run
//!   (its pid gone) is removed by the next run into the same `--out`.
//! - stdout closed (not merely a closed pipe, which the writes report) is a failure (exit 1),
//!   found before anything runs: the writes would succeed into `/dev/null` and the output be
//!   lost ([`check_stdout_open`]).

use std::collections::BTreeSet;
use std::os::fd::AsFd as _;
use std::path::{Path, PathBuf};

use anyhow::anyhow;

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

/// The name of a staging folder starts with this (then `<pid>-<n>`): inside `--out` in earlier
/// versions, after `.<name of --out>` beside it now.
const PREFIX: &str = ".tautline-partial-";

/// The file in an earlier version's staging folder that records the pid of the process that made
/// it (a staging folder beside `--out` carries its pid in its name).
const MARKER: &str = ".tautline-staging";

/// The file in `--out` that lists the outputs of the run that wrote the folder (one name a line):
/// the next run drops those it does not write again, and keeps every other file.
pub const MANIFEST: &str = ".tautline-outputs";

fn failed(e: impl Into<anyhow::Error>, what: String) -> CmdError {
    CmdError::Failed(e.into().context(what))
}

fn pid_is_gone(pid: u32, proc_fs: &Path) -> bool {
    pid != std::process::id() && !proc_fs.join(pid.to_string()).exists()
}

/// Removes the staging folders left by runs that were killed (Linux: no `/proc/<pid>`; without
/// `/proc` nothing is removed): in `parent`, the folders `.<name>.tautline-partial-<pid>-<n>`
/// (staging folders and, after a swap, the previous generation) of a process that is gone; in
/// `out`, the earlier versions' `.tautline-partial-*` folders whose [`MARKER`] names one.
/// Anything else of those names is left alone.
fn sweep(parent: &Path, name: &str, out: &Path) {
    let proc_fs = Path::new("/proc");
    if !proc_fs.is_dir() {
        return;
    }
    let sibling = format!(".{name}{PREFIX}");
    for e in std::fs::read_dir(parent).into_iter().flatten().flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let pid = file
            .strip_prefix(&sibling)
            .and_then(|rest| rest.split_once('-'))
            .and_then(|(pid, _)| pid.parse::<u32>().ok());
        if let Some(pid) = pid
            && e.file_type().is_ok_and(|t| t.is_dir())
            && pid_is_gone(pid, proc_fs)
        {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
    for e in std::fs::read_dir(out).into_iter().flatten().flatten() {
        let ours = e.file_name().to_string_lossy().starts_with(PREFIX)
            && e.file_type().is_ok_and(|t| t.is_dir());
        if !ours {
            continue;
        }
        let pid = std::fs::read_to_string(e.path().join(MARKER))
            .ok()
            .and_then(|t| t.trim().strip_prefix("pid ")?.parse::<u32>().ok());
        if pid.is_some_and(|pid| pid_is_gone(pid, proc_fs)) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// A staging folder beside `--out`; [`Staging::commit`] swaps it in as `--out`'s new content in
/// one step. Dropped without a commit, it removes itself (it is ours: created exclusively by this
/// process).
#[derive(Debug)]
pub struct Staging {
    /// `--out`, resolved (a link to a folder: the folder).
    out: PathBuf,
    path: PathBuf,
    done: bool,
}

impl Staging {
    /// Creates `dir` (if needed), checks that it is writable (exit 1 otherwise: its files are
    /// the user's to protect), and creates a fresh staging folder beside it, named with this
    /// process's pid; first removes the staging folders of earlier runs that were killed
    /// ([`sweep`]).
    pub fn new(dir: &Path) -> Result<Self, CmdError> {
        check_out_dir(dir)?;
        std::fs::create_dir_all(dir)
            .map_err(|e| failed(e, format!("creating {}", dir.display())))?;
        let out = std::fs::canonicalize(dir)
            .map_err(|e| failed(e, format!("resolving {}", dir.display())))?;
        rustix::fs::access(&out, rustix::fs::Access::WRITE_OK)
            .map_err(|e| failed(std::io::Error::from(e), format!("--out {}", dir.display())))?;
        let (Some(parent), Some(name)) = (out.parent(), out.file_name()) else {
            return Err(CmdError::Failed(anyhow!(
                "--out {}: not a folder with a parent",
                dir.display()
            )));
        };
        let name = name.to_string_lossy().into_owned();
        sweep(parent, &name, &out);
        let pid = std::process::id();
        for n in 0..100u32 {
            let path = parent.join(format!(".{name}{PREFIX}{pid}-{n}"));
            match std::fs::create_dir(&path) {
                Ok(()) => {
                    return Ok(Self {
                        out: out.clone(),
                        path,
                        done: false,
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(failed(e, format!("creating {}", path.display()))),
            }
        }
        Err(CmdError::Failed(anyhow!(
            "cannot create a staging folder beside {}",
            out.display()
        )))
    }

    /// The folder the writers write into.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Makes the written files (paths inside the staging folder, as the writers return them)
    /// `--out`'s content in one step, and returns their final paths. Under an exclusive lock on
    /// `--out` (concurrent runs commit one after the other): every entry of `--out` that this run
    /// does not write and that the previous run's [`MANIFEST`] does not list (the user's files) is
    /// linked into the staging folder (files hard-linked, links copied, folders recreated), the
    /// new manifest is written, and the staging folder is exchanged with `--out` (Linux
    /// `renameat2(RENAME_EXCHANGE)`); the previous generation is then removed. A reader of
    /// `--out` sees one run's outputs, never a mix, whenever a run is killed. Where the exchange
    /// is not possible (another file system, a mount point, no `RENAME_EXCHANGE`), each file is
    /// renamed onto its place instead, as earlier versions did.
    pub fn commit(mut self, written: &[PathBuf]) -> Result<Vec<PathBuf>, CmdError> {
        let mut rels = Vec::with_capacity(written.len());
        for p in written {
            let rel = p.strip_prefix(&self.path).map_err(|_| {
                CmdError::Failed(anyhow!(
                    "{} was written outside the staging folder",
                    p.display()
                ))
            })?;
            rels.push(rel.to_path_buf());
        }
        let _lock = lock(&self.out)?;
        let ours: BTreeSet<String> = rels
            .iter()
            .filter_map(|r| r.components().next())
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        let previous: BTreeSet<String> = std::fs::read_to_string(self.out.join(MANIFEST))
            .map(|t| t.lines().map(str::to_owned).collect())
            .unwrap_or_default();
        for e in std::fs::read_dir(&self.out)
            .map_err(|e| failed(e, format!("reading {}", self.out.display())))?
        {
            let e = e.map_err(|e| failed(e, format!("reading {}", self.out.display())))?;
            let name = e.file_name().to_string_lossy().into_owned();
            if ours.contains(&name) || previous.contains(&name) || name == MANIFEST {
                continue;
            }
            link_tree(&e.path(), &self.path.join(&name))?;
        }
        let manifest: String = ours.iter().map(|n| format!("{n}\n")).collect();
        std::fs::write(self.path.join(MANIFEST), manifest)
            .map_err(|e| failed(e, format!("writing {}", self.path.display())))?;
        if let Ok(meta) = std::fs::metadata(&self.out) {
            let _ = std::fs::set_permissions(&self.path, meta.permissions());
        }
        if exchange(&self.path, &self.out).is_ok() {
            // The staging folder's name now holds the previous generation.
            self.done = true;
            let _ = std::fs::remove_dir_all(&self.path);
        } else {
            self.rename_each(&rels)?;
        }
        Ok(rels.iter().map(|r| self.out.join(r)).collect())
    }

    /// The fallback of [`Staging::commit`]: each written file and the manifest renamed onto its
    /// place in `--out`, then the staging folder removed.
    fn rename_each(&mut self, rels: &[PathBuf]) -> Result<(), CmdError> {
        for rel in rels
            .iter()
            .map(PathBuf::as_path)
            .chain([Path::new(MANIFEST)])
        {
            let (from, dest) = (self.path.join(rel), self.out.join(rel));
            std::fs::rename(&from, &dest).map_err(|e| {
                failed(
                    e,
                    format!("moving {} to {}", from.display(), dest.display()),
                )
            })?;
        }
        self.done = true;
        std::fs::remove_dir_all(&self.path)
            .map_err(|e| failed(e, format!("removing {}", self.path.display())))
    }
}

/// `from` (a file, a link or a folder) recreated at `to` without copying a file's bytes: files
/// hard-linked, links copied as links, folders recreated with their entries linked.
fn link_tree(from: &Path, to: &Path) -> Result<(), CmdError> {
    let err =
        |e: std::io::Error| failed(e, format!("linking {} to {}", from.display(), to.display()));
    let meta = std::fs::symlink_metadata(from).map_err(err)?;
    if meta.file_type().is_symlink() {
        std::os::unix::fs::symlink(std::fs::read_link(from).map_err(err)?, to).map_err(err)
    } else if meta.is_dir() {
        std::fs::create_dir(to).map_err(err)?;
        let _ = std::fs::set_permissions(to, meta.permissions());
        for e in std::fs::read_dir(from).map_err(err)? {
            let e = e.map_err(err)?;
            link_tree(&e.path(), &to.join(e.file_name()))?;
        }
        Ok(())
    } else {
        std::fs::hard_link(from, to)
            .or_else(|_| std::fs::copy(from, to).map(|_| ()))
            .map_err(err)
    }
}

/// An exclusive lock on the folder `out` (`flock` of the folder itself, so nothing is left
/// beside it): taken, then checked to still be the folder at `out` (a run that committed while
/// this one waited has swapped another folder in), else taken again on the new one.
fn lock(out: &Path) -> Result<std::fs::File, CmdError> {
    use std::os::unix::fs::MetadataExt as _;
    for _ in 0..1000 {
        let f = std::fs::File::open(out)
            .map_err(|e| failed(e, format!("opening {}", out.display())))?;
        rustix::fs::flock(&f, rustix::fs::FlockOperation::LockExclusive).map_err(|e| {
            failed(
                std::io::Error::from(e),
                format!("locking {}", out.display()),
            )
        })?;
        let (held, now) = (f.metadata(), std::fs::metadata(out));
        if let (Ok(h), Ok(n)) = (held, now)
            && (h.dev(), h.ino()) == (n.dev(), n.ino())
        {
            return Ok(f);
        }
    }
    Err(CmdError::Failed(anyhow!(
        "cannot lock {}: it keeps being replaced",
        out.display()
    )))
}

/// Exchanges the folders `a` and `b` in one step (Linux `renameat2(RENAME_EXCHANGE)`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).map_err(std::io::Error::from)
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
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
