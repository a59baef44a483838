//! Number formatting for labels, reports and command output: one rule for every crate that
//! prints a measured value.

/// `v` to `digits` significant digits, trailing zeros dropped, for labels and reports: plain
/// notation for `1e-4 <= |v| < 1e4`, scientific outside (`1.235e-7`, `1.235e9`); zero, NaN and
/// infinities as `{}` prints them. `digits` is taken in `1..=17`.
pub fn significant(v: f64, digits: usize) -> String {
    let digits = digits.clamp(1, 17) as i32;
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    };
    if !(1e-4..1e4).contains(&v.abs()) {
        let d = (digits - 1).max(0) as usize;
        let s = format!("{v:.d$e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{exponent}", trim(mantissa.to_owned()));
    }
    let decimals = (digits - 1 - v.abs().log10().floor() as i32).max(0) as usize;
    trim(format!("{v:.decimals$}"))
}

/// `text` as one POSIX shell word, for the commands tautline prints (replays, reruns, sbatch
/// lines): as it is when it holds only characters no shell treats specially, else in single
/// quotes (a `'` inside written `'\''`).
pub fn shell_word(text: &str) -> String {
    let plain = !text.is_empty()
        && text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_./,:=+-@%".contains(c));
    if plain {
        text.to_owned()
    } else {
        format!("'{}'", text.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_plain_and_scientific() {
        assert_eq!(significant(52.36561234, 4), "52.37");
        assert_eq!(significant(0.000213456, 4), "0.0002135");
        assert_eq!(significant(523.58771, 4), "523.6");
        assert_eq!(significant(123456.7, 4), "1.235e5");
        assert_eq!(significant(1.23456e-9, 4), "1.235e-9");
        assert_eq!(significant(9.99996, 4), "10");
        assert_eq!(significant(99999.0, 4), "1e5");
        assert_eq!(significant(0.0001, 4), "0.0001");
        assert_eq!(significant(-1.5, 3), "-1.5");
        assert_eq!(significant(0.0, 3), "0");
        assert_eq!(significant(f64::NAN, 3), "NaN");
        assert_eq!(significant(f64::INFINITY, 3), "inf");
        // digits are taken in 1..=17
        assert_eq!(significant(2.25, 0), "2");
        assert_eq!(significant(0.1, 40), significant(0.1, 17));
    }

    #[test]
    fn shell_words_are_quoted_only_when_needed() {
        assert_eq!(shell_word("unknown-delay"), "unknown-delay");
        assert_eq!(shell_word("1,0.3,-1e-3,2"), "1,0.3,-1e-3,2");
        assert_eq!(
            shell_word("my scenarios/a b.json"),
            "'my scenarios/a b.json'"
        );
        assert_eq!(shell_word("it's"), "'it'\\''s'");
        assert_eq!(shell_word(""), "''");
    }
}
