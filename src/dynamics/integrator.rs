//! Integrators of the overdamped equations of motion `dr = v(r) dt (+ noise)`
//! (scene field `run.integrator`).
//!
//! * `euler` (Euler-Maruyama, the paper's): `r' = r + v(r) dt + dW`; one
//!   force evaluation per step; order 1 for the deterministic part and for the
//!   additive noise of these models.
//! * `heun` (stochastic Heun, a predictor-corrector): `r* = r + v(r) dt + dW`,
//!   then `r' = r + (v(r) + v*(r*)) dt / 2 + dW` with the same increment, `v*`
//!   using the polarities at the end of the step; two force evaluations per
//!   step; order 2 for the deterministic part, 1 with additive noise. Topology
//!   (T1s, Delaunay repair) is maintained after the whole step.

use tissue_models::Vec2;

/// The time-stepping scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Euler-Maruyama.
    Euler,
    /// Stochastic Heun predictor-corrector.
    Heun,
}

/// Heun's corrector move from the predicted point: `(v2 - v1) dt / 2`.
#[inline]
pub fn heun_correction(v1: &[Vec2], v2: &[Vec2], dt: f64, displacement: &mut [Vec2]) {
    for ((d, a), b) in displacement.iter_mut().zip(v1).zip(v2) {
        *d = (b - a) * (0.5 * dt);
    }
}

/// Euler-Maruyama displacement of the deterministic part: `d = v dt`.
#[inline]
pub fn euler_displacement(velocity: &[Vec2], dt: f64, displacement: &mut [Vec2]) {
    for (d, v) in displacement.iter_mut().zip(velocity) {
        *d = v * dt;
    }
}
