//! Single-event experiments (`tissue events`; the paper's section 4 and appendix C).
//!
//! Each realisation equilibrates the bare model of the scene (its
//! relaxation, then `equilibrate` time units of dynamics), makes one random
//! cell divide or die through the shared protocol ([`crate::cycling::Cycling::single`]:
//! the same division, apoptosis and removal as in a cycling run), and
//! follows every other cell for `window` time units. Per realisation the
//! event is put at the origin and, for a mitosis, the frame is rotated so
//! that the division line is the x-axis (apoptosis: the lab frame). The
//! tissue's mean displacement (its collective drift) is subtracted.
//!
//! Cells are binned by distance `r` from the event (width `bin_width`, out to
//! half the shorter box side) and angle `theta` (`angle_bins` sectors). Per
//! bin: the mean displacement `u(r, theta)` and the variance
//! `w^2(r, theta) = <|u_i|^2> - |u|^2` (sample variance, n - 1).
//! Profiles: `|u|(r)` (count-weighted mean of `|u|` over the sectors; a
//! sector's vector mean of a smooth field is shorter than the field by
//! about `sin(x)/x`, `x` half the sector angle: 0.989 for 12 sectors),
//! the signed radial component `u_r(r) = <u_i . r_hat>`, `w^2(r)`, and
//! `du^2(r) = w^2(r) - w^2(far)`, with the far-field plateau `w^2(far)` the
//! count-weighted mean of `w^2` over bins whose centre lies beyond
//! `far_field` times the shorter box side.
//!
//! The paper's prediction of the cycling diffusion (its eqs. 4-5): per kind,
//! `<d^2>_mean = (1/A_box) sum_bins area |u|^2` and
//! `<d^2>_fluc = (1/A_box) sum_bins area (w^2 - w^2(far))`, and
//! `D_i = N <d^2>_i / (4 tau_delta)`. Here `|u|^2` is estimated without the
//! noise bias of a sample mean (`|u|^2 - w^2 / n`); the fluctuating sum is
//! kept signed (far bins scatter around zero; clipping them would bias it).
//! `D_i tau_delta` is reported always, `D_i` when the scene has a
//! `[cycling]` table (its `tau_delta`; its `a_min` and `division_distance`
//! are used for the events in any case).

