//! Integrators of the overdamped equations of motion `dr = v(r) dt (+ noise)`.
//! Euler-Maruyama is the paper's scheme: strong order 1/2 with multiplicative
//! noise, 1 for the additive noise of these models; one force evaluation per
//! step.

use tissue_models::Vec2;

/// Euler-Maruyama displacement of the deterministic part: `d = v dt`.
#[inline]
pub fn euler_displacement(velocity: &[Vec2], dt: f64, displacement: &mut [Vec2]) {
    for (d, v) in displacement.iter_mut().zip(velocity) {
        *d = v * dt;
    }
}
