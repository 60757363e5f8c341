//! Polygon geometry and its analytic gradients.
//!
//! All functions take vertex positions in one common frame (for a cell of a
//! periodic tissue: minimum-image vectors relative to one of its own vertices),
//! counter-clockwise. The gradient functions are *local*: they take the vertex
//! `cur` and its polygon neighbours `prev` and `next`, which is what the force
//! loops use, so the functions tested here are the ones that run.

use crate::Vec2;
use nalgebra::Matrix2;

/// z-component of the cross product `a x b`.
#[inline(always)]
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Signed area `1/2 sum c_v` (positive for counter-clockwise polygons).
pub fn area(v: &[Vec2]) -> f64 {
    0.5 * cyclic_pairs(v).map(|(a, b)| cross(a, b)).sum::<f64>()
}

/// Perimeter `sum |r_{v+1} - r_v|`.
pub fn perimeter(v: &[Vec2]) -> f64 {
    cyclic_pairs(v).map(|(a, b)| (b - a).norm()).sum()
}

/// Centroid `S / (6A)` with `S = sum (r_v + r_{v+1}) c_v`.
pub fn centroid(v: &[Vec2]) -> Vec2 {
    let s: Vec2 = cyclic_pairs(v).map(|(a, b)| (a + b) * cross(a, b)).sum();
    s / (6.0 * area(v))
}

fn cyclic_pairs(v: &[Vec2]) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
    (0..v.len()).map(move |i| (v[i], v[(i + 1) % v.len()]))
}

/// `dA/dr_m = ((y_next - y_prev)/2, (x_prev - x_next)/2)`.
#[inline(always)]
pub fn area_gradient(prev: Vec2, next: Vec2) -> Vec2 {
    Vec2::new(0.5 * (next.y - prev.y), 0.5 * (prev.x - next.x))
}

/// `dP/dr_m = unit(r_m - r_prev) + unit(r_m - r_next)`.
#[inline(always)]
pub fn perimeter_gradient(prev: Vec2, cur: Vec2, next: Vec2) -> Vec2 {
    let a = cur - prev;
    let b = cur - next;
    a / a.norm() + b / b.norm()
}

/// The centroid Jacobian at vertex `cur`: entry `(i, j)` is `dC_j / dr_{m,i}`,
/// for a polygon of signed area `area` and centroid `centroid` (same frame).
pub fn centroid_jacobian(
    prev: Vec2,
    cur: Vec2,
    next: Vec2,
    area: f64,
    centroid: Vec2,
) -> Matrix2<f64> {
    let mut jac = Matrix2::zeros();
    for j in 0..2 {
        let mut e = Vec2::zeros();
        e[j] = 1.0;
        let col = centroid_pull(prev, cur, next, area, centroid, e);
        jac[(0, j)] = col.x;
        jac[(1, j)] = col.y;
    }
    jac
}

/// `(dC/dr_m)^T n`: component `i` is `sum_j dC_j/dr_{m,i} n_j`. Times `v0` this
/// is the centroid-motility force of a cell with polarity `n` on vertex `m`.
///
/// Uses `dS_j/dr_{m,i} = delta_ij (c_prev + c_m) + (r_prev + r_m)_j dc_prev/dr_{m,i}
/// + (r_m + r_next)_j dc_m/dr_{m,i}` and `dC = dS/(6A) - C dA/A`.
#[inline(always)]
pub fn centroid_pull(
    prev: Vec2,
    cur: Vec2,
    next: Vec2,
    area: f64,
    centroid: Vec2,
    n: Vec2,
) -> Vec2 {
    let c_prev = cross(prev, cur);
    let c_cur = cross(cur, next);
    let dc_prev = Vec2::new(-prev.y, prev.x);
    let dc_cur = Vec2::new(next.y, -next.x);
    let ds_n =
        n * (c_prev + c_cur) + dc_prev * n.dot(&(prev + cur)) + dc_cur * n.dot(&(cur + next));
    ds_n / (6.0 * area) - area_gradient(prev, next) * (n.dot(&centroid) / area)
}

