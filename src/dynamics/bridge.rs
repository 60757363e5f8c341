//! Brownian-bridge splitting of one step's noise increment into `m` equal
//! sub-steps, for the displacement-capped step (`run.max_move`).
//!
//! Given the increment `W` of a Brownian motion of variance `s2` per unit
//! time over a step `dt`, the sub-increments `W / m + sqrt(s2 dt / m)
//! (Z_j - mean(Z))` with `Z_j` independent standard normals sum to `W`
//! exactly and have the joint law of the `m` increments of the same motion
//! conditioned on their sum (each of variance `s2 dt / m (1 - 1/m)` given
//! `W`). So splitting a step keeps the noise statistics of the unsplit run.

use crate::dynamics::noise::{standard_normal, Purpose, Stream};

/// Largest number of sub-steps of one step.
pub const MAX_SUBSTEPS: u64 = 1024;

/// The `j`-th of `m` bridge normals of `(seed, step, id)`, `j < m`.
#[inline]
fn z(seed: u64, step: u64, id: u64, j: u64, component: u64) -> f64 {
    let mut s = Stream::new(
        seed,
        step * MAX_SUBSTEPS + j,
        2 * id + component,
        Purpose::Bridge,
    );
    standard_normal(&mut s)
}

/// The `m` sub-increments of `total` (component `component` of the noise of
/// `id`), with `sigma_sub = sqrt(s2 dt / m)`.
pub fn split(
    seed: u64,
    step: u64,
    id: u64,
    component: u64,
    total: f64,
    sigma_sub: f64,
    m: u64,
) -> Vec<f64> {
    let zs: Vec<f64> = (0..m).map(|j| z(seed, step, id, j, component)).collect();
    let mean = zs.iter().sum::<f64>() / m as f64;
    zs.iter()
        .map(|zj| total / m as f64 + sigma_sub * (zj - mean))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sub-increments sum to the increment, and each has the conditional
    /// variance sigma_sub^2 (1 - 1/m): 20000 ids, relative standard error of
    /// the variance estimate sqrt(2 / 20000) = 1%, tolerance 4%.
    #[test]
    fn bridge_keeps_the_sum_and_the_conditional_variance() {
        let (m, sigma) = (8, 0.3);
        let mut sub = Vec::new();
        for id in 0..20_000 {
            let total = 0.1 * (id % 7) as f64 - 0.3;
            let parts = split(5, 17, id, id % 2, total, sigma, m);
            assert!((parts.iter().sum::<f64>() - total).abs() < 1e-12);
            sub.push(parts[3] - total / m as f64);
        }
        let n = sub.len() as f64;
        let var = sub.iter().map(|x| x * x).sum::<f64>() / n;
        let expected = sigma * sigma * (1.0 - 1.0 / m as f64);
        assert!(
            (var / expected - 1.0).abs() < 0.04,
            "variance {var} vs {expected}"
        );
    }
}
