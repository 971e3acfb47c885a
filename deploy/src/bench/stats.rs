//! Latency samples and their summary.

use serde::Serialize;

/// p50/p99 of a set of samples, µs.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Latency {
    /// Samples.
    pub n: usize,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Mean, µs.
    pub mean_us: f64,
}

impl Latency {
    /// Summarises samples in ns (None when there are none).
    pub fn of_ns(samples: &[u64]) -> Option<Latency> {
        if samples.is_empty() {
            return None;
        }
        let mut s = samples.to_vec();
        s.sort_unstable();
        let q = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
        Some(Latency {
            n: s.len(),
            p50_us: q(0.50),
            p99_us: q(0.99),
            mean_us: s.iter().sum::<u64>() as f64 / s.len() as f64 / 1e3,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles() {
        let ns: Vec<u64> = (1..=100).map(|i| i * 1000).collect();
        let l = Latency::of_ns(&ns).expect("samples");
        assert_eq!(l.n, 100);
        assert_eq!(l.p50_us, 51.0);
        assert_eq!(l.p99_us, 99.0);
        assert!(Latency::of_ns(&[]).is_none());
    }
}
