//! The record of one finished cell: one line of JSON in its shard's part file (JSON Lines),
//! self-describing:
//!
//! ```json
//! {"format":"tautline-sweep-record/2","spec_hash":"<sha256 hex>","cell":12,"shard":[3,4],
//!  "inputs":{"plant.delay_s":0.1,"controller":"rtdc",...},"results":{"best_cost":12.5,...},
//!  "wall_s":0.82,"tool_version":"0.1.0","check":"<sha256 hex>"}
//! ```
//!
//! `check` is the SHA-256 of the line's text before `,"check":` (everything from the `{`): a
//! record edited after it was written (a result number changed, still valid JSON) fails its
//! check, and a merge or a resume refuses it, naming the file and line. Records of format
//! `tautline-sweep-record/1` (earlier versions) carry no check and are read as they are.
//!
//! Numbers are written in the shortest form that reads back to the same `f64` (floats always
//! carry a `.` or an exponent, integers never do) and are read back with Rust's correctly
//! rounded parser from the record's own text, so a merge reproduces every bit. Non-finite
//! results are written `null`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Deserialize;
use serde_json::value::RawValue;

/// The `format` tag of a record.
pub const RECORD_FORMAT: &str = "tautline-sweep-record/2";

/// The `format` tag of the records of earlier versions, without a `check`.
pub const RECORD_FORMAT_UNCHECKED: &str = "tautline-sweep-record/1";

/// The text between a record's checked part and its checksum.
const CHECK_KEY: &str = ",\"check\":\"";

/// Why a line is not a record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordError {
    /// What does not parse or check.
    pub message: String,
    /// The line is a whole record that fails its checksum (an edit), not a cut-off one: a
    /// resume or a merge refuses it even as a file's last line.
    pub edited: bool,
}

impl RecordError {
    fn cut(message: String) -> Self {
        Self {
            message,
            edited: false,
        }
    }
}

/// The lowercase hex SHA-256 of `text`.
fn sha256_hex(text: &str) -> String {
    use sha2::Digest as _;
    sha2::Sha256::digest(text.as_bytes())
        .iter()
        .fold(String::with_capacity(64), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// One input or result value.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordValue {
    /// No value (a result that does not exist for this cell, or was infinite).
    Null,
    /// A flag.
    Bool(bool),
    /// A whole number.
    UInt(u64),
    /// A float (finite).
    Float(f64),
    /// A name.
    Str(String),
}

impl RecordValue {
    /// A float, `Null` when not finite.
    pub fn float(x: f64) -> RecordValue {
        if x.is_finite() {
            RecordValue::Float(x)
        } else {
            RecordValue::Null
        }
    }

    /// The value as a float (numbers only).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            RecordValue::Float(x) => Some(*x),
            RecordValue::UInt(n) => Some(*n as f64),
            _ => None,
        }
    }

    /// The JSON text of the value.
    pub fn json(&self) -> String {
        match self {
            RecordValue::Null => "null".to_owned(),
            RecordValue::Bool(b) => b.to_string(),
            RecordValue::UInt(n) => n.to_string(),
            RecordValue::Float(x) => serde_json::to_string(x).unwrap_or_else(|_| "null".to_owned()),
            RecordValue::Str(s) => serde_json::to_string(s).unwrap_or_default(),
        }
    }

    /// The value as text for messages and CSV (no quotes; `Null` is empty).
    pub fn text(&self) -> String {
        match self {
            RecordValue::Null => String::new(),
            RecordValue::Str(s) => s.clone(),
            other => other.json(),
        }
    }

    /// Bitwise equality (floats by their bits).
    pub fn same(&self, other: &RecordValue) -> bool {
        match (self, other) {
            (RecordValue::Float(a), RecordValue::Float(b)) => a.to_bits() == b.to_bits(),
            (a, b) => a == b,
        }
    }

    /// Reads a value from its JSON text (as written by [`RecordValue::json`]).
    pub fn from_json(text: &str) -> Result<RecordValue, String> {
        let t = text.trim();
        match t {
            "null" => return Ok(RecordValue::Null),
            "true" => return Ok(RecordValue::Bool(true)),
            "false" => return Ok(RecordValue::Bool(false)),
            _ => {}
        }
        if t.starts_with('"') {
            return serde_json::from_str::<String>(t)
                .map(RecordValue::Str)
                .map_err(|e| e.to_string());
        }
        if t.contains(['.', 'e', 'E']) {
            return t
                .parse::<f64>()
                .map(RecordValue::Float)
                .map_err(|_| format!("{t} is not a number"));
        }
        t.parse::<u64>()
            .map(RecordValue::UInt)
            .map_err(|_| format!("{t} is not a value of a record"))
    }
}

/// A cell's record.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The spec hash.
    pub spec_hash: String,
    /// The cell index.
    pub cell: u64,
    /// The shard `[i, n]` that ran it.
    pub shard: [u64; 2],
    /// The cell's inputs, in the sweep's input order.
    pub inputs: Vec<(String, RecordValue)>,
    /// Its results, by name (sorted).
    pub results: BTreeMap<String, RecordValue>,
    /// Wall time of the cell's run (s).
    pub wall_s: f64,
    /// The tool version that ran it.
    pub tool_version: String,
}

