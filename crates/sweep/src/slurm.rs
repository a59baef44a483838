//! The sbatch scripts of a sweep on Slurm: a job array with one task per shard (each task runs
//! `tautline sweep run SPEC --shard $SLURM_ARRAY_TASK_ID/N --out DIR --threads
//! $SLURM_CPUS_PER_TASK`, `--requeue` so a preempted or failed node's task runs again and resumes
//! from its part file) and a merge job submitted with `--dependency=afterok:<array job>`.

use std::path::{Path, PathBuf};

use crate::merge::shell_word;

/// The settings of the scripts.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// The `tautline` binary the tasks run (absolute).
    pub exe: PathBuf,
    /// The spec file (absolute).
    pub spec: PathBuf,
    /// The out folder (absolute).
    pub out: PathBuf,
    /// The shard count (array size).
    pub shards: u64,
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time`.
    pub time: Option<String>,
    /// `--cpus-per-task`.
    pub cpus_per_task: Option<u32>,
    /// `--mem`.
    pub mem: Option<String>,
    /// The job name.
    pub job_name: String,
}

/// The array script's and the merge script's file names in the out folder.
pub const ARRAY_SCRIPT: &str = "sweep-array.sbatch";
/// See [`ARRAY_SCRIPT`].
pub const MERGE_SCRIPT: &str = "sweep-merge.sbatch";

/// Checks an option value that goes into an `#SBATCH` line: not empty, no white space.
///
/// # Errors
/// A message naming the flag and the value.
pub fn check_word(flag: &str, value: &str) -> Result<(), String> {
    if value.is_empty()
        || value
            .chars()
            .any(|c| c.is_whitespace() || c == '\'' || c == '"')
    {
        return Err(format!(
            "{flag} {value:?}: one word without spaces or quotes"
        ));
    }
    Ok(())
}

fn header(o: &SlurmOptions, name: &str, log: &str, cpus: bool) -> String {
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!("#SBATCH --job-name={name}\n"));
    if let Some(p) = &o.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &o.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if cpus {
        s.push_str(&format!(
            "#SBATCH --cpus-per-task={}\n",
            o.cpus_per_task.unwrap_or(1)
        ));
    }
    if let Some(m) = &o.mem {
        s.push_str(&format!("#SBATCH --mem={m}\n"));
    }
    s.push_str(&format!(
        "#SBATCH --output={}\n",
        o.out.join("logs").join(log).display()
    ));
    s
}

/// The job array script.
pub fn array_script(o: &SlurmOptions) -> String {
    let mut s = header(o, &o.job_name, "sweep-%A_%a.out", true);
    s.push_str(&format!(
        "#SBATCH --array=0-{}\n",
        o.shards.saturating_sub(1)
    ));
    s.push_str("#SBATCH --requeue\n");
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!(
        "exec {} sweep run {} --shard \"${{SLURM_ARRAY_TASK_ID}}/{}\" --out {} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        shell_word(&o.exe.to_string_lossy()),
        shell_word(&o.spec.to_string_lossy()),
        o.shards,
        shell_word(&o.out.to_string_lossy())
    ));
    s
}

/// The merge job script.
pub fn merge_script(o: &SlurmOptions) -> String {
    let mut s = header(o, &format!("{}-merge", o.job_name), "merge-%j.out", false);
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!(
        "exec {} sweep merge {}\n",
        shell_word(&o.exe.to_string_lossy()),
        shell_word(&o.out.to_string_lossy())
    ));
    s
}

/// The commands that submit the array and then the merge after it.
pub fn submit_commands(out: &Path) -> [String; 2] {
    [
        format!(
            "jobid=$(sbatch --parsable {})",
            shell_word(&out.join(ARRAY_SCRIPT).to_string_lossy())
        ),
        format!(
            "sbatch --dependency=afterok:${{jobid%%;*}} {}",
            shell_word(&out.join(MERGE_SCRIPT).to_string_lossy())
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> SlurmOptions {
        SlurmOptions {
            exe: "/opt/tautline/bin/tautline".into(),
            spec: "/home/u/sweeps/tau wind.json".into(),
            out: "/scratch/u/run1".into(),
            shards: 16,
            partition: Some("short".into()),
            time: Some("01:30:00".into()),
            cpus_per_task: Some(4),
            mem: Some("2G".into()),
            job_name: "tautline-tau-wind".into(),
        }
    }

    #[test]
    fn the_array_script_runs_one_shard_per_task_and_requeues() {
        let s = array_script(&opts());
        let expected = "#!/bin/bash\n\
            #SBATCH --job-name=tautline-tau-wind\n\
            #SBATCH --partition=short\n\
            #SBATCH --time=01:30:00\n\
            #SBATCH --cpus-per-task=4\n\
            #SBATCH --mem=2G\n\
            #SBATCH --output=/scratch/u/run1/logs/sweep-%A_%a.out\n\
            #SBATCH --array=0-15\n\
            #SBATCH --requeue\n\
            set -euo pipefail\n\
            exec /opt/tautline/bin/tautline sweep run '/home/u/sweeps/tau wind.json' --shard \"${SLURM_ARRAY_TASK_ID}/16\" --out /scratch/u/run1 --threads \"${SLURM_CPUS_PER_TASK:-1}\"\n";
        assert_eq!(s, expected);
    }

    #[test]
    fn the_merge_script_and_the_commands() {
        let mut o = opts();
        o.partition = None;
        o.time = None;
        o.mem = None;
        let s = merge_script(&o);
        assert_eq!(
            s,
            "#!/bin/bash\n#SBATCH --job-name=tautline-tau-wind-merge\n\
             #SBATCH --output=/scratch/u/run1/logs/merge-%j.out\nset -euo pipefail\n\
             exec /opt/tautline/bin/tautline sweep merge /scratch/u/run1\n"
        );
        let [a, m] = submit_commands(&o.out);
        assert_eq!(
            a,
            "jobid=$(sbatch --parsable /scratch/u/run1/sweep-array.sbatch)"
        );
        assert_eq!(
            m,
            "sbatch --dependency=afterok:${jobid%%;*} /scratch/u/run1/sweep-merge.sbatch"
        );
        assert!(check_word("--time", "1:00:00").is_ok());
        assert!(check_word("--mem", "2 G").unwrap_err().contains("--mem"));
    }
}
