//! Loop timing: deadline pacing at a fixed rate, and fixed-memory histograms for the loop
//! period, its jitter and message latencies.
//!
//! Times are nanoseconds on a monotonic clock, given by the caller, so that the logic is tested
//! without sleeping. [`sleep_until`] is the one function here that touches the clock.

use std::time::{Duration, Instant};

/// A histogram of durations in 1 µs bins up to a maximum, with an overflow count and the exact
/// maximum. Memory is allocated once at construction; [`Histogram::record`] never allocates.
#[derive(Debug, Clone)]
pub struct Histogram {
    bins: Vec<u64>,
    overflow: u64,
    count: u64,
    sum_ns: u128,
    max_ns: u64,
}

/// Width of one histogram bin, ns.
const BIN_NS: u64 = 1_000;

impl Histogram {
    /// A histogram resolving durations up to `max_us` microseconds to 1 µs (longer ones are
    /// counted and their maximum kept).
    #[must_use]
    pub fn new(max_us: usize) -> Self {
        Self {
            bins: vec![0; max_us.max(1)],
            overflow: 0,
            count: 0,
            sum_ns: 0,
            max_ns: 0,
        }
    }

    /// Records one duration.
    pub fn record(&mut self, ns: u64) {
        let bin = usize::try_from(ns / BIN_NS).unwrap_or(usize::MAX);
        match self.bins.get_mut(bin) {
            Some(slot) => *slot += 1,
            None => self.overflow += 1,
        }
        self.count += 1;
        self.sum_ns += u128::from(ns);
        self.max_ns = self.max_ns.max(ns);
    }

    /// Number of durations recorded.
    #[must_use]
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest duration recorded, ns.
    #[must_use]
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// The mean, ns (`None` when empty).
    #[must_use]
    pub fn mean_ns(&self) -> Option<f64> {
        #[allow(
            clippy::cast_precision_loss,
            reason = "statistics, not exact arithmetic"
        )]
        (self.count > 0).then(|| self.sum_ns as f64 / self.count as f64)
    }

    /// The `q`-quantile (nearest rank), as the upper edge of its 1 µs bin in ns, so it is never
    /// below the exact quantile and at most 1 µs above it; the exact maximum when the rank falls
    /// in the overflow. `None` when empty or `q` is outside `[0, 1]`.
    #[must_use]
    pub fn quantile_ns(&self, q: f64) -> Option<u64> {
        if self.count == 0 || !(0.0..=1.0).contains(&q) {
            return None;
        }
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            clippy::cast_precision_loss,
            reason = "rank in [1, count]"
        )]
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (i, n) in self.bins.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return Some((i as u64 + 1) * BIN_NS);
            }
        }
        Some(self.max_ns)
    }

    /// Forgets everything recorded (keeps the memory).
    pub fn clear(&mut self) {
        self.bins.iter_mut().for_each(|b| *b = 0);
        self.overflow = 0;
        self.count = 0;
        self.sum_ns = 0;
        self.max_ns = 0;
    }
}

/// Fixed-rate pacing on absolute deadlines: the k-th tick is due at `start + k·period`, so
/// sleep errors do not accumulate. A tick more than a whole period late skips the missed
/// deadlines (counted as overruns) instead of bursting to catch up.
#[derive(Debug, Clone)]
pub struct Pacer {
    period_ns: u64,
    next_ns: u64,
    overruns: u64,
}

impl Pacer {
    /// The first tick is due one period after `start_ns`.
    #[must_use]
    pub fn new(period_ns: u64, start_ns: u64) -> Self {
        let period_ns = period_ns.max(1);
        Self {
            period_ns,
            next_ns: start_ns + period_ns,
            overruns: 0,
        }
    }

    /// The period, ns.
    #[must_use]
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// When the next tick is due, ns.
    #[must_use]
    pub fn deadline_ns(&self) -> u64 {
        self.next_ns
    }

    /// Deadlines skipped because a tick came more than a period late.
    #[must_use]
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// After a tick due at [`Pacer::deadline_ns`] that ran at `now_ns`: the next deadline.
    pub fn advance(&mut self, now_ns: u64) {
        self.next_ns += self.period_ns;
        if now_ns >= self.next_ns {
            let missed = (now_ns - self.next_ns) / self.period_ns + 1;
            self.overruns += missed;
            self.next_ns += missed * self.period_ns;
        }
    }

    /// After a tick triggered early at `now_ns` (by a fresh input): the next one is due one
    /// period later, so the loop locks onto its input's phase.
    pub fn rephase(&mut self, now_ns: u64) {
        self.next_ns = now_ns + self.period_ns;
    }
}

/// Statistics of a fixed-rate loop: the intervals between ticks and their deviation from the
/// period (the jitter), plus the achieved rate.
#[derive(Debug, Clone)]
pub struct LoopStats {
    period_ns: u64,
    intervals: Histogram,
    jitter: Histogram,
    first_ns: Option<u64>,
    last_ns: Option<u64>,
    ticks: u64,
}

