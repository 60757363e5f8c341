//! What `tissue events` runs: its options, checked, and the bare scene
//! every realisation runs with the protocol settings of the events.

use crate::cycling::SingleKind;
use crate::scene::{CyclingSection, Scene, SceneError};

/// What `tissue events` runs.
#[derive(Clone, Debug)]
pub struct EventsOptions {
    /// Event kinds, each with its own realisations (same seeds).
    pub kinds: Vec<SingleKind>,
    /// Realisations per kind (>= 1).
    pub realisations: u32,
    /// Dynamics after the scene's relaxation before the event (time units, >= 0).
    pub equilibrate: f64,
    /// Time followed after the event (time units, > 0).
    pub window: f64,
    /// Radial bin width (length units, > 0).
    pub bin_width: f64,
    /// Angular sectors (1 to 360).
    pub angle_bins: usize,
    /// Spacing of the Cartesian map of the mean field (length units, > 0).
    pub map_spacing: f64,
    /// Interval of the centre samples that unwrap the trajectories (time units, > 0).
    pub sample_every: f64,
    /// Where the far field starts, as a fraction of the shorter box side
    /// (0 to 0.5 exclusive).
    pub far_field: f64,
}

impl EventsOptions {
    /// Range checks, with the option's name, value and what is allowed.
    pub fn validate(&self, scene: &Scene) -> std::result::Result<(), String> {
        let bad = |name: &str, value: String, allowed: &str| {
            Err(format!("--{name} {value} is not allowed: {allowed}"))
        };
        if self.realisations == 0 {
            return bad("realisations", "0".into(), "must be at least 1");
        }
        if !(self.equilibrate.is_finite() && self.equilibrate >= 0.0) {
            return bad(
                "equilibrate",
                self.equilibrate.to_string(),
                "must be a finite number >= 0",
            );
        }
        let dt = scene.run.dt;
        for (name, value) in [("window", self.window), ("sample-every", self.sample_every)] {
            if !(value.is_finite() && value >= dt) {
                return bad(
                    name,
                    value.to_string(),
                    &format!("must be a finite number >= run.dt = {dt}"),
                );
            }
        }
        let half = half_side(scene);
        if !(self.bin_width.is_finite() && self.bin_width > 0.0 && self.bin_width < half) {
            return bad(
                "bin-width",
                self.bin_width.to_string(),
                &format!("must be > 0 and < half the shorter box side ({half:.3})"),
            );
        }
        if !(self.map_spacing.is_finite() && self.map_spacing > 0.0 && self.map_spacing < half) {
            return bad(
                "map-spacing",
                self.map_spacing.to_string(),
                &format!("must be > 0 and < half the shorter box side ({half:.3})"),
            );
        }
        if !(1..=360).contains(&self.angle_bins) {
            return bad(
                "angle-bins",
                self.angle_bins.to_string(),
                "must be from 1 to 360",
            );
        }
        if !(self.far_field > 0.0 && self.far_field < 0.5) {
            return bad(
                "far-field",
                self.far_field.to_string(),
                "must be > 0 and < 0.5",
            );
        }
        if self.far_field * 2.0 * half + 0.5 * self.bin_width >= half {
            return bad(
                "far-field",
                self.far_field.to_string(),
                "leaves no radial bin beyond it: lower it or narrow --bin-width",
            );
        }
        Ok(())
    }
}

/// Half the shorter box side: the largest distance binned.
pub fn half_side(scene: &Scene) -> f64 {
    let (lx, ly) = scene.box_sides();
    0.5 * lx.min(ly)
}

/// The scene every realisation runs: the bare model (no observers, no
/// cycling schedule), long enough for the equilibration and the window;
/// and the protocol settings of its `[cycling]` table or the defaults.
/// Fails with the scene's own error when the events need a field the scene
/// lacks (the SPV's `run.max_move`).
pub fn event_scene(
    scene: &Scene,
    options: &EventsOptions,
) -> std::result::Result<(Scene, CyclingSection), SceneError> {
    let config = scene
        .cycling
        .clone()
        .unwrap_or_else(|| CyclingSection::with_tau_delta(f64::MAX));
    let mut bare = scene.clone();
    bare.observe = Default::default();
    bare.trajectory = None;
    bare.run.replicas = 1;
    bare.run.duration = options.equilibrate + options.window + 2.0 * scene.run.dt;
    // With the protocol's table, so that its requirements (the SPV's
    // displacement cap) are checked and the model takes its division
    // distance; its schedule is replaced by the single event before the
    // first step (`realise`), and it has no tracers.
    bare.cycling = Some(CyclingSection {
        tracer_fraction: 0.0,
        ..config.clone()
    });
    bare.validate()?;
    Ok((bare, config))
}
