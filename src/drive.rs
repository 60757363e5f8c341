//! Drives shared by every geometry. The active drive: each cell carries a
//! polarity angle `theta_a` with `d theta = sqrt(2 Dr dt) xi` and pushes with
//! `v0 n(theta_a)`. Noise is keyed by the cell's stable tag
//! ([`crate::noise`]), so it does not depend on threads or array order.

use crate::noise::{standard_normal, Purpose, Stream};
use rand::Rng;
use rayon::prelude::*;
use tissue_models::Vec2;

/// Cells per parallel task of the polarity update.
const CHUNK: usize = 512;

/// Self-propulsion with rotational diffusion.
#[derive(Clone, Debug)]
pub struct ActiveDrive {
    v0: f64,
    dr: f64,
    seed: u64,
    theta: Vec<f64>,
    propulsion: Vec<Vec2>,
}

impl ActiveDrive {
    /// Polarities uniform on the circle, drawn per cell tag.
    pub fn new(v0: f64, dr: f64, seed: u64, tags: &[u64]) -> Self {
        let theta: Vec<f64> = tags
            .iter()
            .map(|&t| {
                Stream::new(seed, 0, t, Purpose::InitialPolarity)
                    .random_range(0.0..std::f64::consts::TAU)
            })
            .collect();
        let mut drive = Self {
            v0,
            dr,
            seed,
            theta,
            propulsion: Vec::new(),
        };
        drive.propulsion = drive.theta.iter().map(|&t| polar(v0, t)).collect();
        drive
    }

    /// `v0 n(theta_a)` per cell, in cell order.
    pub fn propulsion(&self) -> &[Vec2] {
        &self.propulsion
    }

    /// Polarity angles (radians, not wrapped), in cell order.
    pub fn angles(&self) -> &[f64] {
        &self.theta
    }

    /// Euler-Maruyama step of the rotational diffusion for step `step`.
    pub fn advance(&mut self, step: u64, dt: f64, tags: &[u64]) {
        let amplitude = (2.0 * self.dr * dt).sqrt();
        if amplitude == 0.0 {
            return;
        }
        let (seed, v0) = (self.seed, self.v0);
        self.theta
            .par_iter_mut()
            .zip(self.propulsion.par_iter_mut())
            .zip(tags.par_iter())
            .with_min_len(CHUNK)
            .for_each(|((theta, p), &tag)| {
                *theta += amplitude
                    * standard_normal(&mut Stream::new(seed, step, tag, Purpose::PolarityNoise));
                *p = polar(v0, *theta);
            });
    }
}

#[inline]
fn polar(r: f64, theta: f64) -> Vec2 {
    let (s, c) = theta.sin_cos();
    Vec2::new(r * c, r * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// <cos(theta(t) - theta(0))> = exp(-Dr t) for rotational diffusion.
    /// 4000 cells after t = 1 (Dr = 1): the standard error of the mean of
    /// cos is below sqrt(0.5/4000) = 0.011; the tolerance is 4 of them.
    #[test]
    fn polarity_decorrelates_at_rate_dr() {
        let tags: Vec<u64> = (0..4000).collect();
        let mut d = ActiveDrive::new(1.0, 1.0, 3, &tags);
        let start = d.angles().to_vec();
        for step in 1..=100 {
            d.advance(step, 0.01, &tags);
        }
        let c: f64 = d
            .angles()
            .iter()
            .zip(&start)
            .map(|(a, b)| (a - b).cos())
            .sum::<f64>()
            / 4000.0;
        assert!((c - (-1.0f64).exp()).abs() < 0.045, "{c}");
        assert!(d
            .propulsion()
            .iter()
            .all(|p| (p.norm() - 1.0).abs() < 1e-12));
    }
}
