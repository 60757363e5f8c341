//! Integrators of the overdamped equations of motion `dr = v(r) dt (+ noise)`
//! (scene field `run.integrator`), and the step they make.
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
//!   unsplit Euler move, then the block its capped moves (a dying SPV cell
//!   used to split the whole tissue's step into ~45 moves; measured in
//!   `benchmarks/results/extreme-cycling.md`).

use super::bridge::{split, BridgeOf, MAX_SUBSTEPS};
use super::simulation::Simulation;
use rayon::prelude::*;
use tissue_models::{ModelError, Tissue, Vec2};

/// Degrees of freedom per parallel task of the element-wise moves.
const MOVE_CHUNK: usize = 2048;

/// The time-stepping scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Euler-Maruyama.
    Euler,
    /// Stochastic Heun predictor-corrector.
    Heun,
}

impl Integrator {
    /// Both schemes, Euler first.
    pub const ALL: [Integrator; 2] = [Integrator::Euler, Integrator::Heun];

    /// The scene's word for the scheme.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Heun => "heun",
        }
    }
}

impl std::fmt::Display for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Heun's corrector move from the predicted point: `(v2 - v1) dt / 2`.
#[inline]
pub fn heun_correction(v1: &[Vec2], v2: &[Vec2], dt: f64, displacement: &mut [Vec2]) {
    displacement
        .par_iter_mut()
        .zip(v1)
        .zip(v2)
        .with_min_len(MOVE_CHUNK)
        .for_each(|((d, a), b)| *d = (b - a) * (0.5 * dt));
}

/// Euler-Maruyama displacement of the deterministic part: `d = v dt`.
#[inline]
pub fn euler_displacement(velocity: &[Vec2], dt: f64, displacement: &mut [Vec2]) {
    displacement
        .par_iter_mut()
        .zip(velocity)
        .with_min_len(MOVE_CHUNK)
        .for_each(|(d, v)| *d = v * dt);
}

/// Scales every displacement longer than `cap` down to length `cap`.
/// Relaxation only: it is a descent, not dynamics, so the cap changes where
/// the descent goes only through which T1s it meets.
pub(super) fn cap_displacements(displacement: &mut [Vec2], cap: f64) {
    for d in displacement {
        let len = d.norm();
        if len > cap {
            *d *= cap / len;
        }
    }
}

impl Simulation {
    /// One step of the dynamics: velocities (shape forces and
    /// self-propulsion), Euler-Maruyama move, polarity update, topology
    /// maintenance, and the sanity check when due.
    pub(super) fn advance(&mut self, step: u64) -> Result<(), ModelError> {
        let dt = self.scene.run.dt;
        let propulsion = self.state.drive.as_ref().map(|d| d.propulsion());
        self.state
            .model
            .velocities(propulsion, &mut self.scratch.velocity);
        euler_displacement(&self.scratch.velocity, dt, &mut self.scratch.displacement);
        if let Some(t) = &self.thermal {
            t.add_noise(
                step,
                dt,
                self.scene.run.noise_substeps,
                &mut self.scratch.displacement,
            );
        }
        let max_move = self.scene.run.max_move;
        if max_move > 0.0 {
            let largest = self
                .scratch
                .displacement
                .iter()
                .map(|d| d.norm())
                .fold(0.0, f64::max);
            let m = ((largest / max_move).ceil() as u64).clamp(1, MAX_SUBSTEPS);
            if m > 1 {
                return if self.stiff_block(max_move) {
                    self.advance_block(step)
                } else {
                    self.advance_split(step, m)
                };
            }
        }
        self.state.model.displace(&self.scratch.displacement)?;
        if let Some(d) = self.state.drive.as_mut() {
            d.advance(
                step,
                dt,
                self.scene.run.noise_substeps,
                self.state.model.cell_tags(),
            );
        }
        if self.scene.run.integrator == Integrator::Heun {
            // Corrector: forces at the predicted point with the polarities
            // at the end of the step; the noise increment is already in.
            let propulsion = self.state.drive.as_ref().map(|d| d.propulsion());
            self.state
                .model
                .velocities(propulsion, &mut self.scratch.predicted);
            heun_correction(
                &self.scratch.velocity,
                &self.scratch.predicted,
                dt,
                &mut self.scratch.displacement,
            );
            self.state.model.displace(&self.scratch.displacement)?;
        }
        self.finish_step(step)
    }

