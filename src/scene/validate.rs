//! Range checks of every scene field: a refused value is a [`SceneError`]
//! naming the field, the value and what is allowed.

use super::{ModelKind, Scene, SceneError, MIN_BOX_SIDE, MIN_CELLS};

impl Scene {
    /// Range checks of every field.
    pub fn validate(&self) -> Result<(), SceneError> {
        let m = &self.model;
        if !(MIN_CELLS..=10_000_000).contains(&m.n_cells) {
            return Err(invalid(
                "model.n_cells",
                m.n_cells,
                format!("an integer from {MIN_CELLS} to 10000000"),
            ));
        }
        positive("model.aspect", m.aspect)?;
        if m.lloyd_iterations > 100 {
            return Err(invalid(
                "model.lloyd_iterations",
                m.lloyd_iterations,
                "an integer from 0 to 100".into(),
            ));
        }
        let (lx, ly) = self.box_sides();
        if lx.min(ly) < MIN_BOX_SIDE {
            return Err(invalid(
                "model.aspect",
                m.aspect,
                format!("such that both box sides are >= {MIN_BOX_SIDE} (they would be {lx:.3} x {ly:.3})"),
            ));
        }
        non_negative("model.s0", m.s0)?;
        positive("model.ka", m.ka)?;
        non_negative("model.kp", m.kp)?;
        positive("model.a0", m.a0)?;
        non_negative("model.v0", m.v0)?;
        non_negative("model.temperature", m.temperature)?;
        if m.kind == ModelKind::Tvm && m.v0 != 0.0 {
            return Err(invalid(
                "model.v0",
                m.v0,
                "0 for model.kind = \"tvm\" (the thermal vertex model has no self-propulsion; use kind = \"avm\" with a temperature for both)".into(),
            ));
        }
        non_negative("model.dr", m.dr)?;
        non_negative("t1.threshold", self.t1.threshold)?;
        positive("t1.lambda", self.t1.lambda)?;
        positive("run.dt", self.run.dt)?;
        positive("run.duration", self.run.duration)?;
        non_negative("run.relax", self.run.relax)?;
        non_negative("run.checkpoint_seconds", self.run.checkpoint_seconds)?;
        non_negative("run.max_move", self.run.max_move)?;
        non_negative("run.fold_grace", self.run.fold_grace)?;
        if self.run.max_move > 0.0 && self.run.integrator != crate::scene::Integrator::Euler {
            return Err(invalid(
                "run.max_move",
                self.run.max_move,
                "0 with run.integrator = \"heun\" (the capped step is an Euler scheme)".into(),
            ));
        }
        if !(1..=1_000_000).contains(&self.run.noise_substeps) {
            return Err(invalid(
                "run.noise_substeps",
                self.run.noise_substeps,
                "an integer from 1 to 1000000".into(),
            ));
        }
        if !(self.t1.interval.is_finite() && self.t1.interval >= self.run.dt) {
            return Err(invalid(
                "t1.interval",
                self.t1.interval,
                format!("a finite number >= run.dt = {}", self.run.dt),
            ));
        }
        let total = (self.run.duration + self.run.relax) / self.run.dt;
        if total > 1e13 {
            return Err(invalid(
                "run.duration",
                self.run.duration,
                "at most 1e13 steps (duration / dt)".into(),
            ));
        }
        if !(1..=1000).contains(&self.run.replicas) {
            return Err(invalid(
                "run.replicas",
                self.run.replicas,
                "an integer from 1 to 1000".into(),
            ));
        }
        if let Some(d) = &self.observe.dynamics {
            positive("observe.dynamics.every", d.every)?;
            positive("observe.dynamics.origin_every", d.origin_every)?;
            non_negative("observe.dynamics.max_lag", d.max_lag)?;
            positive("observe.dynamics.overlap_b", d.overlap_b)?;
            if !(1..=100).contains(&d.lags_per_decade) {
                return Err(invalid(
                    "observe.dynamics.lags_per_decade",
                    d.lags_per_decade,
                    "an integer from 1 to 100".into(),
                ));
            }
            if d.min_origins == 0 {
                return Err(invalid(
                    "observe.dynamics.min_origins",
                    d.min_origins,
                    "an integer >= 1".into(),
                ));
            }
        }
        if let Some(t) = &self.trajectory {
            positive("trajectory.every", t.every)?;
            if !(1..=1_000_000).contains(&t.chunk_frames) {
                return Err(invalid(
                    "trajectory.chunk_frames",
                    t.chunk_frames,
                    "an integer from 1 to 1000000".into(),
                ));
            }
        }
        if let Some(st) = &self.observe.stress {
            positive("observe.stress.every", st.every)?;
            if !(2..=1024).contains(&st.p) || st.p % 2 != 0 {
                return Err(invalid(
                    "observe.stress.p",
                    st.p,
                    "an even integer from 2 to 1024".into(),
                ));
            }
            if st.m < 2 || st.p % st.m != 0 {
                return Err(invalid(
                    "observe.stress.m",
                    st.m,
                    format!("an integer >= 2 that divides observe.stress.p = {}", st.p),
                ));
            }
        }
        if let Some(c) = &self.cycling {
            positive("cycling.tau_delta", c.tau_delta)?;
            let open_unit = |field: &'static str, x: f64, max: f64| {
                if x.is_finite() && x > 0.0 && x < max {
                    Ok(())
                } else {
                    Err(invalid(field, x, format!("a number > 0 and < {max}")))
                }
            };
            open_unit("cycling.a_min", c.a_min, 0.5)?;
            open_unit("cycling.division_distance", c.division_distance, 0.5)?;
            if !(c.tracer_fraction.is_finite() && (0.0..=0.5).contains(&c.tracer_fraction)) {
                return Err(invalid(
                    "cycling.tracer_fraction",
                    c.tracer_fraction,
                    "a number from 0 to 0.5".into(),
                ));
            }
            if m.kind == ModelKind::Spv && self.run.max_move == 0.0 {
                return Err(invalid(
                    "run.max_move",
                    self.run.max_move,
                    "a displacement cap > 0 with [cycling] in the SPV (0.01 recommended): a dying Voronoi cell (A0 = P0 = 0) is stiff as it collapses (measured centre speeds up to 1000 at dt = 0.01; uncapped runs fail)".into(),
                ));
            }
            if self.observe.dynamics.is_some()
                && crate::tracers::tracer_count(self.model.n_cells, c.tracer_fraction) == 0
            {
                return Err(invalid(
                    "cycling.tracer_fraction",
                    c.tracer_fraction,
                    format!(
                        "a fraction that leaves at least one tracer among model.n_cells = {} (observe.dynamics measures tracers only)",
                        self.model.n_cells
                    ),
                ));
            }
        }
        if self.steps() == 0 {
            return Err(invalid(
                "run.duration",
                self.run.duration,
                format!("at least one step (>= dt/2 = {})", self.run.dt / 2.0),
            ));
        }
        Ok(())
    }
}

fn invalid(field: &'static str, value: impl std::fmt::Display, allowed: String) -> SceneError {
    SceneError::Invalid {
        field,
        value: value.to_string(),
        allowed,
    }
}

fn positive(field: &'static str, x: f64) -> Result<(), SceneError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, x, "a finite number > 0".into()))
    }
}

fn non_negative(field: &'static str, x: f64) -> Result<(), SceneError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, x, "a finite number >= 0".into()))
    }
}
