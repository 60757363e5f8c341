//! `tissue sweep collect DIR`: one row per run (`table.csv`), the means
//! and standard errors per parameter point over replicas (`points.csv`),
//! maps of tau_alpha and of the long-time MSD exponent over two axes,
//! Q(t), MSD and local-exponent families along the first axis, and, for a sweep with a
//! `cycling.tau_delta` axis, the collapse tau_alpha / tau_alpha0 against
//! tau_delta / tau_alpha0 with the ansatz 1/tau_alpha = 1/tau_alpha0 +
//! C2/tau_delta fitted (`collapse.csv`, `collapse.json`); for a sweep with a
//! `model.s0` axis and a text axis (`model.kind`), the s0 at which each
//! model reaches given tau_alpha0 (`iso_tau.csv`), the long-time exponent
//! against tau_alpha0, and the models' dynamics at matched tau_alpha0
//! against t / tau_alpha0 (`plots/matched_*`).
//!
//! tau_alpha is never made up: a run whose Q(t) stayed above 1/e has an
//! empty `tau_alpha` and, in `tau_alpha_lower_bound`, the largest lag up to
//! which Q stayed above 1/e.

mod collapse;
mod figures;
mod iso_tau;
mod matched;
mod rows;
mod tables;

use super::execute::Manifest;
use crate::io::run_dir::{write_atomic, write_json};
use anyhow::{bail, Result};
use collapse::collapse;
use figures::{write_alpha_against_tau, write_collapse, write_families, write_maps};
use iso_tau::{iso_tau, iso_tau_csv};
use matched::write_matched;
use rows::{point_rows, read_run, RunRow};
use std::fmt::Write as _;
use std::path::Path;
use tables::{csv, POINT_COLUMNS, RUN_COLUMNS, RUN_LEAD};

/// Writes the tables and figures of the sweep in `dir`; returns a short
/// report.
pub fn collect(dir: &Path) -> Result<String> {
    let m = Manifest::read(dir)?;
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
    if let Some(rows) = iso_tau(&m.keys, &points) {
        write_atomic(&dir.join("iso_tau.csv"), &iso_tau_csv(&rows)?)?;
        write_alpha_against_tau(&plots, &m.keys, &points)?;
        let matched = write_matched(&plots, &m.keys, &points)?;
        if matched > 0 {
            writeln!(
                report,
                "plots/matched_*: the models' dynamics at {matched} matched tau_alpha0"
            )?;
        }
        writeln!(
            report,
            "iso_tau.csv: the s0 of {} (group, tau_alpha0) pairs",
            rows.len()
        )?;
    }
    if let Some((fits, rows)) = collapse(&m.keys, &points) {
        let mut c = ::csv::Writer::from_writer(Vec::new());
        for r in &rows {
            c.serialize(r)?;
        }
        write_atomic(&dir.join("collapse.csv"), &c.into_inner()?)?;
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
