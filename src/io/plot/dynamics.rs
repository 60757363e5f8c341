//! The dynamics figures every run, replica set, comparison and sweep family
//! draws: the MSD on log-log axes, Q(t) on a fixed 0-1 axis over log t with
//! the 1/e line and each curve's tau_alpha marked, and (when asked) the
//! local exponent d log MSD / d log t on a fixed 0-2 axis (ballistic 2,
//! diffusive 1), with the replicas' standard errors as bands.

use super::{write_plot, Axis, Plot, Series, Style};
use crate::stats::local_exponent;
use anyhow::Result;
use plotters::style::RGBColor;
use std::path::PathBuf;

/// One curve of the dynamics figures, on its lags.
pub struct DynamicsCurve<'a> {
    /// Legend entry.
    pub label: String,
    /// Lags (or lags in units of a time scale; see [`DynamicsFigures`]).
    pub lag: &'a [f64],
    /// MSD at the lags.
    pub msd: &'a [f64],
    /// Q at the lags.
    pub overlap: &'a [f64],
    /// Standard errors of the MSD and of Q at the lags, drawn as bands.
    pub se: Option<[&'a [f64]; 2]>,
    /// Its tau_alpha (in the units of `lag`), marked on the Q figure.
    pub tau_alpha: Option<f64>,
    /// Its colour (the palette's next when `None`).
    pub colour: Option<RGBColor>,
    /// Drawn faint (a raw curve beneath its headline).
    pub faint: bool,
}

impl<'a> DynamicsCurve<'a> {
    /// A curve with no errors, marks or colour of its own.
    pub fn new(
        label: impl Into<String>,
        lag: &'a [f64],
        msd: &'a [f64],
        overlap: &'a [f64],
    ) -> Self {
        DynamicsCurve {
            label: label.into(),
            lag,
            msd,
            overlap,
            se: None,
            tau_alpha: None,
            colour: None,
            faint: false,
        }
    }
}

/// Where the dynamics figures go and what they say.
pub struct DynamicsFigures {
    /// The MSD figure's stem.
    pub msd: PathBuf,
    /// The Q(t) figure's stem.
    pub overlap: PathBuf,
    /// The local exponent figure's stem, when wanted.
    pub exponent: Option<PathBuf>,
    /// Titles of the MSD, Q and exponent figures.
    pub titles: [String; 3],
    /// The time axis's label (`time t`, or `t / τ_α0` for rescaled lags).
    pub time: String,
    /// A slope-one guide through the first curve's first point.
    pub slope_one: bool,
}

/// One curve's series in `colour` (no band for a faint curve).
fn series(
    c: &DynamicsCurve,
    points: Vec<(f64, f64)>,
    se: Option<&[f64]>,
    colour: RGBColor,
) -> Series {
    let style = if c.faint { Style::Faint } else { Style::Line };
    let mut s = Series::new(style, c.label.clone(), points).coloured(colour);
    if let (Some(se), false) = (se, c.faint) {
        s.errors = se.to_vec();
    }
    s
}

/// Writes the figures of `curves` (drawn in order: put a headline last).
pub fn write_dynamics_plots(figures: &DynamicsFigures, curves: &[DynamicsCurve]) -> Result<()> {
    let zip = |x: &[f64], y: &[f64]| -> Vec<(f64, f64)> {
        x.iter().copied().zip(y.iter().copied()).collect()
    };
    let mut msd: Vec<Series> = Vec::new();
    let mut overlap: Vec<Series> = Vec::new();
    let mut exponent: Vec<Series> = Vec::new();
    let mut taus: Vec<Series> = Vec::new();
    // Curves without their own colour take the palette's in order, the same
    // in every figure.
    let mut next = 0;
    for c in curves {
        let colour = c.colour.unwrap_or_else(|| {
            next += 1;
            super::PALETTE[(next - 1) % super::PALETTE.len()]
        });
        msd.push(series(c, zip(c.lag, c.msd), c.se.map(|s| s[0]), colour));
        overlap.push(series(c, zip(c.lag, c.overlap), c.se.map(|s| s[1]), colour));
        let (t, a) = local_exponent(c.lag, c.msd);
        exponent.push(series(c, zip(&t, &a), None, colour));
        if let (Some(tau), false) = (c.tau_alpha, c.faint) {
            let mut v = Series::new(Style::Vertical, "", vec![(tau, 0.0)]);
            v.colour = Some(colour);
            taus.push(v);
        }
    }
    if let Some(first) = taus.first_mut() {
        first.label = "τ_α (dotted)".into();
    }
    let lags = curves.first().map_or(&[][..], |c| c.lag);
    let across = |v: f64| -> Vec<(f64, f64)> {
        let positive: Vec<f64> = lags.iter().copied().filter(|t| *t > 0.0).collect();
        match (positive.first(), positive.last()) {
            (Some(&a), Some(&b)) => vec![(a, v), (b, v)],
            _ => Vec::new(),
        }
    };
    if figures.slope_one {
        if let Some(c) = curves.first() {
            let start = c
                .lag
                .iter()
                .zip(c.msd)
                .find(|(t, m)| **t > 0.0 && **m > 0.0);
            if let Some((&t0, &m0)) = start {
                let line = c
                    .lag
                    .iter()
                    .filter(|t| **t > 0.0)
                    .map(|&t| (t, m0 * t / t0))
                    .collect();
                msd.insert(0, Series::guide("∝ t", line));
            }
        }
    }
    overlap.insert(0, Series::guide("1/e", across((-1.0f64).exp())));
    overlap.extend(taus);
    let time = || Axis::log(figures.time.clone());
    write_plot(
        &figures.msd,
        &Plot {
            title: figures.titles[0].clone(),
            x: time(),
            y: Axis::log("mean square displacement ⟨d²⟩"),
            series: msd,
        },
    )?;
    write_plot(
        &figures.overlap,
        &Plot {
            title: figures.titles[1].clone(),
            x: time(),
            y: Axis::linear("self-overlap Q(t)").fixed(0.0, 1.05),
            series: overlap,
        },
    )?;
    if let Some(stem) = &figures.exponent {
        exponent.insert(0, Series::guide("diffusive, 1", across(1.0)));
        write_plot(
            stem,
            &Plot {
                title: figures.titles[2].clone(),
                x: time(),
                y: Axis::linear("local exponent d log⟨d²⟩ / d log t").fixed(0.0, 2.1),
                series: exponent,
            },
        )?;
    }
    Ok(())
}
