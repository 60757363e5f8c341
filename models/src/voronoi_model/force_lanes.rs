//! Passes 1 and 2 of the SPV's forces ([`VoronoiModel`]'s `velocities`) in
//! lanes: four cells of the same number of sides at once (pass 1, the
//! gradients of each cell's energy with respect to its polygon's corners),
//! and four triangles at once (pass 2, `dE/dh` and the force terms through
//! the circumcentre Jacobians), over a chunk of the global passes or the
//! lists around a block of the local ones (`local.rs`).
//!
//! Each lane performs the operations of the scalar pass for its cell or
//! triangle in the same order (`write_corner_gradients`, `triangle_terms`;
//! sums from `-0.0`, as `Iterator::sum` starts them), so the results are
//! the scalar ones bit for bit (`lanes_are_the_scalar_passes` below and
//! `tests/lanes.rs`); cells and triangles left over take the scalar pass.

use super::rings::Corner;
use super::{triangle_terms, SharedVec2, VoronoiModel};
use crate::delaunay::PeriodicDelaunay;
use crate::lanes::{cross, each, Groups, Kernel, Lanes, Visit, F4, LANES, MAX_GROUPED, V4};
use crate::Vec2;

/// Pass 1 over the cells `cell(i)`, `i` in `0..count`, as a [`Kernel`]: a
/// chunk of cells in the global pass (`cell(i) = first + i`), the cells
/// around a block in the local one (`cell(i) = list[i]`).
pub(super) struct CellGradients<'a, C: Fn(usize) -> usize> {
    pub model: &'a VoronoiModel,
    pub cell: C,
    pub count: usize,
    pub groups: &'a mut Groups,
}

impl<C: Fn(usize) -> usize> Kernel for CellGradients<'_, C> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        let model = self.model;
        let cell = &self.cell;
        // One polygon buffer per chunk of cells (the scalar pass's).
        let mut stack = [Vec2::zeros(); 32];
        let mut heap = Vec::new();
        // The groups' polygon lanes, made once per chunk (zeroed for every
        // group they cost a `memset` per four cells); each group writes
        // the `n` entries it reads.
        let mut poly = [V4::zero(lanes); MAX_GROUPED];
        self.groups.visit(
            |i| model.rings.ring(cell(i)).len(),
            self.count,
            #[inline(always)]
            |visit| match visit {
                Visit::Four(n, locals) if n >= 3 => {
                    let cells = each(|l| cell(locals[l]));
                    model.four_cell_gradients(lanes, cells, n, &mut poly)
                }
                Visit::Four(_, locals) => {
                    for l in locals {
                        model.write_corner_gradients(cell(l), &mut stack, &mut heap);
                    }
                }
                Visit::One(l) => model.write_corner_gradients(cell(l), &mut stack, &mut heap),
            },
        );
    }
}

impl VoronoiModel {
    /// `write_corner_gradients` of the four cells `cells`, each of `n`
    /// sides, in lanes; `poly` is scratch (its first `n` entries written
    /// here).
    #[inline(always)]
    fn four_cell_gradients<L: Lanes>(
        &self,
        lanes: L,
        cells: [usize; LANES],
        n: usize,
        poly: &mut [V4<L>; MAX_GROUPED],
    ) {
        let rings: [&[Corner]; LANES] = each(|l| self.rings.ring(cells[l]));
        let triangles = &self.delaunay.triangles;
        let centre = V4::from_fn(lanes, |l| self.points[cells[l]]);
        for (m, v) in poly[..n].iter_mut().enumerate() {
            *v = V4::from_fn(lanes, |l| triangles[rings[l][m].triangle()].circumcentre)
                .minus(centre)
                .min_image(self.periodic_box);
        }
        let poly = &poly[..n];
        let next_of = |m: usize| if m + 1 == n { 0 } else { m + 1 };
        let minus_zero = F4::splat(lanes, -0.0);
        let (mut twice_area, mut perimeter) = (minus_zero, minus_zero);
        for m in 0..n {
            let (a, b) = (poly[m], poly[next_of(m)]);
            twice_area = twice_area + cross(a, b);
            perimeter = perimeter + b.minus(a).norm();
        }
        let area = 0.5 * twice_area;
        let a0 = F4::from_fn(lanes, |l| self.targets.a0[cells[l]]);
        let p0 = F4::from_fn(lanes, |l| self.targets.p0[cells[l]]);
        let ta = 2.0 * self.shape.ka * (area - a0);
        let tp = 2.0 * self.shape.kp * (perimeter - p0);
        let gradients = self.corner_gradients.0.as_flattened();
        for m in 0..n {
            let prev = poly[if m == 0 { n - 1 } else { m - 1 }];
            let (cur, next) = (poly[m], poly[next_of(m)]);
            // area_gradient(prev, next), perimeter_gradient(prev, cur, next)
            let (ax, ay) = (0.5 * (next.y - prev.y), 0.5 * (prev.x - next.x));
            let (a, b) = (cur.minus(prev), cur.minus(next));
            let (na, nb) = (a.norm(), b.norm());
            let (px, py) = (a.x / na + b.x / nb, a.y / na + b.y / nb);
            let g = V4 {
                x: ta * ax + tp * px,
                y: ta * ay + tp * py,
            }
            .to_array();
            for l in 0..LANES {
                gradients[rings[l][m].slot()].store(g[l]);
            }
        }
    }
}

