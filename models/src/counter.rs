//! The models' event counters, by name: a typo in a counter is a compile
//! error, and `summary.json` keys are [`Counter::name`].

use serde::{Deserialize, Serialize};

/// An event counter of a model (T1s, fold repairs, untangles; Delaunay
/// flips and rebuilds).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Counter {
    /// T1s performed.
    T1Count,
    /// T1s refused (the flip would fold a cell).
    T1Refused,
    /// T1s deferred to a later pass.
    T1Deferred,
    /// Short edges whose flip would have folded a cell.
    T1WouldFold,
    /// Folds repaired by an exchange.
    T1Repairs,
    /// Fold repairs that failed.
    T1RepairFailed,
    /// Repairs placed at the crossing of two edges.
    T1CrossingRepairs,
    /// T1s that made a dying cell a triangle.
    T1Apoptosis,
    /// Last-resort untangles.
    Untangles,
    /// Cells re-placed by them.
    UntangledCells,
    /// Whole re-triangulations of the Voronoi model.
    DelaunayRebuilds,
    /// Delaunay edge flips of the Voronoi model.
    DelaunayFlips,
}

impl Counter {
    /// The key of the counter in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Counter::T1Count => "t1_count",
            Counter::T1Refused => "t1_refused",
            Counter::T1Deferred => "t1_deferred",
            Counter::T1WouldFold => "t1_would_fold",
            Counter::T1Repairs => "t1_repairs",
            Counter::T1RepairFailed => "t1_repair_failed",
            Counter::T1CrossingRepairs => "t1_crossing_repairs",
            Counter::T1Apoptosis => "t1_apoptosis",
            Counter::Untangles => "untangles",
            Counter::UntangledCells => "untangled_cells",
            Counter::DelaunayRebuilds => "delaunay_rebuilds",
            Counter::DelaunayFlips => "delaunay_flips",
        }
    }

    /// Whether the counter is one of the vertex mesh's T1 family (the
    /// `t1_*` keys: performed, refused, deferred, repairs).
    pub fn is_t1(self) -> bool {
        self.name().starts_with("t1_")
    }
}

impl std::fmt::Display for Counter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
