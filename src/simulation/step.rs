//! The step of a [`Simulation`]: velocities, the integrator's move
//! ([`crate::dynamics::integrator`] holds the kernels), the capped step's
//! blocks or its whole split, the polarity update, then the end of the step
//! (topology, cycling, checks).

use super::Simulation;
use crate::dynamics::bridge::{split, BridgeOf, MAX_SUBSTEPS};
use crate::dynamics::integrator::{
    euler_displacement, euler_maruyama, heun_correction, BlockMoves,
};
use crate::scene::Integrator;
use tissue_models::pass_clock::{timed, Pass};
use tissue_models::{ModelError, Tissue, Vec2};

impl Simulation {
    /// One step of the dynamics: velocities (shape forces and
    /// self-propulsion), Euler-Maruyama move, polarity update, topology
    /// maintenance, and the sanity check when due.
    pub(super) fn advance(&mut self, step: u64) -> Result<(), ModelError> {
        let dt = self.scene.run.dt;
        let propulsion = self.state.drive.as_ref().map(|d| d.propulsion());
        timed(Pass::Velocities, || {
            self.state
                .model
                .velocities(propulsion, &mut self.scratch.velocity)
        });
        let substeps = self.scene.run.noise_substeps;
        let noise = self.thermal.as_ref().map(|t| (t, step, substeps));
        let (velocity, displacement) = (&self.scratch.velocity, &mut self.scratch.displacement);
        let moves = timed(Pass::Euler, || {
            euler_maruyama(velocity, dt, noise, displacement)
        });
        let max_move = self.scene.run.max_move;
        if max_move > 0.0 {
            let all = match &moves {
                Ok(finite) => finite.as_slice(),
                Err(some_not) => some_not,
            };
            let largest = all.iter().map(|d| d.norm()).fold(0.0, f64::max);
            let m = ((largest / max_move).ceil() as u64).clamp(1, MAX_SUBSTEPS);
            if m > 1 {
                return self.advance_block(step, m);
            }
        }
        let model = &mut self.state.model;
        timed(Pass::Move, || match moves {
            Ok(finite) => {
                model.displace_finite(finite);
                Ok(())
            }
            // Refused, naming the first move that is not finite.
            Err(some_not) => model.displace(some_not),
        })?;
        if let Some(d) = self.state.drive.as_mut() {
            let tags = self.state.model.cell_tags();
            timed(Pass::Polarity, || {
                d.advance(step, dt, self.scene.run.noise_substeps, tags)
            });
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
        timed(Pass::EndOfStep, || self.finish_step(step))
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
    /// unsplit step. Every block goes this way, however large (cheaper than
    /// leaving large blocks to the whole split:
    /// `benchmarks/results/extreme-cycling.md`).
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
