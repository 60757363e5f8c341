//! What can go wrong in a model, as types that code can match: a broken
//! invariant of the mesh or triangulation ([`MeshError`]), a state that left
//! the finite numbers ([`ModelError`]), and a cell-cycling edit that was
//! refused with the state unchanged ([`CyclingRefusal`]).

use crate::Vec2;
use thiserror::Error;

/// A broken invariant, naming the vertex, edge, cell or triangle. The
/// geometric variants are the failures a dynamics can cause; `Topology`
/// and `Triangulation` mean broken bookkeeping (a bug, not physics).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MeshError {
    /// A combinatorial invariant of the vertex mesh does not hold.
    #[error("mesh topology: {0}")]
    Topology(String),
    /// The periodic Delaunay triangulation could not be built or read.
    #[error("triangulation: {0}")]
    Triangulation(String),
    /// A vertex is not a finite position inside the box.
    #[error("mesh geometry: vertex {vertex} at ({x}, {y}) is not a finite position in the box")]
    OutsideBox {
        /// The vertex.
        vertex: usize,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
    },
    /// A cell reaches half the box or more from its first vertex, so its
    /// minimum images are ambiguous.
    #[error("mesh geometry: cell {cell} (tag {tag}) spans half the box or more; minimum images are ambiguous")]
    SpansHalfBox {
        /// Cell index.
        cell: usize,
        /// Its stable tag.
        tag: u64,
    },
    /// A cell's signed area is not positive (inverted or degenerate).
    #[error("mesh geometry: cell {cell} (tag {tag}) has area {area}: inverted or degenerate")]
    NonPositiveArea {
        /// Cell index.
        cell: usize,
        /// Its stable tag.
        tag: u64,
        /// Its signed area (may be NaN).
        area: f64,
    },
    /// Two edges of one cell cross.
    #[error("mesh geometry: cell {cell} (tag {tag}) is not simple: its edges from vertices {from_a} and {from_b} cross")]
    NotSimple {
        /// Cell index.
        cell: usize,
        /// Its stable tag.
        tag: u64,
        /// First vertex of one crossing edge.
        from_a: u32,
        /// First vertex of the other.
        from_b: u32,
    },
    /// Two edges of different cells cross.
    #[error("mesh geometry: edges {}-{} and {}-{} cross", .first[0], .first[1], .second[0], .second[1])]
    EdgesCross {
        /// Ends of one edge.
        first: [u32; 2],
        /// Ends of the other.
        second: [u32; 2],
    },
    /// The cell areas do not tile the box.
    #[error("mesh geometry: cell areas sum to {total}, the box area is {box_area}")]
    AreaSum {
        /// Sum of the cell areas.
        total: f64,
        /// Area of the box.
        box_area: f64,
    },
    /// A centre lies inside a Delaunay triangle's circumcircle.
    #[error("mesh geometry: triangle {triangle} is not Delaunay: centre {centre} lies inside its circumcircle")]
    NotDelaunay {
        /// The triangle.
        triangle: usize,
        /// The centre inside its circumcircle.
        centre: usize,
    },
}

/// A model's state became invalid; the message names the cell, edge or
/// vertex and the cause.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// An invariant of the mesh or triangulation broke.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A degree of freedom was moved to a non-finite position.
    #[error("degree of freedom {index} moved to a non-finite position ({x}, {y})")]
    NonFinite {
        /// Index of the degree of freedom.
        index: usize,
        /// x after the move.
        x: f64,
        /// y after the move.
        y: f64,
    },
}

/// Degrees of freedom per task of [`check_finite`].
const FINITE_CHUNK: usize = 2048;

/// The error for the first degree of freedom whose move in `displacement`
/// is not finite (from `positions`), if any: every model's `displace` checks
/// this before it moves anything.
pub(crate) fn check_finite(positions: &[Vec2], displacement: &[Vec2]) -> Result<(), ModelError> {
    // The first non-finite one, as a serial scan would find it: chunks
    // are counted without stopping at a hit (a loop the compiler turns into
    // vector compares), and only a chunk with a hit is searched.
    let finite = |d: &Vec2| d.x.is_finite() & d.y.is_finite();
    let first_bad = |chunk: usize| {
        let lo = chunk * FINITE_CHUNK;
        let part = &displacement[lo..(lo + FINITE_CHUNK).min(displacement.len())];
        (!all_finite(part)).then(|| lo + part.iter().position(|d| !finite(d)).unwrap_or(0))
    };
    let chunks = displacement.len().div_ceil(FINITE_CHUNK);
    match crate::par::first_map(0, chunks, 1, || (), |_, c| first_bad(c)) {
        Some(index) => {
            let r = positions[index] + displacement[index];
            Err(ModelError::NonFinite {
                index,
                x: r.x,
                y: r.y,
            })
        }
        None => Ok(()),
    }
}

