//! What several commands share: mean and standard error, the least-squares
//! line, the local exponent of a curve, and the seeds of replicas.

use crate::noise::{Purpose, Stream};
use rand::RngCore;
use serde::Serialize;

/// The seed of replica `r` (63 bits, so that TOML, whose integers are
/// signed 64-bit, can hold it in the replica's `scene.toml`).
pub fn replica_seed(seed: u64, r: u32) -> u64 {
    if r == 0 {
        seed
    } else {
        Stream::new(seed, 0, u64::from(r), Purpose::ReplicaSeed).next_u64() >> 1
    }
}

/// Local exponent `d ln MSD / d ln t` between consecutive lags, at their
/// geometric mean time: `(times, alpha)`.
pub fn local_exponent(lag: &[f64], msd: &[f64]) -> (Vec<f64>, Vec<f64>) {
    lag.windows(2)
        .zip(msd.windows(2))
        .filter(|(_, m)| m[0] > 0.0 && m[1] > 0.0)
        .map(|(t, m)| {
            (
                (t[0] * t[1]).sqrt(),
                (m[1] / m[0]).ln() / (t[1] / t[0]).ln(),
            )
        })
        .unzip()
}

/// Mean and standard error of the mean (0 for a single value).
#[derive(Clone, Debug, Serialize)]
pub struct MeanSe {
    /// Mean.
    pub mean: f64,
    /// Standard error of the mean.
    pub se: f64,
    /// Number of replicas that had the value.
    pub n: usize,
}

/// Mean and standard error of `values` (`None` when empty).
pub fn mean_se(values: &[f64]) -> Option<MeanSe> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let se = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64 / n as f64).sqrt()
    } else {
        0.0
    };
    Some(MeanSe { mean, se, n })
}

/// Least-squares slope and intercept of `y` against `x` (`None` for fewer
/// than two points or all `x` equal).
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// `x` for a reader: plain notation with 4 significant digits where that
/// reads (1e-3 <= |x| < 1e6: `69.90`, `0.004210`), scientific with 4
/// otherwise (`1.440e-6`); what the console and the notes print.
pub fn plain(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let decimals = (3 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// `v` with at most `decimals` decimals and no trailing zeros.
pub fn trimmed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// The two-sided tail of a standard normal deviate beyond `z`:
/// `P(|Z| > z) = erfc(z / sqrt 2)`, by the Chebyshev fit of Numerical
/// Recipes' `erfcc` (relative error below 1.2e-7 everywhere).
pub fn normal_two_sided_tail(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * x);
    let poly = -x * x - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    t * poly.exp()
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, as Numerical Recipes' `gammln`:
/// absolute error below 2e-10).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 6] = [
        76.180_091_729_471_46,
        -86.505_320_329_416_77,
        24.014_098_240_830_91,
        -1.231_739_572_450_155,
        0.120_865_097_386_617_9e-2,
        -0.539_523_938_495_3e-5,
    ];
    let tmp = x + 5.5 - (x + 0.5) * (x + 5.5).ln();
    let series = C
        .iter()
        .enumerate()
        .fold(1.000_000_000_190_015, |acc, (j, c)| {
            acc + c / (x + 1.0 + j as f64)
        });
    -tmp + (2.506_628_274_631_000_5 * series / x).ln()
}

/// The regularised incomplete beta function `I_x(a, b)` by its continued
/// fraction (modified Lentz), on the side where it converges fast.
fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    let fraction = |a: f64, b: f64, x: f64| {
        const TINY: f64 = 1e-300;
        let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
        let mut c = 1.0;
        let mut d = 1.0 - qab * x / qap;
        d = if d.abs() < TINY { TINY } else { d };
        d = 1.0 / d;
        let mut h = d;
        for m in 1..300 {
            let m = f64::from(m);
            let m2 = 2.0 * m;
            for aa in [
                m * (b - m) * x / ((qam + m2) * (a + m2)),
                -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
            ] {
                d = 1.0 + aa * d;
                d = if d.abs() < TINY { TINY } else { d };
                c = 1.0 + aa / c;
                c = if c.abs() < TINY { TINY } else { c };
                d = 1.0 / d;
                h *= d * c;
            }
            if (d * c - 1.0).abs() < 1e-15 {
                break;
            }
        }
        h
    };
    if x < (a + 1.0) / (a + b + 2.0) {
        front * fraction(a, b, x) / a
    } else {
        1.0 - front * fraction(b, a, 1.0 - x) / b
    }
}

/// The two-sided tail of Student's t with `df` degrees of freedom beyond
/// `t`: `P(|T| > t) = I_{df / (df + t^2)}(df / 2, 1 / 2)`.
pub fn student_two_sided_tail(t: f64, df: f64) -> f64 {
    if !t.is_finite() {
        return 0.0;
    }
    incomplete_beta(0.5 * df, 0.5, df / (df + t * t))
}

/// The value a Student t with `df` degrees of freedom exceeds (in
/// absolute value) as rarely as a standard normal exceeds `z`: the limit
/// that makes a t statistic from few blocks as strict as `z` standard
/// errors are for many (by bisection, to 1e-9 relative).
pub fn student_limit(z: f64, df: f64) -> f64 {
    let target = normal_two_sided_tail(z);
    let (mut lo, mut hi) = (z, z.max(1.0) * 1e6);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_two_sided_tail(mid, df) > target {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-9 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_plainly() {
        assert_eq!(plain(69.904), "69.90");
        assert_eq!(plain(39.8), "39.80");
        assert_eq!(plain(0.00421), "0.004210");
        assert_eq!(plain(1.44e-6), "1.440e-6");
        assert_eq!(plain(-12345.6), "-12346");
        assert_eq!(plain(2.5e7), "2.500e7");
        assert_eq!(plain(0.0), "0");
    }

    /// Tabulated values: the normal's two-sided 5% and 4-sigma tails;
    /// Student t's 5% points at 1, 4 and 30 degrees of freedom; the t limit
    /// approaches z as the degrees of freedom grow.
    #[test]
    fn normal_and_student_tails_match_their_tables() {
        assert!((normal_two_sided_tail(1.959_964) - 0.05).abs() < 1e-7);
        assert!((normal_two_sided_tail(4.0) / 6.334_248e-5 - 1.0).abs() < 1e-5);
        for (t, df) in [(12.706_2, 1.0), (2.776_45, 4.0), (2.042_27, 30.0)] {
            let p = student_two_sided_tail(t, df);
            assert!((p - 0.05).abs() < 1e-5, "t = {t}, df = {df}: {p}");
        }
        assert!((student_limit(1.959_964, 4.0) - 2.776_45).abs() < 1e-3);
        assert!((student_limit(4.0, 1e6) - 4.0).abs() < 1e-3);
        assert!(student_limit(4.0, 4.0) > 15.0);
    }
}
