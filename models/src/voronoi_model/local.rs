//! Moves of a few cells at a time ([`LocalMoves`] for the Voronoi model):
//! the forces on a block of cells and a move of that block alone, each
//! touching only the triangles around it. The shared layer's capped step
//! uses them for the SPV's stiff cells (a dying cell and the neighbours it
//! drags in): the rest of the tissue makes one Euler move and the block its
//! short ones, so a short move costs the block, not the tissue.

use super::force_lanes::{CellGradients, TriangleTerms};
use super::VoronoiModel;
use crate::error::ModelError;
use crate::lanes::Groups;
use crate::tissue::LocalMoves;
use crate::Vec2;

/// Scratch lists of the local passes, kept so that a move allocates
/// nothing once they have grown.
#[derive(Clone, Debug, Default)]
pub(super) struct Local {
    /// The triangles around the block.
    triangles: Vec<u32>,
    /// The cells at their corners.
    corners: Vec<u32>,
    /// Positions of the block before its move, to undo a refused one.
    at: Vec<Vec2>,
    /// Per cell, the fast cell whose neighbourhood claimed it while
    /// [`LocalMoves::blocks`] runs; `u32::MAX` otherwise.
    owner: Vec<u32>,
    /// Pass 1's groups of cells of one number of sides (scratch).
    groups: Groups,
    /// The block that `triangles` and `corners` are listed for, and the
    /// model's topology count then: a block's moves reuse the lists until
    /// a flip changes the triangulation.
    listed: Vec<usize>,
    listed_at: u64,
}

impl VoronoiModel {
    /// Cell `a` and its neighbours (the cells at the corners of its
    /// triangles), sorted and distinct, into `out`.
    fn neighbourhood(&self, a: usize, out: &mut Vec<usize>) {
        out.clear();
        for t in self.rings.triangles(a) {
            let corners = self.delaunay.triangles[t as usize].corners;
            out.extend(corners.iter().map(|&c| c as usize));
        }
        out.sort_unstable();
        out.dedup();
    }

    /// The circumcentres of `triangles` from the current centres.
    fn refresh_circles(&mut self, triangles: &[u32]) {
        for &t in triangles {
            let t = t as usize;
            self.delaunay.triangles[t].circumcentre =
                self.delaunay.circumcentre_of(&self.points, t);
        }
    }

    /// The triangles around the block `cells` and the cells at their
    /// corners (each sorted, distinct) into `local`, unless they are
    /// listed there already for this block and this triangulation.
    fn list_around(&self, cells: &[usize], local: &mut Local) {
        if local.listed == cells && local.listed_at == self.topology_changes {
            return;
        }
        local.triangles.clear();
        for &a in cells {
            local.triangles.extend(self.rings.triangles(a));
        }
        local.triangles.sort_unstable();
        local.triangles.dedup();
        local.corners.clear();
        for &t in &local.triangles {
            local
                .corners
                .extend(self.delaunay.triangles[t as usize].corners);
        }
        local.corners.sort_unstable();
        local.corners.dedup();
        local.listed.clear();
        local.listed.extend_from_slice(cells);
        local.listed_at = self.topology_changes;
    }
}

