//! Range checks of every scene field: a refused value is a [`SceneError`]
//! naming the field, the value and what is allowed.

use super::{ModelKind, Scene, SceneError, MIN_BOX_SIDE, MIN_CELLS};

/// What a number field allows.
#[derive(Clone, Copy)]
enum Allowed {
    /// A finite number > 0.
    Positive,
    /// A finite number >= 0.
    NonNegative,
    /// A number > 0 and < the bound.
    Below(f64),
    /// A number from the first bound to the second.
    Within(f64, f64),
}

impl Scene {
    /// Range checks of every field, then the relations between fields.
    pub fn validate(&self) -> Result<(), SceneError> {
        for (field, n, lo, hi) in self.integer_fields() {
            integer(field, n, lo, hi)?;
        }
        for (field, x, allowed) in self.number_fields() {
            number(field, x, allowed)?;
        }
        self.check_relations()
    }

    /// Every integer field present with its range `lo..=hi`.
    fn integer_fields(&self) -> Vec<(&'static str, u64, u64, u64)> {
        let mut v = vec![
            ("model.n_cells", self.model.n_cells, MIN_CELLS, 10_000_000),
            (
                "model.lloyd_iterations",
                self.model.lloyd_iterations as u64,
                0,
                100,
            ),
            ("run.noise_substeps", self.run.noise_substeps, 1, 1_000_000),
            ("run.replicas", self.run.replicas as u64, 1, 1000),
        ];
        if let Some(d) = &self.observe.dynamics {
            v.push((
                "observe.dynamics.lags_per_decade",
                d.lags_per_decade as u64,
                1,
                100,
            ));
            v.push(("observe.dynamics.min_origins", d.min_origins, 1, u64::MAX));
        }
        if let Some(t) = &self.trajectory {
            v.push((
                "trajectory.chunk_frames",
                t.chunk_frames as u64,
                1,
                1_000_000,
            ));
        }
        v
    }

    /// Every number field present with what it allows.
    fn number_fields(&self) -> Vec<(&'static str, f64, Allowed)> {
        use Allowed::*;
        let (m, r) = (&self.model, &self.run);
        let mut v = vec![
            ("model.aspect", m.aspect, Positive),
            ("model.s0", m.s0, NonNegative),
            ("model.ka", m.ka, Positive),
            ("model.kp", m.kp, NonNegative),
            ("model.a0", m.a0, Positive),
            ("model.v0", m.v0, NonNegative),
            ("model.temperature", m.temperature, NonNegative),
            ("model.dr", m.dr, NonNegative),
            ("t1.threshold", self.t1.threshold, NonNegative),
            ("t1.lambda", self.t1.lambda, Positive),
            ("run.dt", r.dt, Positive),
            ("run.duration", r.duration, Positive),
            ("run.relax", r.relax, NonNegative),
            ("run.checkpoint_seconds", r.checkpoint_seconds, NonNegative),
            ("run.max_move", r.max_move, NonNegative),
            ("run.fold_grace", r.fold_grace, NonNegative),
        ];
        if let Some(d) = &self.observe.dynamics {
            v.extend([
                ("observe.dynamics.every", d.every, Positive),
                ("observe.dynamics.origin_every", d.origin_every, Positive),
                ("observe.dynamics.max_lag", d.max_lag, NonNegative),
                ("observe.dynamics.overlap_b", d.overlap_b, Positive),
            ]);
        }
        if let Some(t) = &self.trajectory {
            v.push(("trajectory.every", t.every, Positive));
        }
        if let Some(st) = &self.observe.stress {
            v.push(("observe.stress.every", st.every, Positive));
        }
        if let Some(c) = &self.cycling {
            v.extend([
                ("cycling.tau_delta", c.tau_delta, Positive),
                ("cycling.a_min", c.a_min, Below(0.5)),
                ("cycling.division_distance", c.division_distance, Below(0.5)),
                (
                    "cycling.tracer_fraction",
                    c.tracer_fraction,
                    Within(0.0, 0.5),
                ),
            ]);
        }
        v
    }