fn object(out: &mut String, pairs: &mut dyn Iterator<Item = (&String, &RecordValue)>) {
    out.push('{');
    for (i, (k, v)) in pairs.enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push_str(&serde_json::to_string(k).unwrap_or_default());
        out.push(':');
        out.push_str(&v.json());
    }
    out.push('}');
}

impl Record {
    /// The record as one line of JSON, ending in `\n`.
    pub fn line(&self) -> String {
        let mut out = String::with_capacity(512);
        let _ = write!(
            out,
            "{{\"format\":\"{RECORD_FORMAT}\",\"spec_hash\":\"{}\",\"cell\":{},\"shard\":[{},{}],\"inputs\":",
            self.spec_hash, self.cell, self.shard[0], self.shard[1]
        );
        object(&mut out, &mut self.inputs.iter().map(|(k, v)| (k, v)));
        out.push_str(",\"results\":");
        object(&mut out, &mut self.results.iter());
        let _ = write!(
            out,
            ",\"wall_s\":{},\"tool_version\":{}",
            RecordValue::float(self.wall_s).json(),
            serde_json::to_string(&self.tool_version).unwrap_or_default()
        );
        let check = sha256_hex(&out);
        let _ = writeln!(out, "{CHECK_KEY}{check}\"}}");
        out
    }

    /// Parses one line (without its `\n`); `input_order` puts the inputs in the sweep's order
    /// (names not in it follow, sorted).
    ///
    /// # Errors
    /// What does not parse, or that the record fails its checksum ([`RecordError::edited`]).
    pub fn parse(line: &str, input_order: &[String]) -> Result<Record, RecordError> {
        let record = Self::parse_fields(line, input_order).map_err(RecordError::cut)?;
        let format = if line.contains(CHECK_KEY) {
            RECORD_FORMAT
        } else {
            RECORD_FORMAT_UNCHECKED
        };
        if format == RECORD_FORMAT {
            // The last `,"check":"` starts the checksum (a string value cannot hold an
            // unescaped quote, so the key cannot occur inside one).
            let at = line.rfind(CHECK_KEY).unwrap_or(0);
            let stored = line[at + CHECK_KEY.len()..].trim_end_matches("\"}");
            let actual = sha256_hex(&line[..at]);
            if stored != actual {
                return Err(RecordError {
                    message: format!(
                        "the record of cell {} fails its checksum (check {stored}, its text gives \
                         {actual}): it was edited after it was written",
                        record.cell
                    ),
                    edited: true,
                });
            }
        }
        Ok(record)
    }

    fn parse_fields(line: &str, input_order: &[String]) -> Result<Record, String> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Raw<'a> {
            format: String,
            spec_hash: String,
            cell: u64,
            shard: [u64; 2],
            #[serde(borrow)]
            inputs: BTreeMap<String, &'a RawValue>,
            #[serde(borrow)]
            results: BTreeMap<String, &'a RawValue>,
            wall_s: Option<f64>,
            tool_version: String,
            check: Option<String>,
        }
        let raw: Raw<'_> = serde_json::from_str(line).map_err(|e| e.to_string())?;
        match (raw.format.as_str(), &raw.check) {
            (RECORD_FORMAT, Some(_)) | (RECORD_FORMAT_UNCHECKED, None) => {}
            (RECORD_FORMAT, None) => {
                return Err(format!("format {RECORD_FORMAT:?} without its check"));
            }
            (RECORD_FORMAT_UNCHECKED, Some(_)) => {
                return Err(format!("format {RECORD_FORMAT_UNCHECKED:?} has no check"));
            }
            (f, _) => {
                return Err(format!(
                    "format {f:?}, expected {RECORD_FORMAT:?} (or {RECORD_FORMAT_UNCHECKED:?})"
                ));
            }
        }
        let value = |k: &String, v: &RawValue| {
            RecordValue::from_json(v.get()).map_err(|e| format!("field {k}: {e}"))
        };
        let mut inputs = Vec::with_capacity(raw.inputs.len());
        for name in input_order {
            if let Some(v) = raw.inputs.get(name) {
                inputs.push((name.clone(), value(name, v)?));
            }
        }
        for (k, v) in &raw.inputs {
            if !input_order.contains(k) {
                inputs.push((k.clone(), value(k, v)?));
            }
        }
        let mut results = BTreeMap::new();
        for (k, v) in &raw.results {
            results.insert(k.clone(), value(k, v)?);
        }
        Ok(Record {
            spec_hash: raw.spec_hash,
            cell: raw.cell,
            shard: raw.shard,
            inputs,
            results,
            wall_s: raw.wall_s.unwrap_or(f64::NAN),
            tool_version: raw.tool_version,
        })
    }

    /// The first input or result in which `self` and `other` differ (bitwise), if any.
    pub fn difference(&self, other: &Record) -> Option<String> {
        let a: BTreeMap<&String, &RecordValue> = self.inputs.iter().map(|(k, v)| (k, v)).collect();
        let b: BTreeMap<&String, &RecordValue> = other.inputs.iter().map(|(k, v)| (k, v)).collect();
        if let Some((name, x, y)) = diff(&a, &b) {
            return Some(format!("input {name}: {x} vs {y}"));
        }
        let a: BTreeMap<&String, &RecordValue> = self.results.iter().collect();
        let b: BTreeMap<&String, &RecordValue> = other.results.iter().collect();
        diff(&a, &b).map(|(name, x, y)| format!("result {name}: {x} vs {y}"))
    }
}

