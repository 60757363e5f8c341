//! Drives shared by every geometry.
//!
//! * [`ActiveDrive`]: each cell carries a polarity
//!   `n_a = (cos theta_a, sin theta_a)` with `d theta = sqrt(2 Dr dt) xi` and
//!   pushes with `v0 n_a`. Noise is keyed by the cell's stable tag
//!   ([`crate::noise`]), so it does not depend on threads or array order.
//! * [`ThermalDrive`]: Brownian noise `sqrt(2 T dt / gamma) xi` on every
//!   degree of freedom (vertices of a vertex model, centres of a Voronoi
//!   model), keyed by the degree of freedom's index.
//!
//! The state is the unit vector `n_a`, rotated exactly by each angle increment
//! (sine and cosine of the small increment by series, libm beyond |x| = 1):
//! this is cheaper than evaluating `sin_cos(theta)` each step (the profile
//! is in `benchmarks/results/speed.md`).

use crate::noise::{add_normal_pairs, first_normals, standard_normal, Purpose, Stream, LANES};
use rand::Rng;
use rayon::prelude::*;
use tissue_models::lanes::{each, Kernel, Lanes, F4, V4};
use tissue_models::order::gather;
use tissue_models::Vec2;

/// Cells per parallel task of the polarity update.
const CHUNK: usize = 512;

/// Self-propulsion with rotational diffusion.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ActiveDrive {
    v0: f64,
    dr: f64,
    seed: u64,
    /// Unit polarity vectors, in cell order.
    polarity: Vec<Vec2>,
    /// `v0 n_a`, in cell order.
    propulsion: Vec<Vec2>,
}

impl ActiveDrive {
    /// Polarities uniform on the circle, drawn per cell tag.
    pub fn new(v0: f64, dr: f64, seed: u64, tags: &[u64]) -> Self {
        let polarity = tags.iter().map(|&t| initial_polarity(seed, t)).collect();
        Self::with_polarity(v0, dr, seed, polarity)
    }

    /// Polarities at the angles `angles` (radians, cell order), as a saved
    /// state holds them.
    pub fn from_angles(v0: f64, dr: f64, seed: u64, angles: &[f64]) -> Self {
        let polarity = angles.iter().map(|a| Vec2::new(a.cos(), a.sin())).collect();
        Self::with_polarity(v0, dr, seed, polarity)
    }

    fn with_polarity(v0: f64, dr: f64, seed: u64, polarity: Vec<Vec2>) -> Self {
        let propulsion = polarity.iter().map(|n| n * v0).collect();
        Self {
            v0,
            dr,
            seed,
            polarity,
            propulsion,
        }
    }

    /// A cell born by division joins as the last cell, with a random
    /// polarity drawn for its tag (as at the start).
    pub fn add_cell(&mut self, tag: u64) {
        let n = initial_polarity(self.seed, tag);
        self.polarity.push(n);
        self.propulsion.push(n * self.v0);
    }

    /// Cell `index` left the tissue; the last cell takes its index (the
    /// models' `swap_remove` order).
    pub fn remove_cell(&mut self, index: usize) {
        self.polarity.swap_remove(index);
        self.propulsion.swap_remove(index);
    }

    /// The polarities in a new cell numbering (new cell `i` is old cell
    /// `order[i]`: the models' [`tissue_models::Tissue::reorder_cells`]).
    pub fn reorder(&mut self, order: &[u32]) {
        self.polarity = gather(&self.polarity, order);
        self.propulsion = gather(&self.propulsion, order);
    }

    /// Sets the self-propulsion speed and the rotational diffusion
    /// constant (a change of `model.v0` or `model.dr` between two steps);
    /// the polarities stay as they are.
    pub fn set_rates(&mut self, v0: f64, dr: f64) {
        self.v0 = v0;
        self.dr = dr;
        for (p, n) in self.propulsion.iter_mut().zip(&self.polarity) {
            *p = n * v0;
        }
    }

    /// `v0 n_a` per cell, in cell order.
    pub fn propulsion(&self) -> &[Vec2] {
        &self.propulsion
    }

