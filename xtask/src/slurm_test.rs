//! `cargo xtask slurm-test`: `tautline sweep` on a real one-node Slurm.
//!
//! Installs `slurm-wlm` and `munge` from the Debian packages when absent (a failure to install
//! is a failure), starts `munged` (unless one answers already), `slurmctld` and `slurmd` with a
//! private configuration in a temporary folder (one node, loopback, ports 16817/16818), then:
//! 1. the example sweep `fixtures/sweeps/tau-wind.json` as a 4-task array with its dependent
//!    merge job, compared with a local 1-shard run byte for byte (`sweep.csv`, `sweep.json`,
//!    `sweep.parquet`);
//! 2. the same array into a fresh folder, with task 0 cancelled (`scancel JOB_0`) while it runs:
//!    the merge must fail naming exactly the cells of shard 0 without a record, and print the
//!    command that reruns shard 0; only task 0 is resubmitted (`sbatch --array=0`), and the
//!    merge then gives the same bytes.
//!
//! Every daemon it started is stopped by its pid, also on failure.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};

const SPEC: &str = "fixtures/sweeps/tau-wind.json";
const SHARDS: u64 = 4;
const WAIT: Duration = Duration::from_secs(900);

fn root() -> PathBuf {
    let xtask = Path::new(env!("CARGO_MANIFEST_DIR"));
    xtask.parent().unwrap_or(xtask).to_owned()
}

fn output(cmd: &mut Command) -> anyhow::Result<std::process::Output> {
    let text = format!("{cmd:?}");
    cmd.output().with_context(|| format!("running {text}"))
}

