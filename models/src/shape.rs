//! The shape-energy parameters every model shares: the moduli (`kA`, `kP`)
//! and the per-cell targets (`A0_a`, `P0_a`) of
//! `E = sum_a kA (A_a - A0_a)^2 + kP (P_a - P0_a)^2`.

/// The area and perimeter moduli (`kA`, `kP`), shared by all cells.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShapeParams {
    /// Area modulus `kA` (> 0).
    pub ka: f64,
    /// Perimeter modulus `kP` (>= 0).
    pub kp: f64,
}

/// Per-cell target area and perimeter (`A0_a`, `P0_a`), in cell order.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Targets {
    /// Target areas.
    pub a0: Vec<f64>,
    /// Target perimeters.
    pub p0: Vec<f64>,
}

impl Targets {
    /// `(A0_a, P0_a)` of cell `a`.
    #[inline]
    pub fn of(&self, a: usize) -> (f64, f64) {
        (self.a0[a], self.p0[a])
    }

    /// Sets the targets of cell `a`.
    #[inline]
    pub fn set(&mut self, a: usize, a0: f64, p0: f64) {
        self.a0[a] = a0;
        self.p0[a] = p0;
    }

    /// Appends a cell (a daughter) with the targets of cell `a`.
    pub fn push_copy_of(&mut self, a: usize) {
        self.a0.push(self.a0[a]);
        self.p0.push(self.p0[a]);
    }

    /// Removes cell `a`; the last cell takes its index.
    pub fn swap_remove(&mut self, a: usize) {
        self.a0.swap_remove(a);
        self.p0.swap_remove(a);
    }

    /// The targets in a new cell numbering (new cell `i` is old cell
    /// `order[i]`).
    pub fn reorder(&mut self, order: &[u32]) {
        self.a0 = crate::order::gather(&self.a0, order);
        self.p0 = crate::order::gather(&self.p0, order);
    }
}
