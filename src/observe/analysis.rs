//! Scalars from the dynamics curves: tau_alpha, the local and long-time MSD
//! exponent, and the diffusion constant.

use crate::stats::linear_fit;
use serde::Serialize;

/// The Brownian value of `tau_alpha D` for cage size `b`:
/// `-b^2 / (4 ln(1 - 1/e))` (0.13626 for b = 0.5).
pub fn brownian_tau_d(b: f64) -> f64 {
    -b * b / (4.0 * (1.0 - (-1.0f64).exp()).ln())
}

/// First time at which `q` falls below `1/e`, interpolated linearly in
/// `ln t` between the two lags around the crossing. `None` when `q` never
/// falls below `1/e` (the run is too short) or is already below at the first
/// lag (sample more often): never an extrapolated number.
pub fn tau_alpha(lag: &[f64], q: &[f64]) -> Option<f64> {
    let level = (-1.0f64).exp();
    let k = q.iter().position(|&x| x < level)?;
    if k == 0 {
        return None;
    }
    let (t1, t2) = (lag[k - 1].ln(), lag[k].ln());
    let (q1, q2) = (q[k - 1], q[k]);
    Some((t1 + (t2 - t1) * (q1 - level) / (q1 - q2)).exp())
}

/// The long-time behaviour of the MSD, fitted on its last decade of lags.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Diffusion {
    /// `D` from a straight-line fit `MSD = 4 D t + c` on the window.
    pub diffusion: f64,
    /// Slope of `ln MSD` against `ln t` on the same window.
    pub long_time_alpha: f64,
    /// `long_time_alpha < 0.9`.
    pub subdiffusive: bool,
    /// The fit window `[t_min, t_max]`.
    pub fit_window: [f64; 2],
    /// Lags in the window.
    pub fit_points: usize,
}

/// Fits the diffusive tail: the lags in `[t_max / 10, t_max]`, where `t_max`
/// is the largest lag with at least `min_origins` time origins (fewer make the
/// tail too noisy). `None` when fewer than 3 lags qualify.
pub fn diffusion(lag: &[f64], msd: &[f64], origins: &[u64], min_origins: u64) -> Option<Diffusion> {
    let last = origins.iter().rposition(|&o| o >= min_origins)?;
    let t_max = lag[last];
    let idx: Vec<usize> = (0..=last)
        .filter(|&k| lag[k] >= t_max / 10.0 && msd[k] > 0.0)
        .collect();
    if idx.len() < 3 {
        return None;
    }
    let t: Vec<f64> = idx.iter().map(|&k| lag[k]).collect();
    let m: Vec<f64> = idx.iter().map(|&k| msd[k]).collect();
    let (slope, _) = linear_fit(&t, &m)?;
    let lt: Vec<f64> = t.iter().map(|v| v.ln()).collect();
    let lm: Vec<f64> = m.iter().map(|v| v.ln()).collect();
    let (alpha, _) = linear_fit(&lt, &lm)?;
    Some(Diffusion {
        diffusion: slope / 4.0,
        long_time_alpha: alpha,
        subdiffusive: alpha < 0.9,
        fit_window: [t[0], t_max],
        fit_points: idx.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brownian_constant() {
        assert!((brownian_tau_d(0.5) - 0.13626).abs() < 1e-5);
    }

    #[test]
    fn tau_alpha_interpolates_and_refuses_to_invent() {
        let lag = [1.0, 10.0, 100.0];
        // Exactly 1/e halfway in ln q between lags 10 and 100 when linear in ln t.
        let e = (-1.0f64).exp();
        let q = [0.9, e + 0.1, e - 0.1];
        let t = tau_alpha(&lag, &q).unwrap();
        assert!((t - 10f64.powf(1.5)).abs() < 1e-9);
        assert_eq!(tau_alpha(&lag, &[0.9, 0.8, 0.5]), None);
        assert_eq!(tau_alpha(&lag, &[0.1, 0.05, 0.01]), None);
    }

    #[test]
    fn diffusion_of_an_exact_line() {
        let lag: Vec<f64> = (1..=100).map(|k| k as f64).collect();
        let msd: Vec<f64> = lag.iter().map(|t| 4.0 * 0.25 * t + 0.3).collect();
        let origins = vec![50; 100];
        let d = diffusion(&lag, &msd, &origins, 10).unwrap();
        assert!((d.diffusion - 0.25).abs() < 1e-12);
        assert!(!d.subdiffusive);
        assert_eq!(d.fit_window, [10.0, 100.0]);
    }
}
