//! Whether a run was stationary: two tests and a verdict, for
//! `summary.json`'s `stationarity` block.
//!
//! * **Energy trend.** The shape energy per cell, sampled with the dynamics
//!   observables, over the run's last half: ten block means and the slope of
//!   a straight line through them, with its standard error from the
//!   residuals (block means of a stationary series are close to independent
//!   when a block is long against the energy's correlation time).
//! * **Two-time test.** The drift-removed MSD and Q(t) at a few lags,
//!   averaged over the time origins in the run's first half and, separately,
//!   over those in its second half. An ageing state relaxes more slowly the
//!   older it is, so its second-half MSD is smaller and its Q larger; a
//!   stationary one gives the same curves from either half. Each half's
//!   standard error comes from block means over blocks of two lags of
//!   origins (origins closer than a lag see overlapping displacements); the
//!   difference is measured against the standard error it has if the run is
//!   stationary, from the second half's scatter.
//!
//! A difference counts when it is as far from zero as [`Z_LIMIT`]
//! standard errors are for a normal statistic: each z is a Student t whose
//! degrees of freedom are those of the blocks its standard error comes
//! from, so its limit ([`crate::stats::student_limit`]) is 4.6 with fifty
//! blocks and 22 with five.
//! The verdict is `aging` when one does, `too short to tell` when the tests
//! cannot be made or tau_alpha is not resolved well inside the run (a state
//! that has not relaxed ten times in each half can pass both tests and still
//! be ageing), and `stationary` otherwise.

use crate::stats::student_limit;
use serde::{Deserialize, Serialize};

/// Standard errors of a normal statistic beyond which a difference counts
/// (two-sided tail 6.3e-5), applied to each z through the Student t of its
/// blocks' degrees of freedom. Up to nine differences are tested per run
/// (energy, and MSD and Q at up to four lags), and neighbouring blocks'
/// displacement windows overlap by a lag, which makes the standard errors
/// some 20% small. Judged against 4 itself, z from four to six blocks
/// flagged 4 of 46 fluid runs of the matched sweep (`sweeps.md`); with the
/// t limit one (z = -4.8 against 4.4 at a lag of tau_alpha with 50 blocks:
/// faster from the later origins, a slow start next to the glass
/// boundary), while the
/// ageing runs of the tests differ by tens to hundreds of standard errors
/// at lags with many blocks.
pub const Z_LIMIT: f64 = 4.0;

/// Blocks of the last half in the energy trend.
const ENERGY_BLOCKS: usize = 10;

/// Fewest blocks of origins per half for a two-time lag to be tested.
const MIN_BLOCKS: usize = 4;

/// Relaxation times each half must hold for `stationary`.
const TAUS_PER_HALF: f64 = 10.0;

/// The two-time sums an accumulator keeps: for each test lag, the
/// drift-removed MSD and Q of every time origin, averaged over cells.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TwoTimeSums {
    /// First sample of the run's second half.
    pub half: u64,
    /// Test lags in samples, increasing.
    pub lags: Vec<u64>,
    /// Per test lag: `(origin sample, MSD, Q)` of each origin.
    pub values: Vec<Vec<(u64, f64, f64)>>,
}

impl TwoTimeSums {
    /// Test lags for a run of `total_samples` samples among `lags` (the
    /// accumulator's, in samples): the largest lag at most a tenth of a half
    /// (so that each half holds at least [`MIN_BLOCKS`] blocks of two lags)
    /// and those nearest to a tenth, a hundredth and a thousandth of it.
    pub fn new(lags: &[u64], total_samples: u64) -> Self {
        let half = total_samples.div_ceil(2);
        let fit: Vec<u64> = lags.iter().copied().filter(|&l| l * 10 <= half).collect();
        let mut chosen = Vec::new();
        if let Some(&largest) = fit.last() {
            for k in (0..4).rev() {
                let target = (largest as f64 / 10f64.powi(k)).ln();
                let nearest = fit.iter().copied().min_by(|a, b| {
                    let da = ((*a as f64).ln() - target).abs();
                    let db = ((*b as f64).ln() - target).abs();
                    da.total_cmp(&db)
                });
                if let Some(l) = nearest {
                    if chosen.last() != Some(&l) && (k == 0 || (l as f64) < largest as f64 / 3.0) {
                        chosen.push(l);
                    }
                }
            }
        }
        Self {
            half,
            values: vec![Vec::new(); chosen.len()],
            lags: chosen,
        }
    }

    /// Index of `lag` (samples) among the test lags.
    pub fn position(&self, lag: u64) -> Option<usize> {
        self.lags.iter().position(|&l| l == lag)
    }
}

