//! The binned displacement field of one event kind over its realisations:
//! radial and angular bins, the Cartesian map, and the far-field plateau and
//! cycling-diffusion terms that follow from them.

use super::realise::Realisation;
use tissue_models::Vec2;

/// Per-bin sums over realisations.
#[derive(Clone, Debug)]
pub struct Field {
    bin_width: f64,
    angle_bins: usize,
    radial_bins: usize,
    count: Vec<u64>,
    sum: Vec<Vec2>,
    sum_sq: Vec<f64>,
    /// Per radial bin: count and sum of `u_i . r_hat`.
    radial_count: Vec<u64>,
    radial_sum: Vec<f64>,
    /// The Cartesian map: spacing, cells per side, count and sum per cell
    /// (row-major from the lowest y).
    map_spacing: f64,
    map_side: usize,
    map_count: Vec<u64>,
    map_sum: Vec<Vec2>,
}

impl Field {
    /// Empty bins out to `r_max`, and an empty map of spacing `map_spacing`
    /// over the square of half side `r_max`.
    pub fn new(r_max: f64, bin_width: f64, angle_bins: usize, map_spacing: f64) -> Self {
        let radial_bins = ((r_max / bin_width).floor() as usize).max(1);
        let n = radial_bins * angle_bins;
        let map_side = ((2.0 * r_max / map_spacing).floor() as usize).max(1);
        Self {
            map_spacing,
            map_side,
            map_count: vec![0; map_side * map_side],
            map_sum: vec![Vec2::zeros(); map_side * map_side],
            bin_width,
            angle_bins,
            radial_bins,
            count: vec![0; n],
            sum: vec![Vec2::zeros(); n],
            sum_sq: vec![0.0; n],
            radial_count: vec![0; radial_bins],
            radial_sum: vec![0.0; radial_bins],
        }
    }

    /// Adds one cell at `rel` (event frame) that moved `disp`; cells beyond
    /// the last bin are not counted.
    pub fn add(&mut self, rel: Vec2, disp: Vec2) {
        let extent = 0.5 * self.map_side as f64 * self.map_spacing;
        let cell = |x: f64| ((x + extent) / self.map_spacing).floor();
        let (ix, iy) = (cell(rel.x), cell(rel.y));
        let side = self.map_side as f64;
        if (0.0..side).contains(&ix) && (0.0..side).contains(&iy) {
            let m = iy as usize * self.map_side + ix as usize;
            self.map_count[m] += 1;
            self.map_sum[m] += disp;
        }
        let r = rel.norm();
        let i = (r / self.bin_width) as usize;
        if i >= self.radial_bins {
            return;
        }
        let theta = rel.y.atan2(rel.x).rem_euclid(std::f64::consts::TAU);
        let j = ((theta / std::f64::consts::TAU * self.angle_bins as f64) as usize)
            .min(self.angle_bins - 1);
        let b = i * self.angle_bins + j;
        self.count[b] += 1;
        self.sum[b] += disp;
        self.sum_sq[b] += disp.norm_squared();
        if r > 0.0 {
            self.radial_count[i] += 1;
            self.radial_sum[i] += disp.dot(&rel) / r;
        }
    }

    /// Adds every cell of a realisation.
    pub fn add_realisation(&mut self, r: &Realisation) {
        for (&rel, &disp) in r.rel.iter().zip(&r.disp) {
            self.add(rel, disp);
        }
    }