/// Pass 2 over the triangles `triangle(i)`, `i` in `0..count`, as a
/// [`Kernel`]: a chunk in the global pass (`triangle(i) = first + i`), the
/// triangles around a block in the local one.
pub(super) struct TriangleTerms<'a, T: Fn(usize) -> usize> {
    pub delaunay: &'a PeriodicDelaunay,
    pub points: &'a [Vec2],
    pub gradients: &'a [[SharedVec2; 3]],
    pub triangle: T,
    pub count: usize,
}

impl<T: Fn(usize) -> usize> Kernel for TriangleTerms<'_, T> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        let mut i = 0;
        while i + LANES <= self.count {
            self.four_terms(lanes, i);
            i += LANES;
        }
        for i in i..self.count {
            let t = (self.triangle)(i);
            triangle_terms(self.delaunay, self.points, self.gradients, t);
        }
    }
}

impl<T: Fn(usize) -> usize> TriangleTerms<'_, T> {
    /// `triangle_terms` of the triangles `triangle(i + l)`, `l` in
    /// `0..LANES`, in lanes.
    #[inline(always)]
    fn four_terms<L: Lanes>(&self, lanes: L, i: usize) {
        let bx = self.delaunay.periodic_box;
        let t = |l: usize| (self.triangle)(i + l);
        let corners: [[u32; 3]; LANES] = each(|l| self.delaunay.triangles[t(l)].corners);
        let slots: [&[SharedVec2; 3]; LANES] = each(|l| &self.gradients[t(l)]);
        // dE/dh: the three slots in ascending cell order, summed from zero.
        let g = {
            let order: [[usize; 3]; LANES] = each(|l| {
                let c = corners[l];
                let mut o = [0, 1, 2];
                for (x, y) in [(0, 1), (1, 2), (0, 1)] {
                    if c[o[x]] > c[o[y]] {
                        o.swap(x, y);
                    }
                }
                o
            });
            let slot = |i: usize| V4::from_fn(lanes, |l| slots[l][order[l][i]].load());
            V4::zero(lanes).plus(slot(0)).plus(slot(1)).plus(slot(2))
        };
        // corner_jacobians: the corners unwrapped around the first.
        let corner = |i: usize| V4::from_fn(lanes, |l| self.points[corners[l][i] as usize]);
        let p0 = corner(0);
        let p1 = p0.plus(corner(1).minus(p0).min_image(bx));
        let p2 = p0.plus(corner(2).minus(p0).min_image(bx));
        let [jb, jc] = circumcentre_jacobians(p1.minus(p0), p2.minus(p0));
        let mut ja = jb;
        for r in 0..2 {
            for c in 0..2 {
                let identity = f64::from(u8::from(r == c));
                ja[r][c] = identity - jb[r][c] - jc[r][c];
            }
        }
        for (k, j) in [ja, jb, jc].into_iter().enumerate() {
            let term = V4 {
                x: j[0][0] * g.x + j[1][0] * g.y,
                y: j[0][1] * g.x + j[1][1] * g.y,
            }
            .to_array();
            for l in 0..LANES {
                slots[l][k].store(term[l]);
            }
        }
    }
}

