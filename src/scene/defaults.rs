//! The value of every scene field that a scene leaves out (serde defaults).

use super::{ModelKind, MotilityRule};

pub fn seed() -> u64 {
    1
}
pub fn kind() -> ModelKind {
    ModelKind::Avm
}
pub fn n_cells() -> u64 {
    300
}
pub fn one() -> f64 {
    1.0
}
pub fn s0() -> f64 {
    3.95
}
pub fn v0() -> f64 {
    0.05
}
pub fn lloyd() -> u32 {
    2
}
pub fn motility() -> MotilityRule {
    MotilityRule::Centroid
}
pub fn threshold() -> f64 {
    0.04
}
pub fn lambda() -> f64 {
    2.0
}
pub fn interval() -> f64 {
    0.05
}
pub fn dt() -> f64 {
    0.01
}
pub fn duration() -> f64 {
    2000.0
}
pub fn sanity_every() -> u64 {
    1000
}
pub fn integrator() -> crate::scene::Integrator {
    crate::scene::Integrator::Euler
}
pub fn fold_grace() -> f64 {
    0.5
}
pub fn noise_substeps() -> u64 {
    1
}
pub fn checkpoint_seconds() -> f64 {
    600.0
}
pub fn chunk_frames() -> u32 {
    100
}
pub fn replicas() -> u32 {
    1
}
pub fn sample_every() -> f64 {
    0.1
}
pub fn origin_every() -> f64 {
    10.0
}
pub fn lags_per_decade() -> u32 {
    10
}
pub fn overlap_b() -> f64 {
    0.5
}
pub fn min_origins() -> u64 {
    10
}
pub fn correlator_p() -> u32 {
    16
}
pub fn tracer_fraction() -> f64 {
    0.1
}
pub fn a_min() -> f64 {
    0.01
}
pub fn division_distance() -> f64 {
    0.1
}
pub fn correlator_m() -> u32 {
    2
}

pub fn yes() -> bool {
    true
}