use super::{fresh_out, input_error, report_table};
use crate::cycling::{Cycling, SingleKind};
use crate::io::plot::{write_arrows, write_plot, ArrowPlot, Plot, Series};
use crate::io::run_dir::{create_run_dir, write_json, write_npy};
use crate::observe::unwrap::Unwrapper;
use crate::scene::{CyclingSection, Scene, SceneError};
use crate::simulation::Simulation;
use crate::stats::replica_seed;
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;
use std::process::ExitCode;
use tissue_models::Tissue;
use tissue_models::Vec2;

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
fn half_side(scene: &Scene) -> f64 {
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

/// One realisation: positions relative to the event and displacements,
/// both in the event's frame, of the cells followed.
#[derive(Clone, Debug, Default)]
pub struct Realisation {
    /// Minimum-image position relative to the event centre at the event.
    pub rel: Vec<Vec2>,
    /// Displacement over the window, drift removed.
    pub disp: Vec<Vec2>,
}

/// Runs realisation `r` of `kind`.
pub fn realise(
    scene: &Scene,
    config: &CyclingSection,
    kind: SingleKind,
    r: u32,
    options: &EventsOptions,
) -> std::result::Result<Realisation, String> {
    let mut scene = scene.clone();
    scene.seed = replica_seed(scene.seed, r);
    let mut sim = Simulation::new(&scene).map_err(|e| e.to_string())?;
    sim.relax(&mut |_| {}).map_err(|e| e.to_string())?;
    sim.replace_cycling(Cycling::single(
        config,
        scene.seed,
        sim.model(),
        scene.model.a0,
        kind,
        options.equilibrate,
    ));
    let bx = sim.model().periodic_box();
    let sample = scene.interval_steps(options.sample_every);
    let window = scene.interval_steps(options.window);
    let mut centres = Vec::new();
    let mut step = 0;
    // Up to the event.
    let event = loop {
        step += 1;
        sim.step(step).map_err(|e| format!("step {step}: {e}"))?;
        let log = sim.cycling().map_or(&[][..], |c| c.log());
        if let Some(record) = log.first() {
            break record.clone();
        }
        if step > scene.steps() {
            return Err("the event was not applied".into());
        }
    };
    let (Some(position), Some(tag)) = (event.position, event.tag) else {
        return Err(format!(
            "the {} was skipped: no cell could take it",
            kind.name()
        ));
    };
    let excluded: Vec<u64> = [Some(tag), event.daughter_tag]
        .into_iter()
        .flatten()
        .collect();
    let centre = Vec2::new(position[0], position[1]);
    let axis = event
        .axis
        .map_or(Vec2::new(1.0, 0.0), |a| Vec2::new(a[0], a[1]));
    let to_frame = |v: Vec2| Vec2::new(v.x * axis.x + v.y * axis.y, v.y * axis.x - v.x * axis.y);

    sim.model().cell_centres(&mut centres);
    let start_tags = sim.model().cell_tags().to_vec();
    let start = centres.clone();
    let mut unwrapper = Unwrapper::new(bx, &start_tags, &start);
    for k in 1..=window {
        step += 1;
        sim.step(step).map_err(|e| format!("step {step}: {e}"))?;
        if k % sample == 0 || k == window {
            sim.model().cell_centres(&mut centres);
            unwrapper.update(sim.model().cell_tags(), &centres)?;
        }
    }
    // A realisation that ends invalid is reported, not binned.
    sim.model()
        .sanity_check()
        .map_err(|e| format!("at the end (step {step}): {e}"))?;
    let mut end_tags = sim.model().cell_tags().to_vec();
    end_tags.sort_unstable();
    let mut out = Realisation::default();
    for (i, t) in start_tags.iter().enumerate() {
        if excluded.contains(t) || end_tags.binary_search(t).is_err() {
            continue;
        }
        out.rel.push(to_frame(bx.delta(centre, start[i])));
        out.disp.push(to_frame(unwrapper.positions()[i] - start[i]));
    }
    if out.disp.is_empty() {
        return Err("no cell was followed".into());
    }
    let drift = out.disp.iter().sum::<Vec2>() / out.disp.len() as f64;
    for d in &mut out.disp {
        *d -= drift;
    }
    Ok(out)
}

/// Per-bin sums over realisations.
#[derive(Clone, Debug)]
pub struct Field {
    bin_width: f64,
    angle_bins: usize,
    radial_bins: usize,
    count: Vec<u64>,
    sum: Vec<Vec2>,
    sum_sq: Vec<f64>,
    /// Per radial bin: count and sum of `u_i . r_hat`.
    radial_count: Vec<u64>,
    radial_sum: Vec<f64>,
    /// The Cartesian map: spacing, cells per side, count and sum per cell
    /// (row-major from the lowest y).
    map_spacing: f64,
    map_side: usize,
    map_count: Vec<u64>,
    map_sum: Vec<Vec2>,
}

impl Field {
    /// Empty bins out to `r_max`, and an empty map of spacing `map_spacing`
    /// over the square of half side `r_max`.
    pub fn new(r_max: f64, bin_width: f64, angle_bins: usize, map_spacing: f64) -> Self {
        let radial_bins = ((r_max / bin_width).floor() as usize).max(1);
        let n = radial_bins * angle_bins;
        let map_side = ((2.0 * r_max / map_spacing).floor() as usize).max(1);
        Self {
            map_spacing,
            map_side,
            map_count: vec![0; map_side * map_side],
            map_sum: vec![Vec2::zeros(); map_side * map_side],
            bin_width,
            angle_bins,
            radial_bins,
            count: vec![0; n],
            sum: vec![Vec2::zeros(); n],
            sum_sq: vec![0.0; n],
            radial_count: vec![0; radial_bins],
            radial_sum: vec![0.0; radial_bins],
        }
    }

    /// Adds one cell at `rel` (event frame) that moved `disp`; cells beyond
    /// the last bin are not counted.
    pub fn add(&mut self, rel: Vec2, disp: Vec2) {
        let extent = 0.5 * self.map_side as f64 * self.map_spacing;
        let cell = |x: f64| ((x + extent) / self.map_spacing).floor();
        let (ix, iy) = (cell(rel.x), cell(rel.y));
        let side = self.map_side as f64;
        if (0.0..side).contains(&ix) && (0.0..side).contains(&iy) {
            let m = iy as usize * self.map_side + ix as usize;
            self.map_count[m] += 1;
            self.map_sum[m] += disp;
        }
        let r = rel.norm();
        let i = (r / self.bin_width) as usize;
        if i >= self.radial_bins {
            return;
        }
        let theta = rel.y.atan2(rel.x).rem_euclid(std::f64::consts::TAU);
        let j = ((theta / std::f64::consts::TAU * self.angle_bins as f64) as usize)
            .min(self.angle_bins - 1);
        let b = i * self.angle_bins + j;
        self.count[b] += 1;
        self.sum[b] += disp;
        self.sum_sq[b] += disp.norm_squared();
        if r > 0.0 {
            self.radial_count[i] += 1;
            self.radial_sum[i] += disp.dot(&rel) / r;
        }
    }

    /// Adds every cell of a realisation.
    pub fn add_realisation(&mut self, r: &Realisation) {
        for (&rel, &disp) in r.rel.iter().zip(&r.disp) {
            self.add(rel, disp);
        }
    }

    /// Means, variances, profiles and the diffusion prediction for a box of
    /// area `box_area` holding `n_cells` cells; far field beyond `far_from`.
    pub fn finish(&self, box_area: f64, n_cells: f64, far_from: f64) -> FieldReport {
        let (nr, nt, h) = (self.radial_bins, self.angle_bins, self.bin_width);
        let mut mean = vec![[f64::NAN; 2]; nr * nt];
        let mut w2 = vec![f64::NAN; nr * nt];
        for b in 0..nr * nt {
            let n = self.count[b];
            if n >= 1 {
                let m = self.sum[b] / n as f64;
                mean[b] = [m.x, m.y];
            }
            if n >= 2 {
                let m = self.sum[b] / n as f64;
                w2[b] = (self.sum_sq[b] - n as f64 * m.norm_squared()) / (n as f64 - 1.0);
            }
        }
        let centre = |i: usize| (i as f64 + 0.5) * h;
        let weighted = |i: usize, f: &dyn Fn(usize) -> f64| {
            let (mut s, mut c) = (0.0, 0u64);
            for b in i * nt..(i + 1) * nt {
                if self.count[b] >= 2 {
                    s += self.count[b] as f64 * f(b);
                    c += self.count[b];
                }
            }
            (c > 0).then(|| s / c as f64)
        };
        let u_abs: Vec<f64> = (0..nr)
            .map(|i| {
                weighted(i, &|b| (mean[b][0].powi(2) + mean[b][1].powi(2)).sqrt())
                    .unwrap_or(f64::NAN)
            })
            .collect();
        let w2_r: Vec<f64> = (0..nr)
            .map(|i| weighted(i, &|b| w2[b]).unwrap_or(f64::NAN))
            .collect();
        let u_radial: Vec<f64> = (0..nr)
            .map(|i| {
                if self.radial_count[i] > 0 {
                    self.radial_sum[i] / self.radial_count[i] as f64
                } else {
                    f64::NAN
                }
            })
            .collect();
        let (mut far_sum, mut far_count) = (0.0, 0u64);
        let first_far = (0..nr).find(|&i| centre(i) >= far_from).unwrap_or(nr);
        for (&n, &w) in self.count[first_far * nt..]
            .iter()
            .zip(&w2[first_far * nt..])
        {
            if n >= 2 {
                far_sum += n as f64 * w;
                far_count += n;
            }
        }
        let w2_far = (far_count > 0).then(|| far_sum / far_count as f64);
        let du2: Vec<f64> = w2_r
            .iter()
            .map(|w| w - w2_far.unwrap_or(f64::NAN))
            .collect();
        // Spatial averages over the binned disc (annular sectors).
        let (mut d2_mean, mut d2_fluc) = (0.0, 0.0);
        for i in 0..nr {
            let area = std::f64::consts::PI
                * (((i + 1) as f64 * h).powi(2) - (i as f64 * h).powi(2))
                / nt as f64;
            for b in i * nt..(i + 1) * nt {
                let n = self.count[b];
                if n >= 2 {
                    let m2 = mean[b][0].powi(2) + mean[b][1].powi(2);
                    d2_mean += area * (m2 - w2[b] / n as f64);
                    if let Some(far) = w2_far {
                        d2_fluc += area * (w2[b] - far);
                    }
                }
            }
        }
        d2_mean /= box_area;
        d2_fluc /= box_area;
        let side = self.map_side;
        let extent = 0.5 * side as f64 * self.map_spacing;
        let map_mean = self
            .map_sum
            .iter()
            .zip(&self.map_count)
            .map(|(s, &n)| {
                if n > 0 {
                    [s.x / n as f64, s.y / n as f64]
                } else {
                    [f64::NAN; 2]
                }
            })
            .collect();
        FieldReport {
            map_spacing: self.map_spacing,
            map_x: (0..side)
                .map(|i| -extent + (i as f64 + 0.5) * self.map_spacing)
                .collect(),
            map_count: self.map_count.clone(),
            map_mean,
            r: (0..nr).map(centre).collect(),
            radial_bins: nr,
            angle_bins: nt,
            count: self.count.clone(),
            mean,
            w2,
            u_abs,
            u_radial,
            w2_r,
            du2,
            w2_far,
            d2_mean,
            d2_fluc: w2_far.map(|_| d2_fluc),
            d_tau_mean: 0.25 * n_cells * d2_mean,
            d_tau_fluc: w2_far.map(|_| 0.25 * n_cells * d2_fluc),
        }
    }
}

/// The binned field of one event kind and what follows from it.
#[derive(Clone, Debug)]
pub struct FieldReport {
    /// Side of a map cell.
    pub map_spacing: f64,
    /// Centres of the map's cells along x (and y).
    pub map_x: Vec<f64>,
    /// Cells per map cell (row-major from the lowest y).
    pub map_count: Vec<u64>,
    /// Mean displacement per map cell (NaN when empty).
    pub map_mean: Vec<[f64; 2]>,
    /// Radial bin centres.
    pub r: Vec<f64>,
    /// Number of radial bins.
    pub radial_bins: usize,
    /// Number of sectors.
    pub angle_bins: usize,
    /// Cells per bin (radial-major).
    pub count: Vec<u64>,
    /// Mean displacement per bin (NaN when empty).
    pub mean: Vec<[f64; 2]>,
    /// Displacement variance per bin (NaN below two cells).
    pub w2: Vec<f64>,
    /// `|u|(r)`.
    pub u_abs: Vec<f64>,
    /// `u_r(r)`, signed (> 0 away from the event).
    pub u_radial: Vec<f64>,
    /// `w^2(r)`.
    pub w2_r: Vec<f64>,
    /// `du^2(r) = w^2(r) - w^2(far)`.
    pub du2: Vec<f64>,
    /// The far-field plateau.
    pub w2_far: Option<f64>,
    /// `<d^2>` of the mean field.
    pub d2_mean: f64,
    /// `<d^2>` of the fluctuating field.
    pub d2_fluc: Option<f64>,
    /// `D tau_delta = N <d^2> / 4` of the mean field.
    pub d_tau_mean: f64,
    /// The same of the fluctuating field.
    pub d_tau_fluc: Option<f64>,
}

/// One kind's line of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct KindSummary {
    /// `mitosis` or `apoptosis`.
    pub kind: &'static str,
    /// Realisations that completed.
    pub realisations: u32,
    /// Realisations that failed, with their errors.
    pub failed: Vec<String>,
    /// Cells binned over all realisations.
    pub cells_binned: u64,
    /// See [`FieldReport`].
    pub w2_far: Option<f64>,
    /// See [`FieldReport`].
    pub d2_mean: f64,
    /// See [`FieldReport`].
    pub d2_fluc: Option<f64>,
    /// See [`FieldReport`].
    pub d_tau_mean: f64,
    /// See [`FieldReport`].
    pub d_tau_fluc: Option<f64>,
    /// `(r, |u| r)` at the innermost radial bin with cells and at the
    /// middle one (equal for a 1/r field).
    pub u_abs_times_r: Vec<(f64, f64)>,
}

