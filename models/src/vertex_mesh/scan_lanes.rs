//! The T1 pass's search for short edges ([`VertexMesh::short_edge_vertices`])
//! four vertices at a time, in lanes of [`F4`].
//!
//! Each lane computes what the scalar test computes for its vertex and each
//! of its three neighbours (`PeriodicBox::delta`, then the squared length
//! against `t2`, the same operations in the same order), so the vertex it
//! finds is the scalar search's (`lanes_find_the_scalar_short_edges`
//! below). The scalar scan cost 68 instructions per vertex at every pass
//! (8.6 M of the AVM's 203 M in 100 steps at N = 3000).

use super::VertexMesh;
use crate::lanes::{each, Kernel, Lanes, F4, LANES, V4};

/// The first vertex of `lo..hi` with an edge to a higher neighbour shorter
/// than `sqrt(t2)`, as a [`Kernel`].
pub(super) struct ShortEdges<'a> {
    pub mesh: &'a VertexMesh,
    pub lo: usize,
    pub hi: usize,
    pub t2: f64,
}

impl Kernel for ShortEdges<'_> {
    type Output = Option<usize>;
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) -> Option<usize> {
        let ShortEdges { mesh, lo, hi, t2 } = self;
        let (pos, nbr) = (&mesh.positions, &mesh.vertex_neighbours);
        let bx = mesh.periodic_box;
        let limit = F4::splat(lanes, t2);
        let mut i0 = lo;
        while i0 + LANES <= hi {
            let at = V4::from_fn(lanes, |l| pos[i0 + l]);
            let mut hit = [false; LANES];
            // The k-th neighbours of the four vertices, by k.
            let neighbours: [[usize; LANES]; 3] =
                std::array::from_fn(|k| each(|l| nbr[i0 + l][k] as usize));
            for j in neighbours {
                let d = V4::from_fn(lanes, |l| pos[j[l]]).minus(at).min_image(bx);
                let short = d.norm_squared().lt_flag(limit).to_array();
                for l in 0..LANES {
                    hit[l] |= short[l] == 1.0 && j[l] > i0 + l;
                }
            }
            if let Some(l) = hit.iter().position(|&h| h) {
                return Some(i0 + l);
            }
            i0 += LANES;
        }
        (i0..hi).find(|&i| mesh.has_short_edge(i, t2))
    }
}

#[cfg(test)]
mod tests {
    use crate::lanes::{dispatch, force, Path};
    use crate::vertex_mesh::test_support::{kick, random_mesh};
    use rand::SeedableRng;

    /// On every path, from every start, the lanes find the vertex the
    /// scalar test finds first, on meshes with edges of every length
    /// (vertices moved so that some edges are short, across the box's
    /// sides too).
    #[test]
    fn lanes_find_the_scalar_short_edges() {
        let mut mesh = random_mesh(300, 4);
        kick(&mut mesh, 0.2, &mut rand::rngs::StdRng::seed_from_u64(11));
        let n = mesh.n_vertices();
        for path in Path::available() {
            force(path).expect("available");
            let mut hits = 0;
            for t in [0.02, 0.1, 0.3] {
                let t2 = t * t;
                for from in 0..n {
                    for hi in [from + 1, from + 6, n].map(|h| h.min(n)) {
                        let scalar = (from..hi).find(|&i| mesh.has_short_edge(i, t2));
                        let lanes = dispatch(super::ShortEdges {
                            mesh: &mesh,
                            lo: from,
                            hi,
                            t2,
                        });
                        assert_eq!(lanes, scalar, "{path:?} t {t} from {from} to {hi}");
                        hits += usize::from(scalar.is_some());
                    }
                }
            }
            assert!(hits > 0);
        }
        force(*Path::available().last().expect("a path")).expect("available");
    }
}
