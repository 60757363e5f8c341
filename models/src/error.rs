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

/// Degrees of freedom per task of [`check_finite`], about
/// ([`crate::par::balanced_chunk`]).
const FINITE_CHUNK: usize = 2048;

/// Degrees of freedom that [`FiniteMoves::fill`] writes and then scans at a
/// time (16 KB: still in the core's first-level cache when scanned).
const FILL_BLOCK: usize = 1024;
const _: () = assert!(FILL_BLOCK.is_multiple_of(crate::par::LANE_ALIGN));

/// The error for the first degree of freedom whose move in `displacement`
/// is not finite (from `positions`), if any: every model's `displace` checks
/// this before it moves anything.
pub(crate) fn check_finite(positions: &[Vec2], displacement: &[Vec2]) -> Result<(), ModelError> {
    // The first non-finite one, as a serial scan would find it: chunks
    // are counted without stopping at a hit (a loop the compiler turns into
    // vector compares), and only a chunk with a hit is searched.
    let finite = |d: &Vec2| d.x.is_finite() & d.y.is_finite();
    let size = crate::par::balanced_chunk(displacement.len(), FINITE_CHUNK);
    let first_bad = |chunk: usize| {
        let lo = chunk * size;
        let part = &displacement[lo..(lo + size).min(displacement.len())];
        (!all_finite(part)).then(|| lo + part.iter().position(|d| !finite(d)).unwrap_or(0))
    };
    let chunks = displacement.len().div_ceil(size);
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

/// Moves every coordinate of which was found finite as it was written
/// ([`FiniteMoves::fill`]): a model moves by them without scanning them
/// again ([`crate::Tissue::displace_finite`]), one parallel pass fewer per
/// step.
#[derive(Clone, Copy, Debug)]
pub struct FiniteMoves<'a>(&'a [Vec2]);

impl<'a> FiniteMoves<'a> {
    /// Fills `out` in parallel tasks of about `chunk` elements
    /// ([`crate::par::balanced_chunk`]), `fill(first, part)` writing the
    /// part that starts at element `first` (parts of at most
    /// [`FILL_BLOCK`], starting at multiples of
    /// [`crate::par::LANE_ALIGN`]), and scans each part for a coordinate
    /// that is not finite straight after it was written (still in the
    /// core's first-level cache). `Ok` when every coordinate is
    /// finite; otherwise `Err` with the moves, which the model's
    /// [`crate::Tissue::displace`] refuses naming the first one that is
    /// not. Every part is filled either way.
    pub fn fill(
        out: &'a mut [Vec2],
        chunk: usize,
        fill: impl Fn(usize, &mut [Vec2]) + Sync,
    ) -> Result<Self, &'a [Vec2]> {
        use rayon::prelude::*;
        let size = crate::par::balanced_chunk(out.len(), chunk);
        // `reduce`, not `all`: `all` may stop before every part is filled.
        let finite = out
            .par_chunks_mut(size)
            .enumerate()
            .map(|(c, task)| {
                let mut finite = true;
                for (b, part) in task.chunks_mut(FILL_BLOCK).enumerate() {
                    fill(c * size + b * FILL_BLOCK, part);
                    finite &= all_finite(part);
                }
                finite
            })
            .reduce(|| true, |a, b| a & b);
        if finite {
            Ok(FiniteMoves(out))
        } else {
            Err(out)
        }
    }

    /// The moves.
    pub fn as_slice(&self) -> &'a [Vec2] {
        self.0
    }
}

/// Whether every coordinate in `part` is finite: `x - x` is 0 for a
/// finite `x` and NaN for an infinite or NaN one, and a sum stays NaN once
/// it is. Sixteen independent sums (eight 2-vectors a round), which the
/// compiler keeps in four vector registers: about a third of the
/// instructions of a count of `is_finite` tests, and four chains of
/// additions instead of one (one chain of four sums waited on the
/// addition's latency: 6000 vertices took about 3 us).
#[allow(clippy::eq_op)] // `x - x` is the test itself
fn all_finite(part: &[Vec2]) -> bool {
    const ROUND: usize = 8;
    let mut sums = [0.0f64; 2 * ROUND];
    let rounds = part.chunks_exact(ROUND);
    for d in rounds.remainder() {
        sums[0] += d.x - d.x;
        sums[1] += d.y - d.y;
    }
    for p in rounds {
        for (s, d) in sums.chunks_exact_mut(2).zip(p) {
            s[0] += d.x - d.x;
            s[1] += d.y - d.y;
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
    /// slices of lengths up to two whole rounds of eight and some left
    /// over, and passes finite ones, zeros and the largest values included.
    #[test]
    fn all_finite_sees_every_non_finite_coordinate() {
        for len in 1..20 {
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

    /// `FiniteMoves::fill` writes every element whether or not one is
    /// non-finite, in parts that start at multiples of the lane alignment
    /// and hold at most `FILL_BLOCK`, and is `Ok` exactly when all are
    /// finite, with one or two threads.
    #[test]
    fn fill_writes_everything_and_sees_a_non_finite_move() {
        let n = 5000;
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for bad in [None, Some(0), Some(1023), Some(1024), Some(n - 1)] {
                let mut out = vec![Vec2::zeros(); n];
                let value = |i: usize| match bad == Some(i) {
                    true => Vec2::new(1.0, f64::INFINITY),
                    false => Vec2::new(i as f64, -1.0),
                };
                let filled = pool.install(|| {
                    FiniteMoves::fill(&mut out, 2048, |first, part| {
                        assert_eq!(first % crate::par::LANE_ALIGN, 0);
                        assert!(part.len() <= FILL_BLOCK);
                        for (k, d) in part.iter_mut().enumerate() {
                            *d = value(first + k);
                        }
                    })
                    .map(|m| m.as_slice().len())
                    .map_err(|d| d.len())
                });
                assert_eq!(filled.is_ok(), bad.is_none(), "{threads} threads, {bad:?}");
                assert_eq!(filled.unwrap_or_else(|len| len), n);
                for (i, d) in out.iter().enumerate() {
                    let v = value(i);
                    assert!(d.x == v.x && d.y == v.y, "{threads} threads, {bad:?}: {i}");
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
                // Both ends of the first task, and the last point.
                let c = crate::par::balanced_chunk(n, FINITE_CHUNK);
                assert!(c < n);
                for (bad, also) in [(0, n - 1), (c - 1, c), (c, 2 * c + 1), (n - 1, n - 1)] {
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
