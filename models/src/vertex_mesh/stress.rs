//! The tissue stress tensor of a vertex mesh.
//!
//! Per cell `sigma_a = -Pi_a I + (T_a / A_a) sum_e l_e (x) l_e / |l_e|` with
//! tension `T_a = 2 kP (P_a - P0_a)` and pressure `Pi_a = -2 kA (A_a - A0_a)`;
//! the tissue stress is `sum_a A_a sigma_a / A_box`. This is the affine
//! derivative of the shape energy: under `x -> x + eps y` of every vertex and
//! of the box, `dE/d eps = A_box sigma_xy`, and under `x -> (1 + eps) x`,
//! `dE/d eps = A_box sigma_xx` (tested below by finite differences).

use super::VertexMesh;
use crate::polygon;
use crate::shape::{ShapeParams, Targets};

/// A symmetric 2 x 2 tensor as `[xx, xy, yy]`.
pub type Stress = [f64; 3];

impl VertexMesh {
    /// The tissue stress `[sigma_xx, sigma_xy, sigma_yy]` (energy per area).
    pub fn stress(&self, shape: ShapeParams, targets: &Targets) -> Stress {
        let mut poly = Vec::new();
        let mut total = [0.0; 3];
        for a in 0..self.n_cells() {
            self.cell_polygon(a, &mut poly);
            let area = polygon::area(&poly);
            let perimeter = polygon::perimeter(&poly);
            let tension = 2.0 * shape.kp * (perimeter - targets.p0[a]);
            let pressure = -2.0 * shape.ka * (area - targets.a0[a]);
            let s = polygon::area_weighted_stress(&poly, tension, pressure);
            for k in 0..3 {
                total[k] += s[k];
            }
        }
        let box_area = self.periodic_box.lx() * self.periodic_box.ly();
        total.map(|s| s / box_area)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vertex_mesh::test_support::random_mesh;
    use crate::Vec2;

    /// Shape energy with every cell's relative polygon mapped by `f`, which
    /// is the energy of the mesh and its box deformed affinely by `f`.
    fn deformed_energy(
        mesh: &VertexMesh,
        shape: ShapeParams,
        t: &Targets,
        f: [[f64; 2]; 2],
    ) -> f64 {
        let mut poly = Vec::new();
        (0..mesh.n_cells())
            .map(|a| {
                mesh.cell_polygon(a, &mut poly);
                let q: Vec<Vec2> = poly
                    .iter()
                    .map(|r| {
                        Vec2::new(f[0][0] * r.x + f[0][1] * r.y, f[1][0] * r.x + f[1][1] * r.y)
                    })
                    .collect();
                shape.ka * (polygon::area(&q) - t.a0[a]).powi(2)
                    + shape.kp * (polygon::perimeter(&q) - t.p0[a]).powi(2)
            })
            .sum()
    }

    #[test]
    fn stress_is_the_affine_derivative_of_the_energy() {
        let shape = ShapeParams { ka: 1.3, kp: 0.7 };
        for (n, seed) in [(40, 1), (100, 2), (64, 3)] {
            let mesh = random_mesh(n, seed);
            let t = Targets {
                a0: (0..n).map(|a| 0.9 + 0.01 * (a % 7) as f64).collect(),
                p0: vec![3.7; n],
            };
            let s = mesh.stress(shape, &t);
            let box_area = n as f64;
            let h = 1e-6;
            let fd = |f: &dyn Fn(f64) -> [[f64; 2]; 2]| {
                (deformed_energy(&mesh, shape, &t, f(h)) - deformed_energy(&mesh, shape, &t, f(-h)))
                    / (2.0 * h * box_area)
            };
            let shear = fd(&|e| [[1.0, e], [0.0, 1.0]]);
            let dilate_x = fd(&|e| [[1.0 + e, 0.0], [0.0, 1.0]]);
            let dilate_y = fd(&|e| [[1.0, 0.0], [0.0, 1.0 + e]]);
            for (name, analytic, numeric) in [
                ("xy", s[1], shear),
                ("xx", s[0], dilate_x),
                ("yy", s[2], dilate_y),
            ] {
                assert!(
                    (analytic - numeric).abs() < 1e-7 * (1.0 + numeric.abs()),
                    "N = {n}: sigma_{name} = {analytic}, finite difference {numeric}"
                );
            }
        }
    }
}