/// `dh/db` and `dh/dc` ([`super::circumcentre_jacobians`]) in lanes: with
/// `d = 2 b x c` and the numerators `(nx, ny)` of `h = n / d`, each entry
/// is the quotient rule `(dn d - n dd) / d^2`.
#[inline(always)]
pub(super) fn circumcentre_jacobians<L: Lanes>(b: V4<L>, c: V4<L>) -> [[[F4<L>; 2]; 2]; 2] {
    let d = 2.0 * (b.x * c.y - b.y * c.x);
    let (b2, c2) = (b.norm_squared(), c.norm_squared());
    let nx = c.y * b2 - b.y * c2;
    let ny = b.x * c2 - c.x * b2;
    let dn_b = [
        [2.0 * b.x * c.y, 2.0 * b.y * c.y - c2],
        [c2 - 2.0 * b.x * c.x, -2.0 * b.y * c.x],
    ];
    let dd_b = [2.0 * c.y, -2.0 * c.x];
    let dn_c = [
        [-2.0 * c.x * b.y, b2 - 2.0 * c.y * b.y],
        [2.0 * c.x * b.x - b2, 2.0 * c.y * b.x],
    ];
    let dd_c = [-2.0 * b.y, 2.0 * b.x];
    let num = [nx, ny];
    let mut jacobians = [dn_b, dn_c];
    for (m, (dn, dd)) in jacobians.iter_mut().zip([(dn_b, dd_b), (dn_c, dd_c)]) {
        for r in 0..2 {
            for col in 0..2 {
                m[r][col] = (dn[r][col] * d - num[r] * dd[col]) / (d * d);
            }
        }
    }
    jacobians
}

#[cfg(test)]
mod tests {
    use super::super::tests::random_points;
    use super::*;
    use crate::lanes::{force, Path};
    use crate::ShapeParams;
    use crate::Tissue;

    /// The velocities of the lane passes are those of the scalar passes
    /// (every cell's `write_corner_gradients`, every triangle's
    /// `triangle_terms`, then pass 3), bit for bit, on every path, with
    /// and without self-propulsion, on point sets whose cells have four to
    /// nine sides and centres at the box edge.
    #[test]
    fn lanes_are_the_scalar_passes() {
        let shape = ShapeParams { ka: 1.3, kp: 0.7 };
        for (n, seed) in [(300, 1), (301, 2)] {
            let (bx, mut pts) = random_points(n, seed);
            pts[0].x = 0.004;
            pts[2] = Vec2::new(bx.lx() - 0.003, 0.002);
            let mut model = VoronoiModel::new(bx, &pts, shape, [1.0, 3.8], 0.1).unwrap();
            let prop: Vec<Vec2> = (0..n)
                .map(|a| Vec2::new((a as f64).cos(), (a as f64).sin()) * 0.1)
                .collect();
            for propulsion in [None, Some(&prop[..])] {
                let mut scalar = vec![Vec2::zeros(); n];
                model.size_force_scratch();
                let (mut stack, mut heap) = ([Vec2::zeros(); 32], Vec::new());
                for a in 0..n {
                    model.write_corner_gradients(a, &mut stack, &mut heap);
                }
                for t in 0..model.delaunay.triangles.len() {
                    triangle_terms(&model.delaunay, &model.points, &model.corner_gradients.0, t);
                }
                model.forces_through_triangles(propulsion, &mut scalar);
                let bits = |v: &[Vec2]| -> Vec<u64> {
                    v.iter()
                        .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                        .collect()
                };
                for path in Path::available() {
                    force(path).unwrap();
                    let mut lanes = vec![Vec2::zeros(); n];
                    model.velocities(propulsion, &mut lanes);
                    assert_eq!(bits(&lanes), bits(&scalar), "{path:?}, N = {n}");
                }
            }
        }
    }
}