    /// Means, variances, profiles and the diffusion prediction for a box of
    /// area `box_area` holding `n_cells` cells; far field beyond `far_from`.
    pub fn finish(&self, box_area: f64, n_cells: f64, far_from: f64) -> FieldReport {
        let (nr, nt, h) = (self.radial_bins, self.angle_bins, self.bin_width);
        let mut mean = vec![[f64::NAN; 2]; nr * nt];
        let mut w2 = vec![f64::NAN; nr * nt];
        for b in 0..nr * nt {
            let n = self.count[b];
            if n >= 1 {
                let m = self.sum[b] / n as f64;
                mean[b] = [m.x, m.y];
            }
            if n >= 2 {
                let m = self.sum[b] / n as f64;
                w2[b] = (self.sum_sq[b] - n as f64 * m.norm_squared()) / (n as f64 - 1.0);
            }
        }
        let centre = |i: usize| (i as f64 + 0.5) * h;
        let weighted = |i: usize, f: &dyn Fn(usize) -> f64| {
            let (mut s, mut c) = (0.0, 0u64);
            for b in i * nt..(i + 1) * nt {
                if self.count[b] >= 2 {
                    s += self.count[b] as f64 * f(b);
                    c += self.count[b];
                }
            }
            (c > 0).then(|| s / c as f64)
        };
        let u_abs: Vec<f64> = (0..nr)
            .map(|i| {
                weighted(i, &|b| (mean[b][0].powi(2) + mean[b][1].powi(2)).sqrt())
                    .unwrap_or(f64::NAN)
            })
            .collect();
        let w2_r: Vec<f64> = (0..nr)
            .map(|i| weighted(i, &|b| w2[b]).unwrap_or(f64::NAN))
            .collect();
        let u_radial: Vec<f64> = (0..nr)
            .map(|i| {
                if self.radial_count[i] > 0 {
                    self.radial_sum[i] / self.radial_count[i] as f64
                } else {
                    f64::NAN
                }
            })
            .collect();
        let (mut far_sum, mut far_count) = (0.0, 0u64);
        let first_far = (0..nr).find(|&i| centre(i) >= far_from).unwrap_or(nr);
        for (&n, &w) in self.count[first_far * nt..]
            .iter()
            .zip(&w2[first_far * nt..])
        {
            if n >= 2 {
                far_sum += n as f64 * w;
                far_count += n;
            }
        }
        let w2_far = (far_count > 0).then(|| far_sum / far_count as f64);
        let du2: Vec<f64> = w2_r
            .iter()
            .map(|w| w - w2_far.unwrap_or(f64::NAN))
            .collect();
        // Spatial averages over the binned disc (annular sectors).
        let (mut d2_mean, mut d2_fluc) = (0.0, 0.0);
        for i in 0..nr {
            let area = std::f64::consts::PI
                * (((i + 1) as f64 * h).powi(2) - (i as f64 * h).powi(2))
                / nt as f64;
            for b in i * nt..(i + 1) * nt {
                let n = self.count[b];
                if n >= 2 {
                    let m2 = mean[b][0].powi(2) + mean[b][1].powi(2);
                    d2_mean += area * (m2 - w2[b] / n as f64);
                    if let Some(far) = w2_far {
                        d2_fluc += area * (w2[b] - far);
                    }
                }
            }
        }
        d2_mean /= box_area;
        d2_fluc /= box_area;
        let side = self.map_side;
        let extent = 0.5 * side as f64 * self.map_spacing;
        let map_mean = self
            .map_sum
            .iter()
            .zip(&self.map_count)
            .map(|(s, &n)| {
                if n > 0 {
                    [s.x / n as f64, s.y / n as f64]
                } else {
                    [f64::NAN; 2]
                }
            })
            .collect();
        FieldReport {
            map_spacing: self.map_spacing,
            map_x: (0..side)
                .map(|i| -extent + (i as f64 + 0.5) * self.map_spacing)
                .collect(),
            map_count: self.map_count.clone(),
            map_mean,
            r: (0..nr).map(centre).collect(),
            radial_bins: nr,
            angle_bins: nt,
            count: self.count.clone(),
            mean,
            w2,
            u_abs,
            u_radial,
            w2_r,
            du2,
            w2_far,
            d2_mean,
            d2_fluc: w2_far.map(|_| d2_fluc),
            d_tau_mean: 0.25 * n_cells * d2_mean,
            d_tau_fluc: w2_far.map(|_| 0.25 * n_cells * d2_fluc),
        }
    }
}

/// The binned field of one event kind and what follows from it.
#[derive(Clone, Debug)]
pub struct FieldReport {
    /// Side of a map cell.
    pub map_spacing: f64,
    /// Centres of the map's cells along x (and y).
    pub map_x: Vec<f64>,
    /// Cells per map cell (row-major from the lowest y).
    pub map_count: Vec<u64>,
    /// Mean displacement per map cell (NaN when empty).
    pub map_mean: Vec<[f64; 2]>,
    /// Radial bin centres.
    pub r: Vec<f64>,
    /// Number of radial bins.
    pub radial_bins: usize,
    /// Number of sectors.
    pub angle_bins: usize,
    /// Cells per bin (radial-major).
    pub count: Vec<u64>,
    /// Mean displacement per bin (NaN when empty).
    pub mean: Vec<[f64; 2]>,
    /// Displacement variance per bin (NaN below two cells).
    pub w2: Vec<f64>,
    /// `|u|(r)`.
    pub u_abs: Vec<f64>,
    /// `u_r(r)`, signed (> 0 away from the event).
    pub u_radial: Vec<f64>,
    /// `w^2(r)`.
    pub w2_r: Vec<f64>,
    /// `du^2(r) = w^2(r) - w^2(far)`.
    pub du2: Vec<f64>,
    /// The far-field plateau.
    pub w2_far: Option<f64>,
    /// `<d^2>` of the mean field.
    pub d2_mean: f64,
    /// `<d^2>` of the fluctuating field.
    pub d2_fluc: Option<f64>,
    /// `D tau_delta = N <d^2> / 4` of the mean field.
    pub d_tau_mean: f64,
    /// The same of the fluctuating field.
    pub d_tau_fluc: Option<f64>,
}

