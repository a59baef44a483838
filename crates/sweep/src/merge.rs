//! The merge of an out folder's part files.
//!
//! Checks, in order: the folder's `sweep-spec.json` (the resolved spec and its hash); every
//! record of every `part-*.jsonl` (files in name order) carries that hash; a line that does not
//! parse is an error naming `file:line`, except the last line of a file, which (cut off by a
//! killed run) is reported and ignored; a cell recorded twice must hold the same inputs and
//! results bit for bit (else an error naming both places); every cell must have a record (else
//! an error listing the missing cells and the commands that run them). Then the tables (CSV,
//! JSON, Parquet, cells in index order) and the heatmaps are written, each through a temporary
//! file and a rename. The tables hold no wall times, so N shards merge to the same bytes as one.

use std::path::{Path, PathBuf};

use crate::error::SweepError;
use crate::record::Record;
use crate::run::{ShardId, is_part_file, write_atomic};
use crate::spec::Sweep;
use crate::{SPEC_FILE, partition};

/// What a merge did.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    /// Cells merged.
    pub cells: u64,
    /// Part files read.
    pub parts: Vec<PathBuf>,
    /// Records read (duplicates included).
    pub records: u64,
    /// Cells recorded more than once with the same values.
    pub duplicates: u64,
    /// Cut-off last records ignored, as `file:line`.
    pub truncated: Vec<String>,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// The spec hash.
    pub spec_hash: String,
}

pub use tautline_model::format::shell_word;