    /// Polarity angles in (-pi, pi], in cell order.
    pub fn angles(&self) -> Vec<f64> {
        self.polarity.iter().map(|n| n.y.atan2(n.x)).collect()
    }

    /// Euler-Maruyama step of the rotational diffusion for step `step`.
    ///
    /// With `substeps = k > 1` the increment is the sum of the `k` increments
    /// of a grid `k` times finer (fine steps `(step - 1) k + 1 ..= step k`),
    /// so that runs with steps `dt` and `dt / k` follow the same Brownian
    /// path (`tissue accuracy`); `k = 1` is the plain increment.
    pub fn advance(&mut self, step: u64, dt: f64, substeps: u64, tags: &[u64]) {
        let k = substeps.max(1);
        let amplitude = (2.0 * self.dr * dt / k as f64).sqrt();
        if amplitude == 0.0 {
            return;
        }
        let (seed, v0) = (self.seed, self.v0);
        self.polarity
            .par_chunks_mut(CHUNK)
            .zip(self.propulsion.par_chunks_mut(CHUNK))
            .zip(tags.par_chunks(CHUNK))
            .for_each(|((polarity, propulsion), tags)| {
                tissue_models::lanes::dispatch(TurnChunk {
                    polarity,
                    propulsion,
                    tags,
                    seed,
                    step,
                    k,
                    amplitude,
                    v0,
                })
            });
    }

    /// The angle increments of step `step` (as [`ActiveDrive::advance`]
    /// would apply them), in cell order, without applying them.
    pub fn increments(&self, step: u64, dt: f64, substeps: u64, tags: &[u64]) -> Vec<f64> {
        let k = substeps.max(1);
        let amplitude = (2.0 * self.dr * dt / k as f64).sqrt();
        tags.chunks(LANES)
            .flat_map(|tags| {
                let sums = unit_angle_sums(self.seed, step, k, tags);
                sums.into_iter().take(tags.len()).map(|s| amplitude * s)
            })
            .collect()
    }

    /// Rotates every polarity by its angle (cell order).
    pub fn rotate(&mut self, angles: &[f64]) {
        for ((n, p), &a) in self
            .polarity
            .iter_mut()
            .zip(&mut self.propulsion)
            .zip(angles)
        {
            *n = rotate_unit(*n, a);
            *p = *n * self.v0;
        }
    }

    /// Rotational diffusion constant.
    pub fn dr(&self) -> f64 {
        self.dr
    }
}

/// Cells rotated together in lanes ([`rotate_four`]).
const CELL_LANES: usize = tissue_models::lanes::LANES;

// The streams computed together are whole groups of rotated cells.
const _: () = assert!(LANES.is_multiple_of(CELL_LANES));
// The parallel tasks of the noise start at whole groups of streams.
const _: () = assert!(tissue_models::par::LANE_ALIGN.is_multiple_of(LANES));

/// One chunk of [`ActiveDrive::advance`] as a [`Kernel`]: the angle
/// increments of four cells at a time (their streams' first blocks
/// together), then the four rotations in lanes ([`rotate_four`]) where
/// every angle is small, else one by one.
struct TurnChunk<'a> {
    polarity: &'a mut [Vec2],
    propulsion: &'a mut [Vec2],
    tags: &'a [u64],
    seed: u64,
    step: u64,
    k: u64,
    amplitude: f64,
    v0: f64,
}

