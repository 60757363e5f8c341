//! What a run leaves on disk: the run directory and its arrays, the
//! trajectory, plots, pictures of the tissue and ParaView exports.

pub mod clip;
pub mod colours;
pub mod font;
pub mod frames;
pub mod meta;
pub mod movie;
pub mod picture;
pub mod plot;
pub mod run_dir;
pub mod snapshot;
pub mod trajectory;
pub mod vtk;