/// `summary.json` of `tissue events`.
#[derive(Clone, Debug, Serialize)]
pub struct EventsSummary {
    /// Model kind of the scene.
    pub model: String,
    /// Cells.
    pub n_cells: u64,
    /// Options as run.
    pub equilibrate: f64,
    /// See [`EventsOptions`].
    pub window: f64,
    /// See [`EventsOptions`].
    pub bin_width: f64,
    /// See [`EventsOptions`].
    pub angle_bins: usize,
    /// See [`EventsOptions`].
    pub far_field_from: f64,
    /// Per kind.
    pub kinds: Vec<KindSummary>,
    /// Sum of the available `D tau_delta` terms (all four when both kinds ran).
    pub d_delta_tau: f64,
    /// `tau_delta` of the scene's `[cycling]` table, when it has one.
    pub tau_delta: Option<f64>,
    /// `D_delta = d_delta_tau / tau_delta`, when it has one.
    pub d_delta: Option<f64>,
    /// Wall time.
    pub wall_seconds: f64,
}

/// Runs the experiment and writes `out` (which must be fresh): per kind
/// `KIND/` with `r.npy`, `count.npy` (radial x angle), `u.npy`
/// (radial x angle x 2), `w2.npy`, `u_abs.npy`, `u_radial.npy`, `w2_r.npy`,
/// `du2.npy`, and `u_abs` / `du2` plots; `summary.json` at the top.
pub fn run_events(scene: &Scene, options: &EventsOptions, out: &Path) -> Result<EventsSummary> {
    let started = std::time::Instant::now();
    let (bare, config) = event_scene(scene, options)?;
    let (lx, ly) = scene.box_sides();
    let half = half_side(scene);
    let far_from = options.far_field * 2.0 * half;
    create_run_dir(out)?;
    let mut kinds = Vec::new();
    for &kind in &options.kinds {
        let results: Vec<_> = (0..options.realisations)
            .into_par_iter()
            .map(|r| realise(&bare, &config, kind, r, options))
            .collect();
        let mut field = Field::new(
            half,
            options.bin_width,
            options.angle_bins,
            options.map_spacing,
        );
        let mut failed = Vec::new();
        let mut done = 0;
        for (r, res) in results.into_iter().enumerate() {
            match res {
                Ok(real) => {
                    field.add_realisation(&real);
                    done += 1;
                }
                Err(e) => failed.push(format!("realisation {r}: {e}")),
            }
        }
        if done == 0 {
            bail!(
                "every {} realisation failed; the first: {}",
                kind.name(),
                failed[0]
            );
        }
        let report = field.finish(lx * ly, scene.model.n_cells as f64, far_from);
        write_field(&out.join(kind.name()), kind, &report)?;
        let products = [first_filled(&report.u_abs), Some(report.r.len() / 2)]
            .into_iter()
            .flatten()
            .map(|i| (report.r[i], report.u_abs[i] * report.r[i]))
            .collect();
        kinds.push(KindSummary {
            kind: kind.name(),
            realisations: done,
            failed,
            cells_binned: report.count.iter().sum(),
            w2_far: report.w2_far,
            d2_mean: report.d2_mean,
            d2_fluc: report.d2_fluc,
            d_tau_mean: report.d_tau_mean,
            d_tau_fluc: report.d_tau_fluc,
            u_abs_times_r: products,
        });
    }
    let d_delta_tau = kinds
        .iter()
        .map(|k| k.d_tau_mean + k.d_tau_fluc.unwrap_or(0.0))
        .sum();
    let tau_delta = scene.cycling.as_ref().map(|c| c.tau_delta);
    let summary = EventsSummary {
        model: format!("{:?}", scene.model.kind).to_lowercase(),
        n_cells: scene.model.n_cells,
        equilibrate: options.equilibrate,
        window: options.window,
        bin_width: options.bin_width,
        angle_bins: options.angle_bins,
        far_field_from: far_from,
        kinds,
        d_delta_tau,
        tau_delta,
        d_delta: tau_delta.map(|t| d_delta_tau / t),
        wall_seconds: started.elapsed().as_secs_f64(),
    };
    write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

fn first_filled(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| x.is_finite())
}