    /// Whether the model can move a few cells alone; if so, the cells whose
    /// move exceeds `max_move` and their neighbours into `scratch.block`,
    /// for [`Simulation::advance_block`]. (Measured at tau_delta = 30,
    /// N = 300: leaving blocks of more than a quarter of the tissue to the
    /// whole split cost 36.9 us per cell-step, moving every block alone
    /// 12.9.)
    fn stiff_block(&mut self, max_move: f64) -> bool {
        let Some(local) = self.state.model.local_moves() else {
            return false;
        };
        let s = &mut self.scratch;
        s.fast.clear();
        s.fast.extend(
            s.displacement
                .iter()
                .enumerate()
                .filter(|(_, d)| d.norm() > max_move)
                .map(|(a, _)| a),
        );
        local.with_neighbours(&s.fast, &mut s.block);
        true
    }

    /// Step `step` with its stiff block cut (`scratch.block`, from
    /// [`Simulation::stiff_block`]): every other cell makes the unsplit Euler
    /// move (the forces and noise of the step's start), then the block moves
    /// alone in Euler moves none of which goes further than the cap at the
    /// velocities it starts from (the first with the step's start
    /// velocities, as in the whole split) or turns a triangle over (halved
    /// until it does not: flips are cheap, a rebuild is a whole
    /// triangulation), each taking its share of the
    /// step's noise increment in proportion to time (a linear path, exact in
    /// sum). The polarities turn once, as in the unsplit step.
    fn advance_block(&mut self, step: u64) -> Result<(), ModelError> {
        let dt = self.scene.run.dt;
        let max_move = self.scene.run.max_move;
        let k = self.scene.run.noise_substeps;
        let noise: Option<Vec<Vec2>> = self.thermal.as_ref().map(|t| {
            let mut xi = vec![Vec2::zeros(); self.state.model.n_dof()];
            t.add_noise(step, dt, k, &mut xi);
            xi
        });
        let s = &mut self.scratch;
        for &a in &s.block {
            s.displacement[a] = Vec2::zeros();
        }
        self.state.model.displace(&s.displacement)?;
        let propulsion = self.state.drive.as_ref().map(|d| d.propulsion());
        let Some(local) = self.state.model.local_moves() else {
            unreachable!("stiff_block found the model's local moves");
        };
        let floor = dt / (MAX_SUBSTEPS * MAX_SUBSTEPS) as f64;
        let (mut left, mut moves) = (dt, 0);
        while left > 0.0 {
            if moves > 0 {
                local.velocities_of(&s.block, propulsion, &mut s.velocity);
            }
            let fastest = s
                .block
                .iter()
                .map(|&a| s.velocity[a].norm())
                .fold(0.0, f64::max);
            let mut tau = if fastest * left > max_move {
                (max_move / fastest).max(floor).min(left)
            } else {
                left
            };
            // A move that would turn a triangle over is halved until only
            // flips are needed (or it reaches the floor, and the model
            // rebuilds its triangulation).
            loop {
                for &a in &s.block {
                    s.predicted[a] = s.velocity[a] * tau
                        + noise
                            .as_ref()
                            .map_or(Vec2::zeros(), |xi| xi[a] * (tau / dt));
                }
                if local.displace_cells(&s.block, &s.predicted, tau <= floor)? {
                    break;
                }
                tau = (0.5 * tau).max(floor);
            }
            left -= tau;
            moves += 1;
        }
        if let Some(d) = self.state.drive.as_mut() {
            d.advance(step, dt, k, self.state.model.cell_tags());
        }
        self.state.split.capped_steps += 1;
        self.state.split.substeps += moves;
        self.finish_step(step)
    }

