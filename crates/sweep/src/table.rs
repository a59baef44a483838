//! The merged table (one row per cell, in index order: `cell`, the inputs, the results) and its
//! CSV, JSON and Parquet forms. Result columns are the union of the cells' result names, sorted;
//! a cell without one has an empty (null) entry.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::sync::Arc;

use parquet::basic::{IntType, LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use crate::record::{Record, RecordValue};
use crate::spec::Sweep;

/// The column types of the Parquet table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// DOUBLE.
    Float,
    /// INT64, unsigned logical type.
    UInt,
    /// BOOLEAN.
    Bool,
    /// BYTE_ARRAY, string logical type (also for a column of mixed kinds, as JSON text).
    Str,
}

/// The merged table.
#[derive(Debug, Clone)]
pub struct Table {
    /// Column names.
    pub columns: Vec<String>,
    /// Number of input columns (after `cell`).
    pub inputs: usize,
    /// Rows: `cell` first.
    pub rows: Vec<Vec<RecordValue>>,
}

fn csv_field(s: &RecordValue) -> String {
    let t = s.text();
    if t.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", t.replace('"', "\"\""))
    } else {
        t
    }
}

impl Table {
    /// The table of `records` (one per cell, in index order).
    pub fn new(sweep: &Sweep, records: &[Record]) -> Table {
        let inputs = sweep.input_names();
        let results: BTreeSet<&String> = records.iter().flat_map(|r| r.results.keys()).collect();
        let mut columns = vec!["cell".to_owned()];
        columns.extend(inputs.iter().cloned());
        columns.extend(results.iter().map(|s| (*s).clone()));
        let rows = records
            .iter()
            .map(|r| {
                let mut row = Vec::with_capacity(columns.len());
                row.push(RecordValue::UInt(r.cell));
                row.extend(r.inputs.iter().map(|(_, v)| v.clone()));
                for name in &results {
                    row.push(r.results.get(*name).cloned().unwrap_or(RecordValue::Null));
                }
                row
            })
            .collect();
        Table {
            columns,
            inputs: inputs.len(),
            rows,
        }
    }

