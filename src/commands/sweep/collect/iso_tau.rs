//! Models side by side at equal relaxation time: for a sweep with a
//! `model.s0` axis and an axis whose values are not numbers (`model.kind`),
//! the s0 at which each group of points (the values of every axis but s0:
//! a model at one v0 or T) reaches given values of tau_alpha0, by linear
//! interpolation of log10 tau_alpha in s0 between the two bracketing points
//! (`iso_tau.csv`). Equal parameters are not equal states (the SPV relaxes
//! several times faster than the AVM at the same s0 and v0); equal
//! tau_alpha0 is the footing on which their MSD exponents can be compared.

use super::figures::along_s0;
use super::rows::PointRow;
use serde::Serialize;

/// The s0 at which one group reaches one tau_alpha0.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct IsoTau {
    /// The group: the values of the axes other than s0.
    pub group: String,
    /// The tau_alpha0 reached.
    pub tau_alpha0: f64,
    /// The s0 at which it is reached (interpolated).
    pub s0: f64,
    /// The bracketing point below (in s0) and its replica-mean tau_alpha.
    pub s0_below: f64,
    /// See `s0_below`.
    pub tau_below: f64,
    /// The bracketing point above and its tau_alpha.
    pub s0_above: f64,
    /// See `s0_above`.
    pub tau_above: f64,
}

/// The iso-tau rows of a sweep with axes `keys` and points `points`, at
/// every half decade of tau_alpha0 within the range some group resolved;
/// None when the sweep has no `model.s0` axis or no axis that is not
/// numeric. Only points whose complete replicas all resolved tau_alpha
/// take part (a lower bound does not place a crossing).
pub fn iso_tau(keys: &[String], points: &[PointRow]) -> Option<Vec<IsoTau>> {
    let s0 = keys.iter().position(|k| k == "model.s0")?;
    let first = points.first()?;
    (0..keys.len()).find(|&i| first.numbers[i].is_nan())?;
    let groups: Vec<(String, Vec<(f64, f64)>)> = along_s0(keys, points, s0)
        .into_iter()
        .map(|(label, line)| {
            let line = line
                .iter()
                .filter_map(|p| Some((p.numbers[s0], p.resolved_tau_alpha()?.log10())))
                .collect();
            (label, line)
        })
        .collect();
    let (lo, hi) = groups
        .iter()
        .flat_map(|(_, line)| line.iter().map(|p| p.1))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), l| {
            (a.min(l), b.max(l))
        });
    let mut rows = Vec::new();
    if !lo.is_finite() {
        return Some(rows);
    }
    for k in (2.0 * lo).ceil() as i64..=(2.0 * hi).floor() as i64 {
        let target = k as f64 / 2.0;
        for (group, line) in &groups {
            // The first bracket along s0 (tau_alpha falls as s0 grows).
            let bracket = line.windows(2).find(|w| {
                let (a, b) = (w[0].1, w[1].1);
                a != b && (a - target) * (b - target) <= 0.0
            });
            if let Some(w) = bracket {
                let (below, above) = (w[0], w[1]);
                let f = (target - below.1) / (above.1 - below.1);
                rows.push(IsoTau {
                    group: group.clone(),
                    tau_alpha0: 10f64.powf(target),
                    s0: below.0 + f * (above.0 - below.0),
                    s0_below: below.0,
                    tau_below: 10f64.powf(below.1),
                    s0_above: above.0,
                    tau_above: 10f64.powf(above.1),
                });
            }
        }
    }
    Some(rows)
}

/// `iso_tau.csv`'s text.
pub fn iso_tau_csv(rows: &[IsoTau]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    if rows.is_empty() {
        w.write_record([
            "group",
            "tau_alpha0",
            "s0",
            "s0_below",
            "tau_below",
            "s0_above",
            "tau_above",
        ])?;
    }
    Ok(w.into_inner()?)
}
