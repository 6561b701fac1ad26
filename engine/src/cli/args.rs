//! Value parsers for the command line's numbers: each says its range in
//! its error, and negative numbers reach them (`--throws -1` is "not a
//! count from 1 to 100000", not clap's "unexpected argument").

/// A whole number from 1 to `MAX`.
pub fn count<const MAX: usize>(s: &str) -> Result<usize, String> {
    s.trim()
        .parse::<usize>()
        .ok()
        .filter(|n| (1..=MAX).contains(n))
        .ok_or_else(|| format!("must be a whole number from 1 to {MAX}"))
}

/// A random seed: a whole number from 0 to 2^64 - 1.
pub fn seed(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| "a seed must be a whole number from 0 to 18446744073709551615".to_string())
}

/// A finite number from `lo` to `hi` (in `unit`).
pub fn number(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |s: &str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= lo && *v <= hi)
            .ok_or_else(|| format!("must be a number from {lo} to {hi} {unit}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_enforced_and_said() {
        assert_eq!(count::<10>("3"), Ok(3));
        assert!(count::<10>("0").is_err());
        assert_eq!(
            count::<10>("-1"),
            Err("must be a whole number from 1 to 10".into())
        );
        let s = number(0.5, 60.0, "s");
        assert_eq!(s("2.5"), Ok(2.5));
        for bad in ["NaN", "inf", "0.1", "1e9", "x"] {
            assert!(s(bad).is_err(), "{bad}");
        }
        assert!(seed("-3").is_err());
    }
}
