//! The harmonic theory of the stationary energy bias of the two schemes.
//!
//! On one mode of stiffness `k` (friction 1), `dx = -k x dt + sqrt(2 T dt) xi`,
//! with `h = k dt`:
//!
//! - Euler-Maruyama, `x' = (1 - h) x + sqrt(2 T dt) xi`, has the stationary
//!   variance `(T / k) / (1 - h / 2)`, so the mean energy of the mode is
//!   `(T / 2) / (1 - h / 2) = (T / 2) (1 + h / 2 + h^2 / 4 + ...)`;
//! - stochastic Heun (predictor-corrector on the same increment),
//!   `x' = (1 - h + h^2 / 2) x + (1 - h / 2) sqrt(2 T dt) xi`, has
//!   `(T / k) (2 - h) / (2 - h + h^2 / 2)`, a bias of `-h^2 / 4 + O(h^3)`.
//!
//! Summed over the normal modes of the Hessian `H` of the shape energy at a
//! stationary state, the bias of the total energy is
//! `(T / 2) ((dt / 2) tr H + (dt^2 / 4) tr H^2)` (Euler) and
//! `-(T / 8) dt^2 tr H^2` (Heun). Neither needs eigenvalues: `tr H` and
//! `tr H^2 = |H|_F^2` come from central differences of the forces, one
//! column of `H` per coordinate. The tissue is not harmonic (T1s, the
//! perimeter term's nonlinearity), so this is the leading-order prediction
//! the measurement is checked against, not an identity.

use super::config::Config;
use super::stationary::Weak;
use crate::scene::Integrator;
use crate::scene::Scene;
use crate::simulation::State;
use crate::stats::mean_se;
use anyhow::Result;
use rayon::prelude::*;
use serde::Serialize;
use tissue_models::{Model, Tissue, Vec2};

/// Step of the central differences (positions are O(1) to O(sqrt N)).
const EPS: f64 = 1e-6;

/// Mean energy of one mode relative to equipartition, minus one, for
/// `h = k dt`: the exact stationary bias of each scheme.
pub fn mode_bias(integrator: Integrator, h: f64) -> f64 {
    match integrator {
        Integrator::Euler => 1.0 / (1.0 - h / 2.0) - 1.0,
        Integrator::Heun => (2.0 - h) / (2.0 - h + h * h / 2.0) - 1.0,
    }
}

/// The bias of the total shape energy to second order in `dt`, from
/// `tr H` and `tr H^2`, at temperature `t`.
pub fn energy_bias_of(integrator: Integrator, t: f64, dt: f64, trace: f64, trace2: f64) -> f64 {
    match integrator {
        Integrator::Euler => 0.5 * t * (0.5 * dt * trace + 0.25 * dt * dt * trace2),
        Integrator::Heun => -0.125 * t * dt * dt * trace2,
    }
}

/// `(tr H, tr H^2)` of the shape energy of `model` by central differences
/// of its forces (columns in parallel).
pub fn curvature(model: &Model) -> Result<(f64, f64)> {
    let n = model.n_dof();
    let column = |c: usize| -> Result<(f64, f64)> {
        let (m, axis) = (c / 2, c % 2);
        let velocity = |sign: f64| -> Result<Vec<Vec2>> {
            let mut d = vec![Vec2::zeros(); n];
            d[m][axis] = sign * EPS;
            let mut moved = model.clone();
            moved.displace(&d)?;
            let mut v = vec![Vec2::zeros(); n];
            moved.velocities(None, &mut v);
            Ok(v)
        };
        let (plus, minus) = (velocity(1.0)?, velocity(-1.0)?);
        // H = -d(velocity)/dx (friction 1).
        let col: Vec<Vec2> = plus
            .iter()
            .zip(&minus)
            .map(|(p, q)| -(p - q) / (2.0 * EPS))
            .collect();
        Ok((col[m][axis], col.iter().map(|c| c.norm_squared()).sum()))
    };
    let cols: Vec<(f64, f64)> = (0..2 * n)
        .into_par_iter()
        .map(column)
        .collect::<Result<_>>()?;
    Ok(cols
        .iter()
        .fold((0.0, 0.0), |(a, b), (c, d)| (a + c, b + d)))
}

/// One row of the comparison: predicted and measured bias of the mean
/// shape energy per cell against the reference (absolute).
#[derive(Clone, Debug, Serialize)]
pub struct BiasRow {
    /// Integrator.
    pub integrator: Integrator,
    /// Step.
    pub dt: f64,
    /// Predicted bias per cell (minus the reference's own).
    pub predicted: f64,
    /// Measured bias per cell.
    pub measured: Option<f64>,
    /// Its standard error.
    pub measured_se: Option<f64>,
}

/// The theory against the measurement.
#[derive(Clone, Debug, Serialize)]
pub struct EnergyBias {
    /// Temperature.
    pub temperature: f64,
    /// `tr H` per cell, mean over the replicas' equilibrated states.
    pub trace_per_cell: f64,
    /// Its standard error.
    pub trace_per_cell_se: f64,
    /// `tr H^2` per cell.
    pub trace2_per_cell: f64,
    /// One row per ladder point.
    pub rows: Vec<BiasRow>,
    /// Euler: slope of the measured bias in dt (weighted fit of
    /// `s dt + q dt^2`) and its standard error, against `T tr H / 4`.
    pub euler_slope: Option<(f64, f64)>,
    /// `T tr H / 4` per cell.
    pub predicted_slope: f64,
}