/// The verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    /// Both tests pass and each half holds ten relaxation times.
    #[serde(rename = "stationary")]
    Stationary,
    /// A test failed: the state changed over the run.
    #[serde(rename = "aging")]
    Aging,
    /// The tests could not be made, or passed without tau_alpha resolved
    /// well inside the run.
    #[serde(rename = "too short to tell")]
    TooShort,
}

impl Verdict {
    /// The word `summary.json` uses.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Stationary => "stationary",
            Verdict::Aging => "aging",
            Verdict::TooShort => "too short to tell",
        }
    }
}

/// The energy trend over the last half.
#[derive(Clone, Debug, Serialize)]
pub struct EnergyTrend {
    /// Mean energy per cell over the last half.
    pub last_half_mean: f64,
    /// Change over the last half by the fitted slope.
    pub change: f64,
    /// Its standard error.
    pub change_se: f64,
    /// `change / change_se`.
    pub z: f64,
    /// The limit of `|z|`: [`Z_LIMIT`] through the Student t of the
    /// slope's degrees of freedom (blocks less two).
    pub limit: f64,
    /// Samples per block.
    pub block_samples: usize,
}

/// One lag of the two-time test.
#[derive(Clone, Debug, Serialize)]
pub struct TwoTimeLag {
    /// The lag (time units).
    pub lag: f64,
    /// Drift-removed MSD from the first half's origins, and its standard error.
    pub msd_first: f64,
    /// See `msd_first`.
    pub msd_first_se: f64,
    /// The same from the second half's origins.
    pub msd_second: f64,
    /// See `msd_second`.
    pub msd_second_se: f64,
    /// `(msd_second - msd_first)` over the standard error the difference
    /// has if the run is stationary: both halves' block means then scatter
    /// as the second half's do.
    pub msd_z: f64,
    /// Q(t) (drift removed) from the first half's origins.
    pub q_first: f64,
    /// See `q_first`.
    pub q_first_se: f64,
    /// The same from the second half's origins.
    pub q_second: f64,
    /// See `q_second`.
    pub q_second_se: f64,
    /// `(q_second - q_first)` over its standard error, as `msd_z`. Either
    /// is infinite (null in JSON) when neither half scatters and their
    /// means differ, and counts as a difference.
    pub q_z: f64,
    /// Blocks of origins in the first and the second half.
    pub blocks: [usize; 2],
    /// The limit of `|msd_z|` and `|q_z|`: [`Z_LIMIT`] through the Student
    /// t of the fewer blocks' degrees of freedom.
    pub limit: f64,
}

/// `summary.json`'s `stationarity` block.
#[derive(Clone, Debug, Serialize)]
pub struct Stationarity {
    /// The verdict.
    pub verdict: Verdict,
    /// Why, in a sentence.
    pub reason: String,
    /// A difference counts beyond this many standard errors.
    pub z_limit: f64,
    /// The energy trend, when the energy was sampled often enough.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub energy: Option<EnergyTrend>,
    /// The two-time test's lags with enough origins in each half.
    pub two_time: Vec<TwoTimeLag>,
}

/// The energy trend of `energy` (per cell, one value per sample `interval`
/// apart) over its last half; None with fewer than two samples per block.
pub fn energy_trend(energy: &[f64], interval: f64) -> Option<EnergyTrend> {
    let last = &energy[energy.len() / 2..];
    let m = last.len() / ENERGY_BLOCKS;
    if m < 2 {
        return None;
    }
    let means: Vec<f64> = last
        .chunks_exact(m)
        .take(ENERGY_BLOCKS)
        .map(|b| b.iter().sum::<f64>() / m as f64)
        .collect();
    let nb = means.len() as f64;
    let t: Vec<f64> = (0..means.len())
        .map(|b| (b as f64 + 0.5) * m as f64 * interval)
        .collect();
    let (t_mean, y_mean) = (t.iter().sum::<f64>() / nb, means.iter().sum::<f64>() / nb);
    let stt: f64 = t.iter().map(|x| (x - t_mean).powi(2)).sum();
    let sty: f64 = t
        .iter()
        .zip(&means)
        .map(|(x, y)| (x - t_mean) * (y - y_mean))
        .sum();
    let slope = sty / stt;
    let residual: f64 = t
        .iter()
        .zip(&means)
        .map(|(x, y)| (y - y_mean - slope * (x - t_mean)).powi(2))
        .sum();
    let slope_se = (residual / (nb - 2.0) / stt).sqrt();
    let span = nb * m as f64 * interval;
    Some(EnergyTrend {
        last_half_mean: y_mean,
        change: slope * span,
        change_se: slope_se * span,
        z: ratio(slope, slope_se),
        limit: student_limit(Z_LIMIT, nb - 2.0),
        block_samples: m,
    })
}