impl LocalMoves for VoronoiModel {
    fn blocks(&mut self, fast: &[usize], out: &mut Vec<Vec<usize>>) {
        // Union-find over the fast cells, joined where their neighbourhoods
        // meet; `owner` (kept, all `u32::MAX` between calls) records which
        // fast cell claimed a cell first.
        let mut local = std::mem::take(&mut self.local);
        local.owner.resize(self.points.len(), u32::MAX);
        let mut parent: Vec<u32> = (0..fast.len() as u32).collect();
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                parent[i as usize] = parent[parent[i as usize] as usize];
                i = parent[i as usize];
            }
            i
        }
        let mut around = Vec::new();
        for (i, &f) in fast.iter().enumerate() {
            self.neighbourhood(f, &mut around);
            for &c in &around {
                match local.owner[c] {
                    u32::MAX => local.owner[c] = i as u32,
                    j => {
                        let (a, b) = (root(&mut parent, i as u32), root(&mut parent, j));
                        parent[a.max(b) as usize] = a.min(b);
                    }
                }
            }
        }
        out.clear();
        let mut slot = vec![usize::MAX; fast.len()];
        for (i, &f) in fast.iter().enumerate() {
            let r = root(&mut parent, i as u32) as usize;
            if slot[r] == usize::MAX {
                slot[r] = out.len();
                out.push(Vec::new());
            }
            self.neighbourhood(f, &mut around);
            out[slot[r]].extend_from_slice(&around);
        }
        for block in out.iter_mut() {
            block.sort_unstable();
            block.dedup();
            for &c in block.iter() {
                local.owner[c] = u32::MAX;
            }
        }
        self.local = local;
    }

    fn velocities_of(&mut self, cells: &[usize], propulsion: Option<&[Vec2]>, out: &mut [Vec2]) {
        // The global passes restricted: pass 1 for every cell at a corner of
        // a triangle around the block (that fills each such triangle's three
        // slots), pass 2 for those triangles (both in lanes, as the global
        // passes), pass 3 for the block; each element computed as in the
        // global passes, so bit for bit equal.
        self.size_force_scratch();
        let mut local = std::mem::take(&mut self.local);
        self.list_around(cells, &mut local);
        let corners: &[u32] = &local.corners;
        crate::lanes::dispatch(CellGradients {
            model: self,
            cell: move |i| corners[i] as usize,
            count: corners.len(),
            groups: &mut local.groups,
        });
        let triangles: &[u32] = &local.triangles;
        crate::lanes::dispatch(TriangleTerms {
            delaunay: &self.delaunay,
            points: &self.points,
            gradients: &self.corner_gradients.0,
            triangle: move |i| triangles[i] as usize,
            count: triangles.len(),
        });
        for &a in cells {
            out[a] = self.velocity_of(a, propulsion);
        }
        self.local = local;
    }

    fn displace_cells(
        &mut self,
        cells: &[usize],
        displacement: &[Vec2],
        may_rebuild: bool,
    ) -> Result<bool, ModelError> {
        let finite = |d: Vec2| d.x.is_finite() && d.y.is_finite();
        if let Some(&a) = cells.iter().find(|&&a| !finite(displacement[a])) {
            let r = self.points[a] + displacement[a];
            return Err(ModelError::NonFinite {
                index: a,
                x: r.x,
                y: r.y,
            });
        }
        let mut local = std::mem::take(&mut self.local);
        local.at.clear();
        local.at.extend(cells.iter().map(|&a| self.points[a]));
        for &a in cells {
            self.points[a] = self.periodic_box.wrap(self.points[a] + displacement[a]);
        }
        // Only the triangles with a moved corner change their circle, and
        // only their edges can fail: an edge's test involves its two ends
        // and the two corners across it, and each triangle beside the edge
        // has a moved corner if any of the four moved.
        self.list_around(cells, &mut local);
        self.refresh_circles(&local.triangles);
        // Only they can have turned over, too (the rest is as it was:
        // counter-clockwise); that matters only if an edge fails.
        let inverted =
            self.delaunay
                .failing_edges_of(&self.points, &local.triangles, &mut self.upkeep.queue)
                && !self.upkeep.queue.is_empty();
        if inverted && !may_rebuild {
            // Undone exactly: the old positions, and the circles computed
            // from them again.
            for (&a, &p) in cells.iter().zip(&local.at) {
                self.points[a] = p;
            }
            self.refresh_circles(&local.triangles);
            self.local = local;
            return Ok(false);
        }
        self.local = local;
        if self.upkeep.queue.is_empty() || (!inverted && self.repair_by_flips()) {
            return Ok(true);
        }
        // As in `maintain_topology`: a failed rebuild keeps the old
        // triangulation and the sanity check reports it.
        let _ = self.rebuild();
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::delaunay::PeriodicDelaunay;
    use crate::shape::ShapeParams;
    use crate::tissue::Tissue;
    use crate::voronoi_model::tests::{random_moves, random_points, triples};
    use rand::{Rng, SeedableRng};

    fn model(n: usize, seed: u64) -> VoronoiModel {
        let (bx, pts) = random_points(n, seed);
        let shape = ShapeParams { ka: 1.0, kp: 1.0 };
        VoronoiModel::new(bx, &pts, shape, [1.0, 3.8], 0.1).unwrap()
    }

    /// The forces on a block, computed around it alone, are the global
    /// passes' bit for bit (with self-propulsion, after moves and flips).
    #[test]
    fn local_velocities_equal_the_global_ones() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for (n, seed) in [(60, 1), (300, 2)] {
            let mut m = model(n, seed);
            let propulsion = random_moves(&mut rng, n, 0.1);
            for round in 0..10 {
                let d = random_moves(&mut rng, n, 0.02);
                m.displace(&d).unwrap();
                let mut global = vec![Vec2::zeros(); n];
                m.velocities(Some(&propulsion), &mut global);
                let seeds: Vec<usize> = (0..3).map(|_| rng.random_range(0..n)).collect();
                let mut seeds = seeds;
                seeds.sort_unstable();
                seeds.dedup();
                let mut blocks = Vec::new();
                m.blocks(&seeds, &mut blocks);
                let block: Vec<usize> = blocks.concat();
                assert!(block.len() > seeds.len());
                let mut local = vec![Vec2::new(f64::NAN, f64::NAN); n];
                m.velocities_of(&block, Some(&propulsion), &mut local);
                for a in 0..n {
                    if block.contains(&a) {
                        assert_eq!(local[a], global[a], "N = {n} round {round} cell {a}");
                    } else {
                        assert!(local[a].x.is_nan(), "cell {a} outside the block written");
                    }
                }
            }
        }
    }

    /// One block moved again and again, as a capped step moves it: the
    /// lists around it are kept between moves and listed again after a
    /// flip, and after every move its velocities equal the global ones bit
    /// for bit (a stale list would miss a triangle). The moves flip edges
    /// now and then, so both ways are taken.
    #[test]
    fn a_block_moved_again_and_again_keeps_exact_forces() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let n = 200;
        let mut m = model(n, 6);
        let propulsion = random_moves(&mut rng, n, 0.1);
        let mut blocks = Vec::new();
        m.blocks(&[17, 18], &mut blocks);
        let (mut kept, mut listed) = (0, 0);
        for block in &blocks {
            for _ in 0..60 {
                let d = random_moves(&mut rng, n, 0.03);
                let before = m.topology_changes;
                assert!(m.displace_cells(block, &d, true).unwrap());
                if m.topology_changes == before {
                    kept += 1;
                } else {
                    listed += 1;
                }
                let mut global = vec![Vec2::zeros(); n];
                m.velocities(Some(&propulsion), &mut global);
                let mut local = vec![Vec2::zeros(); n];
                m.velocities_of(block, Some(&propulsion), &mut local);
                for &a in block {
                    assert_eq!(local[a], global[a], "cell {a}");
                }
            }
        }
        assert!(
            kept > 10 && listed > 10,
            "{kept} kept, {listed} listed again"
        );
    }

    /// Moving a block alone leaves the triangulation of a fresh rebuild
    /// (same triangles, every ring as the rebuild traces it) and moves the
    /// block's points exactly as the whole move with zeros elsewhere does;
    /// the moves are large enough to flip edges and (now and then) to
    /// invert a triangle, which is refused with the state unchanged unless
    /// a rebuild is allowed (then taken), so every way is tested.
    #[test]
    fn moving_a_block_keeps_the_rebuilt_triangulation() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let (mut flips, mut rebuilds, mut refused) = (0, 0, 0);
        for (n, seed) in [(60, 4), (300, 5)] {
            let mut m = model(n, seed);
            for _ in 0..40 {
                let mut blocks = Vec::new();
                m.blocks(&[rng.random_range(0..n)], &mut blocks);
                let block = blocks.concat();
                let mut d = vec![Vec2::zeros(); n];
                for &a in &block {
                    d[a] = Vec2::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
                }
                let mut whole = m.clone();
                whole.displace(&d).unwrap();
                let before = (m.flips, m.rebuilds);
                let (points, rings) = (m.points.clone(), m.rings.clone());
                if !m.displace_cells(&block, &d, false).unwrap() {
                    // Refused (it would turn a triangle over): unchanged.
                    refused += 1;
                    assert_eq!((&m.points, &m.rings), (&points, &rings));
                    m.sanity_check().unwrap();
                    assert!(m.displace_cells(&block, &d, true).unwrap());
                }
                flips += m.flips - before.0;
                rebuilds += m.rebuilds - before.1;
                assert_eq!(m.points, whole.points);
                let fresh = PeriodicDelaunay::new(m.periodic_box, &m.points).unwrap();
                assert_eq!(triples(&m.delaunay), triples(&fresh));
                assert_eq!(
                    m.rings.to_pairs(),
                    m.delaunay.corners_around_points().unwrap()
                );
                m.sanity_check().unwrap();
                m.check_delaunay_brute_force().unwrap();
            }
        }
        assert!(flips > 20, "only {flips} flips");
        assert!(
            refused > 0 && rebuilds == refused,
            "{refused} refused, {rebuilds} rebuilds"
        );
    }

    /// The blocks of a set of fast cells: each fast cell's neighbourhood
    /// lies in one block, blocks share no cell, each is sorted, and fast
    /// cells whose neighbourhoods meet share a block (so far-apart fast
    /// cells get blocks of their own).
    #[test]
    fn blocks_are_the_joined_neighbourhoods() {
        let mut m = model(300, 6);
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        let (mut separate, mut joined) = (0, 0);
        for _ in 0..50 {
            let fast: Vec<usize> = (0..rng.random_range(1..8))
                .map(|_| rng.random_range(0..300))
                .collect();
            let mut blocks = Vec::new();
            m.blocks(&fast, &mut blocks);
            let mut all: Vec<usize> = blocks.concat();
            let total = all.len();
            all.sort_unstable();
            all.dedup();
            assert_eq!(all.len(), total, "blocks overlap");
            let mut around = Vec::new();
            let home = |c: usize| blocks.iter().position(|b| b.binary_search(&c).is_ok());
            for &f in &fast {
                m.neighbourhood(f, &mut around);
                let b = home(f).unwrap();
                assert!(around.iter().all(|&c| home(c) == Some(b)));
            }
            for b in &blocks {
                assert!(b.windows(2).all(|w| w[0] < w[1]));
            }
            if blocks.len() > 1 {
                separate += 1;
            }
            if blocks.len() < fast.len() {
                joined += 1;
            }
            assert!(m.local.owner.iter().all(|&o| o == u32::MAX));
        }
        assert!(separate > 10 && joined > 0, "{separate} {joined}");
    }

    /// A displacement that is not finite is refused with the cell named,
    /// the state unchanged.
    #[test]
    fn a_non_finite_block_move_is_refused() {
        let mut m = model(60, 7);
        let before = m.points.clone();
        let mut d = vec![Vec2::zeros(); 60];
        d[5] = Vec2::new(f64::NAN, 0.0);
        let e = m.displace_cells(&[2, 5, 9], &d, true).unwrap_err();
        assert!(matches!(e, ModelError::NonFinite { index: 5, .. }), "{e:?}");
        assert_eq!(m.points, before);
    }
}