fn write_field(dir: &Path, kind: SingleKind, f: &FieldReport) -> Result<()> {
    create_run_dir(dir)?;
    let (nr, nt) = (f.radial_bins, f.angle_bins);
    let flat: Vec<f64> = f.mean.iter().flat_map(|m| m.iter().copied()).collect();
    write_npy(&dir.join("r.npy"), &[nr], &f.r)?;
    write_npy(&dir.join("count.npy"), &[nr, nt], &f.count)?;
    write_npy(&dir.join("u.npy"), &[nr, nt, 2], &flat)?;
    write_npy(&dir.join("w2.npy"), &[nr, nt], &f.w2)?;
    write_npy(&dir.join("u_abs.npy"), &[nr], &f.u_abs)?;
    write_npy(&dir.join("u_radial.npy"), &[nr], &f.u_radial)?;
    write_npy(&dir.join("w2_r.npy"), &[nr], &f.w2_r)?;
    write_npy(&dir.join("du2.npy"), &[nr], &f.du2)?;
    let side = f.map_x.len();
    let map_flat: Vec<f64> = f.map_mean.iter().flat_map(|m| m.iter().copied()).collect();
    write_npy(&dir.join("map_x.npy"), &[side], &f.map_x)?;
    write_npy(&dir.join("map_count.npy"), &[side, side], &f.map_count)?;
    write_npy(&dir.join("map_u.npy"), &[side, side, 2], &map_flat)?;
    let spacing = f.map_spacing;
    let longest = f
        .map_mean
        .iter()
        .map(|m| m[0].hypot(m[1]))
        .filter(|l| l.is_finite())
        .fold(0.0, f64::max);
    let scale = if longest > 0.0 {
        0.9 * spacing / longest
    } else {
        0.0
    };
    let arrows = (0..side * side)
        .filter(|&m| f.map_mean[m][0].is_finite())
        .map(|m| {
            let u = f.map_mean[m];
            [
                f.map_x[m % side],
                f.map_x[m / side],
                scale * u[0],
                scale * u[1],
            ]
        })
        .collect();
    let frame = match kind {
        SingleKind::Mitosis => "division line along x",
        SingleKind::Apoptosis => "lab frame",
    };
    write_arrows(
        &dir.join("map_u"),
        &ArrowPlot {
            title: format!(
                "{}: mean displacement ({frame}); longest arrow {longest:.3}",
                kind.name()
            ),
            x_label: "x".into(),
            y_label: "y".into(),
            arrows,
            half: 0.5 * side as f64 * spacing,
        },
    )
    .context("plot map_u")?;
    let log_points = |ys: &[f64]| -> Vec<(f64, f64)> {
        f.r.iter()
            .zip(ys)
            .filter(|(_, y)| y.is_finite() && **y > 0.0)
            .map(|(r, y)| (r.log10(), y.log10()))
            .collect()
    };
    let points = log_points(&f.u_abs);
    let mut series = vec![Series {
        label: "|u|(r)".into(),
        points: points.clone(),
        guide: false,
    }];
    if let Some(&(x0, y0)) = points.first() {
        let x1 = f.r.last().map_or(x0, |r| r.log10());
        series.push(Series {
            label: "1/r".into(),
            points: vec![(x0, y0), (x1, y0 - (x1 - x0))],
            guide: true,
        });
    }
    write_plot(
        &dir.join("u_abs"),
        &Plot {
            title: format!("{}: mean displacement", kind.name()),
            x_label: "log10 r".into(),
            y_label: "log10 |u|".into(),
            series,
        },
    )
    .context("plot u_abs")?;
    write_plot(
        &dir.join("du2"),
        &Plot {
            title: format!("{}: fluctuating displacement", kind.name()),
            x_label: "r".into(),
            y_label: "du^2 = w^2 - w^2(far)".into(),
            series: vec![Series {
                label: "du^2(r)".into(),
                points: f
                    .r
                    .iter()
                    .zip(&f.du2)
                    .filter(|(_, y)| y.is_finite())
                    .map(|(&r, &y)| (r, y))
                    .collect(),
                guide: false,
            }],
        },
    )
    .context("plot du2")?;
    Ok(())
}

