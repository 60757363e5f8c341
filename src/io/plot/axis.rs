//! The axes of every figure: a linear or a logarithmic coordinate in the
//! quantity's own units (a log axis is ticked at the decades and labelled
//! 10ⁿ, with light grid lines at the 2-9 multiples, as a paper's figure
//! is), the range an axis takes from its data, and tick labels with as few
//! digits as the ticks need.

use crate::stats::trimmed;
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use std::ops::Range;

/// One axis's coordinate: `[lo, hi]` in the quantity's units, linear or
/// logarithmic (then `0 < lo < hi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Logarithmic.
    pub log: bool,
}

impl Scale {
    /// Where `v` falls along the axis, 0 at `lo` and 1 at `hi` (outside
    /// [0, 1] beyond the ends; a log axis puts non-positive values far
    /// below).
    pub fn fraction(&self, v: f64) -> f64 {
        if self.log {
            if v <= 0.0 {
                return -1e6;
            }
            (v / self.lo).ln() / (self.hi / self.lo).ln()
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// The value at fraction `f` of the axis (the inverse of
    /// [`Scale::fraction`]).
    pub fn at(&self, f: f64) -> f64 {
        if self.log {
            self.lo * (self.hi / self.lo).powf(f)
        } else {
            self.lo + f * (self.hi - self.lo)
        }
    }

    /// True when `v` can be drawn on this axis (finite; positive on a log
    /// axis).
    pub fn admits(&self, v: f64) -> bool {
        v.is_finite() && (!self.log || v > 0.0)
    }

    /// The scale spanning `values` (those the axis admits) with 5% room
    /// at each end (in log units on a log axis), or `fixed` when given. An
    /// axis with no value spans [0, 1] (a decade from 1 when log); a
    /// single value gets room around it.
    pub fn spanning(values: impl Iterator<Item = f64>, log: bool, fixed: Option<[f64; 2]>) -> Self {
        if let Some([lo, hi]) = fixed {
            return Scale { lo, hi, log };
        }
        let probe = Scale {
            lo: 1.0,
            hi: 10.0,
            log,
        };
        let (lo, hi) = values
            .filter(|&v| probe.admits(v))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() {
            return if log {
                probe
            } else {
                Scale {
                    lo: 0.0,
                    hi: 1.0,
                    log,
                }
            };
        }
        if log {
            let (l, h) = (lo.log10(), hi.log10());
            let pad = 0.05 * (h - l).max(0.2);
            Scale {
                lo: 10f64.powf(l - pad),
                hi: 10f64.powf(h + pad),
                log,
            }
        } else {
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.05 * lo.abs().max(1e-9)
            };
            Scale {
                lo: lo - pad,
                hi: hi + pad,
                log,
            }
        }
    }

    /// The spacing of the linear ticks (about eight across).
    fn step(&self) -> f64 {
        let k = RangedCoordf64::from(self.lo..self.hi).key_points(8usize);
        match k.as_slice() {
            [a, b, ..] => b - a,
            _ => (self.hi - self.lo).abs(),
        }
    }
}

impl Ranged for Scale {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let px = f64::from(limit.0) + self.fraction(*v) * f64::from(limit.1 - limit.0);
        // `as` saturates; far-off values stay far off.
        px.round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if self.log {
            log_ticks(
                self.lo,
                self.hi,
                hint.max_num_points(),
                hint.weight().allow_light_points(),
            )
        } else {
            RangedCoordf64::from(self.lo..self.hi).key_points(hint)
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Scale {
    fn format_ext(&self, v: &f64) -> String {
        if self.log {
            // With two or more decades in range the ticks are decades,
            // labelled as powers; a narrower axis is ticked at multiples,
            // all labelled plainly.
            let decades = (self.lo.log10().ceil() as i32..=self.hi.log10().floor() as i32).count();
            if decades >= 2 {
                log_label(*v)
            } else {
                plain_label(*v)
            }
        } else {
            linear_label(*v, self.step())
        }
    }
}

/// Ticks of a log axis from `lo` to `hi`, at most `max`: the decades when
/// two or more fall inside (every k-th when there are too many), with the
/// 2-9 multiples when `light` (grid lines, unlabelled) and they fit;
/// narrower ranges take the 1-2-5 multiples, then every multiple.
fn log_ticks(lo: f64, hi: f64, max: usize, light: bool) -> Vec<f64> {
    let max = max.max(2);
    let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let inside = |v: &f64| *v >= lo * (1.0 - 1e-12) && *v <= hi * (1.0 + 1e-12);
    let with = |mantissas: &[f64]| -> Vec<f64> {
        (first..=last)
            .flat_map(|e| mantissas.iter().map(move |m| m * 10f64.powi(e)))
            .filter(inside)
            .collect()
    };
    let decades = with(&[1.0]);
    if decades.len() >= 2 {
        if light {
            let all = with(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
            if all.len() <= max {
                return all;
            }
        }
        let every = decades.len().div_ceil(max);
        return decades.into_iter().step_by(every).collect();
    }
    for mantissas in [
        &[1.0, 2.0, 5.0][..],
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    ] {
        let ticks = with(mantissas);
        if ticks.len() >= 2 && ticks.len() <= max {
            return ticks;
        }
    }
    RangedCoordf64::from(lo..hi).key_points(max)
}

/// `n` in superscript digits (with a superscript minus).
pub fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let digits = n
        .unsigned_abs()
        .to_string()
        .chars()
        .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize])
        .collect::<String>();
    if n < 0 {
        format!("⁻{digits}")
    } else {
        digits
    }
}

/// A log-axis tick label: `10ⁿ` at a decade, `m×10ⁿ` between decades
/// (plain digits from 0.01 to 9999).
fn log_label(v: f64) -> String {
    if v <= 0.0 || !v.is_finite() {
        return String::new();
    }
    let e = v.log10();
    if (e - e.round()).abs() < 1e-9 {
        return format!("10{}", superscript(e.round() as i32));
    }
    plain_label(v)
}

/// A tick label of a narrow log axis: the value's digits (three
/// significant), `m×10ⁿ` outside 0.01-9999.
fn plain_label(v: f64) -> String {
    if v <= 0.0 || !v.is_finite() {
        return String::new();
    }
    let n = v.log10().floor() as i32;
    if (-2..=3).contains(&n) {
        return trimmed(v, (2 - n).max(0) as usize);
    }
    let m = v / 10f64.powi(n);
    format!("{}×10{}", trimmed(m, 2), superscript(n))
}

/// A linear tick label: the fewest decimals (up to eight) that give `v`
/// to within a millionth of the tick spacing `step`, so that neighbouring
/// ticks never read alike.
fn linear_label(v: f64, step: f64) -> String {
    let tolerance = if step > 0.0 && step.is_finite() {
        1e-6 * step
    } else {
        1e-9
    };
    let decimals = (0..=8)
        .find(|&d| {
            let p = 10f64.powi(d);
            ((v * p).round() / p - v).abs() <= tolerance
        })
        .unwrap_or(8) as usize;
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_axis_is_ticked_at_its_decades_and_labelled_as_powers() {
        let ticks = log_ticks(0.05, 2.0e4, 10, false);
        assert_eq!(ticks, vec![0.1, 1.0, 10.0, 100.0, 1000.0, 10000.0]);
        let labels: Vec<String> = ticks.iter().map(|&t| log_label(t)).collect();
        assert_eq!(labels, ["10⁻¹", "10⁰", "10¹", "10²", "10³", "10⁴"]);
        // Light lines add the multiples between the decades.
        let light = log_ticks(0.5, 20.0, 100, true);
        assert_eq!(light.first(), Some(&0.5));
        assert!(light.contains(&3.0) && light.contains(&20.0), "{light:?}");
        // Too many decades: every other one.
        assert_eq!(log_ticks(1.0, 1e9, 5, false).len(), 5);
    }

    #[test]
    fn a_narrow_log_axis_takes_multiples_within_its_decade() {
        let ticks = log_ticks(1.5, 9.0, 10, false);
        assert_eq!(ticks, vec![2.0, 5.0]);
        assert_eq!(log_label(2.0), "2");
        let narrow = Scale {
            lo: 0.7,
            hi: 8.0,
            log: true,
        };
        assert_eq!(narrow.format_ext(&1.0), "1");
        assert_eq!(narrow.format_ext(&5.0), "5");
        assert_eq!(log_label(2.0e5), "2×10⁵");
        assert_eq!(log_label(0.05), "0.05");
    }

    #[test]
    fn linear_labels_carry_the_digits_of_their_spacing() {
        assert_eq!(linear_label(0.30000000000000004, 0.1), "0.3");
        assert_eq!(linear_label(1500.0, 500.0), "1500");
        assert_eq!(linear_label(-0.0, 0.2), "0");
        // Ticks every 0.05 read 3.65 and 3.7, not 3.6 and 3.7 twice.
        assert_eq!(linear_label(3.65, 0.1), "3.65");
        assert_eq!(linear_label(3.7000000000000006, 0.05), "3.7");
        assert_eq!(trimmed(3.900, 3), "3.9");
    }

    #[test]
    fn a_span_pads_its_data_and_a_log_span_skips_what_it_cannot_draw() {
        let s = Scale::spanning([0.0, 10.0].into_iter(), false, None);
        assert_eq!((s.lo, s.hi), (-0.5, 10.5));
        let s = Scale::spanning([-1.0, 0.0, 1.0, 100.0].into_iter(), true, None);
        assert!((s.fraction(1.0) - 0.05 / 1.1).abs() < 1e-12, "{s:?}");
        assert!((s.at(s.fraction(7.0)) - 7.0).abs() < 1e-12);
        let fixed = Scale::spanning([5.0].into_iter(), false, Some([0.0, 1.0]));
        assert_eq!((fixed.lo, fixed.hi), (0.0, 1.0));
    }
}
