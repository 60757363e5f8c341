//! What a run leaves on disk: the run directory and its arrays, the
//! trajectory, plots.

pub mod meta;
pub mod plot;
pub mod run_dir;
pub mod trajectory;
