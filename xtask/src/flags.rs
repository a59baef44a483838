//! The value parsers of the commands' flags: a bad value is a clap error (exit code 2) whose
//! message names the flag and the value and says what is allowed.

use tautline_control::LaneWidth;

/// A count that must be at least 1 (`--threads`, `--seeds`, `--dim`, `--iterations`).
pub fn parse_count(text: &str) -> Result<u64, String> {
    match text.trim().parse::<u64>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err("must be a whole number >= 1".to_owned()),
    }
}

/// `--seed`: a whole number from 0 to `u64::MAX`, with a message that says so (clap's own names
/// only the parse error, "invalid digit found in string", for `-1`).
pub fn parse_seed(text: &str) -> Result<u64, String> {
    text.trim().parse::<u64>().map_err(|e| {
        format!(
            "{e}: a seed is a whole number from 0 to {} (no sign)",
            u64::MAX
        )
    })
}

/// `--lanes`: a known width that this CPU has.
pub fn parse_lanes(text: &str) -> Result<LaneWidth, String> {
    LaneWidth::parse(text)
        .and_then(|w| w.resolved().map(|_| w))
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::{parse_count, parse_seed};

    #[test]
    fn counts_are_whole_numbers_from_one() {
        assert_eq!(parse_count("1"), Ok(1));
        assert_eq!(parse_count(" 30 "), Ok(30));
        for bad in ["0", "-1", "2.5", "x", ""] {
            assert_eq!(
                parse_count(bad),
                Err("must be a whole number >= 1".to_owned()),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn seeds_are_whole_numbers_without_a_sign() {
        assert_eq!(parse_seed("0"), Ok(0));
        assert_eq!(parse_seed("18446744073709551615"), Ok(u64::MAX));
        for bad in ["-1", "1.5", "abc", "18446744073709551616"] {
            let msg = parse_seed(bad).unwrap_err();
            assert!(msg.contains("whole number from 0 to"), "{bad}: {msg}");
        }
    }
}