/// `x / se`, with 0 / 0 read as no difference.
fn ratio(x: f64, se: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else if se == 0.0 {
        f64::INFINITY.copysign(x)
    } else {
        x / se
    }
}

/// Mean and standard error of the block means of `values` (origin sample,
/// value) in blocks of `block` samples from `start`; None with fewer than
/// [`MIN_BLOCKS`] blocks.
fn block_mean(values: &[(u64, f64)], start: u64, block: u64) -> Option<(f64, f64, usize)> {
    let mut sums: Vec<(f64, usize)> = Vec::new();
    for &(s, v) in values {
        let b = ((s - start) / block) as usize;
        if sums.len() <= b {
            sums.resize(b + 1, (0.0, 0));
        }
        sums[b].0 += v;
        sums[b].1 += 1;
    }
    let means: Vec<f64> = sums
        .iter()
        .filter(|b| b.1 > 0)
        .map(|b| b.0 / b.1 as f64)
        .collect();
    let n = means.len();
    if n < MIN_BLOCKS {
        return None;
    }
    let mean = means.iter().sum::<f64>() / n as f64;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    Some((mean, (var / n as f64).sqrt(), n))
}

/// The two-time test of `sums`, samples `interval` apart.
pub fn two_time(sums: &TwoTimeSums, interval: f64) -> Vec<TwoTimeLag> {
    let mut out = Vec::new();
    for (&lag, values) in sums.lags.iter().zip(&sums.values) {
        let block = 2 * lag;
        let half = |second: bool, pick: fn(&(u64, f64, f64)) -> f64| -> Vec<(u64, f64)> {
            values
                .iter()
                .filter(|v| (v.0 >= sums.half) == second)
                .map(|v| (v.0, pick(v)))
                .collect()
        };
        let stats = |second: bool, pick: fn(&(u64, f64, f64)) -> f64| {
            block_mean(
                &half(second, pick),
                if second { sums.half } else { 0 },
                block,
            )
        };
        let (Some(m1), Some(m2), Some(q1), Some(q2)) = (
            stats(false, |v| v.1),
            stats(true, |v| v.1),
            stats(false, |v| v.2),
            stats(true, |v| v.2),
        ) else {
            continue;
        };
        // The standard error of the difference if the run is stationary:
        // both halves then scatter as the second does (an ageing run's
        // early transient inflates the first half's scatter, which would
        // hide the very difference it makes).
        // When the second half does not scatter at all (Q = 1 at a short
        // lag), the halves' own standard errors are used.
        let null_se = |second: (f64, f64, usize), first: (f64, f64, usize)| {
            let var = second.1 * second.1 * second.2 as f64;
            let se = (var / first.2 as f64 + var / second.2 as f64).sqrt();
            if se > 0.0 {
                se
            } else {
                first.1.hypot(second.1)
            }
        };
        out.push(TwoTimeLag {
            lag: lag as f64 * interval,
            msd_first: m1.0,
            msd_first_se: m1.1,
            msd_second: m2.0,
            msd_second_se: m2.1,
            msd_z: ratio(m2.0 - m1.0, null_se(m2, m1)),
            q_first: q1.0,
            q_first_se: q1.1,
            q_second: q2.0,
            q_second_se: q2.1,
            q_z: ratio(q2.0 - q1.0, null_se(q2, q1)),
            blocks: [m1.2, m2.2],
            limit: student_limit(Z_LIMIT, (m1.2.min(m2.2) - 1) as f64),
        });
    }
    out
}

