//! What several commands share: mean and standard error, the least-squares
//! line, the local exponent of a curve, and the seeds of replicas.

use crate::noise::{Purpose, Stream};
use rand::RngCore;
use serde::Serialize;

/// The seed of replica `r` (63 bits, so that TOML, whose integers are
/// signed 64-bit, can hold it in the replica's `scene.toml`).
pub fn replica_seed(seed: u64, r: u32) -> u64 {
    if r == 0 {
        seed
    } else {
        Stream::new(seed, 0, u64::from(r), Purpose::ReplicaSeed).next_u64() >> 1
    }
}

/// Local exponent `d ln MSD / d ln t` between consecutive lags, at their
/// geometric mean time: `(times, alpha)`.
pub fn local_exponent(lag: &[f64], msd: &[f64]) -> (Vec<f64>, Vec<f64>) {
    lag.windows(2)
        .zip(msd.windows(2))
        .filter(|(_, m)| m[0] > 0.0 && m[1] > 0.0)
        .map(|(t, m)| {
            (
                (t[0] * t[1]).sqrt(),
                (m[1] / m[0]).ln() / (t[1] / t[0]).ln(),
            )
        })
        .unzip()
}

/// Mean and standard error of the mean (0 for a single value).
#[derive(Clone, Debug, Serialize)]
pub struct MeanSe {
    /// Mean.
    pub mean: f64,
    /// Standard error of the mean.
    pub se: f64,
    /// Number of replicas that had the value.
    pub n: usize,
}

/// Mean and standard error of `values` (`None` when empty).
pub fn mean_se(values: &[f64]) -> Option<MeanSe> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let se = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64 / n as f64).sqrt()
    } else {
        0.0
    };
    Some(MeanSe { mean, se, n })
}

/// Least-squares slope and intercept of `y` against `x` (`None` for fewer
/// than two points or all `x` equal).
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// `x` for a reader: plain notation with 4 significant digits where that
/// reads (1e-3 <= |x| < 1e6: `69.90`, `0.004210`), scientific with 4
/// otherwise (`1.440e-6`); what the console and the notes print.
pub fn plain(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let decimals = (3 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// `v` with at most `decimals` decimals and no trailing zeros.
pub fn trimmed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_plainly() {
        assert_eq!(plain(69.904), "69.90");
        assert_eq!(plain(39.8), "39.80");
        assert_eq!(plain(0.00421), "0.004210");
        assert_eq!(plain(1.44e-6), "1.440e-6");
        assert_eq!(plain(-12345.6), "-12346");
        assert_eq!(plain(2.5e7), "2.500e7");
        assert_eq!(plain(0.0), "0");
    }
}
