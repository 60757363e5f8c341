//! Unwrapped cell-centre trajectories, keyed by stable cell tags.
//!
//! Each sample adds the minimum-image displacement since the previous sample
//! to the cell's unwrapped position, so cells crossing the box edge and
//! arrays reordered by topology changes never corrupt a displacement. This is
//! exact as long as no cell moves half a box between two samples; a move of
//! more than a quarter box is refused as an error (the sampling interval is
//! then far too long).

use std::collections::HashMap;
use tissue_models::{PeriodicBox, Vec2};

/// Unwrapped positions of the cells seen at the first sample.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Unwrapper {
    periodic_box: PeriodicBox,
    /// Tags in slot order (the order of the first sample).
    tags: Vec<u64>,
    /// Slot of each tag.
    slot: HashMap<u64, usize>,
    /// Last wrapped position per slot.
    last: Vec<Vec2>,
    /// Unwrapped position per slot.
    unwrapped: Vec<Vec2>,
}

impl Unwrapper {
    /// Starts from the wrapped centres `centres` of the cells `tags`.
    pub fn new(periodic_box: PeriodicBox, tags: &[u64], centres: &[Vec2]) -> Self {
        Self {
            periodic_box,
            tags: tags.to_vec(),
            slot: tags.iter().enumerate().map(|(i, &t)| (t, i)).collect(),
            last: centres.to_vec(),
            unwrapped: centres.to_vec(),
        }
    }

    /// Adds one sample. Cells not seen at the start are ignored; a cell seen
    /// at the start but missing now keeps its last position.
    pub fn update(&mut self, tags: &[u64], centres: &[Vec2]) -> Result<(), String> {
        let limit = 0.25 * self.periodic_box.lx().min(self.periodic_box.ly());
        let same_order = tags == self.tags.as_slice();
        for (k, (&tag, &c)) in tags.iter().zip(centres).enumerate() {
            let i = if same_order {
                k
            } else {
                match self.slot.get(&tag) {
                    Some(&i) => i,
                    None => continue,
                }
            };
            let d = self.periodic_box.delta(self.last[i], c);
            if d.norm() > limit {
                return Err(format!(
                    "cell tag {tag} moved {:.3} between two samples (more than a quarter box, {limit:.3}): sample more often",
                    d.norm()
                ));
            }
            self.unwrapped[i] += d;
            self.last[i] = c;
        }
        Ok(())
    }

    /// Unwrapped positions in slot order.
    pub fn positions(&self) -> &[Vec2] {
        &self.unwrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_a_cell_across_the_boundary_and_through_reordering() {
        let bx = PeriodicBox::new(10.0, 10.0);
        let mut u = Unwrapper::new(bx, &[7, 9], &[Vec2::new(9.8, 5.0), Vec2::new(1.0, 1.0)]);
        // Cell 7 crosses x = 10 and the arrays come back in the other order.
        u.update(&[9, 7], &[Vec2::new(1.0, 1.5), Vec2::new(0.3, 5.0)])
            .unwrap();
        assert!((u.positions()[0] - Vec2::new(10.3, 5.0)).norm() < 1e-12);
        assert!((u.positions()[1] - Vec2::new(1.0, 1.5)).norm() < 1e-12);
        assert!(u
            .update(&[7, 9], &[Vec2::new(5.0, 5.0), Vec2::new(1.0, 1.5)])
            .is_err());
    }
}
