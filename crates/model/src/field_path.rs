//! The one grammar of a path to a field of a scenario file: object keys joined by dots, list
//! indices either as `[I]` or as a dot segment of digits, `*` (or `[*]`) for every entry of a
//! list. `disturbance.components[0].offset` and `disturbance.components.0.offset` are the same
//! path. The uncertainty section's keys ([`crate::scenario::uncertainty`]) and the sweep axes' paths
//! (`tautline-sweep`) are both read with [`FieldPath::parse`]; [`FieldPath`]'s `Display` is the
//! bracket form, and [`FieldPath::prefix_text`] gives a walked prefix in the spelling the user
//! wrote.

use std::fmt;

/// One step of a [`FieldPath`].
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Segment {
    /// An object key.
    Key(String),
    /// A list index (a dot segment of digits also names an object key of those digits, see
    /// [`Segment::key_text`]).
    Index(usize),
    /// Every entry of a list (`*` or `[*]`).
    All,
}

impl Segment {
    /// The key this segment names in an object: the key, or an index's digits.
    pub fn key_text(&self) -> String {
        match self {
            Self::Key(k) => k.clone(),
            Self::Index(i) => i.to_string(),
            Self::All => "*".to_owned(),
        }
    }
}

/// The longest index a path may hold, in digits (an index past a billion names no scenario list).
const MAX_INDEX_DIGITS: usize = 9;

/// A parsed field path, with the text it was read from.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct FieldPath {
    segments: Vec<Segment>,
    /// Byte offset in `text` where each segment's spelling ends.
    ends: Vec<usize>,
    text: String,
}

impl FieldPath {
    /// Parses `text`.
    ///
    /// # Errors
    /// A message naming the path and what is wrong: an empty path or segment, a bracket that is
    /// not closed, a bracket that holds neither digits nor `*`, an index of more than nine
    /// digits, a character after `]` that is neither `.` nor `[`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = |why: &str| format!("path {text:?}: {why}");
        if text.is_empty() {
            return Err(bad("empty"));
        }
        let (mut segments, mut ends) = (Vec::new(), Vec::new());
        let bytes = text.as_bytes();
        let mut i = 0;
        let mut expect_segment = true;
        while i < bytes.len() {
            match bytes[i] {
                b'[' => {
                    if segments.is_empty() {
                        return Err(bad("an index before any key"));
                    }
                    let close = text[i..]
                        .find(']')
                        .map(|k| i + k)
                        .ok_or_else(|| bad("a '[' without its ']'"))?;
                    segments.push(index_of(&text[i + 1..close]).ok_or_else(|| {
                        bad("a bracket holds neither an index of up to nine digits nor *")
                    })?);
                    i = close + 1;
                    ends.push(i);
                    expect_segment = false;
                }
                b'.' => {
                    if expect_segment {
                        return Err(bad("an empty segment"));
                    }
                    i += 1;
                    expect_segment = true;
                }
                _ if !expect_segment => {
                    return Err(bad("a ']' followed by neither '.' nor '['"));
                }
                _ => {
                    let end = text[i..].find(['.', '[']).map_or(text.len(), |k| i + k);
                    let seg = &text[i..end];
                    if seg.contains(']') {
                        return Err(bad("a ']' without its '['"));
                    }
                    segments.push(index_of(seg).unwrap_or_else(|| Segment::Key(seg.to_owned())));
                    ends.push(end);
                    i = end;
                    expect_segment = false;
                }
            }
        }
        if expect_segment {
            return Err(bad("an empty last segment"));
        }
        Ok(Self {
            segments,
            ends,
            text: text.to_owned(),
        })
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The text the path was parsed from.
    pub fn as_text(&self) -> &str {
        &self.text
    }

    /// The first `n` segments as the user spelled them (`""` for none).
    pub fn prefix_text(&self, n: usize) -> &str {
        match n {
            0 => "",
            n => &self.text[..self.ends[n.min(self.ends.len()) - 1]],
        }
    }