/// The first name whose values differ: `(name, a's, b's)`.
fn diff(
    a: &BTreeMap<&String, &RecordValue>,
    b: &BTreeMap<&String, &RecordValue>,
) -> Option<(String, String, String)> {
    let show = |v: Option<&&RecordValue>| v.map_or("(absent)".to_owned(), |v| v.json());
    for k in a.keys().chain(b.keys()) {
        let (x, y) = (a.get(k), b.get(k));
        let same = matches!((x, y), (Some(x), Some(y)) if x.same(y));
        if !same {
            return Some(((*k).clone(), show(x), show(y)));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_reads_back_bit_for_bit() {
        let r = Record {
            spec_hash: "ab".into(),
            cell: 7,
            shard: [1, 3],
            inputs: vec![
                ("plant.delay_s".into(), RecordValue::Float(0.1 + 0.2)),
                ("controller".into(), RecordValue::Str("rc \"x\"".into())),
                ("seed".into(), RecordValue::UInt(u64::MAX)),
            ],
            results: [
                ("a".to_owned(), RecordValue::Float(-0.0)),
                ("b".to_owned(), RecordValue::Float(1e300)),
                ("c".to_owned(), RecordValue::Float(5e-324)),
                ("d".to_owned(), RecordValue::Null),
                ("e".to_owned(), RecordValue::Bool(true)),
                ("f".to_owned(), RecordValue::Float(3.0)),
            ]
            .into_iter()
            .collect(),
            wall_s: 0.25,
            tool_version: "0.1.0".into(),
        };
        let line = r.line();
        assert!(line.ends_with("}\n") && !line[..line.len() - 1].contains('\n'));
        let order = vec![
            "plant.delay_s".to_owned(),
            "controller".into(),
            "seed".into(),
        ];
        let back = Record::parse(line.trim_end(), &order).unwrap();
        assert_eq!(back.difference(&r), None);
        assert_eq!(back.line(), line);
        let mut other = r.clone();
        other.results.insert(
            "b".into(),
            RecordValue::Float(f64::from_bits(1e300f64.to_bits() + 1)),
        );
        assert!(r.difference(&other).unwrap().starts_with("result b:"));
        let cut = Record::parse(&line[..line.len() / 2], &order).unwrap_err();
        assert!(!cut.edited, "{cut:?}");
        // The record ends in its check: the SHA-256 of the text before it.
        let at = line.rfind(",\"check\":\"").unwrap();
        assert_eq!(&line[at + 10..line.len() - 3], sha256_hex(&line[..at]));
    }

    fn sample() -> (Record, Vec<String>) {
        let r = Record {
            spec_hash: "ab".into(),
            cell: 3,
            shard: [0, 1],
            inputs: vec![("plant.delay_s".into(), RecordValue::Float(0.1))],
            results: [("best_cost".to_owned(), RecordValue::Float(12.5))]
                .into_iter()
                .collect(),
            wall_s: 0.5,
            tool_version: "0.1.0".into(),
        };
        (r, vec!["plant.delay_s".to_owned()])
    }

    #[test]
    fn an_edited_record_fails_its_check_and_is_not_taken_for_a_cut_one() {
        let (r, order) = sample();
        let line = r.line();
        // A result number changed, the line still valid JSON of the same shape.
        let edited = line.replace("\"best_cost\":12.5", "\"best_cost\":12.4");
        assert_ne!(edited, line);
        let e = Record::parse(edited.trim_end(), &order).unwrap_err();
        assert!(
            e.edited && e.message.contains("fails its checksum"),
            "{e:?}"
        );
        // So is an edited input, the spec hash, or the check itself.
        for (from, to) in [
            ("0.1", "0.2"),
            ("\"ab\"", "\"ac\""),
            ("\"check\":\"", "\"check\":\"0"),
        ] {
            let e = Record::parse(line.replacen(from, to, 1).trim_end(), &order).unwrap_err();
            assert!(e.edited, "{from} -> {to}: {e:?}");
        }
        // Without its check a format-2 record is refused; a format-1 record (no check) is read.
        let at = line.rfind(",\"check\":\"").unwrap();
        let stripped = format!("{}}}", &line[..at]);
        assert!(Record::parse(&stripped, &order).is_err());
        let old = stripped.replace(RECORD_FORMAT, RECORD_FORMAT_UNCHECKED);
        assert_eq!(Record::parse(&old, &order).unwrap().difference(&r), None);
    }
}
