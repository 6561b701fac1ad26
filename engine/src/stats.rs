//! Bounded summaries of measurements that go on for hours.
//!
//! A run can last a whole show day (the soak runs 8 simulated hours, 864 000
//! frames), so per-event measurements are not kept one by one: a
//! [`LogHistogram`] counts them in logarithmic bins of fixed number and
//! answers quantiles to within half a bin (0.5% of the value), in constant
//! memory however long the run.

/// Bins per factor of ten: each bin spans about 1% of its value.
const BINS_PER_DECADE: f64 = 230.0;
/// The smallest value told apart from zero, and the number of decades kept
/// above it (values above the top land in the last bin).
const FLOOR: f64 = 1e-3;
const DECADES: f64 = 12.0;
const BINS: usize = (BINS_PER_DECADE * DECADES) as usize + 2;

/// Counts of non-negative values in logarithmic bins, from 0.001 to 1e9 in
/// whatever unit the caller uses (microseconds here: 1 ns to 16 minutes).
#[derive(Debug, Clone, PartialEq)]
pub struct LogHistogram {
    counts: Vec<u64>,
    count: u64,
    max: f64,
    /// The sum of the values recorded (NaN and negatives as 0), for the mean.
    sum: f64,
}

impl Default for LogHistogram {
    fn default() -> Self {
        LogHistogram::new()
    }
}

impl LogHistogram {
    pub fn new() -> LogHistogram {
        LogHistogram {
            counts: vec![0; BINS],
            count: 0,
            max: 0.0,
            sum: 0.0,
        }
    }

    fn bin(value: f64) -> usize {
        if value.is_nan() || value < FLOOR {
            return 0;
        }
        let k = ((value / FLOOR).log10() * BINS_PER_DECADE).floor() + 1.0;
        (k.max(1.0) as usize).min(BINS - 1)
    }

    /// The value a bin stands for: its geometric middle (0 for the first).
    fn value(bin: usize) -> f64 {
        if bin == 0 {
            return 0.0;
        }
        FLOOR * 10f64.powf((bin as f64 - 0.5) / BINS_PER_DECADE)
    }

    /// Counts `value` (NaN and negatives count as 0).
    pub fn record(&mut self, value: f64) {
        self.counts[Self::bin(value)] += 1;
        self.count += 1;
        if value > self.max {
            self.max = value;
        }
        if value > 0.0 && value.is_finite() {
            self.sum += value;
        }
    }

    /// The mean of the values recorded, exactly (NaN when empty).
    pub fn mean(&self) -> f64 {
        if self.count == 0 {
            f64::NAN
        } else {
            self.sum / self.count as f64
        }
    }

    /// How many values were recorded.
    pub fn len(&self) -> u64 {
        self.count
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The largest value recorded (0 when empty).
    pub fn max(&self) -> f64 {
        self.max
    }

    /// The `q` quantile (0..=1) to within half a bin, NaN when empty; the
    /// same rank as `sorted[(q * (n - 1)).round()]` of the values sorted.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        let rank = (q.clamp(0.0, 1.0) * (self.count - 1) as f64).round() as u64;
        let mut seen = 0;
        for (bin, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen > rank {
                return Self::value(bin).min(self.max);
            }
        }
        self.max
    }

    /// Adds another histogram's counts to this one.
    pub fn merge(&mut self, other: &LogHistogram) {
        self.sum += other.sum;
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        self.count += other.count;
        self.max = self.max.max(other.max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_within_a_bin_of_the_sorted_values() {
        let mut h = LogHistogram::new();
        let values: Vec<f64> = (1..=1000).map(|k| (k as f64).powf(1.7) * 0.37).collect();
        for &v in &values {
            h.record(v);
        }
        assert_eq!(h.len(), 1000);
        for q in [0.0, 0.1, 0.5, 0.9, 0.99, 1.0] {
            let exact = values[(q * 999.0_f64).round() as usize];
            let got = h.quantile(q);
            assert!((got / exact - 1.0).abs() < 0.006, "q {q}: {got} vs {exact}");
        }
        assert_eq!(h.max(), values[999]);
    }

    #[test]
    fn memory_does_not_grow_with_the_count() {
        let mut h = LogHistogram::new();
        let before = h.counts.len();
        for k in 0..200_000 {
            h.record(k as f64);
        }
        assert_eq!(h.counts.len(), before);
        assert_eq!(h.len(), 200_000);
    }

    #[test]
    fn odd_values_land_at_the_ends() {
        let mut h = LogHistogram::new();
        assert!(h.quantile(0.5).is_nan());
        h.record(f64::NAN);
        h.record(-3.0);
        h.record(0.0);
        assert_eq!(h.quantile(1.0), 0.0);
        h.record(1e300);
        assert_eq!(h.quantile(1.0), LogHistogram::value(BINS - 1));
        let mut g = LogHistogram::new();
        g.record(5.0);
        h.merge(&g);
        assert_eq!(h.len(), 5);
    }
}
