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
                    "cell tag {tag} moved {:.3} between two samples (more than a quarter box, {limit:.3}): \
                     sample more often (observe.dynamics.every) if cells are that fast; otherwise the \
                     step blew up (in the SPV two centres close together feel forces growing as one \
                     over their distance): cap it with run.max_move or lower run.dt",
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

/// The tissue's centre-of-mass drift when cells come and go: the mean
/// minimum-image displacement, between two samples, of the cells present at
/// both, accumulated. (The centre of mass of the cells present jumps when a
/// cell is added or removed although nothing moved; this does not.)
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct DriftTracker {
    last: HashMap<u64, Vec2>,
    drift: Vec2,
}

impl DriftTracker {
    /// Adds one sample of all cells and returns the drift so far.
    pub fn update(&mut self, periodic_box: PeriodicBox, tags: &[u64], centres: &[Vec2]) -> Vec2 {
        let (mut sum, mut n) = (Vec2::zeros(), 0usize);
        for (tag, &c) in tags.iter().zip(centres) {
            if let Some(&last) = self.last.get(tag) {
                sum += periodic_box.delta(last, c);
                n += 1;
            }
        }
        if n > 0 {
            self.drift += sum / n as f64;
        }
        self.last.clear();
        self.last
            .extend(tags.iter().copied().zip(centres.iter().copied()));
        self.drift
    }
}

/// The cells the dynamics observables follow: all of them, or, with cell
/// cycling, the tracers only, with the drift measured on the whole tissue.
/// Used alike by the run's observer and by `tissue analyze`.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct TrackedCells {
    /// Tracer tags (sorted), when cycling is on.
    tracers: Option<Vec<u64>>,
    unwrapper: Option<Unwrapper>,
    drift: Option<DriftTracker>,
}

impl TrackedCells {
    /// Follows every cell (`tracers = None`) or the `tracers` (sorted).
    pub fn new(tracers: Option<Vec<u64>>) -> Self {
        Self {
            drift: tracers.as_ref().map(|_| DriftTracker::default()),
            tracers,
            unwrapper: None,
        }
    }

    /// Adds the sample of all cells (`tags`, wrapped `centres`) to `acc`.
    pub fn sample(
        &mut self,
        periodic_box: PeriodicBox,
        tags: &[u64],
        centres: &[Vec2],
        acc: &mut super::dynamics::DynamicsAccumulator,
    ) -> Result<(), String> {
        match (self.unwrapper.as_mut(), &self.tracers) {
            (None, None) => self.unwrapper = Some(Unwrapper::new(periodic_box, tags, centres)),
            (None, Some(tracers)) => {
                let (t, c): (Vec<u64>, Vec<Vec2>) = tags
                    .iter()
                    .zip(centres)
                    .filter(|(t, _)| tracers.binary_search(t).is_ok())
                    .unzip();
                self.unwrapper = Some(Unwrapper::new(periodic_box, &t, &c));
            }
            (Some(u), _) => u.update(tags, centres)?,
        }
        let positions = self
            .unwrapper
            .as_ref()
            .map(|u| u.positions())
            .unwrap_or(&[]);
        match self.drift.as_mut() {
            Some(drift) => {
                let com = drift.update(periodic_box, tags, centres);
                acc.add_with_drift(positions, com);
            }
            None => acc.add(positions),
        }
        Ok(())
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

    #[test]
    fn drift_ignores_cells_that_come_and_go() {
        let bx = PeriodicBox::new(10.0, 10.0);
        let mut d = DriftTracker::default();
        d.update(bx, &[1, 2], &[Vec2::new(9.9, 1.0), Vec2::new(3.0, 3.0)]);
        // Both move by (0.2, 0); cell 3 appears far away, cell 2 stays.
        let drift = d.update(
            bx,
            &[3, 1, 2],
            &[
                Vec2::new(7.0, 7.0),
                Vec2::new(0.1, 1.0),
                Vec2::new(3.2, 3.0),
            ],
        );
        assert!((drift - Vec2::new(0.2, 0.0)).norm() < 1e-12);
        // Cell 2 leaves: the drift is cell 1's and 3's mean move.
        let drift = d.update(bx, &[3, 1], &[Vec2::new(7.1, 7.0), Vec2::new(0.2, 1.0)]);
        assert!((drift - Vec2::new(0.3, 0.0)).norm() < 1e-12);
    }
}