/// The verdict on a run of `duration` time units from its energy trend
/// (None when the energy was not sampled or too rarely), its two-time test
/// and its tau_alpha (drift removed; None when not reached).
pub fn assess(
    energy: Option<EnergyTrend>,
    two_time: Vec<TwoTimeLag>,
    tau_alpha: Option<f64>,
    duration: f64,
) -> Stationarity {
    let g = crate::stats::plain;
    let mut failed = Vec::new();
    if let Some(e) = energy.as_ref().filter(|e| e.z.abs() > e.limit) {
        failed.push(format!(
            "the energy per cell changed by {} +- {} over the last half",
            g(e.change),
            g(e.change_se)
        ));
    }
    for p in &two_time {
        if p.msd_z.abs() > p.limit {
            failed.push(format!(
                "MSD({}) is {} from the second half's origins against {} from the first's (z = {:.1})",
                g(p.lag),
                g(p.msd_second),
                g(p.msd_first),
                p.msd_z
            ));
        }
        if p.q_z.abs() > p.limit {
            failed.push(format!(
                "Q({}) is {:.3} from the second half's origins against {:.3} from the first's (z = {:.1})",
                g(p.lag),
                p.q_second,
                p.q_first,
                p.q_z
            ));
        }
    }
    let (verdict, reason) = if let Some(first) = failed.first() {
        let more = match failed.len() {
            1 => String::new(),
            n => format!(" (and {} more differences)", n - 1),
        };
        (Verdict::Aging, format!("{first}{more}"))
    } else if two_time.is_empty() {
        (
            Verdict::TooShort,
            format!(
                "no lag has {MIN_BLOCKS} blocks of two lags of time origins in each half; \
                 run longer or open origins more often (observe.dynamics.origin_every)"
            ),
        )
    } else {
        // The test closest to its limit.
        let (z, limit) = two_time
            .iter()
            .flat_map(|p| [(p.msd_z.abs(), p.limit), (p.q_z.abs(), p.limit)])
            .chain(energy.as_ref().map(|e| (e.z.abs(), e.limit)))
            .fold((0.0, Z_LIMIT), |best, t| {
                if t.0 / t.1 > best.0 / best.1 {
                    t
                } else {
                    best
                }
            });
        let passed = format!(
            "no difference beyond its limit ({Z_LIMIT} standard errors, Student t for few blocks; \
             closest: {z:.1} against {limit:.1}){}",
            if energy.is_none() {
                ", energy not sampled often enough to test"
            } else {
                ""
            }
        );
        match tau_alpha {
            Some(tau) if tau * TAUS_PER_HALF <= 0.5 * duration => (Verdict::Stationary, passed),
            Some(tau) => (
                Verdict::TooShort,
                format!(
                    "{passed}, but each half holds {:.1} relaxation times (tau_alpha = {}); \
                     {TAUS_PER_HALF} are needed to call it stationary",
                    0.5 * duration / tau,
                    g(tau)
                ),
            ),
            None => (
                Verdict::TooShort,
                format!("{passed}, but tau_alpha is not reached within the run"),
            ),
        }
    };
    Stationarity {
        verdict,
        reason,
        z_limit: Z_LIMIT,
        energy,
        two_time,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Test lags: the largest at most a tenth of a half, the others about
    /// decades below, distinct.
    #[test]
    fn test_lags_are_decades_below_a_tenth_of_a_half() {
        let lags = [
            1, 2, 3, 5, 10, 13, 20, 50, 100, 126, 200, 500, 1000, 1259, 2000, 5000,
        ];
        let t = TwoTimeSums::new(&lags, 20000);
        assert_eq!(t.lags, vec![1, 10, 100, 1000]);
        let t = TwoTimeSums::new(&lags, 300);
        assert_eq!(t.lags, vec![1, 13]);
        assert!(TwoTimeSums::new(&lags, 10).lags.is_empty());
    }

    /// A straight line of slope 1e-3 plus alternating noise of 1e-4: the
    /// change over the last half is the slope times its span, to rounding,
    /// and far beyond its standard error; a constant gives z = 0.
    #[test]
    fn energy_trend_of_a_line_and_of_a_constant() {
        let e: Vec<f64> = (0..400)
            .map(|i| 1.0 + 1e-3 * i as f64 + if i % 2 == 0 { 1e-4 } else { -1e-4 })
            .collect();
        let t = energy_trend(&e, 0.5).unwrap();
        assert!((t.change - 1e-3 / 0.5 * 100.0).abs() < 1e-9, "{t:?}");
        assert!(t.z > 1e3);
        let flat = energy_trend(&[2.0; 400], 0.5).unwrap();
        assert_eq!((flat.change, flat.z), (0.0, 0.0));
        // Two samples per block need 20 in the last half.
        assert!(energy_trend(&[1.0; 38], 1.0).is_none());
        assert!(energy_trend(&[1.0; 39], 1.0).is_some());
    }

    /// Block means: values 0, 1, 2, 3 in four blocks give mean 1.5 and
    /// standard error sqrt(var / 4) with var = 5/3.
    #[test]
    fn block_means_and_their_standard_error() {
        let v: Vec<(u64, f64)> = (0..8).map(|s| (100 + s, (s / 2) as f64)).collect();
        let (m, se, n) = block_mean(&v, 100, 2).unwrap();
        assert_eq!((m, n), (1.5, 4));
        assert!((se - (5.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-15);
        assert!(block_mean(&v[..6], 100, 2).is_none());
    }
}
