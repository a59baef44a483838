//! The `--out DIR` folder of every subcommand and stdout: one rule for all.
//!
//! - `--out` naming an existing file (or a link to one, or a dangling link) is bad input (exit 2),
//!   refused before anything runs.
//! - Files are never written in place: the library writers write into a fresh staging folder
//!   `DIR/.tautline-partial-<pid>-<n>` (created exclusively, so nothing in it is a link), and each
//!   finished file is then renamed onto `DIR/<name>`. A rename replaces the directory entry: a
//!   link already at `DIR/<name>` is replaced by the file, its target is never written. A run
//!   holds an `flock` on its staging folder's marker for its whole life (Linux); a staging folder
//!   of this user whose marker no one holds is abandoned, and the next run into `DIR` removes it
//!   (whatever pid namespace either run is in).
//! - A run's files replace the folder's as one unit ([`Staging::commit`]): under an exclusive
//!   `flock` on `DIR/.tautline.lock` (opened read-only, so any user who may write `DIR` may take
//!   it), abandoned commits are finished first, a folder in the way of one of the run's files
//!   fails the commit before anything moves, the staging folder gets a journal naming its files,
//!   they are renamed into place and, last, the manifest `DIR/.tautline-outputs` (the run's files
//!   with their sizes and SHA-256). Concurrent runs into one folder commit one after the other,
//!   never interleaved. A run killed (or failing) between two renames leaves its journal; the
//!   next run into the folder finishes those renames (only plain files of the staging folder,
//!   by plain names) before anything else. Until then the manifest is the previous run's, and
//!   the files whose digests do not match it are the interrupted run's.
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

/// The file in a staging folder that names, once a commit starts, the files it moves (one
/// relative path a line after the header), the manifest last.
const JOURNAL: &str = ".tautline-commit";

/// The header of a journal.
const JOURNAL_HEADER: &str = "tautline-commit/1";

/// The lock file of an `--out` folder: a commit holds an exclusive `flock` on it.
pub const LOCK: &str = ".tautline.lock";

/// The manifest of an `--out` folder: the files of the last complete commit.
pub const MANIFEST: &str = ".tautline-outputs";

/// The format tag of a manifest.
const MANIFEST_FORMAT: &str = "tautline-outputs/1";

/// An exclusive `flock` on a file, held until dropped (Linux; elsewhere a no-op).
#[derive(Debug)]
struct Flock {
    _file: std::fs::File,
}

/// Opens `path` read-only without following a link, creating it (empty) if it does not exist:
/// a lock file another user made readable is still lockable (`flock` needs no write access).
fn open_lockable(path: &Path) -> std::io::Result<std::fs::File> {
    let open = |create: bool| {
        let mut opts = std::fs::OpenOptions::new();
        if create {
            opts.write(true).create_new(true);
        } else {
            opts.read(true);
        }
        #[cfg(target_os = "linux")]
        {
            use std::os::unix::fs::OpenOptionsExt as _;
            opts.custom_flags(rustix::fs::OFlags::NOFOLLOW.bits() as i32);
        }
        opts.open(path)
    };
    match open(false) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => match open(true) {
            Ok(_) => open(false),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => open(false),
            Err(e) => Err(e),
        },
        r => r,
    }
}

impl Flock {
    /// Blocks until the lock on `path` is ours. A file system without locks (some network
    /// mounts) is not a reason to fail the run: it goes on unlocked, and says so.
    fn take(path: &Path) -> Result<Self, CmdError> {
        let file = open_lockable(path)
            .with_context(|| format!("opening the lock {}", path.display()))
            .map_err(CmdError::Failed)?;
        #[cfg(target_os = "linux")]
        if let Err(e) = rustix::fs::flock(&file, rustix::fs::FlockOperation::LockExclusive) {
            eprintln!(
                "warning: cannot lock {} ({e}): concurrent runs into this folder may mix their files",
                path.display()
            );
        }
        Ok(Self { _file: file })
    }

