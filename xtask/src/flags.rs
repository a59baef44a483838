//! The value parsers of the commands' flags: a bad value is a clap error (exit code 2) whose
//! message names the flag and the value and says what is allowed.

use tautline_control::LaneWidth;

/// A count that must be at least 1 (`--seeds`, `--iterations`).
pub fn parse_count(text: &str) -> Result<u64, String> {
    match text.trim().parse::<u64>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err("must be a whole number >= 1".to_owned()),
    }
}

/// The largest `--dim` of `cargo xtask hho-benchmarks` (the HHO paper's scalability study goes to
/// 10000; a larger one made the population's allocation abort the process).
pub const MAX_DIM: u64 = 10_000;

/// `--dim`: a whole number from 1 to [`MAX_DIM`].
pub fn parse_dim(text: &str) -> Result<u64, String> {
    match text.trim().parse::<u64>() {
        Ok(n) if (1..=MAX_DIM).contains(&n) => Ok(n),
        _ => Err(format!("must be a whole number from 1 to {MAX_DIM}")),
    }
}

/// The most worker threads `--threads` accepts: far more than any machine these runs are for has
/// cores, and few enough that the operating system can start them (a huge count made the thread
/// start-up abort the process instead of giving an error).
pub const MAX_THREADS: u64 = 1024;

/// `--threads`: a whole number from 1 to [`MAX_THREADS`].
pub fn parse_threads(text: &str) -> Result<u64, String> {
    match text.trim().parse::<u64>() {
        Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
        _ => Err(format!("must be a whole number from 1 to {MAX_THREADS}")),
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

/// `--lanes`: a known width that this CPU has, in any case (`AVX2` is `avx2`, as every enum value
/// of the command lines).
pub fn parse_lanes(text: &str) -> Result<LaneWidth, String> {
    LaneWidth::parse_available(text).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::{
        MAX_DIM, MAX_THREADS, parse_count, parse_dim, parse_lanes, parse_seed, parse_threads,
    };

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
    fn dimensions_are_bounded() {
        assert_eq!(parse_dim("1"), Ok(1));
        assert_eq!(parse_dim("10000"), Ok(MAX_DIM));
        for bad in ["0", "10001", "1e10", "10000000000", "-1"] {
            assert_eq!(
                parse_dim(bad),
                Err("must be a whole number from 1 to 10000".to_owned()),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn lane_names_are_case_insensitive() {
        for (text, want) in [("AVX2", "avx2"), ("Scalar", "scalar"), (" auto ", "auto")] {
            // avx2 may be unavailable on this CPU: then the error names the width, not the case.
            match parse_lanes(text) {
                Ok(w) => assert_eq!(w.name(), want),
                Err(e) => assert!(e.contains("not available"), "{text}: {e}"),
            }
        }
        assert!(
            parse_lanes("AVX3")
                .unwrap_err()
                .contains("unknown lane width")
        );
    }

    #[test]
    fn threads_are_bounded() {
        assert_eq!(parse_threads("1"), Ok(1));
        assert_eq!(parse_threads("1024"), Ok(MAX_THREADS));
        for bad in ["0", "1025", "99999999999", "-2", "two"] {
            assert_eq!(
                parse_threads(bad),
                Err("must be a whole number from 1 to 1024".to_owned()),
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