/// Weighted least squares of `y = s x + q x^2` (weights `1 / se^2`):
/// `(s, se of s)`.
fn slope_fit(points: &[(f64, f64, f64)]) -> Option<(f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y, se) in points {
        let w = 1.0 / (se * se).max(1e-300);
        a11 += w * x * x;
        a12 += w * x * x * x;
        a22 += w * x * x * x * x;
        b1 += w * x * y;
        b2 += w * x * x * y;
    }
    let det = a11 * a22 - a12 * a12;
    (det > 0.0).then(|| ((a22 * b1 - a12 * b2) / det, (a22 / det).sqrt()))
}

/// The energy bias predicted from the curvature of `starts` against the
/// one `weak` measured.
pub fn energy_bias(
    scene: &Scene,
    config: &Config,
    starts: &[State],
    weak: &Weak,
) -> Result<EnergyBias> {
    let t = scene.model.temperature;
    let n = scene.model.n_cells as f64;
    let curv: Vec<(f64, f64)> = starts
        .iter()
        .map(|s| curvature(s.model()))
        .collect::<Result<_>>()?;
    let traces: Vec<f64> = curv.iter().map(|c| c.0 / n).collect();
    let trace = mean_se(&traces).expect("at least one replica");
    let trace2 = curv.iter().map(|c| c.1 / n).sum::<f64>() / curv.len() as f64;
    let reference = energy_bias_of(Integrator::Heun, t, config.dt_ref, trace.mean, trace2);
    let energy_ref = weak
        .reference
        .iter()
        .find(|q| q.0 == "energy")
        .and_then(|q| q.1)
        .unwrap_or(f64::NAN);
    let rows: Vec<BiasRow> = weak
        .points
        .iter()
        .map(|p| {
            let e = p.errors.iter().find(|e| e.quantity == "energy");
            BiasRow {
                integrator: p.integrator,
                dt: p.dt,
                predicted: energy_bias_of(p.integrator, t, p.dt, trace.mean, trace2) - reference,
                measured: e.and_then(|e| e.relative).map(|v| v * energy_ref),
                measured_se: e.and_then(|e| e.se).map(|v| v * energy_ref),
            }
        })
        .collect();
    let euler: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter(|r| r.integrator == Integrator::Euler)
        .filter_map(|r| Some((r.dt, r.measured?, r.measured_se?)))
        .collect();
    Ok(EnergyBias {
        temperature: t,
        trace_per_cell: trace.mean,
        trace_per_cell_se: trace.se,
        trace2_per_cell: trace2,
        rows,
        euler_slope: slope_fit(&euler),
        predicted_slope: 0.25 * t * trace.mean,
    })
}

/// The comparison as Markdown.
pub fn markdown(b: &EnergyBias) -> String {
    let mut t = format!(
        "\nenergy bias per cell against the harmonic theory (T = {}, tr H per cell = {:.4} +- {:.4}, \
         tr H^2 per cell = {:.4}); absolute, minus the reference's own predicted bias\n\n\
         | integrator | dt | predicted | measured |\n| --- | --- | --- | --- |\n",
        b.temperature, b.trace_per_cell, b.trace_per_cell_se, b.trace2_per_cell
    );
    for r in &b.rows {
        let m = match (r.measured, r.measured_se) {
            (Some(v), Some(s)) => format!("{v:.3e} +- {s:.1e}"),
            _ => "n/a".into(),
        };
        t.push_str(&format!(
            "| {} | {:.5} | {:.3e} | {m} |\n",
            r.integrator, r.dt, r.predicted
        ));
    }
    match b.euler_slope {
        Some((s, se)) => t.push_str(&format!(
            "\nEuler: slope in dt {s:.4e} +- {se:.1e} (fit of s dt + q dt^2), predicted T tr H / 4 = {:.4e}\n",
            b.predicted_slope
        )),
        None => t.push_str("\nEuler: too few points for a slope\n"),
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed forms equal the stationary variance of each scheme's
    /// linear recursion `x' = a x + b xi`, `b^2 / (1 - a^2)`, divided by
    /// the exact `T / k` (here T = k = 1, so h = dt), and their second-order
    /// expansions are those summed into `energy_bias_of`.
    #[test]
    fn mode_biases_are_the_recursions_stationary_variances() {
        for h in [1e-3f64, 0.01, 0.1, 0.5, 1.0] {
            let sigma2 = 2.0 * h;
            let euler = sigma2 / (1.0 - (1.0 - h) * (1.0 - h)) - 1.0;
            let a = 1.0 - h + h * h / 2.0;
            let heun = (1.0 - h / 2.0).powi(2) * sigma2 / (1.0 - a * a) - 1.0;
            assert!(
                (mode_bias(Integrator::Euler, h) - euler).abs() < 1e-12,
                "h = {h}"
            );
            assert!(
                (mode_bias(Integrator::Heun, h) - heun).abs() < 1e-12,
                "h = {h}"
            );
        }
        // One mode of k = 1 at T = 2: mean energy T / 2 = 1, so the energy
        // bias is the relative one; both expansions are right to second
        // order (the remainders are h^3 / 8).
        let h: f64 = 1e-3;
        let e = energy_bias_of(Integrator::Euler, 2.0, h, 1.0, 1.0);
        assert!((e - mode_bias(Integrator::Euler, h)).abs() < h.powi(3));
        let e = energy_bias_of(Integrator::Heun, 2.0, h, 1.0, 1.0);
        assert!((e - mode_bias(Integrator::Heun, h)).abs() < h.powi(3));
    }

    /// The weighted fit recovers the slope of an exact quadratic.
    #[test]
    fn slope_of_an_exact_quadratic() {
        let pts: Vec<(f64, f64, f64)> = [0.1, 0.2, 0.4]
            .iter()
            .map(|&x| (x, 3.0 * x - 2.0 * x * x, 0.1))
            .collect();
        let (s, _) = slope_fit(&pts).unwrap();
        assert!((s - 3.0).abs() < 1e-9);
    }
}
