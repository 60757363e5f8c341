//! The SPV's divisions and removals as local edits of its triangulation
//! (`PeriodicDelaunay::take_point` and `insert_point`): a division takes
//! the mother's centre out and inserts the two daughters', a removal
//! takes the centre out; only the triangles around the cell change, and
//! only the rings of the cells at their corners are traced again. When an
//! edit refuses, the caller triangulates afresh, as every event did before
//! (then the model's rings and triangles are those of a fresh
//! triangulation, numbered as it numbers them).

use super::VoronoiModel;
use crate::Vec2;

impl VoronoiModel {
    /// Cell `cell`'s centre to `mother` and a new last centre at
    /// `daughter` (both wrapped, `division_distance` apart), the
    /// triangulation edited to match: the mother's old centre is taken
    /// out, then her new one and the daughter's are inserted (moving the
    /// mother's alone could invert one of her triangles, and taking the old
    /// one out last would leave it on the line between the two). Whatever
    /// the answer, the centres are moved; `false`: the triangulation and
    /// the rings must be made afresh.
    pub(super) fn split_locally(&mut self, cell: usize, mother: Vec2, daughter: Vec2) -> bool {
        let mut touched = std::mem::take(&mut self.upkeep.touched);
        let taken = self.take_centre(cell, &mut touched);
        let mut done = taken.is_some();
        self.points[cell] = mother;
        self.points.push(daughter);
        self.rings.push_empty();
        // The mother's new centre from where her old one was, the
        // daughter's from the last triangle made (one at the mother's).
        let mut start = taken.unwrap_or(0);
        for p in [cell, self.points.len() - 1] {
            if done {
                let edit = self
                    .delaunay
                    .insert_point(&self.points, p, start, &mut touched);
                done = self.count_flips(edit);
                start = touched.last().map_or(0, |&t| t as usize);
            }
        }
        done = done && self.retrace_rings(&touched);
        self.upkeep.touched = touched;
        done
    }

    /// Takes centre `cell` out (the last cell takes its number, in the
    /// centres and the rings; the caller does the same in its other
    /// arrays), the triangulation edited to match. Whatever the answer,
    /// the centre is gone; `false`: the triangulation and the rings must be
    /// made afresh.
    pub(super) fn remove_locally(&mut self, cell: usize) -> bool {
        let mut touched = std::mem::take(&mut self.upkeep.touched);
        let mut done = self.take_centre(cell, &mut touched).is_some();
        if done {
            self.delaunay.renumber_last_point(cell);
        }
        self.points.swap_remove(cell);
        self.rings.swap_remove(cell);
        done = done && self.retrace_rings(&touched);
        self.upkeep.touched = touched;
        done
    }

    /// Centre `cell` out of the triangulation (`touched` cleared first);
    /// its ring is left empty. The triangle made where it was, or `None`
    /// when the edit refused.
    fn take_centre(&mut self, cell: usize, touched: &mut Vec<u32>) -> Option<usize> {
        touched.clear();
        self.topology_changes += 1;
        let ring = self.rings.take(cell);
        let taken = self.delaunay.take_point(&self.points, cell, &ring, touched);
        self.count_flips(taken.map(|(flips, _)| flips));
        taken.map(|(_, t)| t)
    }

    /// Whether an edit was done, its flips counted.
    fn count_flips(&mut self, edit: Option<u64>) -> bool {
        edit.map(|flips| self.flips += flips).is_some()
    }
}
