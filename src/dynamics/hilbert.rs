//! Cells listed along a Hilbert curve, so that cells close in space are
//! close in memory: the initial centres are listed so, and a run re-sorts
//! its cells so every `run.sort_every` steps (HOOMD-blue's practice), since
//! cells that move far from their first neighbours scatter the memory a
//! step touches (measured in `benchmarks/results/scaling.md`).

use tissue_models::{PeriodicBox, Vec2};

/// The cells of wrapped centres `centres` in Hilbert-curve order (order 16
/// over the box): entry `i` is the old index of the cell listed `i`th.
/// Ties keep their index order, so the order is a function of the centres
/// alone.
pub fn hilbert_order(bx: PeriodicBox, centres: &[Vec2]) -> Vec<u32> {
    let mut order: Vec<u32> = (0..centres.len() as u32).collect();
    order.sort_by_cached_key(|&i| {
        let p = centres[i as usize];
        hilbert_index(p.x / bx.lx(), p.y / bx.ly())
    });
    order
}

/// Position along a Hilbert curve of order 16 of a point of the unit square.
fn hilbert_index(x: f64, y: f64) -> u64 {
    const SIDE: u64 = 1 << 16;
    let cell = |u: f64| ((u * SIDE as f64) as u64).min(SIDE - 1);
    let (mut x, mut y) = (cell(x), cell(y));
    let mut d = 0;
    let mut s = SIDE / 2;
    while s > 0 {
        let rx = u64::from(x & s > 0);
        let ry = u64::from(y & s > 0);
        d += s * s * ((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                x = SIDE - 1 - x;
                y = SIDE - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The curve's first-order cells come in its U order, and neighbours
    /// along it are neighbours in space: consecutive points of a fine grid
    /// listed along the curve are one grid step apart.
    #[test]
    fn the_curve_is_continuous() {
        assert_eq!(
            [(0.25, 0.25), (0.25, 0.75), (0.75, 0.75), (0.75, 0.25)]
                .map(|(x, y)| hilbert_index(x, y) / (1 << 30)),
            [0, 1, 2, 3]
        );
        let n = 64;
        let bx = PeriodicBox::new(1.0, 1.0);
        let grid: Vec<Vec2> = (0..n * n)
            .map(|k| {
                Vec2::new(
                    ((k % n) as f64 + 0.5) / n as f64,
                    ((k / n) as f64 + 0.5) / n as f64,
                )
            })
            .collect();
        let order = hilbert_order(bx, &grid);
        for w in order.windows(2) {
            let d = grid[w[1] as usize] - grid[w[0] as usize];
            assert!((d.norm() - 1.0 / n as f64).abs() < 1e-12, "jump {d:?}");
        }
    }
}
