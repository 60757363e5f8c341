//! Mean square displacement and self-overlap at log-spaced lags, averaged
//! over cells and over time origins, raw and with the centre-of-mass drift
//! removed.
//!
//! Samples arrive every `interval` time units as unwrapped positions in a
//! fixed slot order. A time origin is opened every `origin_every` samples;
//! it keeps its reference positions until its largest lag has passed. At
//! each sample, every open origin whose next lag has arrived adds
//! `|dr|^2`, `Theta(b - |dr|)` and their drift-removed versions for every
//! cell. Memory: (open origins) x N positions; work per sample: N per origin
//! whose lag is due, so a few N per sample on average.

use super::stationarity::TwoTimeSums;
use tissue_models::Vec2;

/// Sums for one lag.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct LagSums {
    msd: f64,
    overlap: f64,
    msd_com: f64,
    overlap_com: f64,
    /// Number of (origin, cell) pairs summed.
    pairs: u64,
    /// Number of origins summed.
    origins: u64,
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Origin {
    sample: u64,
    positions: Vec<Vec2>,
    com: Vec2,
    next_lag: usize,
}

/// Accumulates MSD and Q(t) on the fly.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct DynamicsAccumulator {
    interval: f64,
    /// Lags in samples, increasing, distinct.
    lags: Vec<u64>,
    origin_every: u64,
    b: f64,
    sums: Vec<LagSums>,
    origins: Vec<Origin>,
    samples: u64,
    /// Per-origin values at the stationarity test's lags, when the run's
    /// length is known (absent from checkpoints of older versions).
    #[serde(default)]
    two_time: Option<TwoTimeSums>,
}

/// Log-spaced distinct integer lags from 1 to `max` with about `per_decade`
/// per decade.
pub fn log_lags(max: u64, per_decade: u32) -> Vec<u64> {
    let mut lags = Vec::new();
    let mut k = 0;
    loop {
        let lag = 10f64.powf(k as f64 / per_decade as f64).round() as u64;
        if lag > max {
            break;
        }
        if lags.last() != Some(&lag) {
            lags.push(lag);
        }
        k += 1;
    }
    lags
}

/// The measured curves, one entry per lag with at least one origin.
#[derive(Clone, Debug, Default)]
pub struct DynamicsCurves {
    /// Lag times.
    pub lag: Vec<f64>,
    /// MSD(t).
    pub msd: Vec<f64>,
    /// Q(t).
    pub overlap: Vec<f64>,
    /// MSD(t) with the centre-of-mass displacement subtracted.
    pub msd_com_removed: Vec<f64>,
    /// Q(t) with the centre-of-mass displacement subtracted.
    pub overlap_com_removed: Vec<f64>,
    /// Number of time origins averaged at each lag.
    pub origins: Vec<u64>,
}

impl DynamicsAccumulator {
    /// Samples `interval` apart, lags up to `max_lag` samples with
    /// `per_decade` per decade, an origin every `origin_every` samples,
    /// cage size `b`.
    pub fn new(interval: f64, max_lag: u64, per_decade: u32, origin_every: u64, b: f64) -> Self {
        let lags = log_lags(max_lag.max(1), per_decade);
        Self {
            interval,
            sums: vec![LagSums::default(); lags.len()],
            lags,
            origin_every: origin_every.max(1),
            b,
            origins: Vec::new(),
            samples: 0,
            two_time: None,
        }
    }

    /// Also keeps what the two-time stationarity test needs, for a run of
    /// `total_samples` samples.
    pub fn with_two_time(mut self, total_samples: u64) -> Self {
        self.two_time = Some(TwoTimeSums::new(&self.lags, total_samples));
        self
    }

    /// The two-time test's values, when kept.
    pub fn two_time(&self) -> Option<&TwoTimeSums> {
        self.two_time.as_ref()
    }

    /// Samples added so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Samples apart of the lags (time units).
    pub fn interval(&self) -> f64 {
        self.interval
    }

    /// Adds the sample of unwrapped positions (fixed slot order); the drift
    /// removed is that of their centre of mass.
    pub fn add(&mut self, positions: &[Vec2]) {
        self.add_with_drift(positions, mean(positions));
    }

