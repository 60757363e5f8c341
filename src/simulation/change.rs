//! Parameters changed between two steps of a running simulation
//! ([`Simulation::set`]): which scene fields may change, and how each new
//! value reaches the state. A change is a new scene, validated as a scene
//! file is, that differs from the running one in one field.

use super::Simulation;
use crate::dynamics::drive::ThermalDrive;
use crate::scene::{Scene, SceneError};
use tissue_models::{ShapeParams, Tissue};

/// The fields a running simulation takes new values of. Every other field
/// fixes the tissue (kind, size, seed), the step (dt, integrator, caps,
/// schedules) or what is observed, which the state was built for.
pub const CHANGEABLE: [&str; 8] = [
    "model.v0",
    "model.dr",
    "model.s0",
    "model.temperature",
    "model.ka",
    "model.kp",
    "cycling.tau_delta",
    "run.duration",
];

impl Simulation {
    /// Sets `argument` (`key=value`, as `--set` takes it) between two
    /// steps: the value is validated with the whole scene, then reaches
    /// the state. `model.v0` and `model.dr` change the active drive (the
    /// polarities stay), `model.s0` every living cell's target perimeter
    /// (`P0 = s0 sqrt(A0)`; dying cells keep their zero targets),
    /// `model.temperature` the thermal noise, `model.ka` and `model.kp`
    /// the moduli, `cycling.tau_delta` the event rate from now on
    /// ([`crate::cycling::Cycling::set_tau_delta`]), `run.duration` where
    /// the run ends. Any other key, a change that would add or remove the
    /// cells' polarities (v0 and dr both 0 on one side) or start a
    /// protocol the scene has none of, is refused, the state unchanged.
    pub fn set(&mut self, argument: &str) -> Result<(), SceneError> {
        let new = self.scene.with_override("set", argument)?;
        let key = argument.split_once('=').map_or(argument, |(k, _)| k).trim();
        self.change_to(key, new)
    }

    fn change_to(&mut self, key: &str, new: Scene) -> Result<(), SceneError> {
        let fixed = |reason: String| SceneError::FixedDuringRun {
            field: key.to_string(),
            reason,
        };
        if !CHANGEABLE.contains(&key) {
            return Err(fixed(format!(
                "the state was built for it; only {} can (set the others in the scene before \
                 the simulation is built)",
                CHANGEABLE.join(", ")
            )));
        }
        let (old, m) = (&self.scene.model, &new.model);
        if old.has_polarity() != m.has_polarity() {
            return Err(fixed(format!(
                "the cells {} polarities (they carry them when v0 > 0 or dr > 0 at the start), \
                 and v0 = {}, dr = {} would {} them",
                if old.has_polarity() {
                    "carry"
                } else {
                    "carry no"
                },
                m.v0,
                m.dr,
                if old.has_polarity() { "remove" } else { "need" }
            )));
        }
        if key == "cycling.tau_delta" && self.state.cycling.is_none() {
            return Err(fixed(
                "the scene has no [cycling] table, and the protocol cannot start during a run"
                    .into(),
            ));
        }
        let done = self.state.steps_done;
        if new.steps() < done {
            return Err(fixed(format!(
                "{} is before the time the run has reached ({})",
                new.run.duration,
                done as f64 * new.run.dt
            )));
        }
        let s = &mut self.state;
        if let Some(d) = s.drive.as_mut() {
            d.set_rates(m.v0, m.dr);
        }
        if m.s0 != old.s0 {
            for a in 0..s.model.n_cells() {
                let (a0, _) = s.model.targets(a);
                if a0 > 0.0 {
                    s.model.set_targets(a, a0, m.s0 * a0.sqrt());
                }
            }
        }
        s.model.set_moduli(ShapeParams { ka: m.ka, kp: m.kp });
        self.thermal = (m.temperature > 0.0).then(|| ThermalDrive::new(m.temperature, new.seed));
        if let (Some(c), Some(section)) = (s.cycling.as_mut(), &new.cycling) {
            c.set_tau_delta(section.tau_delta, done as f64 * new.run.dt);
        }
        self.scene = new;
        Ok(())
    }
}
