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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::DEFAULT_SCENE;
    use crate::simulation::Control;

    fn relaxed(extra: &[&str]) -> Simulation {
        let mut o: Vec<String> = ["model.n_cells=64", "run.duration=4", "run.relax=1"]
            .map(String::from)
            .into();
        o.extend(extra.iter().map(|s| s.to_string()));
        let scene = Scene::from_text(DEFAULT_SCENE, "test", &o).unwrap();
        let mut sim = Simulation::new(&scene).unwrap();
        sim.relax(&mut |_| {}).unwrap();
        sim
    }

    fn go(sim: &mut Simulation, until: u64) {
        sim.run_until(until, &mut |_| Control::Continue).unwrap();
    }

    /// Every kind of refused change leaves the state alone: the run
    /// continued after the refusals is, position for position, the run
    /// without them. Each refusal is the error its cause calls for.
    #[test]
    fn refused_changes_leave_the_run_as_it_was() {
        let mut a = relaxed(&[]);
        let mut b = a.clone();
        go(&mut a, 100);
        go(&mut b, 100);
        for (bad, fixed) in [
            ("model.n_cells=80", true),
            ("run.dt=0.005", true),
            ("model.kind=spv", true),
            ("cycling.tau_delta=10", true),
            ("run.duration=0.5", true),
            ("model.v0=-1", false),
            ("model.s00=3", false),
        ] {
            let e = a.set(bad).expect_err(bad);
            assert_eq!(
                matches!(e, SceneError::FixedDuringRun { .. }),
                fixed,
                "{bad}: {e}"
            );
        }
        go(&mut a, 400);
        go(&mut b, 400);
        assert_eq!(a.snapshot().vertices, b.snapshot().vertices);
        assert_eq!(a.scene().to_toml(), b.scene().to_toml());
    }

    /// Each change reaches the state: v0 the propulsion (|v0 n| = v0),
    /// s0 the target perimeters (P0 = s0 sqrt(A0) for every living cell),
    /// kA and kP the moduli, tau_delta the wait to the next event (the
    /// remaining wait scaled by the ratio of the rates, so halving
    /// tau_delta halves it).
    #[test]
    fn changes_reach_the_drive_the_targets_the_moduli_and_the_schedule() {
        let mut sim = relaxed(&["cycling.tau_delta=300"]);
        go(&mut sim, 50);
        let t = sim.time();
        let wait = sim.cycling().unwrap().next_time() - t;
        assert!(wait > 0.0);
        for change in [
            "model.v0=0.2",
            "model.s0=3.7",
            "model.ka=2",
            "model.kp=0.5",
            "cycling.tau_delta=150",
        ] {
            sim.set(change).unwrap();
        }
        let new_wait = sim.cycling().unwrap().next_time() - t;
        assert!(
            (new_wait - wait / 2.0).abs() <= 1e-12 * wait,
            "{wait} -> {new_wait}"
        );
        let speeds = sim.state.drive.as_ref().unwrap().propulsion().to_vec();
        assert!(speeds.iter().all(|p| (p.norm() - 0.2).abs() < 1e-12));
        let model = sim.model();
        for a in 0..model.n_cells() {
            let (a0, p0) = model.targets(a);
            if a0 > 0.0 {
                assert_eq!(p0, 3.7 * a0.sqrt());
            }
        }
        assert_eq!(model.moduli(), ShapeParams { ka: 2.0, kp: 0.5 });
        assert_eq!(sim.scene().model.s0, 3.7);
    }

    /// A run done in pieces of `run_until` is the run done in one call,
    /// step for step, and one that goes past `run.duration` extends it.
    #[test]
    fn a_run_in_pieces_is_the_run_in_one_call() {
        let mut whole = relaxed(&["cycling.tau_delta=30"]);
        let mut parts = whole.clone();
        whole.run(&mut |_| Control::Continue).unwrap();
        for until in [1, 37, 250, 399, 400] {
            parts
                .run_until(until, &mut |s| match s.steps_done() % 7 {
                    0 => Control::Stop,
                    _ => Control::Continue,
                })
                .unwrap();
            while parts.steps_done() < until {
                go(&mut parts, until);
            }
        }
        assert_eq!(whole.snapshot().vertices, parts.snapshot().vertices);
        assert_eq!(whole.snapshot().tags, parts.snapshot().tags);
        go(&mut parts, 450);
        assert_eq!(parts.scene().steps(), 450);
    }
}
