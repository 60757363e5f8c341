//! Brownian-bridge splitting of one step's noise increment into `m` equal
//! sub-steps, for the displacement-capped step (`run.max_move`).
//!
//! Given the increment `W` of a Brownian motion of variance `s2` per unit
//! time over a step `dt`, the sub-increments `W / m + sqrt(s2 dt / m)
//! (Z_j - mean(Z))` with `Z_j` independent standard normals sum to `W`
//! exactly and have the joint law of the `m` increments of the same motion
//! conditioned on their sum (each of variance `s2 dt / m (1 - 1/m)` given
//! `W`). So splitting a step keeps the noise statistics of the unsplit run.

use crate::noise::{standard_normal, Purpose, Stream};

/// Largest number of sub-steps of one step.
pub const MAX_SUBSTEPS: u64 = 1024;

/// Whose increment a bridge splits: each has its own stream purpose, so
/// no two bridges share numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BridgeOf {
    /// Component `axis` (0: x, 1: y) of the thermal noise of degree of
    /// freedom `dof`.
    Thermal {
        /// Index of the degree of freedom.
        dof: u64,
        /// 0 or 1.
        axis: u64,
    },
    /// The polarity angle increment of the cell with tag `tag`.
    Polarity {
        /// Stable cell tag.
        tag: u64,
    },
}

impl BridgeOf {
    /// The stream purpose and id of this bridge. The polarity bridge keeps
    /// the id it always had (`2 tag + 2`, from a packing the thermal bridge
    /// shared until it got its own purpose), so that active runs with a
    /// displacement cap keep their trajectories.
    fn key(self) -> (Purpose, u64) {
        match self {
            BridgeOf::Thermal { dof, axis } => (Purpose::ThermalBridge, 2 * dof + axis),
            BridgeOf::Polarity { tag } => (Purpose::PolarityBridge, 2 * tag + 2),
        }
    }
}

/// The `j`-th of `m` bridge normals of `of` at `step`, `j < m`.
#[inline]
fn z(seed: u64, step: u64, of: BridgeOf, j: u64) -> f64 {
    let (purpose, id) = of.key();
    let mut s = Stream::new(seed, step * MAX_SUBSTEPS + j, id, purpose);
    standard_normal(&mut s)
}

/// The `m` sub-increments of `total` (the increment of `of` over step
/// `step`), with `sigma_sub = sqrt(s2 dt / m)`.
pub fn split(seed: u64, step: u64, of: BridgeOf, total: f64, sigma_sub: f64, m: u64) -> Vec<f64> {
    let zs: Vec<f64> = (0..m).map(|j| z(seed, step, of, j)).collect();
    let mean = zs.iter().sum::<f64>() / m as f64;
    zs.iter()
        .map(|zj| total / m as f64 + sigma_sub * (zj - mean))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    /// Sub-increments sum to the increment, and each has the conditional
    /// variance sigma_sub^2 (1 - 1/m): 20000 ids, relative standard error of
    /// the variance estimate sqrt(2 / 20000) = 1%, tolerance 4%.
    #[test]
    fn bridge_keeps_the_sum_and_the_conditional_variance() {
        let (m, sigma) = (8, 0.3);
        let mut sub = Vec::new();
        for id in 0..20_000 {
            let total = 0.1 * (id % 7) as f64 - 0.3;
            let of = BridgeOf::Thermal {
                dof: id,
                axis: id % 2,
            };
            let parts = split(5, 17, of, total, sigma, m);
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

    /// Every stream one capped step draws (thermal noise and polarity noise
    /// on the fine grid of `run.noise_substeps`, both bridges over `m`
    /// sub-steps) for 60 degrees of freedom and 25 cells: no two give the
    /// same numbers. (With the bridges sharing one purpose, the x-bridge of
    /// degree of freedom t + 1 and the polarity bridge of tag t did.)
    #[test]
    fn no_two_streams_of_a_step_share_numbers() {
        use std::collections::HashMap;
        let (seed, step, k, m) = (3, 41, 3, 4);
        let mut keys: Vec<(Purpose, u64, u64)> = Vec::new();
        for j in 1..=k {
            let fine = (step - 1) * k + j;
            keys.extend((0..60).map(|dof| (Purpose::ThermalNoise, fine, dof)));
            keys.extend((0..25).map(|tag| (Purpose::PolarityNoise, fine, tag)));
        }
        for j in 0..m {
            let sub = step * MAX_SUBSTEPS + j;
            for dof in 0..60 {
                for axis in 0..2 {
                    let (p, id) = BridgeOf::Thermal { dof, axis }.key();
                    keys.push((p, sub, id));
                }
            }
            for tag in 0..25 {
                let (p, id) = BridgeOf::Polarity { tag }.key();
                keys.push((p, sub, id));
            }
        }
        let mut first: HashMap<u64, (Purpose, u64, u64)> = HashMap::new();
        for &(p, s, id) in &keys {
            let x = Stream::new(seed, s, id, p).next_u64();
            if let Some(other) = first.insert(x, (p, s, id)) {
                panic!("streams {other:?} and {:?} coincide", (p, s, id));
            }
        }
        assert_eq!(first.len(), keys.len());
    }
}
