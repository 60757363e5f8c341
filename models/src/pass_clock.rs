//! Wall-clock time of each pass of the step, summed over calls, for
//! finding where a step's time goes: behind the cargo feature `pass-clock`
//! (off by default; without it [`timed`] is the plain call and [`take`]
//! has nothing).
//!
//! On this project's shared machine a whole-step comparison of two
//! binaries does not resolve a change of a few per cent; the passes of one
//! process, timed on the same state with one and then two threads, do
//! (`benchmarks/results/speed.md`, session 29). `cargo bench --bench
//! scaling --features pass-clock` prints them beside its speed-ups.
//! Passes nest: a model's own passes are parts of the step's
//! [`Pass::Velocities`], [`Pass::Move`] and [`Pass::EndOfStep`]. The
//! step's own passes are timed in its common path (the Euler step within
//! the cap); Heun's corrector and the capped step's blocks and splits
//! count only in the model's passes.

/// A timed part of the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Every model's velocities (shape forces and self-propulsion).
    Velocities,
    /// The Euler(-Maruyama) displacement with its thermal noise and the
    /// finiteness scan of the moves.
    Euler,
    /// The model's move (the SPV's with its tessellation's upkeep).
    Move,
    /// The polarity update.
    Polarity,
    /// The end of the step: topology, cycling, sorting, checks.
    EndOfStep,
    /// Vertex models, part of the velocities: the per-cell pass into the
    /// slots (small meshes).
    VertexCells,
    /// Vertex models, part of the velocities: the per-vertex gather of
    /// the slots (small meshes).
    VertexGather,
    /// Vertex models, part of the velocities: the per-cell pass with the
    /// slots added to their vertices chunk by chunk (large meshes, every
    /// part of it).
    VertexScatter,
    /// Vertex models, part of the end of the step: the T1 pass.
    T1,
    /// Vertex models, part of the end of the step: the fold repair passes.
    FoldRepair,
    /// SPV, part of the velocities: the per-cell gradients (pass 1).
    VoronoiCells,
    /// SPV, part of the velocities: the per-triangle terms (pass 2).
    VoronoiTriangles,
    /// SPV, part of the velocities: the per-cell sums of the terms
    /// (pass 3).
    VoronoiSums,
    /// SPV, part of the move: the centres' wrapped move.
    VoronoiWrap,
    /// SPV, part of the move: the circumcentres.
    VoronoiCircumcentres,
    /// SPV, part of the move: the Delaunay upkeep (in-circle tests and
    /// flips).
    VoronoiUpkeep,
}

impl Pass {
    /// Every pass, in the order [`take`] reports them.
    pub const ALL: [Pass; COUNT] = [
        Pass::Velocities,
        Pass::Euler,
        Pass::Move,
        Pass::Polarity,
        Pass::EndOfStep,
        Pass::VertexCells,
        Pass::VertexGather,
        Pass::VertexScatter,
        Pass::T1,
        Pass::FoldRepair,
        Pass::VoronoiCells,
        Pass::VoronoiTriangles,
        Pass::VoronoiSums,
        Pass::VoronoiWrap,
        Pass::VoronoiCircumcentres,
        Pass::VoronoiUpkeep,
    ];

    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Pass::Velocities => "velocities",
            Pass::Euler => "euler",
            Pass::Move => "move",
            Pass::Polarity => "polarity",
            Pass::EndOfStep => "end-of-step",
            Pass::VertexCells => "vm-cells",
            Pass::VertexGather => "vm-gather",
            Pass::VertexScatter => "vm-scatter",
            Pass::T1 => "vm-t1",
            Pass::FoldRepair => "vm-fold",
            Pass::VoronoiCells => "spv-cells",
            Pass::VoronoiTriangles => "spv-triangles",
            Pass::VoronoiSums => "spv-sums",
            Pass::VoronoiWrap => "spv-wrap",
            Pass::VoronoiCircumcentres => "spv-circumcentres",
            Pass::VoronoiUpkeep => "spv-upkeep",
        }
    }
}

/// The number of passes.
pub const COUNT: usize = 16;

/// Whether this build times its passes (the feature `pass-clock`).
pub const ENABLED: bool = cfg!(feature = "pass-clock");

#[cfg(feature = "pass-clock")]
static TOTALS: [std::sync::atomic::AtomicU64; COUNT] =
    [const { std::sync::atomic::AtomicU64::new(0) }; COUNT];

/// `f()`, its wall-clock time added to `pass`'s total when the feature is
/// on; the plain call otherwise.
#[inline(always)]
pub fn timed<T>(pass: Pass, f: impl FnOnce() -> T) -> T {
    #[cfg(feature = "pass-clock")]
    {
        let start = std::time::Instant::now();
        let out = f();
        let ns = u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX);
        TOTALS[pass as usize].fetch_add(ns, std::sync::atomic::Ordering::Relaxed);
        out
    }
    #[cfg(not(feature = "pass-clock"))]
    {
        let _ = pass;
        f()
    }
}

/// Each pass's total since the last call, in [`Pass::ALL`]'s order, and
/// the totals reset; every total is zero without the feature.
pub fn take() -> [(Pass, std::time::Duration); COUNT] {
    Pass::ALL.map(|pass| {
        #[cfg(feature = "pass-clock")]
        let ns = TOTALS[pass as usize].swap(0, std::sync::atomic::Ordering::Relaxed);
        #[cfg(not(feature = "pass-clock"))]
        let ns = 0;
        (pass, std::time::Duration::from_nanos(ns))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pass_is_listed_once_in_its_own_place() {
        for (i, pass) in Pass::ALL.iter().enumerate() {
            assert_eq!(*pass as usize, i, "{}", pass.name());
        }
    }

    #[test]
    fn a_timed_call_returns_its_value_and_counts_only_with_the_feature() {
        take();
        let value = timed(Pass::T1, || {
            std::thread::sleep(std::time::Duration::from_millis(2));
            7
        });
        assert_eq!(value, 7);
        let totals = take();
        let t1 = totals[Pass::T1 as usize].1;
        if ENABLED {
            assert!(t1 >= std::time::Duration::from_millis(2), "{t1:?}");
        } else {
            assert_eq!(t1, std::time::Duration::ZERO);
        }
        if !ENABLED {
            assert!(take().iter().all(|(_, d)| d.is_zero()));
        }
    }
}