    /// The lock on `path` if no one holds it (Linux), `None` when another open file holds it or
    /// it cannot be opened. Elsewhere always `None`: nothing is taken for abandoned.
    fn try_take(path: &Path) -> Option<Self> {
        let file = open_lockable(path).ok()?;
        #[cfg(target_os = "linux")]
        {
            rustix::fs::flock(&file, rustix::fs::FlockOperation::NonBlockingLockExclusive).ok()?;
            Some(Self { _file: file })
        }
        #[cfg(not(target_os = "linux"))]
        {
            let _ = file;
            None
        }
    }
}

/// A name a journal may list: one plain component (no separator, not `.` or `..`).
fn plain_name(name: &str) -> bool {
    let mut parts = Path::new(name).components();
    matches!(
        (parts.next(), parts.next()),
        (Some(std::path::Component::Normal(n)), None) if n == std::ffi::OsStr::new(name)
    )
}

/// Finishes the commit an abandoned run began in `staging` (its journal present): every listed
/// file still in the staging folder (a regular file, not a link) is renamed onto its place in
/// `dir`, in the journal's order (the manifest last). Only plain names are taken. Runs under the
/// folder's lock.
fn roll_forward(dir: &Path, staging: &Path) {
    let Ok(text) = std::fs::read_to_string(staging.join(JOURNAL)) else {
        return;
    };
    let mut lines = text.lines();
    if lines.next() != Some(JOURNAL_HEADER) {
        return;
    }
    for name in lines.filter(|n| plain_name(n)) {
        let from = staging.join(name);
        if std::fs::symlink_metadata(&from).is_ok_and(|m| m.is_file()) {
            let _ = std::fs::rename(from, dir.join(name));
        }
    }
}

/// Whether `path` belongs to this process's effective user (Linux; elsewhere `true`).
fn owned_by_us(meta: &std::fs::Metadata) -> bool {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::MetadataExt as _;
        meta.uid() == rustix::process::geteuid().as_raw()
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = meta;
        true
    }
}

/// Finishes or removes the staging folders in `dir` that their runs abandoned: folders (not
/// links) named [`PREFIX`]..., owned by this user, whose [`MARKER`] no live run holds locked
/// (a run holds its marker's `flock` for its whole life, in any pid namespace). A journal in
/// one is rolled forward ([`roll_forward`]) before the folder is removed. Anything else of that
/// name is left alone. The caller holds the folder's lock.
fn sweep(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let ours = e.file_name().to_string_lossy().starts_with(PREFIX)
            && std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir() && owned_by_us(&m));
        let marker = path.join(MARKER);
        if !ours || !std::fs::symlink_metadata(&marker).is_ok_and(|m| m.is_file()) {
            continue;
        }
        if let Some(_abandoned) = Flock::try_take(&marker) {
            roll_forward(dir, &path);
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
    /// The `flock` on the marker, held while the run lives: what tells other runs it is alive.
    _alive: Option<Flock>,
}

