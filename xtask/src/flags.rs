//! Value parsers shared by the commands' flags: a bad value is a clap error (exit code 2) whose
//! message names the flag and the value and says what is allowed.

/// A count that must be at least 1 (`--threads`, `--seeds`, `--dim`, `--iterations`).
pub fn parse_count(text: &str) -> Result<u64, String> {
    match text.trim().parse::<u64>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err("must be a whole number >= 1".to_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::parse_count;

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
}
