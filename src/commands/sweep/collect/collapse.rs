//! The collapse of a sweep with a `cycling.tau_delta` axis: tau_alpha /
//! tau_alpha0 against tau_delta / tau_alpha0, and the ansatz
//! 1/tau_alpha = 1/tau_alpha0 + C2/tau_delta fitted per group and pooled.

use super::rows::PointRow;
use serde::Serialize;
use std::collections::BTreeMap;

/// The fit of the ansatz in one group of points (or pooled).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct C2Fit {
    /// The group (the values of the axes other than tau_delta), or "pooled".
    pub group: String,
    /// C2 by least squares of `1/tau_alpha - 1/tau_alpha0 = C2 / tau_delta`
    /// through the origin.
    pub c2: f64,
    /// Its standard error (0 for one point).
    pub c2_se: f64,
    /// Points in the fit.
    pub points: usize,
}

/// Least squares of `v = C2 u` through the origin, with the standard error
/// of the slope from the residuals (`n - 1` degrees of freedom).
pub fn fit_through_origin(u: &[f64], v: &[f64]) -> Option<(f64, f64)> {
    let suu: f64 = u.iter().map(|x| x * x).sum();
    if u.is_empty() || suu <= 0.0 {
        return None;
    }
    let c = u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>() / suu;
    let n = u.len();
    let se = if n > 1 {
        let rss: f64 = u.iter().zip(v).map(|(a, b)| (b - c * a).powi(2)).sum();
        (rss / (n - 1) as f64 / suu).sqrt()
    } else {
        0.0
    };
    Some((c, se))
}

/// One point of the collapse.
#[derive(Clone, Debug, Serialize)]
pub(super) struct CollapsePoint {
    pub(super) group: String,
    pub(super) tau_delta: f64,
    pub(super) tau_alpha: f64,
    pub(super) tau_alpha0: f64,
    pub(super) x: f64,
    pub(super) y: f64,
    /// Standard error of `y` from those of tau_alpha and tau_alpha0 over
    /// replicas (relative errors added in quadrature).
    pub(super) y_se: f64,
    pub(super) c2_of_point: f64,
    pub(super) ansatz_pooled: f64,
    pub(super) residual: f64,
}

/// A group of the collapse: its bare tau_alpha0 and standard error, and
/// `(tau_delta, tau_alpha, standard error)` of its points with cycling.
type Group = (Option<(f64, f64)>, Vec<(f64, f64, f64)>);

/// The collapse of the points with cycling against their group's bare
/// tau_alpha0 (points of the group without cycling events).
pub(super) fn collapse(
    keys: &[String],
    points: &[PointRow],
) -> Option<(Vec<C2Fit>, Vec<CollapsePoint>)> {
    let td = keys.iter().position(|k| k == "cycling.tau_delta")?;
    let group_of = |p: &PointRow| {
        keys.iter()
            .zip(&p.values)
            .enumerate()
            .filter(|(i, _)| *i != td)
            .map(|(_, (k, v))| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut groups: BTreeMap<String, Group> = BTreeMap::new();
    for p in points {
        let Some(tau) = p.resolved_tau_alpha() else {
            continue;
        };
        let se = p.tau_alpha.as_ref().map_or(0.0, |m| m.se);
        let g = groups.entry(group_of(p)).or_default();
        if p.events == Some(0.0) {
            g.0 = Some((tau, se));
        } else {
            g.1.push((p.numbers[td], tau, se));
        }
    }
    let mut fits = Vec::new();
    let mut rows = Vec::new();
    let (mut pu, mut pv) = (Vec::new(), Vec::new());
    for (name, (tau0, pts)) in &groups {
        let Some((tau0, se0)) = *tau0 else { continue };
        let u: Vec<f64> = pts.iter().map(|(d, _, _)| 1.0 / d).collect();
        let v: Vec<f64> = pts.iter().map(|(_, t, _)| 1.0 / t - 1.0 / tau0).collect();
        if let Some((c2, se)) = fit_through_origin(&u, &v) {
            fits.push(C2Fit {
                group: name.clone(),
                c2,
                c2_se: se,
                points: u.len(),
            });
        }
        for &(d, t, se) in pts {
            rows.push(CollapsePoint {
                group: name.clone(),
                tau_delta: d,
                tau_alpha: t,
                tau_alpha0: tau0,
                x: d / tau0,
                y: t / tau0,
                y_se: t / tau0 * ((se / t).powi(2) + (se0 / tau0).powi(2)).sqrt(),
                c2_of_point: d * (1.0 / t - 1.0 / tau0),
                ansatz_pooled: f64::NAN,
                residual: f64::NAN,
            });
        }
        pu.extend(u);
        pv.extend(v);
    }
    let (c2, se) = fit_through_origin(&pu, &pv)?;
    fits.push(C2Fit {
        group: "pooled".into(),
        c2,
        c2_se: se,
        points: pu.len(),
    });
    for r in &mut rows {
        r.ansatz_pooled = r.x / (r.x + c2);
        r.residual = r.y - r.ansatz_pooled;
    }
    Some((fits, rows))
}

#[cfg(test)]
mod tests {
    use super::fit_through_origin;

    /// Points exactly on `v = 2 u` give C2 = 2 with no error; scattered
    /// points give the hand-computed slope and error.
    #[test]
    fn the_ansatz_fit_through_the_origin() {
        let (c, se) = fit_through_origin(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).unwrap();
        assert!((c - 2.0).abs() < 1e-15 && se.abs() < 1e-15);
        // u = (1, 2), v = (1, 3): slope = 7 / 5, residuals (-0.4, 0.2),
        // rss = 0.2, se = sqrt(0.2 / 1 / 5) = 0.2.
        let (c, se) = fit_through_origin(&[1.0, 2.0], &[1.0, 3.0]).unwrap();
        assert!(
            (c - 1.4).abs() < 1e-12 && (se - 0.2).abs() < 1e-12,
            "{c} {se}"
        );
        assert!(fit_through_origin(&[], &[]).is_none());
    }
}