    /// Step `step` as `m` sub-steps of `dt / m` (the displacement cap): the
    /// step's thermal and polarity increments are split by a Brownian
    /// bridge ([`crate::dynamics::bridge`]), so their sums, and the noise statistics,
    /// are those of the unsplit step. Within a sub-step the move is cut
    /// further where the velocities grow (at most [`MAX_SUBSTEPS`] moves
    /// per sub-step), the sub-step's noise shared in proportion to time: a
    /// linear path between the bridge points, exact in sum.
    /// `self.scratch.velocity` holds the forces at the start of the step.
    fn advance_split(&mut self, step: u64, m: u64) -> Result<(), ModelError> {
        let dt = self.scene.run.dt;
        let h = dt / m as f64;
        let seed = self.scene.seed;
        let k = self.scene.run.noise_substeps;
        // The step's thermal increments, split per degree of freedom. They
        // are drawn again here (they are keyed by step and id, so these are
        // the ones already in `self.scratch.displacement`): only split steps, which
        // are rare, pay for it, not every step.
        let thermal: Option<Vec<[Vec<f64>; 2]>> = self.thermal.as_ref().map(|t| {
            let mut xi = vec![Vec2::zeros(); self.state.model.n_dof()];
            t.add_noise(step, dt, k, &mut xi);
            let sigma = (2.0 * self.scene.model.temperature * h).sqrt();
            xi.iter()
                .enumerate()
                .map(|(i, x)| {
                    [0u64, 1].map(|axis| {
                        let of = BridgeOf::Thermal {
                            dof: i as u64,
                            axis,
                        };
                        split(seed, step, of, x[axis as usize], sigma, m)
                    })
                })
                .collect()
        });
        // The step's polarity increments, split per cell.
        let angles: Option<Vec<Vec<f64>>> = self.state.drive.as_ref().map(|d| {
            let tags = self.state.model.cell_tags();
            let sigma = (2.0 * d.dr() * h).sqrt();
            d.increments(step, dt, k, tags)
                .iter()
                .zip(tags)
                .map(|(&a, &tag)| split(seed, step, BridgeOf::Polarity { tag }, a, sigma, m))
                .collect()
        });
        let mut sub_angles = vec![0.0; self.state.model.n_cells()];
        let max_move = self.scene.run.max_move;
        let mut moves = 0;
        for j in 0..m as usize {
            // Bridge sub-step j, itself cut into Euler moves none of which
            // goes further than the cap at the velocities it starts from
            // (they can grow within the step: a collapsing cell), each
            // taking its share of the sub-step's noise increment.
            let mut left = h;
            let mut inner = 0;
            while left > 0.0 {
                if j > 0 || inner > 0 {
                    let propulsion = self.state.drive.as_ref().map(|d| d.propulsion());
                    self.state
                        .model
                        .velocities(propulsion, &mut self.scratch.velocity);
                }
                let fastest = self
                    .scratch
                    .velocity
                    .iter()
                    .map(|v| v.norm())
                    .fold(0.0, f64::max);
                let tau = if fastest * left > max_move && inner + 1 < MAX_SUBSTEPS {
                    (max_move / fastest).max(h / MAX_SUBSTEPS as f64)
                } else {
                    left
                };
                euler_displacement(&self.scratch.velocity, tau, &mut self.scratch.displacement);
                if let Some(th) = &thermal {
                    let share = tau / h;
                    for (d, parts) in self.scratch.displacement.iter_mut().zip(th) {
                        *d += share * Vec2::new(parts[0][j], parts[1][j]);
                    }
                }
                self.state.model.displace(&self.scratch.displacement)?;
                left -= tau;
                inner += 1;
            }
            moves += inner;
            if let (Some(d), Some(a)) = (self.state.drive.as_mut(), &angles) {
                for (s, parts) in sub_angles.iter_mut().zip(a) {
                    *s = parts[j];
                }
                d.rotate(&sub_angles);
            }
        }
        self.state.split.capped_steps += 1;
        self.state.split.substeps += moves;
        self.finish_step(step)
    }
}