impl Staging {
    /// Creates `dir` (if needed) and a fresh staging folder in it, its marker locked for this
    /// run's life; first finishes or removes the staging folders of abandoned runs ([`sweep`]).
    pub fn new(dir: &Path) -> Result<Self, CmdError> {
        check_out_dir(dir)?;
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating {}", dir.display()))
            .map_err(CmdError::Failed)?;
        {
            let _lock = Flock::take(&dir.join(LOCK))?;
            sweep(dir);
        }
        let pid = std::process::id();
        for n in 0..100u32 {
            let path = dir.join(format!("{PREFIX}{pid}-{n}"));
            match std::fs::create_dir(&path) {
                Ok(()) => {
                    let mut staging = Self {
                        dir: dir.to_path_buf(),
                        path,
                        done: false,
                        _alive: None,
                    };
                    let marker = staging.path.join(MARKER);
                    std::fs::write(&marker, format!("pid {pid}\n"))
                        .with_context(|| format!("writing {}", staging.path.display()))
                        .map_err(CmdError::Failed)?;
                    staging._alive = Some(Flock::take(&marker)?);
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

    /// Replaces the folder's outputs with every written file (paths inside the staging folder,
    /// as the writers return them, each a plain file name) as one unit: under the folder's lock,
    /// abandoned commits first finished ([`sweep`]), then a journal, the renames, and the
    /// manifest last (see the module's docs); then removes the staging folder. Returns the final
    /// paths (the manifest not among them). A rename that fails leaves the staging folder and
    /// its journal for the next run into the folder to finish.
    pub fn commit(mut self, written: &[PathBuf]) -> Result<Vec<PathBuf>, CmdError> {
        let mut rels = Vec::with_capacity(written.len() + 1);
        for p in written {
            let name = p
                .strip_prefix(&self.path)
                .ok()
                .and_then(|r| r.to_str())
                .filter(|n| plain_name(n) && !n.contains('\n'))
                .ok_or_else(|| {
                    CmdError::Failed(anyhow!(
                        "{} is not a file name in the staging folder",
                        p.display()
                    ))
                })?;
            rels.push(name.to_owned());
        }
        let manifest = manifest(&self.path, &rels)?;
        let staged = self.path.join(MANIFEST);
        std::fs::write(&staged, manifest)
            .with_context(|| format!("writing {}", staged.display()))
            .map_err(CmdError::Failed)?;
        rels.push(MANIFEST.to_owned());
        let _lock = Flock::take(&self.dir.join(LOCK))?;
        sweep(&self.dir);
        // A folder where a file of this run should go: refused before anything moves.
        if let Some(rel) = rels
            .iter()
            .find(|r| std::fs::symlink_metadata(self.dir.join(r)).is_ok_and(|m| m.is_dir()))
        {
            return Err(CmdError::Failed(anyhow!(
                "{} is a folder: the run's {rel} cannot replace it (nothing was moved)",
                self.dir.join(rel).display()
            )));
        }
        // The journal appears whole (written beside, then renamed): a run abandoned from here
        // on is finished by the next one.
        let journal = format!("{JOURNAL_HEADER}\n{}\n", rels.join("\n"));
        let tmp = self.path.join(format!("{JOURNAL}.tmp"));
        std::fs::write(&tmp, journal)
            .and_then(|()| std::fs::rename(&tmp, self.path.join(JOURNAL)))
            .with_context(|| format!("writing the journal in {}", self.path.display()))
            .map_err(CmdError::Failed)?;
        let mut out = Vec::with_capacity(rels.len());
        for (k, rel) in rels.iter().enumerate() {
            let (from, dest) = (self.path.join(rel), self.dir.join(rel));
            if let Err(e) = std::fs::rename(&from, &dest) {
                // Kept, journal and all, for the next run to finish.
                self.done = true;
                return Err(CmdError::Failed(anyhow!(e).context(format!(
                    "moving {} to {} ({k} of the run's {} files moved; the next run into {} \
                     finishes the rest)",
                    from.display(),
                    dest.display(),
                    rels.len(),
                    self.dir.display()
                ))));
            }
            out.push(dest);
        }
        out.pop();
        self.done = true;
        std::fs::remove_dir_all(&self.path)
            .with_context(|| format!("removing {}", self.path.display()))
            .map_err(CmdError::Failed)?;
        Ok(out)
    }
}

/// The manifest of the staged files `rels` (relative to `staging`): JSON with the format tag,
/// the writing process and each file's size and SHA-256.
fn manifest(staging: &Path, rels: &[String]) -> Result<String, CmdError> {
    use sha2::Digest as _;
    let mut files = Vec::with_capacity(rels.len());
    for rel in rels {
        let path = staging.join(rel);
        let mut f = std::fs::File::open(&path)
            .with_context(|| format!("reading {}", path.display()))
            .map_err(CmdError::Failed)?;
        let mut h = sha2::Sha256::new();
        let (mut buf, mut bytes) = (vec![0u8; 1 << 16], 0u64);
        loop {
            let k = match std::io::Read::read(&mut f, &mut buf) {
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                r => r
                    .with_context(|| format!("reading {}", path.display()))
                    .map_err(CmdError::Failed)?,
            };
            if k == 0 {
                break;
            }
            h.update(&buf[..k]);
            bytes += k as u64;
        }
        let digest: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
        files.push(serde_json::json!({ "name": rel, "bytes": bytes, "sha256": digest }));
    }
    let m = serde_json::json!({
        "format": MANIFEST_FORMAT,
        "pid": std::process::id(),
        "files": files,
    });
    Ok(format!("{m:#}\n"))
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
