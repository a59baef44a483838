//! Sweeps of tunings and Monte Carlo runs over scenario fields, split into shards that run
//! anywhere (one machine, a Slurm job array) and merge into the result one machine would give,
//! bit for bit.
//!
//! - [`spec`]: the sweep spec file (JSON), its validation against the scenario, the cells (the
//!   cartesian product of the axes) and their estimated cost in simulated steps, the spec hash.
//! - [`partition`](mod@partition): the deterministic cost-balanced split of the cells into `N` shards.
//! - [`record`]: one self-describing JSON line per finished cell.
//! - [`run`]: runs one cell, and one shard into its part file, appending and fsyncing each record
//!   before the next cell starts, skipping the cells a previous (killed) run recorded.
//! - [`merge`](mod@merge): checks the part files of a folder and writes `sweep.csv`, `sweep.json`,
//!   `sweep.parquet` and the spec's heatmaps.
//! - [`slurm`]: the sbatch scripts of a job array and its dependent merge.

pub mod error;
pub mod heatmap;
pub mod merge;
pub mod partition;
pub mod path;
pub mod record;
pub mod run;
pub mod slurm;
pub mod spec;
pub mod table;

pub use error::SweepError;
pub use merge::{MergeReport, merge, merge_into};
pub use partition::{Partition, partition};
pub use run::{ShardId, ShardReport, run_cell, run_shard};
pub use spec::Sweep;
pub use spec::result_names;

/// The file in the out folder that holds the resolved spec (spec and scenario) and its hash.
pub const SPEC_FILE: &str = "sweep-spec.json";

/// The version of the tool, written into every record.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The name of shard `i` of `n`'s part file.
pub fn part_file_name(i: u64, n: u64) -> String {
    format!("part-{i}-of-{n}.jsonl")
}
