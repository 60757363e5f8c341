//! `tissue sweep collect DIR`: one row per run (`table.csv`), the means
//! and standard errors per parameter point over replicas (`points.csv`),
//! maps of log10 tau_alpha and of the long-time MSD exponent over two axes,
//! Q(t) and MSD families along the first axis, and, for a sweep with a
//! `cycling.tau_delta` axis, the collapse tau_alpha / tau_alpha0 against
//! tau_delta / tau_alpha0 with the ansatz 1/tau_alpha = 1/tau_alpha0 +
//! C2/tau_delta fitted (`collapse.csv`, `collapse.json`).
//!
//! tau_alpha is never made up: a run whose Q(t) stayed above 1/e has an
//! empty `tau_alpha` and, in `tau_alpha_lower_bound`, the largest lag up to
//! which Q stayed above 1/e.

use super::execute::{point_dir, status_of, Manifest, PointStatus};
use crate::io::plot::{
    write_dynamics_plots, write_heatmap, write_heatmaps, write_plot, DynamicsCurve, HeatMap, Plot,
    Series,
};
use crate::io::run_dir::{read_npy, write_atomic, write_json};
use crate::runner::read_summary;
use crate::stats::{mean_se, MeanSe};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// What one run gave.
#[derive(Clone, Debug, Default)]
pub struct RunRow {
    /// The point's index and name.
    pub index: usize,
    /// Directory name.
    pub name: String,
    /// Axis values as written in the sweep.
    pub values: Vec<String>,
    /// Numeric axis values (NaN for text).
    pub numbers: Vec<f64>,
    /// Replica and seed.
    pub replica: u32,
    /// Seed.
    pub seed: u64,
    /// `complete`, `failed`, `unfinished` or `pending`.
    pub status: String,
    /// tau_alpha (drift removed) and raw, when reached.
    pub tau_alpha: Option<f64>,
    /// Raw tau_alpha.
    pub tau_alpha_raw: Option<f64>,
    /// The largest lag at which Q stayed above 1/e, when tau_alpha was not
    /// reached.
    pub tau_alpha_lower_bound: Option<f64>,
    /// D, long-time alpha, subdiffusive flag.
    pub diffusion: Option<f64>,
    /// Long-time alpha.
    pub long_time_alpha: Option<f64>,
    /// `long_time_alpha < 0.9`.
    pub subdiffusive: Option<bool>,
    /// tau_alpha D.
    pub tau_alpha_d: Option<f64>,
    /// Mean shape index at the end.
    pub mean_shape_index: Option<f64>,
    /// T1s per cell per time.
    pub t1_rate: Option<f64>,
    /// Cycling events per cell, when cycling.
    pub events_per_cell: Option<f64>,
    /// Cycling events (0: a bare run even with a `[cycling]` table).
    pub events: Option<f64>,
    /// Wall seconds of the run.
    pub wall_seconds: Option<f64>,
    /// Why it failed.
    pub error: Option<String>,
    /// Q(t) and MSD (drift removed) with their lags, when written.
    pub curves: Option<[Vec<f64>; 3]>,
}

