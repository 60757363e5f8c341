//! What each run of a sweep gave (its summary and curves, read back) and
//! the statistics of each parameter point over its replicas.

use crate::commands::sweep::execute::{point_dir, status_of, Manifest, PointStatus};
use crate::io::run_dir::read_npy;
use crate::runner::read_summary;
use crate::stats::{mean_se, MeanSe};
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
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
    /// The stationarity verdict (`stationary`, `aging`, `too short to
    /// tell`), when the run gave one.
    pub stationarity: Option<String>,
    /// Wall seconds of the run.
    pub wall_seconds: Option<f64>,
    /// Why it failed.
    pub error: Option<String>,
    /// Q(t) and MSD (drift removed) with their lags, when written.
    pub curves: Option<[Vec<f64>; 3]>,
}

/// Reads point `k`'s run: a complete point's summary and curves; an error
/// names a file that is there but cannot be read.
pub(super) fn read_run(dir: &Path, m: &Manifest, k: usize) -> Result<RunRow> {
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
    r.stationarity = s.stationarity.map(|st| st.verdict);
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

pub(super) fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

pub(super) fn opt<T: std::fmt::Display>(x: Option<T>) -> String {
    x.map_or(String::new(), |v| v.to_string())
}

/// The per-point statistics over replicas.
#[derive(Clone, Debug, Default, Serialize)]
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
    /// Complete replicas whose verdict is `stationary`.
    pub stationary: usize,
    /// Complete replicas whose verdict is `aging`.
    pub aging: usize,
    /// Cycling events of the first complete replica (0: bare).
    pub events: Option<f64>,
    /// Replica-mean Q(t) and MSD (lag, Q, MSD) over complete replicas with
    /// the same lags.
    #[serde(skip)]
    pub curves: Option<[Vec<f64>; 3]>,
    /// Standard errors of the replica-mean Q(t) and MSD, when two or more
    /// replicas give them.
    #[serde(skip)]
    pub curves_se: Option<[Vec<f64>; 2]>,
}

impl PointRow {
    /// The replica-mean tau_alpha when every complete replica (at least
    /// one) reached it: a point with a lower bound among its replicas has
    /// no mean to place.
    pub fn resolved_tau_alpha(&self) -> Option<f64> {
        (self.complete > 0 && self.resolved == self.complete)
            .then(|| self.tau_alpha.as_ref().map(|m| m.mean))
            .flatten()
    }
}

pub(super) fn point_rows(runs: &[RunRow]) -> Vec<PointRow> {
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
            let verdicts = |v: &str| {
                done.iter()
                    .filter(|r| r.stationarity.as_deref() == Some(v))
                    .count()
            };
            let curves: Vec<&[Vec<f64>; 3]> =
                done.iter().filter_map(|r| r.curves.as_ref()).collect();
            let same_lags = curves
                .first()
                .filter(|c0| curves.iter().all(|c| c[0] == c0[0]));
            // Mean and standard error at each lag over the replicas, of
            // Q (j = 1) and of the MSD (j = 2).
            let column = |j: usize| -> (Vec<f64>, Vec<f64>) {
                (0..curves[0][0].len())
                    .map(|i| {
                        mean_se(&curves.iter().map(|c| c[j][i]).collect::<Vec<_>>())
                            .map_or((f64::NAN, f64::NAN), |m| (m.mean, m.se))
                    })
                    .unzip()
            };
            let stats = same_lags.map(|c0| (c0[0].clone(), column(1), column(2)));
            let mean_curves = stats
                .as_ref()
                .map(|(lag, q, m)| [lag.clone(), q.0.clone(), m.0.clone()]);
            let curves_se = stats
                .filter(|_| curves.len() >= 2)
                .map(|(_, q, m)| [q.1, m.1]);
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
                stationary: verdicts("stationary"),
                aging: verdicts("aging"),
                events: done.first().and_then(|r| r.events),
                curves: mean_curves,
                curves_se,
            }
        })
        .collect()
}