/// Whether every coordinate in `part` is finite: `x - x` is 0 for a
/// finite `x` and NaN for an infinite or NaN one, and a sum stays NaN once
/// it is. Four independent sums (two 2-vectors a round), which the compiler
/// keeps in vector registers: about a third of the instructions of a count
/// of `is_finite` tests.
#[allow(clippy::eq_op)] // `x - x` is the test itself
fn all_finite(part: &[Vec2]) -> bool {
    let mut sums = [0.0f64; 4];
    let pairs = part.chunks_exact(2);
    for d in pairs.remainder() {
        sums[0] += d.x - d.x;
        sums[1] += d.y - d.y;
    }
    for p in pairs {
        let v = [p[0].x, p[0].y, p[1].x, p[1].y];
        for (s, x) in sums.iter_mut().zip(v) {
            *s += x - x;
        }
    }
    sums.iter().all(|&s| s == 0.0)
}

/// Why a cell-cycling operation was not performed; the state is unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
pub enum CyclingRefusal {
    /// A vertex-model triangle has no two non-adjacent edges to divide across.
    #[error("the cell is a triangle: it has no two non-adjacent edges")]
    TooFewSides,
    /// The two edges chosen for a division share a vertex.
    #[error("the two division edges are adjacent")]
    AdjacentEdges,
    /// The cells around the edit are not distinct (a tiny periodic box).
    #[error("the cells around the cell are not distinct")]
    DegenerateCells,
    /// The edit would fold (invert or make non-simple) a cell.
    #[error("the edit would fold a cell")]
    WouldFold,
    /// Every edge pair would give a daughter less than
    /// `MIN_DAUGHTER_FRACTION` of the parent's area.
    #[error("every division would cut off a sliver")]
    Sliver,
    /// Only triangles are removed from a vertex mesh.
    #[error("the cell is not a triangle")]
    NotATriangle,
    /// A neighbour of the removed triangle is itself a triangle and would be
    /// left with two sides.
    #[error("a neighbour is a triangle")]
    NeighbourTooSmall,
    /// No edge of a dying vertex-model cell could be flipped to make it a
    /// triangle (each T1 would fold a cell or leave a neighbour with two
    /// sides).
    #[error("no edge of the cell can be flipped to make it a triangle")]
    NoT1,
    /// The triangulation of the new centres could not be built.
    #[error("the new centres could not be triangulated")]
    Triangulation,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `all_finite` sees one infinite or NaN coordinate in any place of
    /// slices of odd and even lengths (the pairs and the one left over),
    /// and passes finite ones, zeros and the largest values included.
    #[test]
    fn all_finite_sees_every_non_finite_coordinate() {
        for len in 1..8 {
            let good = vec![Vec2::new(-f64::MAX, 0.0); len];
            assert!(all_finite(&good), "{len}");
            for at in 0..len {
                for axis in 0..2 {
                    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                        let mut part = good.clone();
                        part[at][axis] = bad;
                        assert!(!all_finite(&part), "{len} {at} {axis} {bad}");
                    }
                }
            }
        }
    }

    /// The first non-finite move is found wherever it is (both ends of a
    /// chunk, the last partial chunk), with one or two threads; finite
    /// moves pass.
    #[test]
    fn the_first_non_finite_move_is_reported() {
        let n = 5000;
        let positions = vec![Vec2::new(1.0, 2.0); n];
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut d = vec![Vec2::new(1e-3, -1e-3); n];
                assert!(check_finite(&positions, &d).is_ok());
                for (bad, also) in [(0, 4999), (2047, 2048), (2048, 4000), (4999, 4999)] {
                    d.fill(Vec2::new(1e-3, -1e-3));
                    d[bad].y = f64::NAN;
                    d[also].x = f64::INFINITY;
                    match check_finite(&positions, &d) {
                        Err(ModelError::NonFinite { index, .. }) => assert_eq!(index, bad),
                        other => panic!("{other:?}"),
                    }
                }
            });
        }
    }
}
