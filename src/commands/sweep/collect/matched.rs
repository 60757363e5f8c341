//! The models' dynamics side by side at matched relaxation time: for each
//! half decade of tau_alpha0 that two or more models reach, the point of
//! each model whose replica-mean tau_alpha0 is nearest (within a quarter
//! decade), its MSD, Q(t) and local exponent drawn against t / tau_alpha0,
//! so that the shapes of the curves, not their time scales, are compared
//! (`matched_{msd,overlap,exponent}-tau=T`). For sweeps with a `model.s0`
//! axis and an axis whose values are not numbers (`model.kind`), as
//! `iso_tau.csv` is.

use super::figures::{caption, model_of, slices};
use super::rows::PointRow;
use crate::io::plot::{write_dynamics_plots, DynamicsCurve, DynamicsFigures, PALETTE};
use crate::stats::trimmed;
use anyhow::Result;
use std::path::Path;

/// How far (in decades) a point's tau_alpha0 may lie from the target.
const WITHIN: f64 = 0.25;

/// One model's point nearest a target: the point and its tau_alpha0.
struct Chosen<'a> {
    model: String,
    point: &'a PointRow,
    tau: f64,
}

/// For each half-decade target (log10 tau), the nearest point of each
/// model, in the order the models first appear; targets at which fewer
/// than two models have a point are left out.
fn matches<'a>(keys: &[String], points: &'a [PointRow]) -> Vec<(f64, Vec<Chosen<'a>>)> {
    let usable: Vec<(&PointRow, f64)> = points
        .iter()
        .filter(|p| p.curves.is_some())
        .filter_map(|p| Some((p, p.resolved_tau_alpha()?)))
        .filter(|(_, t)| *t > 0.0)
        .collect();
    let mut models: Vec<String> = Vec::new();
    for (p, _) in &usable {
        let m = model_of(keys, p);
        if !models.contains(&m) {
            models.push(m);
        }
    }
    let (lo, hi) = usable
        .iter()
        .map(|(_, t)| t.log10())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), l| {
            (a.min(l), b.max(l))
        });
    let mut out = Vec::new();
    if !lo.is_finite() {
        return out;
    }
    for k in (2.0 * lo).ceil() as i64..=(2.0 * hi).floor() as i64 {
        let target = k as f64 / 2.0;
        let chosen: Vec<Chosen> = models
            .iter()
            .filter_map(|m| {
                let (p, t) = usable
                    .iter()
                    .filter(|(p, _)| model_of(keys, p) == *m)
                    .min_by(|a, b| {
                        (a.1.log10() - target)
                            .abs()
                            .total_cmp(&(b.1.log10() - target).abs())
                    })?;
                ((t.log10() - target).abs() <= WITHIN).then(|| Chosen {
                    model: m.clone(),
                    point: p,
                    tau: *t,
                })
            })
            .collect();
        if chosen.len() >= 2 {
            out.push((target, chosen));
        }
    }
    out
}

/// A standard error to two significant figures (`0.36`, `12`, `1200`).
fn two_figures(se: f64) -> String {
    if !(se.is_finite() && se > 0.0) {
        return "0".into();
    }
    let decimals = (1 - se.log10().floor() as i32).max(0) as usize;
    let p = 10f64.powi(se.log10().floor() as i32 - 1);
    trimmed((se / p).round() * p, decimals)
}

/// Writes the matched figures; returns how many targets were drawn.
pub(super) fn write_matched(plots: &Path, keys: &[String], points: &[PointRow]) -> Result<usize> {
    if !keys.iter().any(|k| k == "model.s0") {
        return Ok(0);
    }
    let all = matches(keys, points);
    for (target, chosen) in &all {
        let scaled: Vec<Vec<f64>> = chosen
            .iter()
            .map(|c| {
                c.point.curves.as_ref().map_or(Vec::new(), |[lag, _, _]| {
                    lag.iter().map(|t| t / c.tau).collect()
                })
            })
            .collect();
        let curves: Vec<DynamicsCurve> = chosen
            .iter()
            .zip(&scaled)
            .enumerate()
            .filter_map(|(k, (c, lag))| {
                let [_, q, msd] = c.point.curves.as_ref()?;
                // The point's own axes, the model first.
                let label = slices(keys, std::slice::from_ref(c.point), &[])
                    .first()
                    .map_or(String::new(), |(l, _)| caption(keys, l));
                let se = c.point.tau_alpha.as_ref().map_or(0.0, |m| m.se);
                let mut curve = DynamicsCurve::new(
                    format!("{label} (τ_α0 = {:.0} ± {})", c.tau, two_figures(se)),
                    lag,
                    msd,
                    q,
                );
                curve.se = c
                    .point
                    .curves_se
                    .as_ref()
                    .map(|[q, m]| [m.as_slice(), q.as_slice()]);
                curve.tau_alpha = Some(1.0);
                curve.colour = Some(PALETTE[k % PALETTE.len()]);
                Some(curve)
            })
            .collect();
        let tau = 10f64.powf(*target);
        let name = format!("tau={tau:.0}");
        let models: Vec<&str> = chosen.iter().map(|c| c.model.as_str()).collect();
        let at = format!("{} at τ_α0 ≈ {tau:.0}", models.join(" and "));
        write_dynamics_plots(
            &DynamicsFigures {
                msd: plots.join(format!("matched_msd-{name}")),
                overlap: plots.join(format!("matched_overlap-{name}")),
                exponent: Some(plots.join(format!("matched_exponent-{name}"))),
                titles: [
                    format!("MSD (drift removed), {at}"),
                    format!("self-overlap Q (drift removed), {at}"),
                    format!("local MSD exponent, {at}"),
                ],
                time: "t / τ_α0".into(),
                slope_one: false,
            },
            &curves,
        )?;
    }
    Ok(all.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::MeanSe;

    fn point(model: &str, s0: f64, tau: f64) -> PointRow {
        PointRow {
            values: vec![model.into(), s0.to_string()],
            numbers: vec![f64::NAN, s0],
            complete: 1,
            resolved: 1,
            tau_alpha: Some(MeanSe {
                mean: tau,
                se: 0.0,
                n: 1,
            }),
            curves: Some([vec![1.0], vec![1.0], vec![1.0]]),
            ..Default::default()
        }
    }

    #[test]
    fn errors_read_to_two_figures() {
        assert_eq!(two_figures(0.358), "0.36");
        assert_eq!(two_figures(12.3), "12");
        assert_eq!(two_figures(1234.0), "1200");
        assert_eq!(two_figures(0.0), "0");
    }

    /// Targets every half decade; each model's nearest point within a
    /// quarter decade; a target only one model reaches is left out.
    #[test]
    fn each_model_contributes_its_nearest_point_to_a_target() {
        let keys = vec!["model.kind".to_string(), "model.s0".to_string()];
        let points = vec![
            point("avm", 3.8, 1100.0),
            point("avm", 3.9, 120.0),
            point("spv", 3.7, 900.0),
            point("spv", 3.8, 30.0),
        ];
        let m = matches(&keys, &points);
        let targets: Vec<f64> = m.iter().map(|(t, _)| *t).collect();
        // 10^1.5 (spv 30 and nothing of the avm within 0.25) is left out;
        // 10^2 has avm 120 (0.08 off) but spv 30 is 0.52 off: left out;
        // 10^3 has both.
        assert_eq!(targets, vec![3.0]);
        let chosen: Vec<(&str, f64)> = m[0].1.iter().map(|c| (c.model.as_str(), c.tau)).collect();
        assert_eq!(chosen, vec![("avm", 1100.0), ("spv", 900.0)]);
    }
}