impl Kernel for TurnChunk<'_> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        let (seed, step, k, v0) = (self.seed, self.step, self.k, self.v0);
        for ((ns, ps), tags) in self
            .polarity
            .chunks_mut(LANES)
            .zip(self.propulsion.chunks_mut(LANES))
            .zip(self.tags.chunks(LANES))
        {
            let sums = unit_angle_sums(seed, step, k, tags);
            let mut angles = sums;
            for a in &mut angles {
                *a *= self.amplitude;
            }
            let n = tags.len();
            // Four cells at a time in lanes where all four turn by small
            // angles, the others one by one.
            let mut done = 0;
            if angles[..n].iter().all(|a| a.abs() <= 1.0) {
                for (four, (ns, ps)) in ns
                    .chunks_exact_mut(CELL_LANES)
                    .zip(ps.chunks_exact_mut(CELL_LANES))
                    .enumerate()
                {
                    let at = four * CELL_LANES;
                    let four_angles = each(|l| angles[at + l]);
                    if let (Ok(ns), Ok(ps)) = (ns.try_into(), ps.try_into()) {
                        rotate_four(lanes, ns, ps, four_angles, v0);
                        done = at + CELL_LANES;
                    }
                }
            }
            for ((n, p), &angle) in ns[done..]
                .iter_mut()
                .zip(ps[done..].iter_mut())
                .zip(&angles[done..])
            {
                *n = rotate_unit(*n, angle);
                *p = *n * v0;
            }
        }
    }
}

/// [`rotate_unit`] of four polarities by angles of at most 1 in size (the
/// series of [`sin_cos_small`]), in lanes, and their propulsion `v0 n`:
/// lane `l` is bit for bit `rotate_unit(ns[l], angles[l])`.
#[inline(always)]
fn rotate_four<L: Lanes>(
    lanes: L,
    ns: &mut [Vec2; CELL_LANES],
    ps: &mut [Vec2; CELL_LANES],
    angles: [f64; CELL_LANES],
    v0: f64,
) {
    let x = F4::from_fn(lanes, |l| angles[l]);
    let x2 = x * x;
    // Horner as in `sin_cos_small`, in a plain loop (lane arithmetic stays
    // out of closures: `tissue_models::lanes::Kernel`).
    let (mut s, mut c) = (F4::splat(lanes, 1.0), F4::splat(lanes, 1.0));
    for &r in SIN.iter().rev() {
        s = 1.0 - x2 * r * s;
    }
    for &r in COS.iter().rev() {
        c = 1.0 - x2 * r * c;
    }
    let s = x * s;
    let n = V4::from_fn(lanes, |l| ns[l]);
    let (rx, ry) = (c * n.x - s * n.y, s * n.x + c * n.y);
    let factor = 1.5 - 0.5 * (rx * rx + ry * ry);
    let turned = V4 {
        x: rx * factor,
        y: ry * factor,
    };
    *ns = turned.to_array();
    *ps = turned.scale(F4::splat(lanes, v0)).to_array();
}

/// The polarity a cell of tag `tag` starts with: uniform on the circle.
fn initial_polarity(seed: u64, tag: u64) -> Vec2 {
    let theta = Stream::new(seed, 0, tag, Purpose::InitialPolarity)
        .random_range(0.0..std::f64::consts::TAU);
    let (s, c) = theta.sin_cos();
    Vec2::new(c, s)
}

/// For each cell of `tags` (at most [`LANES`]), the sum of the `k` standard
/// normals of the fine steps of `step`; entries past `tags.len()` are
/// unused. The streams' first blocks are computed together.
#[inline]
fn unit_angle_sums(seed: u64, step: u64, k: u64, tags: &[u64]) -> [f64; LANES] {
    let last = tags.last().copied().unwrap_or(0);
    let ids = std::array::from_fn(|l| tags.get(l).copied().unwrap_or(last));
    let mut sums = [0.0; LANES];
    for j in 1..=k {
        let fine = (step - 1) * k + j;
        let purpose = Purpose::PolarityNoise;
        let first = first_normals::<1>(seed, fine, ids, purpose);
        // From the first block where the ziggurat's common case takes it,
        // else from the stream itself (the same deviate).
        let mut xi = first.normal[0];
        for l in first.uncommon(tags.len()) {
            xi[l] = standard_normal(&mut first.stream(l));
        }
        // Summed from the first normal on, as `Iterator::sum` (from -0.0)
        // did: bit for bit the same angles.
        if j == 1 {
            sums = xi;
        } else {
            for (sum, xi) in sums.iter_mut().zip(xi) {
                *sum += xi;
            }
        }
    }
    sums
}

