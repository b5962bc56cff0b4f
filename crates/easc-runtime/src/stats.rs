//! Timing statistics with a preallocated log-linear histogram (no allocation per sample).

/// Sub-buckets per power of two: relative resolution 1/32 (≈ 3 %).
const SUB_BITS: u32 = 5;
const SUB: usize = 1 << SUB_BITS;
/// Values up to 2^40 ns (≈ 18 minutes) are binned; larger ones land in the last bucket (the
/// exact maximum is kept separately).
const TOP_BITS: usize = 40;
const BUCKETS: usize = (TOP_BITS - SUB_BITS as usize + 1) * SUB;

/// A histogram of nanosecond durations. Values below 32 ns are exact; above, each bucket spans
/// 1/32 of its power of two. Quantiles report the bucket's upper bound (never optimistic).
#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u64; BUCKETS]>,
    total: u64,
    min: u64,
    max: u64,
    sum: u128,
}

impl core::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Histogram")
            .field("count", &self.total)
            .field("min", &self.min)
            .field("max", &self.max)
            .finish()
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

#[inline]
fn bucket(v: u64) -> usize {
    if v < SUB as u64 {
        return v as usize;
    }
    let msb = 63 - v.leading_zeros(); // ≥ SUB_BITS
    if msb as usize >= TOP_BITS {
        return BUCKETS - 1;
    }
    let shift = msb - SUB_BITS;
    let sub = ((v >> shift) as usize) & (SUB - 1);
    ((msb - SUB_BITS + 1) as usize) * SUB + sub
}

/// Upper bound (inclusive) of bucket `b`.
fn upper(b: usize) -> u64 {
    if b < SUB {
        return b as u64;
    }
    let group = (b / SUB) as u32; // ≥ 1
    let sub = (b % SUB) as u64;
    let shift = group - 1;
    (((SUB as u64) + sub + 1) << shift) - 1
}

impl Histogram {
    /// An empty histogram (allocates its buckets once, here).
    pub fn new() -> Self {
        Self {
            counts: Box::new([0; BUCKETS]),
            total: 0,
            min: u64::MAX,
            max: 0,
            sum: 0,
        }
    }

    /// Add one sample \[ns\]. Allocation-free.
    #[inline]
    pub fn record(&mut self, v: u64) {
        self.counts[bucket(v)] += 1;
        self.total += 1;
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        self.sum += v as u128;
    }

    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.total
    }
    /// Largest sample (exact) \[ns\]; 0 when empty.
    pub fn max(&self) -> u64 {
        self.max
    }
    /// Smallest sample (exact) \[ns\]; 0 when empty.
    pub fn min(&self) -> u64 {
        if self.total == 0 {
            0
        } else {
            self.min
        }
    }
    /// Mean \[ns\]; 0 when empty.
    pub fn mean(&self) -> f64 {
        if self.total == 0 {
            0.0
        } else {
            self.sum as f64 / self.total as f64
        }
    }

    /// The `q`-quantile (0 ≤ q ≤ 1) as the upper bound of the bucket holding it, capped at the
    /// exact maximum \[ns\]; 0 when empty.
    pub fn quantile(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (b, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return upper(b).min(self.max);
            }
        }
        self.max
    }

    /// p50, p99, p99.9 and max as JSON \[ns\].
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "count": self.total,
            "min_ns": self.min(),
            "mean_ns": self.mean(),
            "p50_ns": self.quantile(0.5),
            "p99_ns": self.quantile(0.99),
            "p999_ns": self.quantile(0.999),
            "max_ns": self.max,
        })
    }
}

/// Timing statistics of one layer (loop or sequence).
#[derive(Debug, Clone, Default)]
pub struct LayerStats {
    /// Wake-up latency: actual wake time − scheduled release \[ns\].
    pub wake_latency: Histogram,
    /// Compute time: end of the tick's work − wake time \[ns\].
    pub compute: Histogram,
    /// Ticks run.
    pub ticks_run: u64,
    /// Scheduled releases that got no tick because the layer was late by a whole period or
    /// more (skipped under the deadline-miss policy).
    pub ticks_skipped: u64,
    /// Ticks that finished after their deadline (the next release).
    pub deadline_misses: u64,
}

impl LayerStats {
    /// As JSON (the `/easc/stats` message and the run report).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "ticks_run": self.ticks_run,
            "ticks_skipped": self.ticks_skipped,
            "deadline_misses": self.deadline_misses,
            "wake_latency": self.wake_latency.to_json(),
            "compute": self.compute.to_json(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_monotone_and_tight() {
        let mut last = 0;
        for v in (0..5000u64).chain([1 << 20, (1 << 20) + 1, 123_456_789, 1 << 39]) {
            let b = bucket(v);
            assert!(b >= last || v < 5000, "{v}");
            assert!(upper(b) >= v, "{v}: upper {}", upper(b));
            // relative resolution 1/32
            assert!((upper(b) - v) as f64 <= v as f64 / 32.0 + 1.0, "{v}");
            if v < 5000 {
                last = b;
            }
        }
        assert_eq!(bucket(u64::MAX), BUCKETS - 1);
    }

    #[test]
    fn quantiles_against_sorted_reference() {
        let mut h = Histogram::new();
        let mut vals: Vec<u64> = (0..10_000u64).map(|i| (i * 7919) % 100_003 + 10).collect();
        for v in &vals {
            h.record(*v);
        }
        vals.sort();
        for q in [0.5, 0.99, 0.999, 1.0] {
            let exact = vals[((q * vals.len() as f64).ceil() as usize).max(1) - 1];
            let got = h.quantile(q);
            assert!(got >= exact && got as f64 <= exact as f64 * (1.0 + 1.0 / 32.0) + 1.0);
        }
        assert_eq!(h.quantile(1.0), *vals.last().unwrap());
        assert_eq!(h.count(), 10_000);
        assert_eq!(h.min(), vals[0]);
        assert_eq!(Histogram::new().quantile(0.5), 0);
    }
}