    /// The column's index.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// `sweep.csv`: a header, then one line per cell; floats in shortest round-trip form, null
    /// as an empty field.
    pub fn csv(&self) -> String {
        let mut out = String::with_capacity(64 * (self.rows.len() + 1) * self.columns.len());
        let header: Vec<String> = self
            .columns
            .iter()
            .map(|c| csv_field(&RecordValue::Str(c.clone())))
            .collect();
        out.push_str(&header.join(","));
        out.push('\n');
        for row in &self.rows {
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&csv_field(v));
            }
            out.push('\n');
        }
        out
    }

    /// `sweep.json`: `{"spec_hash": H, "cells": [{"cell", "inputs", "results"}, ...]}`, cells in
    /// index order, one a line.
    pub fn json(&self, spec_hash: &str) -> String {
        let mut out = String::with_capacity(128 * (self.rows.len() + 1) * self.columns.len());
        let _ = write!(out, "{{\"spec_hash\":\"{spec_hash}\",\"cells\":[");
        let key = |c: &String| serde_json::to_string(c).unwrap_or_default();
        for (r, row) in self.rows.iter().enumerate() {
            out.push_str(if r == 0 { "\n" } else { ",\n" });
            let _ = write!(out, "{{\"cell\":{},\"inputs\":{{", row[0].json());
            for i in 0..self.inputs {
                if i > 0 {
                    out.push(',');
                }
                let _ = write!(out, "{}:{}", key(&self.columns[1 + i]), row[1 + i].json());
            }
            out.push_str("},\"results\":{");
            let mut first = true;
            let results = self.columns.iter().zip(row).skip(1 + self.inputs);
            for (name, v) in results {
                if *v == RecordValue::Null {
                    continue;
                }
                if !first {
                    out.push(',');
                }
                first = false;
                let _ = write!(out, "{}:{}", key(name), v.json());
            }
            out.push_str("}}");
        }
        out.push_str("\n]}\n");
        out
    }

    /// The Parquet kind of column `i`: the kind of its non-null values (strings when mixed).
    pub fn kind(&self, i: usize) -> ColumnKind {
        let mut kind = None;
        for row in &self.rows {
            let k = match &row[i] {
                RecordValue::Null => continue,
                RecordValue::Float(_) => ColumnKind::Float,
                RecordValue::UInt(_) => ColumnKind::UInt,
                RecordValue::Bool(_) => ColumnKind::Bool,
                RecordValue::Str(_) => ColumnKind::Str,
            };
            match kind {
                None => kind = Some(k),
                Some(prev) if prev == k => {}
                // Whole numbers among floats (none are written so, but be safe): floats.
                Some(ColumnKind::Float) | Some(ColumnKind::UInt)
                    if matches!(k, ColumnKind::Float | ColumnKind::UInt) =>
                {
                    kind = Some(ColumnKind::Float);
                }
                Some(_) => return ColumnKind::Str,
            }
        }
        kind.unwrap_or(ColumnKind::Float)
    }

    /// `sweep.parquet`: one row group, uncompressed, every column optional (null where the
    /// CSV is empty); the bytes depend only on the table.
    ///
    /// # Errors
    /// The Parquet writer's message.
    pub fn parquet(&self) -> Result<Vec<u8>, String> {
        let err = |e: parquet::errors::ParquetError| e.to_string();
        let kinds: Vec<ColumnKind> = (0..self.columns.len()).map(|i| self.kind(i)).collect();
        let mut fields = Vec::with_capacity(kinds.len());
        for (name, kind) in self.columns.iter().zip(&kinds) {
            let b = match kind {
                ColumnKind::Float => Type::primitive_type_builder(name, PhysicalType::DOUBLE),
                ColumnKind::UInt => Type::primitive_type_builder(name, PhysicalType::INT64)
                    .with_logical_type(Some(LogicalType::Integer(IntType {
                        bit_width: 64,
                        is_signed: false,
                    }))),
                ColumnKind::Bool => Type::primitive_type_builder(name, PhysicalType::BOOLEAN),
                ColumnKind::Str => Type::primitive_type_builder(name, PhysicalType::BYTE_ARRAY)
                    .with_logical_type(Some(LogicalType::String)),
            };
            fields.push(Arc::new(
                b.with_repetition(Repetition::OPTIONAL)
                    .build()
                    .map_err(err)?,
            ));
        }
        let schema = Arc::new(
            Type::group_type_builder("sweep")
                .with_fields(fields)
                .build()
                .map_err(err)?,
        );
        let props = Arc::new(
            WriterProperties::builder()
                .set_created_by(format!("tautline-sweep {}", crate::TOOL_VERSION))
                .build(),
        );
        let mut buf = Vec::new();
        let mut w = SerializedFileWriter::new(&mut buf, schema, props).map_err(err)?;
        let mut rg = w.next_row_group().map_err(err)?;
        let mut i = 0;
        while let Some(mut col) = rg.next_column().map_err(err)? {
            let cells = self.rows.iter().map(|r| &r[i]);
            let defs: Vec<i16> = cells
                .clone()
                .map(|v| i16::from(*v != RecordValue::Null))
                .collect();
            match kinds[i] {
                ColumnKind::Float => {
                    let vals: Vec<f64> = cells.filter_map(RecordValue::as_f64).collect();
                    col.typed::<DoubleType>()
                        .write_batch(&vals, Some(&defs), None)
                        .map_err(err)?;
                }
                ColumnKind::UInt => {
                    let vals: Vec<i64> = cells
                        .filter_map(|v| match v {
                            RecordValue::UInt(n) => Some(*n as i64),
                            _ => None,
                        })
                        .collect();
                    col.typed::<Int64Type>()
                        .write_batch(&vals, Some(&defs), None)
                        .map_err(err)?;
                }
                ColumnKind::Bool => {
                    let vals: Vec<bool> = cells
                        .filter_map(|v| match v {
                            RecordValue::Bool(b) => Some(*b),
                            _ => None,
                        })
                        .collect();
                    col.typed::<BoolType>()
                        .write_batch(&vals, Some(&defs), None)
                        .map_err(err)?;
                }
                ColumnKind::Str => {
                    let vals: Vec<ByteArray> = cells
                        .filter(|v| **v != RecordValue::Null)
                        .map(|v| ByteArray::from(v.text().as_str()))
                        .collect();
                    col.typed::<ByteArrayType>()
                        .write_batch(&vals, Some(&defs), None)
                        .map_err(err)?;
                }
            }
            col.close().map_err(err)?;
            i += 1;
        }
        rg.close().map_err(err)?;
        w.close().map_err(err)?;
        Ok(buf)
    }
}