    /// Whether `self` names `other` or a set that contains it: the same segments, where `All`
    /// in `self` matches any index (or `All`) in `other`.
    pub fn covers(&self, other: &FieldPath) -> bool {
        self.segments.len() == other.segments.len()
            && self
                .segments
                .iter()
                .zip(&other.segments)
                .all(|(a, b)| match (a, b) {
                    (Segment::All, Segment::Index(_) | Segment::All) => true,
                    (a, b) => a == b,
                })
    }
}

/// The bracket form: keys joined by dots, indices as `[I]`, `[*]`.
impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, s) in self.segments.iter().enumerate() {
            match s {
                Segment::Key(key) if k == 0 => write!(f, "{key}")?,
                Segment::Key(key) => write!(f, ".{key}")?,
                Segment::Index(i) => write!(f, "[{i}]")?,
                Segment::All => write!(f, "[*]")?,
            }
        }
        Ok(())
    }
}

/// `*` as `All`, up to nine digits as an index, anything else `None`.
fn index_of(s: &str) -> Option<Segment> {
    if s == "*" {
        Some(Segment::All)
    } else if !s.is_empty() && s.len() <= MAX_INDEX_DIGITS && s.bytes().all(|b| b.is_ascii_digit())
    {
        s.parse().ok().map(Segment::Index)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> FieldPath {
        FieldPath::parse(s).unwrap()
    }

    #[test]
    fn both_spellings_are_one_path() {
        let a = p("disturbance.components[0].sines[1].phase_rad");
        let b = p("disturbance.components.0.sines.1.phase_rad");
        assert_eq!(a.segments(), b.segments());
        assert_eq!(
            a.to_string(),
            "disturbance.components[0].sines[1].phase_rad"
        );
        assert_eq!(b.to_string(), a.to_string());
        assert_eq!(
            a.segments(),
            [
                Segment::Key("disturbance".into()),
                Segment::Key("components".into()),
                Segment::Index(0),
                Segment::Key("sines".into()),
                Segment::Index(1),
                Segment::Key("phase_rad".into()),
            ]
        );
        assert_eq!(p("plant.delay_s").to_string(), "plant.delay_s");
        assert_eq!(
            p("coupling.sines[*].amplitude").segments(),
            p("coupling.sines.*.amplitude").segments()
        );
    }

    #[test]
    fn a_prefix_keeps_the_users_spelling() {
        let a = p("disturbance.components[2].offset");
        assert_eq!(a.prefix_text(0), "");
        assert_eq!(a.prefix_text(2), "disturbance.components");
        assert_eq!(a.prefix_text(3), "disturbance.components[2]");
        let b = p("disturbance.components.2.offset");
        assert_eq!(b.prefix_text(3), "disturbance.components.2");
        assert_eq!(b.prefix_text(4), b.as_text());
    }

    #[test]
    fn a_wildcard_covers_every_index() {
        let all = p("disturbance.components[0].sines[*].amplitude");
        assert!(all.covers(&p("disturbance.components.0.sines.3.amplitude")));
        assert!(all.covers(&all));
        assert!(!all.covers(&p("disturbance.components[1].sines[3].amplitude")));
        assert!(!p("disturbance.components[0].sines[3].amplitude").covers(&all));
        assert!(!all.covers(&p("disturbance.components[0].sines[3]")));
    }

    #[test]
    fn malformed_paths_are_named() {
        for (text, why) in [
            ("", "empty"),
            ("a..b", "an empty segment"),
            ("a.", "an empty last segment"),
            (".a", "an empty segment"),
            ("a[0", "without its ']'"),
            ("a[x]", "neither an index"),
            ("a[1234567890]", "neither an index"),
            ("a[0]b", "followed by neither"),
            ("a]b", "without its '['"),
            ("[0].a", "before any key"),
        ] {
            let e = FieldPath::parse(text).unwrap_err();
            assert!(
                e.contains(why) && e.contains(&format!("{text:?}")),
                "{text}: {e}"
            );
        }
        // Ten digits in a dot segment are a key (no scenario list is that long).
        assert_eq!(
            p("a.1234567890").segments()[1],
            Segment::Key("1234567890".into())
        );
    }
}
