//! Integrators of the overdamped equations of motion `dr = v(r) dt (+ noise)`
//! (scene field `run.integrator`): the kernels of the moves; the step that
//! uses them is the simulation's (`crate::simulation`).
//!
//! * `euler` (Euler-Maruyama, the paper's): `r' = r + v(r) dt + dW`; one
//!   force evaluation per step; order 1 for the deterministic part and for the
//!   additive noise of these models.
//! * `heun` (stochastic Heun, a predictor-corrector): `r* = r + v(r) dt + dW`,
//!   then `r' = r + (v(r) + v*(r*)) dt / 2 + dW` with the same increment, `v*`
//!   using the polarities at the end of the step; two force evaluations per
//!   step; order 2 for the deterministic part, 1 with additive noise. Topology
//!   (T1s, Delaunay repair) is maintained after the whole step.
//! * The displacement cap (`run.max_move`): a step whose largest move exceeds
//!   the cap is split into equal Euler sub-steps, its noise increments by a
//!   Brownian bridge ([`super::bridge`]). Where the model can move a few
//!   cells at a time (the SPV, [`tissue_models::LocalMoves`]), only the fast
//!   cells and their neighbours are cut: the rest of the tissue makes the
//!   unsplit Euler move, then the block its capped moves (so a dying SPV
//!   cell does not split the whole tissue's step:
//!   `benchmarks/results/extreme-cycling.md`).

use super::bridge::MAX_SUBSTEPS;
use super::drive::ThermalDrive;
use rayon::prelude::*;
use tissue_models::{par, FiniteMoves, LocalMoves, ModelError, Vec2};

/// Degrees of freedom per parallel task of the element-wise moves, about
/// ([`par::balanced_chunk`]).
const MOVE_CHUNK: usize = 2048;

/// Heun's corrector move from the predicted point: `(v2 - v1) dt / 2`.
#[inline]
pub fn heun_correction(v1: &[Vec2], v2: &[Vec2], dt: f64, displacement: &mut [Vec2]) {
    let chunk = par::balanced_chunk(displacement.len(), MOVE_CHUNK);
    displacement
        .par_chunks_mut(chunk)
        .zip(v1.par_chunks(chunk))
        .zip(v2.par_chunks(chunk))
        .for_each(|((d, a), b)| {
            for ((d, a), b) in d.iter_mut().zip(a).zip(b) {
                *d = (b - a) * (0.5 * dt);
            }
        });
}

/// Euler-Maruyama displacement of the deterministic part: `d = v dt`,
/// without the finiteness scan of [`euler_maruyama`] (its callers change
/// the moves before they make them, through the model's checked
/// `displace`).
#[inline]
pub fn euler_displacement(velocity: &[Vec2], dt: f64, displacement: &mut [Vec2]) {
    par::zip_apply(displacement, velocity, MOVE_CHUNK, |d, v| *d = v * dt);
}

/// The whole Euler-Maruyama displacement: `d = v dt`, then, where `noise`
/// gives the drive, the step and its noise sub-steps, the thermal
/// increment ([`ThermalDrive::add_noise`]), each chunk of degrees of
/// freedom both at once and scanned for non-finite moves straight after
/// ([`FiniteMoves::fill`]): one parallel pass instead of three, the same
/// numbers (every degree of freedom's increment depends on its id alone).
/// `Err` with the moves when one is not finite.
pub fn euler_maruyama<'a>(
    velocity: &[Vec2],
    dt: f64,
    noise: Option<(&ThermalDrive, u64, u64)>,
    displacement: &'a mut [Vec2],
) -> Result<FiniteMoves<'a>, &'a [Vec2]> {
    FiniteMoves::fill(displacement, MOVE_CHUNK, |first, ds| {
        for (d, v) in ds.iter_mut().zip(&velocity[first..]) {
            *d = v * dt;
        }
        if let Some((thermal, step, substeps)) = noise {
            thermal.add_noise_at(step, dt, substeps, first, ds);
        }
    })
}

/// Scales every displacement longer than `cap` down to length `cap`.
/// Relaxation only: it is a descent, not dynamics, so the cap changes where
/// the descent goes only through which T1s it meets.
pub fn cap_displacements(displacement: &mut [Vec2], cap: f64) {
    for d in displacement {
        let len = d.norm();
        if len > cap {
            *d *= cap / len;
        }
    }
}

/// One block of a capped step moving alone (the simulation's block step).
pub struct BlockMoves<'a> {
    /// The model's local moves.
    pub local: &'a mut dyn LocalMoves,
    /// The block's cells.
    pub block: &'a [usize],
    /// Velocities by cell: the step's start ones on entry.
    pub velocity: &'a mut [Vec2],
    /// The moves by cell (scratch).
    pub moves: &'a mut [Vec2],
}

impl BlockMoves<'_> {
    /// The block's Euler moves over `dt`, none longer than `max_move` at the
    /// velocities it starts from nor turning a triangle over (halved until
    /// it does not, down to a floor of `dt / MAX_SUBSTEPS^2`, where the
    /// model may rebuild), each with its share of the `noise` increment in
    /// proportion to time; returns how many.
    pub fn run(
        &mut self,
        propulsion: Option<&[Vec2]>,
        noise: Option<&[Vec2]>,
        dt: f64,
        max_move: f64,
    ) -> Result<u64, ModelError> {
        let floor = dt / (MAX_SUBSTEPS * MAX_SUBSTEPS) as f64;
        let (mut left, mut moves) = (dt, 0);
        while left > 0.0 {
            if moves > 0 {
                self.local
                    .velocities_of(self.block, propulsion, self.velocity);
            }
            let fastest = self
                .block
                .iter()
                .map(|&a| self.velocity[a].norm())
                .fold(0.0, f64::max);
            let mut tau = if fastest * left > max_move {
                (max_move / fastest).max(floor).min(left)
            } else {
                left
            };
            loop {
                for &a in self.block {
                    self.moves[a] = self.velocity[a] * tau
                        + noise.map_or(Vec2::zeros(), |xi| xi[a] * (tau / dt));
                }
                if self
                    .local
                    .displace_cells(self.block, self.moves, tau <= floor)?
                {
                    break;
                }
                tau = (0.5 * tau).max(floor);
            }
            left -= tau;
            moves += 1;
        }
        Ok(moves)
    }
}