impl LoopStats {
    /// Statistics for a loop of the given period.
    #[must_use]
    pub fn new(period_ns: u64) -> Self {
        let max_us = usize::try_from((period_ns / 1000) * 20)
            .unwrap_or(100_000)
            .max(10_000);
        Self {
            period_ns,
            intervals: Histogram::new(max_us),
            jitter: Histogram::new(max_us),
            first_ns: None,
            last_ns: None,
            ticks: 0,
        }
    }

    /// Records a tick at `now_ns`.
    pub fn tick(&mut self, now_ns: u64) {
        if let Some(last) = self.last_ns {
            let interval = now_ns.saturating_sub(last);
            self.intervals.record(interval);
            self.jitter.record(interval.abs_diff(self.period_ns));
        }
        self.first_ns.get_or_insert(now_ns);
        self.last_ns = Some(now_ns);
        self.ticks += 1;
    }

    /// Ticks recorded.
    #[must_use]
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Achieved rate: intervals per second between the first and the last tick.
    #[must_use]
    pub fn rate_hz(&self) -> Option<f64> {
        let (first, last) = (self.first_ns?, self.last_ns?);
        #[allow(clippy::cast_precision_loss, reason = "statistics")]
        (last > first).then(|| (self.ticks - 1) as f64 * 1e9 / (last - first) as f64)
    }

    /// Histogram of tick-to-tick intervals.
    #[must_use]
    pub fn intervals(&self) -> &Histogram {
        &self.intervals
    }

    /// Histogram of `|interval − period|`.
    #[must_use]
    pub fn jitter(&self) -> &Histogram {
        &self.jitter
    }

    /// Starts a new measurement window.
    pub fn clear(&mut self) {
        self.intervals.clear();
        self.jitter.clear();
        self.first_ns = None;
        self.last_ns = None;
        self.ticks = 0;
    }
}

/// Sleeps until `deadline`, the last `spin` of it busy-waiting (`Duration::ZERO`: sleep only).
/// Linux's sleep overshoots by tens of microseconds; spinning trades a core for precision.
pub fn sleep_until(deadline: Instant, spin: Duration) {
    let now = Instant::now();
    if deadline <= now {
        return;
    }
    let remaining = deadline - now;
    if remaining > spin {
        std::thread::sleep(remaining - spin);
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nearest-rank quantile of a sorted slice: the independent reference.
    fn nearest_rank(sorted: &[u64], q: f64) -> u64 {
        let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
        sorted[rank - 1]
    }

    #[test]
    fn quantiles_match_the_sorted_reference_within_one_bin() {
        // A deterministic, skewed sample (a linear congruential generator).
        let mut state = 12345_u64;
        let mut values = Vec::new();
        let mut h = Histogram::new(5_000);
        for _ in 0..10_000 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            let ns = (u * u * 3_000_000.0) as u64;
            values.push(ns);
            h.record(ns);
        }
        values.sort_unstable();
        for q in [0.0, 0.1, 0.5, 0.9, 0.99, 0.999, 1.0] {
            let exact = nearest_rank(&values, q);
            let got = h.quantile_ns(q).unwrap();
            assert!(
                got >= exact && got - exact <= 1_000,
                "q={q}: {got} vs {exact}"
            );
        }
        assert_eq!(h.max_ns(), *values.last().unwrap());
        let mean = values.iter().sum::<u64>() as f64 / values.len() as f64;
        assert!((h.mean_ns().unwrap() - mean).abs() < 1e-6 * mean);
    }

    #[test]
    fn overflowing_quantiles_report_the_maximum() {
        let mut h = Histogram::new(10);
        h.record(5_000);
        h.record(50_000);
        assert_eq!(h.quantile_ns(0.5), Some(6_000));
        assert_eq!(h.quantile_ns(1.0), Some(50_000));
        assert_eq!(Histogram::new(10).quantile_ns(0.5), None);
    }

    #[test]
    fn the_pacer_keeps_absolute_deadlines_and_skips_missed_ones() {
        let mut p = Pacer::new(1_000_000, 0);
        assert_eq!(p.deadline_ns(), 1_000_000);
        p.advance(1_050_000); // 50 µs late: the next deadline does not drift
        assert_eq!(p.deadline_ns(), 2_000_000);
        p.advance(5_500_000); // 3.5 ms late: deadlines 3, 4 and 5 ms are skipped
        assert_eq!(p.deadline_ns(), 6_000_000);
        assert_eq!(p.overruns(), 3);
        p.rephase(6_200_000);
        assert_eq!(p.deadline_ns(), 7_200_000);
    }

    #[test]
    fn loop_stats_measure_rate_and_jitter() {
        let mut s = LoopStats::new(1_000_000);
        // Ticks at 0, 1.1, 2.0, 3.0, 4.0 ms.
        for t in [0, 1_100_000, 2_000_000, 3_000_000, 4_000_000] {
            s.tick(t);
        }
        assert!((s.rate_hz().unwrap() - 1000.0).abs() < 1e-9);
        assert_eq!(s.jitter().count(), 4);
        assert_eq!(s.jitter().max_ns(), 100_000);
        assert_eq!(s.jitter().quantile_ns(0.5), Some(1_000)); // three zeros, one 100 µs
    }
}
