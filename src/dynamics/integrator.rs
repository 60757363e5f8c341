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
use tissue_models::{par, LocalMoves, ModelError, Tissue, Vec2};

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
        .par_chunks_mut(MOVE_CHUNK)
        .zip(v1.par_chunks(MOVE_CHUNK))
        .zip(v2.par_chunks(MOVE_CHUNK))
        .for_each(|((d, a), b)| {
            for ((d, a), b) in d.iter_mut().zip(a).zip(b) {
                *d = (b - a) * (0.5 * dt);
            }
        });
}

/// Euler-Maruyama displacement of the deterministic part: `d = v dt`.
#[inline]
pub fn euler_displacement(velocity: &[Vec2], dt: f64, displacement: &mut [Vec2]) {
    par::zip_apply(displacement, velocity, MOVE_CHUNK, |d, v| *d = v * dt);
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
                return self.advance_block(step, m);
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

    /// Step `step`, whose largest move exceeds the cap, with its stiff
    /// blocks cut, when the model can move a few cells alone (else the whole
    /// split, [`Simulation::advance_split`], into `m` sub-steps): each cell
    /// whose move exceeds the cap with its neighbours, joined where they
    /// meet, is a block; every other cell makes the unsplit Euler move (the
    /// forces and noise of the step's start), then each block in turn moves
    /// alone ([`BlockMoves::run`]: the first move with the step's start
    /// velocities, as in the whole split), so a block's number of moves is
    /// set by its own fastest cell. The polarities turn once, as in the
    /// unsplit step. Every block goes this way, however large (measured at
    /// tau_delta = 30, N = 300: leaving blocks of more than a quarter of the
    /// tissue to the whole split cost 36.9 us per cell-step, moving them
    /// alone 12.9 as one block).
    fn advance_block(&mut self, step: u64, m: u64) -> Result<(), ModelError> {
        let dt = self.scene.run.dt;
        let max_move = self.scene.run.max_move;
        let k = self.scene.run.noise_substeps;
        let Some(local) = self.state.model.local_moves() else {
            return self.advance_split(step, m);
        };
        let noise: Option<Vec<Vec2>> = self.thermal.as_ref().map(|t| {
            let mut xi = vec![Vec2::zeros(); local.n_dof()];
            t.add_noise(step, dt, k, &mut xi);
            xi
        });
        let s = &mut self.scratch;
        s.fast.clear();
        s.fast.extend(
            s.displacement
                .iter()
                .enumerate()
                .filter(|(_, d)| d.norm() > max_move)
                .map(|(a, _)| a),
        );
        local.blocks(&s.fast, &mut s.blocks);
        for &a in s.blocks.iter().flatten() {
            s.displacement[a] = Vec2::zeros();
        }
        local.displace(&s.displacement)?;
        let propulsion = self.state.drive.as_ref().map(|d| d.propulsion());
        let mut moves = 0;
        for block in &s.blocks {
            let mut cut = BlockMoves {
                local: &mut *local,
                block,
                velocity: &mut s.velocity,
                moves: &mut s.predicted,
            };
            moves += cut.run(propulsion, noise.as_deref(), dt, max_move)?;
        }
        if let Some(d) = self.state.drive.as_mut() {
            d.advance(step, dt, k, local.cell_tags());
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

/// One block of a capped step moving alone ([`Simulation::advance_block`]).
struct BlockMoves<'a> {
    local: &'a mut dyn LocalMoves,
    block: &'a [usize],
    /// Velocities by cell: the step's start ones on entry.
    velocity: &'a mut [Vec2],
    /// The moves by cell (scratch).
    moves: &'a mut [Vec2],
}

impl BlockMoves<'_> {
    /// The block's Euler moves over `dt`, none longer than `max_move` at the
    /// velocities it starts from nor turning a triangle over (halved until
    /// it does not, down to a floor of `dt / MAX_SUBSTEPS^2`, where the
    /// model may rebuild), each with its share of the `noise` increment in
    /// proportion to time; returns how many.
    fn run(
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