/// `[1, 2, 3, 7]` as `1-3, 7`.
pub fn ranges(cells: &[u64]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < cells.len() {
        let mut j = i;
        while j + 1 < cells.len() && cells[j + 1] == cells[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            cells[i].to_string()
        } else {
            format!("{}-{}", cells[i], cells[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

/// Reads and checks the folder's records (see the module docs) and returns the sweep and one
/// record per cell, in index order.
///
/// # Errors
/// [`SweepError::Incomplete`] (missing cells), [`SweepError::Conflict`],
/// [`SweepError::Corrupt`], [`SweepError::OtherSpec`], I/O errors.
pub fn collect(dir: &Path) -> Result<(Sweep, Vec<Record>, MergeReport), SweepError> {
    let spec_file = dir.join(SPEC_FILE);
    let text = std::fs::read_to_string(&spec_file).map_err(SweepError::io(&spec_file))?;
    let sweep = Sweep::from_resolved(&text, &spec_file)?;
    let names = sweep.input_names();
    let mut parts: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(SweepError::io(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_part_file(p))
        .collect();
    parts.sort();
    let n = sweep.cells() as usize;
    let mut slots: Vec<Option<(Record, String)>> = vec![None; n];
    let mut report = MergeReport {
        cells: sweep.cells(),
        parts: parts.clone(),
        records: 0,
        duplicates: 0,
        truncated: Vec::new(),
        files: Vec::new(),
        spec_hash: sweep.hash.clone(),
    };
    let mut shard_counts = std::collections::BTreeSet::new();
    for part in &parts {
        let text = std::fs::read_to_string(part).map_err(SweepError::io(part))?;
        let mut offset = 0usize;
        let mut line_no = 0usize;
        while offset < text.len() {
            line_no += 1;
            let end = text[offset..].find('\n').map(|e| offset + e);
            let line = &text[offset..end.unwrap_or(text.len())];
            let is_last = end.is_none_or(|e| e + 1 >= text.len());
            let place = format!("{}:{line_no}", part.display());
            let parsed = Record::parse(line, &names);
            let rec = match (end, parsed) {
                (Some(_), Ok(r)) => r,
                (_, Err(e)) if !is_last || e.edited => {
                    return Err(SweepError::Corrupt {
                        place,
                        message: e.message,
                    });
                }
                _ => {
                    report.truncated.push(place);
                    break;
                }
            };
            offset = end.map_or(text.len(), |e| e + 1);
            report.records += 1;
            if rec.spec_hash != sweep.hash {
                return Err(SweepError::OtherSpec {
                    path: PathBuf::from(place),
                    found: rec.spec_hash,
                    expected: sweep.hash.clone(),
                });
            }
            if rec.cell >= n as u64 {
                return Err(SweepError::Corrupt {
                    place,
                    message: format!("cell {} is not below the sweep's {n} cells", rec.cell),
                });
            }
            let expected = sweep.inputs(rec.cell);
            let same_inputs = expected.len() == rec.inputs.len()
                && expected
                    .iter()
                    .zip(&rec.inputs)
                    .all(|((a, x), (b, y))| a == b && x.same(y));
            if !same_inputs {
                return Err(SweepError::Corrupt {
                    place,
                    message: format!("the inputs of cell {} are not the spec's", rec.cell),
                });
            }
            shard_counts.insert(rec.shard[1]);
            let slot = &mut slots[rec.cell as usize];
            match slot {
                None => *slot = Some((rec, place)),
                Some((first, first_place)) => match first.difference(&rec) {
                    None => report.duplicates += 1,
                    Some(what) => {
                        return Err(SweepError::Conflict {
                            cell: rec.cell,
                            first: first_place.clone(),
                            second: place,
                            what,
                        });
                    }
                },
            }
        }
    }
    let missing: Vec<u64> = (0..n as u64)
        .filter(|&k| slots[k as usize].is_none())
        .collect();
    if !missing.is_empty() {
        // The shards to rerun, in the shard count the parts were run with (1 if none or mixed).
        let count = match shard_counts.len() {
            1 => shard_counts.iter().next().copied().unwrap_or(1),
            _ => 1,
        };
        // A part file named for more shards than cells cannot come from a run: name one shard.
        let count = if count > sweep.cells() { 1 } else { count };
        let p = partition(&sweep.costs, count);
        let owner = p.shard_of(n);
        let mut shards: Vec<usize> = missing.iter().map(|&k| owner[k as usize]).collect();
        shards.dedup();
        shards.sort_unstable();
        shards.dedup();
        let commands: Vec<String> = shards
            .iter()
            .map(|&s| {
                let id = ShardId {
                    index: s as u64,
                    count,
                };
                format!(
                    "  tautline sweep run {} --shard {id} --out {}",
                    shell_word(&sweep.spec_path.to_string_lossy()),
                    shell_word(&dir.to_string_lossy())
                )
            })
            .collect();
        return Err(SweepError::Incomplete {
            count: missing.len() as u64,
            cells: n as u64,
            list: ranges(&missing),
            commands: commands.join("\n"),
            missing,
        });
    }
    let records = slots.into_iter().flatten().map(|(r, _)| r).collect();
    Ok((sweep, records, report))
}

/// Merges the folder: [`collect`], then `sweep.csv`, `sweep.json`, `sweep.parquet` and the
/// spec's heatmaps into `dir`.
///
/// # Errors
/// As [`collect`], and [`SweepError::Output`] when a file cannot be written.
pub fn merge(dir: &Path) -> Result<MergeReport, SweepError> {
    merge_into(dir, dir)
}

/// As [`merge`], with the outputs written into `into` (a staging folder, which the caller moves
/// into `dir` as one unit) rather than `dir`; `report.files` are the paths in `into`.
///
/// # Errors
/// As [`merge`].
pub fn merge_into(dir: &Path, into: &Path) -> Result<MergeReport, SweepError> {
    crate::run::remove_stale_temporaries(dir);
    let (sweep, records, mut report) = collect(dir)?;
    let table = crate::table::Table::new(&sweep, &records);
    let csv = into.join("sweep.csv");
    write_atomic(&csv, table.csv().as_bytes())?;
    let json = into.join("sweep.json");
    write_atomic(&json, table.json(&sweep.hash).as_bytes())?;
    let pq = into.join("sweep.parquet");
    let bytes = table.parquet().map_err(|message| SweepError::Output {
        path: pq.clone(),
        message,
    })?;
    write_atomic(&pq, &bytes)?;
    report.files = vec![csv, json, pq];
    for h in &sweep.spec.heatmaps {
        report
            .files
            .extend(crate::heatmap::heatmaps(into, &sweep, &table, h)?);
    }
    Ok(report)
}
