//! Latency percentiles in constant memory, so a run of days keeps a flat
//! footprint: a histogram with logarithmic buckets 1 % wide from 1 µs to
//! 1000 s (2 083 buckets, 16 KiB). A reported percentile is the geometric
//! centre of its bucket: within 0.5 % of the exact order statistic for
//! latencies in that range (shorter ones count as 1 µs, longer as 1000 s).

/// Ratio between neighbouring bucket edges.
const GROWTH: f64 = 1.01;
/// Lower edge of the first bucket, ms.
const FLOOR_MS: f64 = 1e-3;
/// Buckets: ln(1e9) / ln(1.01), rounded up.
const BUCKETS: usize = 2083;

/// A latency histogram.
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    counts: Box<[u64; BUCKETS]>,
    total: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self {
            counts: Box::new([0; BUCKETS]),
            total: 0,
        }
    }
}

impl LatencyHistogram {
    /// Adds one latency in milliseconds (NaN counts as the floor).
    pub fn record(&mut self, latency_ms: f64) {
        let ratio = (latency_ms / FLOOR_MS).max(1.0);
        let bucket = (ratio.ln() / GROWTH.ln()) as usize;
        self.counts[bucket.min(BUCKETS - 1)] += 1;
        self.total += 1;
    }

    /// Latencies recorded.
    pub fn len(&self) -> u64 {
        self.total
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// The `p` quantile (0..=1) in ms, the order statistic of rank
    /// `round((n − 1) · p)`; 0 when empty.
    pub fn quantile_ms(&self, p: f64) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        let rank = ((self.total - 1) as f64 * p.clamp(0.0, 1.0)).round() as u64;
        let mut seen = 0;
        for (bucket, &count) in self.counts.iter().enumerate() {
            seen += count;
            if seen > rank {
                return FLOOR_MS * GROWTH.powf(bucket as f64 + 0.5);
            }
        }
        FLOOR_MS * GROWTH.powf(BUCKETS as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_sorting_within_half_a_percent() {
        // Latencies from 0.05 ms to 500 ms, against the exact order statistics.
        let mut exact: Vec<f64> = (0..20_000)
            .map(|i| 0.05 * 1.0005f64.powi((i * 7919) % 20_000))
            .collect();
        let mut histogram = LatencyHistogram::default();
        for &latency in &exact {
            histogram.record(latency);
        }
        exact.sort_by(f64::total_cmp);
        for p in [0.0, 0.1, 0.5, 0.9, 0.95, 0.99, 1.0] {
            let want = exact[((exact.len() - 1) as f64 * p).round() as usize];
            let got = histogram.quantile_ms(p);
            assert!((got / want - 1.0).abs() < 0.005, "p {p}: {got} vs {want}");
        }
        assert_eq!(histogram.len(), 20_000);
        assert_eq!(LatencyHistogram::default().quantile_ms(0.5), 0.0);
    }
}
