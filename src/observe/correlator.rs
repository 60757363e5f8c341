//! The multiple-tau correlator (Ramirez, Sinha, Mountain, Schmidt, J. Chem.
//! Phys. 133, 154103 (2010)) for the autocorrelation of a scalar series, on
//! the fly, in O(p log n) memory.
//!
//! Level 0 holds the last `p` values and correlates them at lags 0..p-1.
//! Every `m` values of level `l` are averaged into one value of level `l + 1`,
//! which correlates at lags `j m^(l+1)` for `j` in `p/m..p-1`. So the lags are
//! spaced evenly within a level and geometrically across levels.
//!
//! Coarse-graining error: at level `l` the correlator multiplies block means
//! of `B = m^l` samples, so it estimates the correlation of block means, not
//! of points. For an exponential correlation of time `tau` (in samples) that
//! is larger than the point correlation by the factor
//! `f(B) = (1 - r^B)(1 - r^-B) / (B^2 (1 - r)(1 - r^-1))`, `r = exp(-1/tau)`,
//! about `1 + (B / tau)^2 / 12` for `B << tau` ([`block_mean_factor`]).

/// One level of the correlator.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Level {
    /// Newest value first.
    shift: Vec<f64>,
    /// Number of valid entries of `shift`.
    filled: usize,
    /// Sums of products at each lag index.
    sum: Vec<f64>,
    /// Number of products at each lag index.
    count: Vec<u64>,
    /// Running sum of values to pass to the next level.
    accumulator: f64,
    accumulated: usize,
}

impl Level {
    fn new(p: usize) -> Self {
        Self {
            shift: vec![0.0; p],
            filled: 0,
            sum: vec![0.0; p],
            count: vec![0; p],
            accumulator: 0.0,
            accumulated: 0,
        }
    }
}

/// Multiple-tau autocorrelation of a scalar series sampled every `interval`.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Correlator {
    p: usize,
    m: usize,
    interval: f64,
    levels: Vec<Level>,
}

impl Correlator {
    /// `p` lags per level (even, >= 2), averaging factor `m` (>= 2, divides
    /// `p`), samples `interval` apart.
    pub fn new(p: usize, m: usize, interval: f64) -> Self {
        Self {
            p,
            m,
            interval,
            levels: vec![Level::new(p)],
        }
    }

    /// Adds the next value of the series.
    pub fn add(&mut self, x: f64) {
        self.add_at(0, x);
    }

    fn add_at(&mut self, level: usize, x: f64) {
        if level == self.levels.len() {
            self.levels.push(Level::new(self.p));
        }
        let first = if level == 0 { 0 } else { self.p / self.m };
        let lv = &mut self.levels[level];
        lv.shift.rotate_right(1);
        lv.shift[0] = x;
        lv.filled = (lv.filled + 1).min(self.p);
        for j in first..lv.filled {
            lv.sum[j] += x * lv.shift[j];
            lv.count[j] += 1;
        }
        lv.accumulator += x;
        lv.accumulated += 1;
        if lv.accumulated == self.m {
            let mean = lv.accumulator / self.m as f64;
            lv.accumulator = 0.0;
            lv.accumulated = 0;
            self.add_at(level + 1, mean);
        }
    }

    /// `(lag, <x(t0 + lag) x(t0)>)` for every lag with at least one
    /// product, in increasing lag order (not normalised).
    pub fn correlation(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        for (l, lv) in self.levels.iter().enumerate() {
            let first = if l == 0 { 0 } else { self.p / self.m };
            let spacing = (self.m as f64).powi(l as i32);
            for j in first..self.p {
                if lv.count[j] > 0 {
                    out.push((
                        j as f64 * spacing * self.interval,
                        lv.sum[j] / lv.count[j] as f64,
                    ));
                }
            }
        }
        out
    }

    /// [`Correlator::correlation`] divided by its value at lag 0 (empty if
    /// that is zero or missing).
    pub fn normalised(&self) -> Vec<(f64, f64)> {
        let c = self.correlation();
        match c.first() {
            Some(&(lag, c0)) if lag == 0.0 && c0 > 0.0 => {
                c.iter().map(|&(t, v)| (t, v / c0)).collect()
            }
            _ => Vec::new(),
        }
    }
}

/// The factor by which the correlation of `B`-sample block means exceeds the
/// point correlation, for an exponential correlation of time `tau` samples.
pub fn block_mean_factor(block: f64, tau: f64) -> f64 {
    if block <= 1.0 {
        return 1.0;
    }
    let r: f64 = (-1.0 / tau).exp();
    (1.0 - r.powf(block)) * (1.0 - r.powf(-block)) / (block * block * (1.0 - r) * (1.0 - 1.0 / r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// On an AR(1) series of correlation time tau = 20 samples, the
    /// correlator equals the direct O(n^2) estimate of the point correlation
    /// times the block-mean factor. Tolerance 0.03: the statistical error of
    /// a correlation estimate from n = 2^17 samples with tau = 20 is about
    /// sqrt(2 tau / n) = 0.017 at any lag, and the correlator and the direct
    /// estimate share their samples, so they differ by less.
    #[test]
    fn agrees_with_a_direct_correlation_of_an_ar1_series() {
        let tau = 20.0_f64;
        let r = (-1.0 / tau).exp();
        let n = 1 << 17;
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut x = 0.0;
        let series: Vec<f64> = (0..n)
            .map(|_| {
                let xi: f64 = StandardNormal.sample(&mut rng);
                x = r * x + (1.0 - r * r).sqrt() * xi;
                x
            })
            .collect();
        let mut c = Correlator::new(16, 2, 1.0);
        for &v in &series {
            c.add(v);
        }
        let direct = |lag: usize| {
            let k = n - lag;
            let s: f64 = (0..k).map(|i| series[i] * series[i + lag]).sum();
            let s0: f64 = series.iter().map(|v| v * v).sum::<f64>() / n as f64;
            s / k as f64 / s0
        };
        let out = c.normalised();
        assert!(out.len() > 60, "{} lags", out.len());
        let mut compared = 0;
        for &(lag, value) in &out {
            if lag > 5.0 * tau {
                break;
            }
            // Block size of the level that produced this lag.
            let level = out
                .iter()
                .position(|&(l, _)| l == lag)
                .map(|i| if i < 16 { 0 } else { 1 + (i - 16) / 8 })
                .unwrap();
            let block = 2f64.powi(level as i32);
            let expected = direct(lag as usize) * block_mean_factor(block, tau);
            assert!(
                (value - expected).abs() < 0.03,
                "lag {lag}: correlator {value}, direct x factor {expected}"
            );
            compared += 1;
        }
        assert!(compared > 30);
        assert!((block_mean_factor(8.0, 20.0) - (1.0 + 64.0 / 400.0 / 12.0)).abs() < 2e-3);
    }
}