    /// The checks that relate fields: the box, the model's drive, the
    /// step's structure, the stress correlator's blocks, the cycling
    /// protocol's needs, and at least one step.
    fn check_relations(&self) -> Result<(), SceneError> {
        let (m, r) = (&self.model, &self.run);
        let (lx, ly) = self.box_sides();
        if lx.min(ly) < MIN_BOX_SIDE {
            return Err(invalid(
                "model.aspect",
                m.aspect,
                format!("such that both box sides are >= {MIN_BOX_SIDE} (they would be {lx:.3} x {ly:.3})"),
            ));
        }
        if m.kind == ModelKind::Tvm && m.v0 != 0.0 {
            return Err(invalid(
                "model.v0",
                m.v0,
                "0 for model.kind = \"tvm\" (the thermal vertex model has no self-propulsion; use kind = \"avm\" with a temperature for both)".into(),
            ));
        }
        if r.max_move > 0.0 && r.integrator != crate::scene::Integrator::Euler {
            return Err(invalid(
                "run.max_move",
                r.max_move,
                "0 with run.integrator = \"heun\" (the capped step is an Euler scheme)".into(),
            ));
        }
        if !(self.t1.interval.is_finite() && self.t1.interval >= r.dt) {
            return Err(invalid(
                "t1.interval",
                self.t1.interval,
                format!("a finite number >= run.dt = {}", r.dt),
            ));
        }
        if (r.duration + r.relax) / r.dt > 1e13 {
            return Err(invalid(
                "run.duration",
                r.duration,
                "at most 1e13 steps (duration / dt)".into(),
            ));
        }
        if let Some(st) = &self.observe.stress {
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
            if m.kind == ModelKind::Spv && r.max_move == 0.0 {
                return Err(invalid(
                    "run.max_move",
                    r.max_move,
                    "a displacement cap > 0 with [cycling] in the SPV (0.01 recommended): a dying Voronoi cell (A0 = P0 = 0) is stiff as it collapses (uncapped runs fail: benchmarks/results/extreme-cycling.md)".into(),
                ));
            }
            if self.observe.dynamics.is_some()
                && crate::tracers::tracer_count(m.n_cells, c.tracer_fraction) == 0
            {
                return Err(invalid(
                    "cycling.tracer_fraction",
                    c.tracer_fraction,
                    format!(
                        "a fraction that leaves at least one tracer among model.n_cells = {} (observe.dynamics measures tracers only)",
                        m.n_cells
                    ),
                ));
            }
        }
        if self.steps() == 0 {
            return Err(invalid(
                "run.duration",
                r.duration,
                format!("at least one step (>= dt/2 = {})", r.dt / 2.0),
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

/// Checks an integer field against `lo..=hi`.
fn integer(field: &'static str, n: u64, lo: u64, hi: u64) -> Result<(), SceneError> {
    if (lo..=hi).contains(&n) {
        return Ok(());
    }
    let allowed = if hi == u64::MAX {
        format!("an integer >= {lo}")
    } else {
        format!("an integer from {lo} to {hi}")
    };
    Err(invalid(field, n, allowed))
}

/// Checks a number field against what it allows.
fn number(field: &'static str, x: f64, allowed: Allowed) -> Result<(), SceneError> {
    let (ok, text) = match allowed {
        Allowed::Positive => (x > 0.0, "a finite number > 0".to_string()),
        Allowed::NonNegative => (x >= 0.0, "a finite number >= 0".to_string()),
        Allowed::Below(max) => (x > 0.0 && x < max, format!("a number > 0 and < {max}")),
        Allowed::Within(lo, hi) => (
            (lo..=hi).contains(&x),
            format!("a number from {lo} to {hi}"),
        ),
    };
    if x.is_finite() && ok {
        Ok(())
    } else {
        Err(invalid(field, x, text))
    }
}