/// The table printed by `tissue events`.
pub fn markdown(s: &EventsSummary) -> String {
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.4e}"));
    let mut t = String::from(
        "| kind | realisations | failed | w2(far) | <d2>_mean | <d2>_fluc | D tau_delta (mean) | D tau_delta (fluc) |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for k in &s.kinds {
        t += &format!(
            "| {} | {} | {} | {} | {:.4e} | {} | {:.4e} | {} |\n",
            k.kind,
            k.realisations,
            k.failed.len(),
            opt(k.w2_far),
            k.d2_mean,
            opt(k.d2_fluc),
            k.d_tau_mean,
            opt(k.d_tau_fluc)
        );
    }
    t += &format!("\nD_delta tau_delta = {:.4e}", s.d_delta_tau);
    if let (Some(tau), Some(d)) = (s.tau_delta, s.d_delta) {
        t += &format!(" -> D_delta = {d:.4e} at tau_delta = {tau}");
    }
    t.push('\n');
    t
}

/// Which events `tissue events` makes.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum KindChoice {
    /// Divisions only.
    Mitosis,
    /// Deaths only.
    Apoptosis,
    /// Both, one realisation set each.
    Both,
}

/// Arguments of `tissue events`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: super::SceneArgs,
    /// Which events.
    #[arg(long, value_enum, default_value = "both")]
    kind: KindChoice,
    /// Realisations per kind (the paper: 1000).
    #[arg(long, default_value_t = 100)]
    realisations: u32,
    /// Dynamics after the scene's relaxation before the event (time units).
    #[arg(long, default_value_t = 10.0)]
    equilibrate: f64,
    /// Time the other cells are followed after the event (time units).
    #[arg(long, default_value_t = 10.0)]
    window: f64,
    /// Radial bin width (length units).
    #[arg(long, default_value_t = 0.5)]
    bin_width: f64,
    /// Angular sectors (relative to the division line for mitosis).
    #[arg(long, default_value_t = 12)]
    angle_bins: usize,
    /// Spacing of the Cartesian map of the mean field (the paper's Fig. 5
    /// uses 1.5).
    #[arg(long, default_value_t = 1.5)]
    map_spacing: f64,
    /// Interval of the centre samples that unwrap trajectories (time units).
    #[arg(long, default_value_t = 0.1)]
    sample_every: f64,
    /// Start of the far field, as a fraction of the shorter box side.
    #[arg(long, default_value_t = 0.35)]
    far_field: f64,
}