/// Runs `cmd`; its stdout when it succeeds, else an error with its stderr.
fn checked(cmd: &mut Command) -> anyhow::Result<String> {
    let text = format!("{cmd:?}");
    let out = output(cmd)?;
    if !out.status.success() {
        bail!(
            "{text} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

fn have_slurm() -> bool {
    [
        "/usr/sbin/slurmctld",
        "/usr/sbin/slurmd",
        "/usr/sbin/munged",
        "/usr/bin/sbatch",
    ]
    .iter()
    .all(|p| Path::new(p).exists())
}

fn install() -> anyhow::Result<()> {
    if have_slurm() {
        return Ok(());
    }
    eprintln!("xtask slurm-test: installing slurm-wlm and munge (apt-get)");
    let apt = |args: &[&str]| {
        checked(
            Command::new("apt-get")
                .args(args)
                .env("DEBIAN_FRONTEND", "noninteractive"),
        )
    };
    apt(&["update", "-qq"]).context("installing slurm-wlm and munge failed")?;
    apt(&["install", "-y", "-qq", "slurm-wlm", "munge"])
        .context("installing slurm-wlm and munge failed")?;
    if !have_slurm() {
        bail!("installing slurm-wlm and munge failed: the daemons are still missing");
    }
    Ok(())
}

/// The daemons this run started, stopped by pid on drop.
#[derive(Default)]
struct Daemons {
    pids: Vec<(String, u32)>,
}

impl Drop for Daemons {
    fn drop(&mut self) {
        for (name, pid) in self.pids.iter().rev() {
            eprintln!("xtask slurm-test: stopping {name} (pid {pid})");
            let _ = Command::new("kill").arg(pid.to_string()).status();
            // Wait until it has exited (gone, or a zombie), then SIGKILL after 15 s.
            let t0 = Instant::now();
            while alive(*pid) {
                if t0.elapsed() > Duration::from_secs(15) {
                    eprintln!("xtask slurm-test: {name} (pid {pid}) ignores SIGTERM: SIGKILL");
                    let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
                    break;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
}

/// True while process `pid` runs (not gone, not a zombie).
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            let state = s.rsplit_once(')')?.1.split_whitespace().next()?.to_owned();
            Some(state != "Z" && state != "X")
        })
        .unwrap_or(false)
}

fn read_pid(path: &Path, wait: Duration) -> anyhow::Result<u32> {
    let t0 = Instant::now();
    loop {
        if let Some(pid) = std::fs::read_to_string(path)
            .ok()
            .and_then(|t| t.trim().parse().ok())
        {
            return Ok(pid);
        }
        if t0.elapsed() > wait {
            bail!("no pid in {} after {:?}", path.display(), wait);
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn munge_answers() -> bool {
    Command::new("sh")
        .args(["-c", "munge -n | unmunge"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn start(dir: &Path, daemons: &mut Daemons) -> anyhow::Result<PathBuf> {
    if !munge_answers() {
        if !Path::new("/etc/munge/munge.key").exists() {
            checked(Command::new("mungekey").arg("--create"))?;
            checked(Command::new("chown").args(["munge:munge", "/etc/munge/munge.key"]))?;
        }
        std::fs::create_dir_all("/run/munge")?;
        checked(Command::new("chown").args(["munge:munge", "/run/munge"]))?;
        checked(Command::new("su").args(["-s", "/bin/sh", "munge", "-c", "/usr/sbin/munged"]))?;
        let pid = read_pid(Path::new("/run/munge/munged.pid"), Duration::from_secs(10))?;
        daemons.pids.push(("munged".into(), pid));
        if !munge_answers() {
            bail!("munged started (pid {pid}) but `munge -n | unmunge` fails");
        }
    }
    let host = checked(Command::new("hostname").arg("-s"))?
        .trim()
        .to_owned();
    for sub in ["state", "spool", "log"] {
        std::fs::create_dir_all(dir.join(sub))?;
    }
    let d = dir.display();
    let conf = format!(
        "ClusterName=local\nSlurmctldHost={host}\nSlurmUser=root\nSlurmdUser=root\n\
         AuthType=auth/munge\nStateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
         SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
         SlurmctldLogFile={d}/log/ctld.log\nSlurmdLogFile={d}/log/d.log\n\
         ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
         JobAcctGatherType=jobacct_gather/none\nSelectType=select/cons_tres\n\
         SelectTypeParameters=CR_Core\nReturnToService=2\nMpiDefault=none\n\
         SlurmctldPort=16817\nSlurmdPort=16818\n\
         NodeName={host} CPUs=2 State=UNKNOWN\n\
         PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP\n"
    );
    let conf_path = dir.join("slurm.conf");
    std::fs::write(&conf_path, conf)?;
    checked(
        Command::new("slurmctld")
            .arg("-f")
            .arg(&conf_path)
            .env("SLURM_CONF", &conf_path),
    )?;
    let pid = read_pid(&dir.join("slurmctld.pid"), Duration::from_secs(20))?;
    daemons.pids.push(("slurmctld".into(), pid));
    checked(
        Command::new("slurmd")
            .arg("-f")
            .arg(&conf_path)
            .env("SLURM_CONF", &conf_path),
    )?;
    let pid = read_pid(&dir.join("slurmd.pid"), Duration::from_secs(20))?;
    daemons.pids.push(("slurmd".into(), pid));
    let t0 = Instant::now();
    loop {
        let state = output(
            Command::new("sinfo")
                .args(["-h", "-o", "%t"])
                .env("SLURM_CONF", &conf_path),
        )
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_default();
        if state == "idle" {
            break;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            bail!("the node is {state:?}, not idle, after 60 s (logs in {d}/log)");
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    Ok(conf_path)
}

struct Slurm {
    conf: PathBuf,
}

impl Slurm {
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn sbatch(&self, args: &[&str]) -> anyhow::Result<String> {
        let out = checked(self.cmd("sbatch").arg("--parsable").args(args))?;
        Ok(out.trim().split(';').next().unwrap_or("").to_owned())
    }

    fn wait_gone(&self, job: &str) -> anyhow::Result<()> {
        let t0 = Instant::now();
        loop {
            let out = checked(self.cmd("squeue").args(["-h", "-j", job]))?;
            if out.trim().is_empty() {
                return Ok(());
            }
            if t0.elapsed() > WAIT {
                bail!("job {job} still queued after {WAIT:?}:\n{out}");
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }

    /// The state of array task `job_task` (`R`, `PD`, ...), empty when it left the queue.
    fn state(&self, job_task: &str) -> String {
        output(self.cmd("squeue").args(["-h", "-o", "%t", "-j", job_task]))
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
            .unwrap_or_default()
    }
}

fn tables(dir: &Path) -> anyhow::Result<Vec<Vec<u8>>> {
    ["sweep.csv", "sweep.json", "sweep.parquet"]
        .iter()
        .map(|f| {
            std::fs::read(dir.join(f)).with_context(|| format!("reading {}", dir.join(f).display()))
        })
        .collect()
}

fn records(part: &Path) -> Vec<u64> {
    std::fs::read_to_string(part)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v["cell"].as_u64())
        .collect()
}

/// The running test: the tautline binary, the sweep, the scratch folder and the cluster.
struct Test {
    exe: PathBuf,
    spec: PathBuf,
    tmp: PathBuf,
    slurm: Slurm,
}

impl Test {
    /// `tautline ARGS` against the test's cluster.
    fn tautline(&self, args: &[&str]) -> Command {
        let mut c = Command::new(&self.exe);
        c.args(args).env("SLURM_CONF", &self.slurm.conf);
        c
    }

    fn spec_s(&self) -> String {
        self.spec.to_string_lossy().into_owned()
    }

    /// `tautline sweep slurm` into `out` with SHARDS tasks; what it printed.
    fn sweep_slurm(&self, out: &str) -> anyhow::Result<String> {
        let n = SHARDS.to_string();
        checked(&mut self.tautline(&[
            "sweep",
            "slurm",
            &self.spec_s(),
            "--shards",
            &n,
            "--out",
            out,
            "--cpus-per-task",
            "1",
        ]))
    }

    /// The local 1-shard run and merge: the tables every Slurm run must reproduce.
    fn local_reference(&self) -> anyhow::Result<Vec<Vec<u8>>> {
        let t = Instant::now();
        let reference = self.tmp.join("local");
        let r = reference.to_string_lossy().into_owned();
        checked(&mut self.tautline(&[
            "sweep",
            "run",
            &self.spec_s(),
            "--shard",
            "0/1",
            "--out",
            &r,
        ]))?;
        checked(&mut self.tautline(&["sweep", "merge", &r]))?;
        let expected = tables(&reference)?;
        eprintln!(
            "xtask slurm-test: local 1-shard run and merge in {:.1} s",
            t.elapsed().as_secs_f64()
        );
        Ok(expected)
    }

    /// Part 1 of the test: the array and its dependent merge job give the `expected` tables.
    fn array_and_merge(&self, expected: &[Vec<u8>]) -> anyhow::Result<()> {
        let t = Instant::now();
        let out1 = self.tmp.join("array");
        let o1 = out1.to_string_lossy().into_owned();
        let printed = self.sweep_slurm(&o1)?;
        if !printed.contains("sbatch --dependency=afterok:") {
            bail!("`tautline sweep slurm` printed no dependent merge command:\n{printed}");
        }
        let array = out1
            .join("sweep-array.sbatch")
            .to_string_lossy()
            .into_owned();
        let merge_script = out1
            .join("sweep-merge.sbatch")
            .to_string_lossy()
            .into_owned();
        let job = self.slurm.sbatch(&[&array])?;
        let merge_job = self
            .slurm
            .sbatch(&[&format!("--dependency=afterok:{job}"), &merge_script])?;
        self.slurm.wait_gone(&job)?;
        self.slurm.wait_gone(&merge_job)?;
        let got = tables(&out1).context("the merge job wrote no tables (see its log in logs/)")?;
        if got != expected {
            bail!("the 4-task array's merge differs from the local 1-shard run");
        }
        eprintln!(
            "xtask slurm-test: {SHARDS}-task array + merge job = local run, byte for byte ({:.1} s)",
            t.elapsed().as_secs_f64()
        );
        Ok(())
    }

    /// The number of cells of shard `victim` in the sweep's plan.
    fn shard_cells(&self, victim: u64) -> anyhow::Result<usize> {
        let n = SHARDS.to_string();
        let plan: serde_json::Value = serde_json::from_str(&checked(&mut self.tautline(&[
            "sweep",
            "plan",
            &self.spec_s(),
            "--json",
            "--shards",
            &n,
        ]))?)?;
        Ok(plan["partition"]["cells"][victim as usize]
            .as_u64()
            .unwrap_or(0) as usize)
    }

    /// Waits until array task `task` runs with at least one record in `part` and at least two
    /// of its `shard_cells` cells still to do.
    fn wait_mid_run(&self, task: &str, part: &Path, shard_cells: usize) -> anyhow::Result<()> {
        let t0 = Instant::now();
        loop {
            let done = records(part).len();
            if self.slurm.state(task) == "R" && done >= 1 && done + 2 <= shard_cells {
                return Ok(());
            }
            if done >= shard_cells || self.slurm.state(task).is_empty() && done > 0 {
                bail!("task {task} finished ({done} records) before it could be cancelled mid-run");
            }
            if t0.elapsed() > WAIT {
                bail!("task {task} never ran");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// `tautline sweep merge OUT`, which must fail with exit 1; its stderr.
    fn failed_merge(&self, out: &str) -> anyhow::Result<String> {
        let merge = output(&mut self.tautline(&["sweep", "merge", out]))?;
        let err = String::from_utf8_lossy(&merge.stderr).into_owned();
        if merge.status.code() != Some(1) {
            bail!(
                "merge after the cancel: exit {:?}, expected 1:\n{err}",
                merge.status.code()
            );
        }
        Ok(err)
    }

    /// Part 2 of the test: a task cancelled while it runs, then resubmitted alone. The merge names
    /// the cells without a record, and after the resubmission gives the `expected` tables.
    fn cancel_and_resubmit(&self, expected: &[Vec<u8>]) -> anyhow::Result<()> {
        let t = Instant::now();
        let out2 = self.tmp.join("cancel");
        let o2 = out2.to_string_lossy().into_owned();
        self.sweep_slurm(&o2)?;
        let array2 = out2
            .join("sweep-array.sbatch")
            .to_string_lossy()
            .into_owned();
        let job = self.slurm.sbatch(&[&array2])?;
        let victim = 0u64;
        let task = format!("{job}_{victim}");
        let part = out2.join(format!("part-{victim}-of-{SHARDS}.jsonl"));
        let shard_cells = self.shard_cells(victim)?;
        self.wait_mid_run(&task, &part, shard_cells)?;
        checked(self.slurm.cmd("scancel").arg(&task))?;
        self.slurm.wait_gone(&job)?;
        let recorded = records(&part);
        let err = self.failed_merge(&o2)?;
        let missing = missing_cells(&err)?;
        let sweep = tautline_sweep::Sweep::load(&self.spec)?;
        let shard = &tautline_sweep::partition(&sweep.costs, SHARDS).shards[victim as usize];
        let expected_missing: Vec<u64> = shard
            .iter()
            .copied()
            .filter(|c| !recorded.contains(c))
            .collect();
        if missing != expected_missing || missing.is_empty() || shard.len() != shard_cells {
            bail!(
                "the merge named {missing:?} missing; shard {victim} is {shard:?} with {recorded:?} \
                 recorded by the cancelled task:\n{err}"
            );
        }
        let rerun = format!("--shard {victim}/{SHARDS} --out {o2}");
        if !err.contains(&rerun) {
            bail!("the merge did not print the rerun command ({rerun}):\n{err}");
        }
        eprintln!(
            "xtask slurm-test: task {task} cancelled after {} of {shard_cells} cells; merge names the other {}: {}",
            recorded.len(),
            missing.len(),
            missing
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(",")
        );
        let again = self
            .slurm
            .sbatch(&["--array", &victim.to_string(), &array2])?;
        self.slurm.wait_gone(&again)?;
        let after = records(&part);
        if after.len() != shard_cells || after[..recorded.len()] != recorded[..] {
            bail!(
                "after the resubmission part {} holds cells {after:?}: not the {} recorded ones then the rest, each once",
                part.display(),
                recorded.len()
            );
        }
        checked(&mut self.tautline(&["sweep", "merge", &o2]))?;
        if tables(&out2)? != expected {
            bail!("after resubmitting task {victim}, the merge differs from the local 1-shard run");
        }
        eprintln!(
            "xtask slurm-test: resubmitted task {victim} resumed; merge = local run, byte for byte ({:.1} s)",
            t.elapsed().as_secs_f64()
        );
        Ok(())
    }
}

/// The cells a failed merge names in `err` as without a record (`3, 5-7; ...`).
fn missing_cells(err: &str) -> anyhow::Result<Vec<u64>> {
    let mut missing: Vec<u64> = Vec::new();
    let list_start = err
        .find("have no record: ")
        .map(|i| i + "have no record: ".len());
    if let Some(i) = list_start {
        let list = &err[i..err[i..].find(';').map_or(err.len(), |j| i + j)];
        for part in list.split(", ") {
            match part.split_once('-') {
                Some((a, b)) => missing.extend(a.parse::<u64>()?..=b.parse::<u64>()?),
                None => missing.push(part.parse()?),
            }
        }
    }
    Ok(missing)
}

/// Builds the tautline binary in the test profile (optimised, opt-level 2: the artifacts
/// `cargo test` already built).
fn build_tautline(root: &Path) -> anyhow::Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    checked(Command::new(&cargo).current_dir(root).args([
        "build",
        "--profile",
        "test",
        "-p",
        "tautline-cli",
        "--bin",
        "tautline",
    ]))?;
    Ok(())
}

/// Runs the test.
pub fn run() -> anyhow::Result<()> {
    let t_all = Instant::now();
    install()?;
    let root = root();
    build_tautline(&root)?;
    let tmp = tempfile::Builder::new()
        .prefix("tautline-slurm-")
        .tempdir()?;
    let tmp_path = tmp.path().to_owned();
    let mut daemons = Daemons::default();
    let conf = start(&tmp_path.join("slurm"), &mut daemons)?;
    let test = Test {
        exe: root.join("target/debug/tautline"),
        spec: root.join(SPEC),
        tmp: tmp_path,
        slurm: Slurm { conf },
    };
    eprintln!(
        "xtask slurm-test: slurm is up ({:.1} s)",
        t_all.elapsed().as_secs_f64()
    );
    let expected = test.local_reference()?;
    test.array_and_merge(&expected)?;
    test.cancel_and_resubmit(&expected)?;
    drop(daemons);
    eprintln!(
        "xtask slurm-test: passed in {:.1} s",
        t_all.elapsed().as_secs_f64()
    );
    Ok(())
}