/// Reads point `k`'s run: a complete point's summary and curves; an error
/// names a file that is there but cannot be read.
fn read_run(dir: &Path, m: &Manifest, k: usize) -> Result<RunRow> {
    let e = &m.points[k];
    let p = &e.point;
    let run = point_dir(dir, p);
    let (status, error) = status_of(&run)?;
    let mut r = RunRow {
        index: p.index,
        name: p.name.clone(),
        values: p.values.iter().map(|(_, v)| value_text(v)).collect(),
        numbers: p
            .values
            .iter()
            .map(|(_, v)| {
                v.as_float()
                    .or(v.as_integer().map(|i| i as f64))
                    .unwrap_or(f64::NAN)
            })
            .collect(),
        replica: p.replica,
        seed: p.seed,
        status: format!("{status:?}").to_lowercase(),
        error,
        ..Default::default()
    };
    if status != PointStatus::Complete {
        return Ok(r);
    }
    let Some(s) = read_summary(&run)? else {
        return Ok(r);
    };
    r.tau_alpha = s.tau_alpha;
    r.tau_alpha_raw = s.tau_alpha_raw;
    if let Some(d) = &s.diffusion_fit {
        r.diffusion = d.diffusion;
        r.long_time_alpha = d.long_time_alpha;
        r.subdiffusive = d.subdiffusive;
    }
    r.tau_alpha_d = s.tau_alpha_d;
    r.mean_shape_index = s.mean_shape_index;
    r.t1_rate = s.t1_rate;
    r.wall_seconds = s.wall_seconds;
    if let Some(events) = s.cycling.as_ref().and_then(|c| c.events) {
        r.events = Some(events);
        r.events_per_cell = s.n_cells.map(|n| events / n);
    }
    let obs = run.join("observables");
    if obs.join("lag.npy").exists() {
        let read = |name: &str| read_npy::<f64>(&obs.join(name)).map(|r| r.1);
        let (lag, q, msd) = (
            read("lag.npy")?,
            read("overlap_com_removed.npy")?,
            read("msd_com_removed.npy")?,
        );
        if q.len() != lag.len() || msd.len() != lag.len() {
            anyhow::bail!(
                "{}: lag.npy, overlap_com_removed.npy and msd_com_removed.npy differ in length",
                obs.display()
            );
        }
        if r.tau_alpha.is_none() {
            let e = (-1.0f64).exp();
            r.tau_alpha_lower_bound = lag
                .iter()
                .zip(&q)
                .take_while(|(_, q)| **q > e)
                .map(|(l, _)| *l)
                .last();
        }
        r.curves = Some([lag, q, msd]);
    }
    Ok(r)
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn opt<T: std::fmt::Display>(x: Option<T>) -> String {
    x.map_or(String::new(), |v| v.to_string())
}

/// The per-point statistics over replicas.
#[derive(Clone, Debug, Serialize)]
pub struct PointRow {
    /// Axis values.
    pub values: Vec<String>,
    /// Numeric axis values.
    #[serde(skip)]
    pub numbers: Vec<f64>,
    /// Replicas in the sweep, complete ones, and those that resolved
    /// tau_alpha.
    pub replicas: usize,
    /// Complete replicas.
    pub complete: usize,
    /// Replicas whose tau_alpha was reached.
    pub resolved: usize,
    /// Over the replicas that reached it.
    pub tau_alpha: Option<MeanSe>,
    /// The largest lower bound of the replicas that did not.
    pub tau_alpha_lower_bound: Option<f64>,
    /// Over the replicas with a fit.
    pub diffusion: Option<MeanSe>,
    /// Over the replicas with a fit.
    pub long_time_alpha: Option<MeanSe>,
    /// Over complete replicas.
    pub mean_shape_index: Option<MeanSe>,
    /// Over complete replicas.
    pub t1_rate: Option<MeanSe>,
    /// Cycling events of the first complete replica (0: bare).
    pub events: Option<f64>,
    /// Replica-mean Q(t) and MSD (lag, Q, MSD) over complete replicas with
    /// the same lags.
    #[serde(skip)]
    pub curves: Option<[Vec<f64>; 3]>,
}

fn point_rows(runs: &[RunRow]) -> Vec<PointRow> {
    let mut groups: BTreeMap<usize, Vec<&RunRow>> = BTreeMap::new();
    let mut order: Vec<Vec<String>> = Vec::new();
    for r in runs {
        let k = match order.iter().position(|v| *v == r.values) {
            Some(k) => k,
            None => {
                order.push(r.values.clone());
                order.len() - 1
            }
        };
        groups.entry(k).or_default().push(r);
    }
    groups
        .into_values()
        .map(|g| {
            let done: Vec<&&RunRow> = g.iter().filter(|r| r.status == "complete").collect();
            let stat = |f: &dyn Fn(&RunRow) -> Option<f64>| {
                mean_se(&done.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
            };
            let curves: Vec<&[Vec<f64>; 3]> =
                done.iter().filter_map(|r| r.curves.as_ref()).collect();
            let mean_curves = curves.first().and_then(|c0| {
                let same = curves.iter().all(|c| c[0] == c0[0]);
                same.then(|| {
                    let n = curves.len() as f64;
                    let avg = |j: usize| {
                        (0..c0[0].len())
                            .map(|i| curves.iter().map(|c| c[j][i]).sum::<f64>() / n)
                            .collect()
                    };
                    [c0[0].clone(), avg(1), avg(2)]
                })
            });
            PointRow {
                values: g[0].values.clone(),
                numbers: g[0].numbers.clone(),
                replicas: g.len(),
                complete: done.len(),
                resolved: done.iter().filter(|r| r.tau_alpha.is_some()).count(),
                tau_alpha: stat(&|r| r.tau_alpha),
                tau_alpha_lower_bound: done
                    .iter()
                    .filter_map(|r| r.tau_alpha_lower_bound)
                    .reduce(f64::max),
                diffusion: stat(&|r| r.diffusion),
                long_time_alpha: stat(&|r| r.long_time_alpha),
                mean_shape_index: stat(&|r| r.mean_shape_index),
                t1_rate: stat(&|r| r.t1_rate),
                events: done.first().and_then(|r| r.events),
                curves: mean_curves,
            }
        })
        .collect()
}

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
struct CollapsePoint {
    group: String,
    tau_delta: f64,
    tau_alpha: f64,
    tau_alpha0: f64,
    x: f64,
    y: f64,
    c2_of_point: f64,
    ansatz_pooled: f64,
    residual: f64,
}

/// A group of the collapse: its bare tau_alpha0, and `(tau_delta,
/// tau_alpha)` of its points with cycling.
type Group = (Option<f64>, Vec<(f64, f64)>);

/// The collapse of the points with cycling against their group's bare
/// tau_alpha0 (points of the group without cycling events).
fn collapse(keys: &[String], points: &[PointRow]) -> Option<(Vec<C2Fit>, Vec<CollapsePoint>)> {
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
        let Some(tau) = p
            .tau_alpha
            .as_ref()
            .filter(|_| p.resolved == p.complete && p.complete > 0)
        else {
            continue;
        };
        let g = groups.entry(group_of(p)).or_default();
        if p.events == Some(0.0) {
            g.0 = Some(tau.mean);
        } else {
            g.1.push((p.numbers[td], tau.mean));
        }
    }
    let mut fits = Vec::new();
    let mut rows = Vec::new();
    let (mut pu, mut pv) = (Vec::new(), Vec::new());
    for (name, (tau0, pts)) in &groups {
        let Some(tau0) = *tau0 else { continue };
        let u: Vec<f64> = pts.iter().map(|(d, _)| 1.0 / d).collect();
        let v: Vec<f64> = pts.iter().map(|(_, t)| 1.0 / t - 1.0 / tau0).collect();
        if let Some((c2, se)) = fit_through_origin(&u, &v) {
            fits.push(C2Fit {
                group: name.clone(),
                c2,
                c2_se: se,
                points: u.len(),
            });
        }
        for &(d, t) in pts {
            rows.push(CollapsePoint {
                group: name.clone(),
                tau_delta: d,
                tau_alpha: t,
                tau_alpha0: tau0,
                x: d / tau0,
                y: t / tau0,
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

/// A column of a CSV table: its header and its cell of a row (a header
/// with a comma names two cells, written together).
struct Column<R> {
    header: &'static str,
    cell: fn(&R) -> String,
}

/// A row of a table that starts with the sweep's axis values.
trait Row {
    /// The axis values as written in the sweep.
    fn axis_values(&self) -> &[String];
}

impl Row for RunRow {
    fn axis_values(&self) -> &[String] {
        &self.values
    }
}

impl Row for PointRow {
    fn axis_values(&self) -> &[String] {
        &self.values
    }
}

/// `table.csv`'s columns before the axes.
const RUN_LEAD: &[Column<RunRow>] = &[
    Column {
        header: "index",
        cell: |r| r.index.to_string(),
    },
    Column {
        header: "name",
        cell: |r| r.name.clone(),
    },
];

/// `table.csv`'s columns after the axes.
const RUN_COLUMNS: &[Column<RunRow>] = &[
    Column {
        header: "replica",
        cell: |r| r.replica.to_string(),
    },
    Column {
        header: "seed",
        cell: |r| r.seed.to_string(),
    },
    Column {
        header: "status",
        cell: |r| r.status.clone(),
    },
    Column {
        header: "tau_alpha",
        cell: |r| opt(r.tau_alpha),
    },
    Column {
        header: "tau_alpha_raw",
        cell: |r| opt(r.tau_alpha_raw),
    },
    Column {
        header: "tau_alpha_lower_bound",
        cell: |r| opt(r.tau_alpha_lower_bound),
    },
    Column {
        header: "diffusion",
        cell: |r| opt(r.diffusion),
    },
    Column {
        header: "long_time_alpha",
        cell: |r| opt(r.long_time_alpha),
    },
    Column {
        header: "subdiffusive",
        cell: |r| opt(r.subdiffusive),
    },
    Column {
        header: "tau_alpha_d",
        cell: |r| opt(r.tau_alpha_d),
    },
    Column {
        header: "mean_shape_index",
        cell: |r| opt(r.mean_shape_index),
    },
    Column {
        header: "t1_rate",
        cell: |r| opt(r.t1_rate),
    },
    Column {
        header: "events_per_cell",
        cell: |r| opt(r.events_per_cell),
    },
    Column {
        header: "wall_seconds",
        cell: |r| opt(r.wall_seconds),
    },
    Column {
        header: "error",
        cell: |r| r.error.as_deref().unwrap_or("").replace([',', '\n'], ";"),
    },
];

/// `mean,se`, or two empty cells.
fn mean_se_cells(x: &Option<MeanSe>) -> String {
    x.as_ref()
        .map_or(",".to_string(), |m| format!("{},{}", m.mean, m.se))
}

/// `points.csv`'s columns after the axes.
const POINT_COLUMNS: &[Column<PointRow>] = &[
    Column {
        header: "replicas",
        cell: |q| q.replicas.to_string(),
    },
    Column {
        header: "complete",
        cell: |q| q.complete.to_string(),
    },
    Column {
        header: "resolved",
        cell: |q| q.resolved.to_string(),
    },
    Column {
        header: "tau_alpha_mean,tau_alpha_se",
        cell: |q| mean_se_cells(&q.tau_alpha),
    },
    Column {
        header: "tau_alpha_lower_bound",
        cell: |q| opt(q.tau_alpha_lower_bound),
    },
    Column {
        header: "diffusion_mean,diffusion_se",
        cell: |q| mean_se_cells(&q.diffusion),
    },
    Column {
        header: "long_time_alpha_mean,long_time_alpha_se",
        cell: |q| mean_se_cells(&q.long_time_alpha),
    },
    Column {
        header: "mean_shape_index_mean,mean_shape_index_se",
        cell: |q| mean_se_cells(&q.mean_shape_index),
    },
    Column {
        header: "t1_rate_mean,t1_rate_se",
        cell: |q| mean_se_cells(&q.t1_rate),
    },
];

/// A CSV table: the `lead` columns, one per axis (`keys`), then `columns`,
/// a row each.
fn csv<R: Row>(keys: &[String], lead: &[Column<R>], columns: &[Column<R>], rows: &[R]) -> String {
    let header: Vec<&str> = lead
        .iter()
        .map(|c| c.header)
        .chain(keys.iter().map(String::as_str))
        .chain(columns.iter().map(|c| c.header))
        .collect();
    let mut t = header.join(",") + "\n";
    for r in rows {
        let cells: Vec<String> = lead
            .iter()
            .map(|c| (c.cell)(r))
            .chain(r.axis_values().iter().cloned())
            .chain(columns.iter().map(|c| (c.cell)(r)))
            .collect();
        t.push_str(&cells.join(","));
        t.push('\n');
    }
    t
}

/// Writes the tables and figures of the sweep in `dir`; returns a short
/// report.
pub fn collect(dir: &Path) -> Result<String> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{} is not a sweep directory (no manifest.json)",
            dir.display()
        )
    })?;
    let m: Manifest = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a sweep manifest", path.display()))?;
    if m.points.is_empty() {
        bail!("{}: the sweep has no points", dir.display());
    }
    let runs: Vec<RunRow> = (0..m.points.len())
        .map(|k| read_run(dir, &m, k))
        .collect::<Result<_>>()?;
    write_atomic(
        &dir.join("table.csv"),
        csv(&m.keys, RUN_LEAD, RUN_COLUMNS, &runs).as_bytes(),
    )?;
    let points = point_rows(&runs);
    let p = csv(&m.keys, &[], POINT_COLUMNS, &points);
    write_atomic(&dir.join("points.csv"), p.as_bytes())?;
    // The figures are collect's own: made anew, none left from an earlier
    // collect of fewer points.
    let plots = dir.join("plots");
    if plots.exists() {
        std::fs::remove_dir_all(&plots)?;
    }
    std::fs::create_dir_all(&plots)?;
    write_maps(&plots, &m.keys, &points)?;
    write_families(&plots, &m.keys, &points)?;
    let mut report = format!(
        "{} runs ({} complete, {} failed) at {} parameter points; {} of the complete runs resolved tau_alpha\n",
        runs.len(),
        runs.iter().filter(|r| r.status == "complete").count(),
        runs.iter().filter(|r| r.status == "failed").count(),
        points.len(),
        runs.iter().filter(|r| r.tau_alpha.is_some()).count()
    );
    if let Some((fits, rows)) = collapse(&m.keys, &points) {
        let mut c = String::from(
            "group,tau_delta,tau_alpha,tau_alpha0,x,y,c2_of_point,ansatz_pooled,residual\n",
        );
        for r in &rows {
            writeln!(
                c,
                "{},{},{},{},{},{},{},{},{}",
                r.group,
                r.tau_delta,
                r.tau_alpha,
                r.tau_alpha0,
                r.x,
                r.y,
                r.c2_of_point,
                r.ansatz_pooled,
                r.residual
            )?;
        }
        write_atomic(&dir.join("collapse.csv"), c.as_bytes())?;
        write_json(&dir.join("collapse.json"), &fits)?;
        for f in &fits {
            writeln!(
                report,
                "C2 ({}): {:.4} +- {:.4} over {} points",
                f.group, f.c2, f.c2_se, f.points
            )?;
        }
        write_collapse(&plots, &fits, &rows)?;
    }
    Ok(report)
}

/// Indices of the first two axes whose values are all numbers, with more
/// than one value each.
fn map_axes(points: &[PointRow]) -> Option<(usize, usize)> {
    let n = points.first()?.numbers.len();
    let numeric: Vec<usize> = (0..n)
        .filter(|&i| {
            points.iter().all(|p| p.numbers[i].is_finite())
                && points.iter().any(|p| p.numbers[i] != points[0].numbers[i])
        })
        .collect();
    Some((*numeric.first()?, *numeric.get(1)?))
}

/// The points grouped by the values of every axis but `skip`, with the
/// group's label (`-key=value...`, empty for one group).
fn slices<'a>(
    keys: &[String],
    points: &'a [PointRow],
    skip: &[usize],
) -> Vec<(String, Vec<&'a PointRow>)> {
    let mut out: Vec<(String, Vec<&PointRow>)> = Vec::new();
    for p in points {
        let label: String = keys
            .iter()
            .zip(&p.values)
            .enumerate()
            .filter(|(i, _)| !skip.contains(i))
            .map(|(_, (k, v))| format!("-{}={v}", k.rsplit('.').next().unwrap_or(k)))
            .collect();
        match out.iter_mut().find(|(l, _)| *l == label) {
            Some((_, g)) => g.push(p),
            None => out.push((label, vec![p])),
        }
    }
    out
}

fn write_maps(plots: &Path, keys: &[String], points: &[PointRow]) -> Result<()> {
    let Some((ix, iy)) = map_axes(points) else {
        return Ok(());
    };
    let groups = slices(keys, points, &[ix, iy]);
    let (mut tau_maps, mut alpha_maps) = (Vec::new(), Vec::new());
    for (label, group) in &groups {
        let mut xs: Vec<f64> = group.iter().map(|p| p.numbers[ix]).collect();
        let mut ys: Vec<f64> = group.iter().map(|p| p.numbers[iy]).collect();
        for v in [&mut xs, &mut ys] {
            v.sort_by(f64::total_cmp);
            v.dedup();
        }
        let cell = |x: f64, y: f64| {
            group
                .iter()
                .find(|p| p.numbers[ix] == x && p.numbers[iy] == y)
        };
        let mut tau = Vec::new();
        let mut alpha = Vec::new();
        let mut marks = Vec::new();
        for &y in &ys {
            for &x in &xs {
                let p = cell(x, y);
                let unresolved = p.is_some_and(|p| p.resolved < p.complete || p.complete == 0);
                let t = p.and_then(|p| {
                    p.tau_alpha
                        .as_ref()
                        .map(|m| m.mean)
                        .or(p.tau_alpha_lower_bound)
                });
                tau.push(t.filter(|t| *t > 0.0).map(f64::log10));
                marks.push(unresolved);
                alpha.push(
                    p.filter(|p| p.resolved > 0)
                        .and_then(|p| p.long_time_alpha.as_ref().map(|m| m.mean)),
                );
            }
        }
        // An axis spanning more than a decade of positive values is drawn in
        // log10 (a logspace axis).
        let logged = |v: &mut Vec<f64>, key: &String| {
            let (lo, hi) = (v[0], v[v.len() - 1]);
            if lo > 0.0 && hi / lo > 10.0 {
                v.iter_mut().for_each(|x| *x = x.log10());
                format!("log10 {key}")
            } else {
                key.clone()
            }
        };
        let (xl, yl) = (logged(&mut xs, &keys[ix]), logged(&mut ys, &keys[iy]));
        let tau_map = HeatMap {
            title: format!("log10 tau_alpha{label} (x: not resolved, colour: lower bound)"),
            x_label: xl.clone(),
            y_label: yl.clone(),
            xs: xs.clone(),
            ys: ys.clone(),
            values: tau,
            marks: marks.clone(),
        };
        let alpha_map = HeatMap {
            title: format!("long-time MSD exponent{label} (blank: tau_alpha not resolved)"),
            x_label: xl,
            y_label: yl,
            xs,
            ys,
            values: alpha,
            marks: vec![false; marks.len()],
        };
        write_heatmap(&plots.join(format!("tau_alpha_map{label}")), &tau_map)?;
        write_heatmap(&plots.join(format!("alpha_map{label}")), &alpha_map)?;
        tau_maps.push(tau_map);
        alpha_maps.push(alpha_map);
    }
    // The slices side by side (for example the AVM beside the SPV on a
    // model.kind axis), when there are a few.
    if (2..=4).contains(&groups.len()) {
        write_heatmaps(&plots.join("tau_alpha_maps"), &tau_maps)?;
        write_heatmaps(&plots.join("alpha_maps"), &alpha_maps)?;
    }
    Ok(())
}

fn write_families(plots: &Path, keys: &[String], points: &[PointRow]) -> Result<()> {
    if keys.is_empty() {
        return Ok(());
    }
    for (label, group) in slices(keys, points, &[0]) {
        let curves: Vec<DynamicsCurve> = group
            .iter()
            .filter_map(|p| {
                let [lag, q, msd] = p.curves.as_ref()?;
                Some(DynamicsCurve {
                    label: format!("{} = {}", keys[0], p.values[0]),
                    lag,
                    msd,
                    overlap: q,
                })
            })
            .collect();
        if curves.is_empty() {
            continue;
        }
        write_dynamics_plots(
            &plots.join(format!("msd_family{label}")),
            &plots.join(format!("overlap_family{label}")),
            [
                &format!("MSD, drift removed{label}"),
                &format!("Q(t), drift removed{label}"),
            ],
            &curves,
            false,
        )?;
    }
    Ok(())
}

fn write_collapse(plots: &Path, fits: &[C2Fit], rows: &[CollapsePoint]) -> Result<()> {
    let pooled = fits.last().map_or(f64::NAN, |f| f.c2);
    let mut series: Vec<Series> = Vec::new();
    for f in fits.iter().filter(|f| f.group != "pooled") {
        let mut pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.group == f.group && r.x > 0.0 && r.y > 0.0)
            .map(|r| (r.x.log10(), r.y.log10()))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        series.push(Series {
            label: format!("{} (C2 = {:.2})", f.group, f.c2),
            points: pts,
            guide: false,
        });
    }
    let (lo, hi) = rows
        .iter()
        .filter(|r| r.x > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r.x), b.max(r.x))
        });
    if lo.is_finite() && pooled.is_finite() {
        let n = 50;
        let curve = (0..=n)
            .map(|i| {
                let x = (lo.ln() + (hi / lo).ln() * f64::from(i) / f64::from(n)).exp();
                (x.log10(), (x / (x + pooled)).log10())
            })
            .collect();
        series.push(Series {
            label: format!("x / (x + C2), C2 = {pooled:.2}"),
            points: curve,
            guide: true,
        });
    }
    write_plot(
        &plots.join("collapse"),
        &Plot {
            title: "tau_alpha / tau_alpha0 against tau_delta / tau_alpha0".into(),
            x_label: "log10 tau_delta / tau_alpha0".into(),
            y_label: "log10 tau_alpha / tau_alpha0".into(),
            series,
        },
    )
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