/// Runs `tissue events`.
pub fn main(args: Args) -> ExitCode {
    let (scene, _) = match args.scene.load() {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    let kinds = match args.kind {
        KindChoice::Mitosis => vec![SingleKind::Mitosis],
        KindChoice::Apoptosis => vec![SingleKind::Apoptosis],
        KindChoice::Both => vec![SingleKind::Mitosis, SingleKind::Apoptosis],
    };
    let options = EventsOptions {
        kinds,
        realisations: args.realisations,
        equilibrate: args.equilibrate,
        window: args.window,
        bin_width: args.bin_width,
        angle_bins: args.angle_bins,
        map_spacing: args.map_spacing,
        sample_every: args.sample_every,
        far_field: args.far_field,
    };
    if let Err(e) = options.validate(&scene) {
        return input_error(e);
    }
    if let Err(e) = event_scene(&scene, &options) {
        return input_error(format!(
            "{e} (the events of `tissue events` are cell-cycling events)"
        ));
    }
    let out = match fresh_out(args.scene.out, "events") {
        Ok(o) => o,
        Err(code) => return code,
    };
    report_table(&out, run_events(&scene, &options, &out), markdown)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic radial field u = A r_hat / r on r in [0.5, 5]: u_r(r) r
    /// is A in every bin (to the bin's spread in 1/r), |u|(r) is shorter by
    /// a sector's sin(x)/x, and <d^2>_mean is the analytic
    /// (1/A_box) int 2 pi r (A/r)^2 dr = 2 pi A^2 ln 10 / A_box times that
    /// factor squared, to the bins' discretisation (3%).
    #[test]
    fn radial_one_over_r_field() {
        let (a, h, r_max) = (0.3, 0.25, 5.0);
        let mut f = Field::new(r_max, h, 8, 1.0);
        // A polar grid: 360 radii, 16 angles per sector.
        for k in 0..360 {
            let r = 0.5 + (k as f64 + 0.5) * 4.5 / 360.0;
            for j in 0..128 {
                let t = (j as f64 + 0.5) * std::f64::consts::TAU / 128.0;
                let rel = Vec2::new(r * t.cos(), r * t.sin());
                f.add(rel, rel * (a / (r * r)));
            }
        }
        let rep = f.finish(100.0, 100.0, 4.0);
        for (i, &r) in rep.r.iter().enumerate() {
            if rep.u_abs[i].is_finite() && r > 0.6 {
                assert!(
                    (rep.u_abs[i] * r / a - 1.0).abs() < 0.05,
                    "r = {r}: {}",
                    rep.u_abs[i] * r
                );
                assert!((rep.u_radial[i] * r / a - 1.0).abs() < 0.05, "r = {r}");
                // A sector's mean of radial vectors is shorter by about
                // sin(x)/x, x = half the sector angle (0.974 for 8 sectors).
                let x = std::f64::consts::PI / 8.0;
                let ratio = rep.u_abs[i] / rep.u_radial[i];
                assert!(
                    (ratio / (x.sin() / x) - 1.0).abs() < 0.02,
                    "r = {r}: {ratio}"
                );
            }
        }
        // Every map cell's mean points away from the event (the map cells
        // are small against r, so within 0.35 rad of the radial direction).
        for (m, u) in rep.map_mean.iter().enumerate() {
            if u[0].is_finite() {
                let side = rep.map_x.len();
                let at = Vec2::new(rep.map_x[m % side], rep.map_x[m / side]);
                let u = Vec2::new(u[0], u[1]);
                assert!(
                    u.dot(&at) > 0.94 * u.norm() * at.norm(),
                    "map cell at {at:?}: {u:?}"
                );
            }
        }
        // The binned mean field loses the same factor squared.
        let x = std::f64::consts::PI / 8.0;
        let analytic = 2.0 * std::f64::consts::PI * a * a * 10f64.ln() / 100.0;
        let expected = analytic * (x.sin() / x).powi(2);
        assert!(
            (rep.d2_mean / expected - 1.0).abs() < 0.03,
            "{} vs {expected}",
            rep.d2_mean
        );
    }

    /// Pure noise (no mean field): w^2 equals the noise variance in every
    /// bin, du^2 scatters around zero, and the bias-corrected <d^2>_mean is
    /// zero to its standard error. Variance 2 s^2 per cell (s per
    /// component) over ~40000 cells; the tolerances are 5 standard errors.
    #[test]
    fn pure_noise_has_flat_w2_and_no_mean_field() {
        use crate::noise::{standard_normal, Purpose, Stream};
        let s = 0.1;
        let mut f = Field::new(6.0, 0.5, 6, 1.5);
        let n = 40_000;
        for i in 0..n {
            let mut st = Stream::new(5, i, 0, Purpose::ThermalBridge);
            let x = 12.0 * (((i as f64 * 0.754_877_7) % 1.0) - 0.5);
            let y = 12.0 * (((i as f64 * 0.569_840_3) % 1.0) - 0.5);
            let d = Vec2::new(standard_normal(&mut st), standard_normal(&mut st)) * s;
            f.add(Vec2::new(x, y), d);
        }
        let rep = f.finish(144.0, 144.0, 4.0);
        let var = 2.0 * s * s;
        let far = rep.w2_far.unwrap();
        assert!((far / var - 1.0).abs() < 0.05, "far {far} vs {var}");
        for (i, w) in rep.w2_r.iter().enumerate() {
            let cells: u64 = rep.count[i * 6..(i + 1) * 6].iter().sum();
            let se = var * (2.0 / cells as f64).sqrt();
            assert!(
                (w - var).abs() < 5.0 * se,
                "bin {i}: {w} vs {var} (se {se})"
            );
        }
        // <d^2>_mean sums area_b (|mean_b|^2 - w2_b / n_b) / A_box over the
        // 72 bins; each term has mean 0 and sd ~ var / n_b, and n_b is about
        // rho area_b with rho = n / A_box, so the sum has sd
        // var sqrt(72) / n.
        let se = var * 72f64.sqrt() / n as f64;
        assert!(rep.d2_mean.abs() < 5.0 * se, "{} vs se {se}", rep.d2_mean);
    }
}