/// `n` rotated by `angle`, renormalised by one Newton step towards |n| = 1
/// (which keeps rounding from accumulating over 1e9 rotations).
#[inline]
fn rotate_unit(n: Vec2, angle: f64) -> Vec2 {
    let (s, c) = sin_cos_small(angle);
    let r = Vec2::new(c * n.x - s * n.y, s * n.x + c * n.y);
    r * (1.5 - 0.5 * r.norm_squared())
}

/// Brownian noise on the degrees of freedom at temperature `T` (friction 1).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ThermalDrive {
    temperature: f64,
    seed: u64,
}

impl ThermalDrive {
    /// Noise at temperature `temperature` (>= 0) from the streams of `seed`.
    pub fn new(temperature: f64, seed: u64) -> Self {
        Self { temperature, seed }
    }

    /// Adds the Euler-Maruyama noise increment of step `step`,
    /// `sqrt(2 T dt) (xi_x, xi_y)`, to the displacement of every degree of
    /// freedom (id = its index).
    /// `substeps` as in [`ActiveDrive::advance`].
    pub fn add_noise(&self, step: u64, dt: f64, substeps: u64, displacement: &mut [Vec2]) {
        let chunk = tissue_models::par::balanced_chunk(displacement.len(), 2 * CHUNK);
        displacement
            .par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(c, ds)| self.add_noise_at(step, dt, substeps, c * chunk, ds));
    }

    /// [`ThermalDrive::add_noise`] for `ds.len()` degrees of freedom from
    /// id `first` on (their displacements `ds`), on this thread: each
    /// one's increment depends on its id alone, so any cut into parts
    /// whose ids start at multiples of [`LANES`] gives the same numbers
    /// (every [`tissue_models::par::balanced_chunk`] is one).
    pub fn add_noise_at(&self, step: u64, dt: f64, substeps: u64, first: usize, ds: &mut [Vec2]) {
        let k = substeps.max(1);
        let amplitude = (2.0 * self.temperature * dt / k as f64).sqrt();
        if amplitude == 0.0 {
            return;
        }
        for (group, ds) in ds.chunks_mut(LANES).enumerate() {
            let id0 = (first + group * LANES) as u64;
            for j in 1..=k {
                let fine = (step - 1) * k + j;
                add_normal_pairs(self.seed, fine, id0, Purpose::ThermalNoise, amplitude, ds);
            }
        }
    }
}

/// libm's `(sin x, cos x)`, out of line: the compiler treats the libm
/// functions as pure and, inlined, evaluated them on every call and kept
/// the result only for |x| > 1 (a callgrind count of the libm calls is in
/// `benchmarks/results/speed.md`).
#[cold]
#[inline(never)]
fn sin_cos_libm(x: f64) -> (f64, f64) {
    x.sin_cos()
}

/// The ratios of successive Taylor coefficients of `sin x / x` in `x^2`,
/// `1 / ((2k)(2k+1))`, for Horner's rule ([`sin_cos_small`]).
const SIN: [f64; 9] = [
    1.0 / 6.0,
    1.0 / 20.0,
    1.0 / 42.0,
    1.0 / 72.0,
    1.0 / 110.0,
    1.0 / 156.0,
    1.0 / 210.0,
    1.0 / 272.0,
    1.0 / 342.0,
];

/// The same for `cos x`, `1 / ((2k-1)(2k))`.
const COS: [f64; 10] = [
    1.0 / 2.0,
    1.0 / 12.0,
    1.0 / 30.0,
    1.0 / 56.0,
    1.0 / 90.0,
    1.0 / 132.0,
    1.0 / 182.0,
    1.0 / 240.0,
    1.0 / 306.0,
    1.0 / 380.0,
];