/// The first bin with a value (cells in it).
pub fn first_filled(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic radial field u = A r_hat / r on r in [0.5, 5]: u_r(r) r
    /// is A in every bin (to the bin's spread in 1/r), |u|(r) is shorter by
    /// a sector's sin(x)/x, and <d^2>_mean is the analytic
    /// (1/A_box) int 2 pi r (A/r)^2 dr = 2 pi A^2 ln 10 / A_box times that
    /// factor squared, to the bins' discretisation (3%).
    #[test]
    fn radial_one_over_r_field() {
        let (a, h, r_max) = (0.3, 0.25, 5.0);
        let mut f = Field::new(r_max, h, 8, 1.0);
        // A polar grid: 360 radii, 16 angles per sector.
        for k in 0..360 {
            let r = 0.5 + (k as f64 + 0.5) * 4.5 / 360.0;
            for j in 0..128 {
                let t = (j as f64 + 0.5) * std::f64::consts::TAU / 128.0;
                let rel = Vec2::new(r * t.cos(), r * t.sin());
                f.add(rel, rel * (a / (r * r)));
            }
        }
        let rep = f.finish(100.0, 100.0, 4.0);
        for (i, &r) in rep.r.iter().enumerate() {
            if rep.u_abs[i].is_finite() && r > 0.6 {
                assert!(
                    (rep.u_abs[i] * r / a - 1.0).abs() < 0.05,
                    "r = {r}: {}",
                    rep.u_abs[i] * r
                );
                assert!((rep.u_radial[i] * r / a - 1.0).abs() < 0.05, "r = {r}");
                // A sector's mean of radial vectors is shorter by about
                // sin(x)/x, x = half the sector angle (0.974 for 8 sectors).
                let x = std::f64::consts::PI / 8.0;
                let ratio = rep.u_abs[i] / rep.u_radial[i];
                assert!(
                    (ratio / (x.sin() / x) - 1.0).abs() < 0.02,
                    "r = {r}: {ratio}"
                );
            }
        }
        // Every map cell's mean points away from the event (the map cells
        // are small against r, so within 0.35 rad of the radial direction).
        for (m, u) in rep.map_mean.iter().enumerate() {
            if u[0].is_finite() {
                let side = rep.map_x.len();
                let at = Vec2::new(rep.map_x[m % side], rep.map_x[m / side]);
                let u = Vec2::new(u[0], u[1]);
                assert!(
                    u.dot(&at) > 0.94 * u.norm() * at.norm(),
                    "map cell at {at:?}: {u:?}"
                );
            }
        }
        // The binned mean field loses the same factor squared.
        let x = std::f64::consts::PI / 8.0;
        let analytic = 2.0 * std::f64::consts::PI * a * a * 10f64.ln() / 100.0;
        let expected = analytic * (x.sin() / x).powi(2);
        assert!(
            (rep.d2_mean / expected - 1.0).abs() < 0.03,
            "{} vs {expected}",
            rep.d2_mean
        );
    }

    /// Pure noise (no mean field): w^2 equals the noise variance in every
    /// bin, du^2 scatters around zero, and the bias-corrected <d^2>_mean is
    /// zero to its standard error. Variance 2 s^2 per cell (s per
    /// component) over ~40000 cells; the tolerances are 5 standard errors.
    #[test]
    fn pure_noise_has_flat_w2_and_no_mean_field() {
        use crate::noise::{standard_normal, Purpose, Stream};
        let s = 0.1;
        let mut f = Field::new(6.0, 0.5, 6, 1.5);
        let n = 40_000;
        for i in 0..n {
            let mut st = Stream::new(5, i, 0, Purpose::ThermalBridge);
            let x = 12.0 * (((i as f64 * 0.754_877_7) % 1.0) - 0.5);
            let y = 12.0 * (((i as f64 * 0.569_840_3) % 1.0) - 0.5);
            let d = Vec2::new(standard_normal(&mut st), standard_normal(&mut st)) * s;
            f.add(Vec2::new(x, y), d);
        }
        let rep = f.finish(144.0, 144.0, 4.0);
        let var = 2.0 * s * s;
        let far = rep.w2_far.unwrap();
        assert!((far / var - 1.0).abs() < 0.05, "far {far} vs {var}");
        for (i, w) in rep.w2_r.iter().enumerate() {
            let cells: u64 = rep.count[i * 6..(i + 1) * 6].iter().sum();
            let se = var * (2.0 / cells as f64).sqrt();
            assert!(
                (w - var).abs() < 5.0 * se,
                "bin {i}: {w} vs {var} (se {se})"
            );
        }
        // <d^2>_mean sums area_b (|mean_b|^2 - w2_b / n_b) / A_box over the
        // 72 bins; each term has mean 0 and sd ~ var / n_b, and n_b is about
        // rho area_b with rho = n / A_box, so the sum has sd
        // var sqrt(72) / n.
        let se = var * 72f64.sqrt() / n as f64;
        assert!(rep.d2_mean.abs() < 5.0 * se, "{} vs se {se}", rep.d2_mean);
    }
}