/// `A sigma` of one cell for the tissue stress:
/// `-Pi A I + T sum_e l_e (x) l_e / |l_e|` as `[xx, xy, yy]`, with
/// tension `T` and pressure `Pi` of the cell and `v` its polygon.
pub fn area_weighted_stress(v: &[Vec2], tension: f64, pressure: f64) -> [f64; 3] {
    let n = v.len();
    let area = area(v);
    let mut s = [-pressure * area, 0.0, -pressure * area];
    for k in 0..n {
        let l = v[(k + 1) % n] - v[k];
        let len = l.norm();
        s[0] += tension * l.x * l.x / len;
        s[1] += tension * l.x * l.y / len;
        s[2] += tension * l.y * l.y / len;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A random star-shaped, non-regular polygon (counter-clockwise) around a
    /// random origin, with `n` vertices.
    fn random_polygon(rng: &mut impl Rng, n: usize) -> Vec<Vec2> {
        let origin = Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
        let mut angles: Vec<f64> = (0..n)
            .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
            .collect();
        angles.sort_by(f64::total_cmp);
        angles
            .iter()
            .map(|&a| origin + Vec2::new(a.cos(), a.sin()) * rng.random_range(0.4..1.3))
            .collect()
    }

    fn fd_gradient(v: &[Vec2], m: usize, f: impl Fn(&[Vec2]) -> f64) -> Vec2 {
        let h = 1e-6;
        let mut g = Vec2::zeros();
        for i in 0..2 {
            let mut plus = v.to_vec();
            let mut minus = v.to_vec();
            plus[m][i] += h;
            minus[m][i] -= h;
            g[i] = (f(&plus) - f(&minus)) / (2.0 * h);
        }
        g
    }

    fn neighbours(v: &[Vec2], m: usize) -> (Vec2, Vec2, Vec2) {
        let n = v.len();
        (v[(m + n - 1) % n], v[m], v[(m + 1) % n])
    }

    #[test]
    fn gradients_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for trial in 0..200 {
            let v = random_polygon(&mut rng, 3 + trial % 8);
            if area(&v) < 0.05 {
                continue;
            }
            let (a, c) = (area(&v), centroid(&v));
            for m in 0..v.len() {
                let (p, r, q) = neighbours(&v, m);
                let ga = area_gradient(p, q);
                let gp = perimeter_gradient(p, r, q);
                assert!(
                    (ga - fd_gradient(&v, m, area)).norm() < 1e-7,
                    "area gradient"
                );
                assert!(
                    (gp - fd_gradient(&v, m, perimeter)).norm() < 1e-6,
                    "perimeter gradient"
                );
                let jac = centroid_jacobian(p, r, q, a, c);
                for j in 0..2 {
                    let fd = fd_gradient(&v, m, |w| centroid(w)[j]);
                    let an = Vec2::new(jac[(0, j)], jac[(1, j)]);
                    assert!(
                        (an - fd).norm() < 1e-5 * (1.0 + fd.norm()),
                        "centroid jacobian {an:?} vs {fd:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn gradient_sums_are_translation_identities() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for trial in 0..100 {
            let v = random_polygon(&mut rng, 3 + trial % 9);
            let (a, c) = (area(&v), centroid(&v));
            let mut sum_a = Vec2::zeros();
            let mut sum_p = Vec2::zeros();
            let mut sum_c = Matrix2::zeros();
            for m in 0..v.len() {
                let (p, r, q) = neighbours(&v, m);
                sum_a += area_gradient(p, q);
                sum_p += perimeter_gradient(p, r, q);
                sum_c += centroid_jacobian(p, r, q, a, c);
            }
            assert!(sum_a.norm() < 1e-12);
            assert!(sum_p.norm() < 1e-12);
            assert!((sum_c - Matrix2::identity()).norm() < 1e-9, "{sum_c}");
        }
    }

    #[test]
    fn unit_square() {
        let v = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert_eq!(area(&v), 1.0);
        assert_eq!(perimeter(&v), 4.0);
        assert!((centroid(&v) - Vec2::new(0.5, 0.5)).norm() < 1e-15);
    }
}