/// `(sin x, cos x)`: Taylor series to x^19 / x^20 for |x| <= 1 (truncation
/// below 1e-19), libm otherwise.
#[inline]
fn sin_cos_small(x: f64) -> (f64, f64) {
    if x.abs() > 1.0 {
        return sin_cos_libm(x);
    }
    let x2 = x * x;
    let s = SIN.iter().rev().fold(1.0, |acc, r| 1.0 - x2 * r * acc);
    let c = COS.iter().rev().fold(1.0, |acc, r| 1.0 - x2 * r * acc);
    (x * s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four rotations in lanes are the scalar rotations bit for bit,
    /// on every path this CPU has.
    #[test]
    fn rotations_in_lanes_are_the_scalar_ones() {
        struct Four(Vec<Vec2>, [f64; CELL_LANES]);
        impl Kernel for Four {
            type Output = Vec<Vec2>;
            fn run<L: Lanes>(self, lanes: L) -> Vec<Vec2> {
                let mut ns: [Vec2; CELL_LANES] = self.0.clone().try_into().unwrap();
                let mut ps = [Vec2::zeros(); CELL_LANES];
                rotate_four(lanes, &mut ns, &mut ps, self.1, 0.3);
                ns.into_iter().chain(ps).collect()
            }
        }
        for i in 0..200 {
            let t = f64::from(i) * 0.7;
            let ns: Vec<Vec2> = (0..CELL_LANES)
                .map(|l| Vec2::new((t + l as f64).cos(), (t + l as f64).sin()))
                .collect();
            let angles =
                std::array::from_fn(|l| (f64::from(i) - 100.0) * 0.0066 * (l as f64 - 1.5));
            let scalar: Vec<Vec2> = {
                let turned: Vec<Vec2> = ns
                    .iter()
                    .zip(angles)
                    .map(|(&n, a)| rotate_unit(n, a))
                    .collect();
                turned
                    .iter()
                    .copied()
                    .chain(turned.iter().map(|n| n * 0.3))
                    .collect()
            };
            for path in tissue_models::lanes::Path::available() {
                tissue_models::lanes::force(path).unwrap();
                let lanes = tissue_models::lanes::dispatch(Four(ns.clone(), angles));
                let bits = |v: &[Vec2]| -> Vec<u64> {
                    v.iter()
                        .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                        .collect()
                };
                assert_eq!(bits(&lanes), bits(&scalar), "{path:?}, angles {angles:?}");
            }
        }
    }

    /// A step of the polarities (streams eight at a time, rotations four
    /// at a time in lanes, the rest one by one) is the scalar step, the
    /// increments applied one cell after the other, bit for bit, on every
    /// path: for a number of cells that leaves remainders, and for a
    /// rotational diffusion fast enough that some angles exceed 1 (the
    /// libm sine and cosine).
    #[test]
    fn a_polarity_step_is_the_scalar_one() {
        let tags: Vec<u64> = (0..1003).map(|t| t * 7 + 1).collect();
        for (dr, dt) in [(1.0, 0.01), (40.0, 0.01)] {
            for path in tissue_models::lanes::Path::available() {
                tissue_models::lanes::force(path).unwrap();
                let mut lanes = ActiveDrive::new(0.1, dr, 5, &tags);
                let mut scalar = lanes.clone();
                for step in 1..=3 {
                    lanes.advance(step, dt, 1, &tags);
                    let angles = scalar.increments(step, dt, 1, &tags);
                    scalar.rotate(&angles);
                }
                let bits = |v: &[Vec2]| -> Vec<u64> {
                    v.iter()
                        .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                        .collect()
                };
                assert_eq!(
                    bits(&lanes.polarity),
                    bits(&scalar.polarity),
                    "{path:?}, Dr {dr}"
                );
                assert_eq!(
                    bits(&lanes.propulsion),
                    bits(&scalar.propulsion),
                    "{path:?}"
                );
            }
        }
    }

    /// The noise drawn sixteen streams at a time from their first blocks
    /// is each stream's own, drawn alone from `Stream::new`: thermal
    /// increments of every degree of freedom and polarity increments of
    /// every cell, bit for bit, on every path, for sizes that leave
    /// partial groups.
    #[test]
    fn noise_in_lanes_is_each_streams_own() {
        let (seed, step, dt) = (13, 7, 0.01);
        for path in tissue_models::lanes::Path::available() {
            tissue_models::lanes::force(path).unwrap();
            let mut d = vec![Vec2::zeros(); 2053];
            ThermalDrive::new(0.5, seed).add_noise(step, dt, 1, &mut d);
            let amplitude = (2.0 * 0.5 * dt).sqrt();
            for (i, d) in d.iter().enumerate() {
                let mut s = Stream::new(seed, step, i as u64, Purpose::ThermalNoise);
                let (x, y) = (standard_normal(&mut s), standard_normal(&mut s));
                let alone = amplitude * Vec2::new(x, y);
                assert_eq!(
                    (d.x.to_bits(), d.y.to_bits()),
                    (alone.x.to_bits(), alone.y.to_bits()),
                    "{path:?}, {i}"
                );
            }
            let tags: Vec<u64> = (0..1003).map(|t| 3 * t + 2).collect();
            let drive = ActiveDrive::new(0.1, 1.0, seed, &tags);
            let amplitude = (2.0 * 1.0 * dt).sqrt();
            for (a, &tag) in drive.increments(step, dt, 1, &tags).iter().zip(&tags) {
                let xi = standard_normal(&mut Stream::new(seed, step, tag, Purpose::PolarityNoise));
                assert_eq!(
                    a.to_bits(),
                    (amplitude * xi).to_bits(),
                    "{path:?}, tag {tag}"
                );
            }
        }
    }

    #[test]
    fn small_angle_sin_cos_matches_libm() {
        for i in -1000..=1000 {
            let x = f64::from(i) * 1.3e-3;
            let (s, c) = sin_cos_small(x);
            assert!(
                (s - x.sin()).abs() < 4e-16 && (c - x.cos()).abs() < 4e-16,
                "x = {x}"
            );
        }
    }

    /// The thermal increment of a free degree of freedom has mean 0 and
    /// variance 2 T dt per component, independent components. 20000 draws:
    /// the standard error of the variance estimate is sqrt(2 / 20000) = 1%
    /// of it; of the mean, 0.7% of the standard deviation; the tolerances
    /// are 4 of them.
    #[test]
    fn thermal_noise_has_variance_2_t_dt() {
        let (t, dt) = (4.5e-4, 0.01);
        let drive = ThermalDrive::new(t, 7);
        let mut d = vec![Vec2::zeros(); 10_000];
        drive.add_noise(3, dt, 1, &mut d);
        let mut second = vec![Vec2::zeros(); 10_000];
        drive.add_noise(4, dt, 1, &mut second);
        d.extend(second);
        let n = d.len() as f64;
        let var = 2.0 * t * dt;
        for k in 0..2 {
            let mean = d.iter().map(|v| v[k]).sum::<f64>() / n;
            let v = d.iter().map(|v| (v[k] - mean).powi(2)).sum::<f64>() / (n - 1.0);
            assert!(
                mean.abs() < 4.0 * 0.007 * var.sqrt(),
                "component {k}: mean {mean}"
            );
            assert!(
                (v / var - 1.0).abs() < 0.04,
                "component {k}: variance {v} vs {var}"
            );
        }
        let cov = d.iter().map(|v| v.x * v.y).sum::<f64>() / n;
        assert!(cov.abs() < 4.0 * var / n.sqrt(), "covariance {cov}");
    }

    /// <cos(theta(t) - theta(0))> = exp(-Dr t) for rotational diffusion.
    /// 4000 cells after t = 1 (Dr = 1): the standard error of the mean of
    /// cos is below sqrt(0.5/4000) = 0.011; the tolerance is 4 of them.
    #[test]
    fn polarity_decorrelates_at_rate_dr() {
        let tags: Vec<u64> = (0..4000).collect();
        let mut d = ActiveDrive::new(1.0, 1.0, 3, &tags);
        let start = d.angles();
        for step in 1..=100 {
            d.advance(step, 0.01, 1, &tags);
        }
        let c: f64 = d
            .angles()
            .iter()
            .zip(&start)
            .map(|(a, b)| (a - b).cos())
            .sum::<f64>()
            / 4000.0;
        assert!((c - (-1.0f64).exp()).abs() < 0.045, "{c}");
        assert!(d
            .propulsion()
            .iter()
            .all(|p| (p.norm() - 1.0).abs() < 1e-12));
    }
}
