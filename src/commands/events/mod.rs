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

mod field;
mod options;
mod realise;
mod write;

use field::first_filled;
pub use field::{Field, FieldReport};
use options::half_side;
pub use options::{event_scene, EventsOptions};
pub use realise::{realise, Realisation};
use write::write_field;

use super::{fresh_out, input_error, report_table};

/// What `tissue events` writes into its directory (for `--force`).
fn owns(name: &str) -> bool {
    matches!(name, "summary.json" | "mitosis" | "apoptosis" | "plots") || name.contains(".partial.")
}
use crate::cycling::SingleKind;
use crate::io::run_dir::{create_run_dir, write_json};
use crate::scene::Scene;
use anyhow::{bail, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;
use std::process::ExitCode;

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
    let out = match fresh_out(args.scene.out, "events", args.scene.force, owns) {
        Ok(o) => o,
        Err(code) => return code,
    };
    report_table(&out, run_events(&scene, &options, &out), markdown)
}