    /// Adds the sample of unwrapped positions with `drift`, the tissue's
    /// accumulated drift to remove (with cell cycling: measured on all
    /// cells, while `positions` are the tracers').
    pub fn add_with_drift(&mut self, positions: &[Vec2], com: Vec2) {
        let s = self.samples;
        let b2 = self.b * self.b;
        for o in &mut self.origins {
            if o.next_lag < self.lags.len() && s - o.sample == self.lags[o.next_lag] {
                let dcom = com - o.com;
                let sums = &mut self.sums[o.next_lag];
                for (r, r0) in positions.iter().zip(&o.positions) {
                    let d = r - r0;
                    let d2 = d.norm_squared();
                    let dc2 = (d - dcom).norm_squared();
                    sums.msd += d2;
                    sums.msd_com += dc2;
                    sums.overlap += f64::from(u8::from(d2 < b2));
                    sums.overlap_com += f64::from(u8::from(dc2 < b2));
                }
                sums.pairs += positions.len() as u64;
                sums.origins += 1;
                if let Some(t) = self.two_time.as_mut() {
                    if let Some(k) = t.position(self.lags[o.next_lag]) {
                        t.values[k].push(origin_means(positions, o, dcom, b2));
                    }
                }
                o.next_lag += 1;
            }
        }
        let n_lags = self.lags.len();
        self.origins.retain(|o| o.next_lag < n_lags);
        if s.is_multiple_of(self.origin_every) {
            self.origins.push(Origin {
                sample: s,
                positions: positions.to_vec(),
                com,
                next_lag: 0,
            });
        }
        self.samples += 1;
    }

    /// The averaged curves so far.
    pub fn curves(&self) -> DynamicsCurves {
        let mut c = DynamicsCurves::default();
        for (lag, s) in self.lags.iter().zip(&self.sums) {
            if s.pairs == 0 {
                continue;
            }
            let n = s.pairs as f64;
            c.lag.push(*lag as f64 * self.interval);
            c.msd.push(s.msd / n);
            c.overlap.push(s.overlap / n);
            c.msd_com_removed.push(s.msd_com / n);
            c.overlap_com_removed.push(s.overlap_com / n);
            c.origins.push(s.origins);
        }
        c
    }
}

/// `(origin sample, MSD, Q)` of origin `o` at the sample `positions`,
/// drift `dcom` removed, cage `b2 = b^2`: its own means over cells, summed
/// apart from the curves' sums so that those keep their order of addition.
fn origin_means(positions: &[Vec2], o: &Origin, dcom: Vec2, b2: f64) -> (u64, f64, f64) {
    let (mut msd, mut q) = (0.0, 0.0);
    for (r, r0) in positions.iter().zip(&o.positions) {
        let dc2 = (r - r0 - dcom).norm_squared();
        msd += dc2;
        q += f64::from(u8::from(dc2 < b2));
    }
    let n = positions.len().max(1) as f64;
    (o.sample, msd / n, q / n)
}

fn mean(p: &[Vec2]) -> Vec2 {
    if p.is_empty() {
        return Vec2::zeros();
    }
    p.iter().sum::<Vec2>() / p.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lags_are_distinct_and_log_spaced() {
        let l = log_lags(1000, 10);
        assert_eq!(l[0], 1);
        assert_eq!(*l.last().unwrap(), 1000);
        assert!(l.windows(2).all(|w| w[1] > w[0]));
        assert!(l.len() > 25 && l.len() <= 31);
    }

    /// Four cells moving at unit speed along +-x and +-y plus a common drift
    /// (3, 0): with the drift removed MSD = t^2 and Q = Theta(b - t)
    /// exactly; raw MSD = (1 + 9) t^2.
    #[test]
    fn ballistic_cells_and_common_drift() {
        let dirs = [
            Vec2::new(1.0, 0.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(0.0, -1.0),
        ];
        let mut acc = DynamicsAccumulator::new(0.1, 50, 10, 7, 0.5);
        for s in 0..200 {
            let t = s as f64 * 0.1;
            let p: Vec<Vec2> = dirs.iter().map(|d| (d + Vec2::new(3.0, 0.0)) * t).collect();
            acc.add(&p);
        }
        let c = acc.curves();
        assert_eq!(c.lag.len(), log_lags(50, 10).len());
        for k in 0..c.lag.len() {
            let t = c.lag[k];
            assert!((c.msd_com_removed[k] - t * t).abs() < 1e-9, "t = {t}");
            assert!((c.msd[k] - 10.0 * t * t).abs() < 1e-8, "t = {t}");
            let q = if t < 0.5 - 1e-9 { 1.0 } else { 0.0 };
            if (t - 0.5).abs() > 1e-6 {
                assert_eq!(c.overlap_com_removed[k], q, "t = {t}");
            }
            // Origins every 7 samples, while the lag still fits in 200.
            assert_eq!(c.origins[k], (200 - (t / 0.1).round() as u64).div_ceil(7));
        }
    }
}
