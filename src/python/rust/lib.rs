//! `tissue._tissue`: the Python face of the shared layer. It converts and
//! validates, nothing more: scenes are validated by the code behind
//! `--set`, a simulation is the program's [`tissue::simulation::Simulation`],
//! run directories are written by the runner and read by the program's own
//! readers. Arrays leave as numpy copies, so nothing dangles after a T1, a
//! division or a removal.
//!
//! Rooms: [`convert`] (values between Python, TOML and numpy, errors),
//! [`scene`] (`Scene`), [`frame`] (`Frame`: one state as arrays and a
//! picture), [`simulation`] (`Simulation`: stepping in short chunks with the
//! GIL released, callbacks, changes, checkpoints), [`runs`] (`run`,
//! `open_run`, `open_sweep`).

mod convert;
mod frame;
mod runs;
mod scene;
mod simulation;

use pyo3::prelude::*;

pyo3::create_exception!(
    _tissue,
    SceneError,
    pyo3::exceptions::PyValueError,
    "A scene, a value for it, or a change of a running simulation was refused; the message \
     names the field, the value and what is allowed."
);
pyo3::create_exception!(
    _tissue,
    RunError,
    pyo3::exceptions::PyRuntimeError,
    "A run stopped because its state became invalid (or its output could not be written)."
);
pyo3::create_exception!(
    _tissue,
    RunDirError,
    pyo3::exceptions::PyValueError,
    "A run directory, sweep directory or checkpoint cannot be read: damaged, partial, or not \
     one; the message names the file."
);

#[pymodule]
fn _tissue(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("RunDirError", py.get_type::<RunDirError>())?;
    m.add("CHANGEABLE", tissue::simulation::CHANGEABLE.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<frame::Frame>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<runs::Run>()?;
    m.add_class::<runs::Frames>()?;
    m.add_function(wrap_pyfunction!(runs::run, m)?)?;
    m.add_function(wrap_pyfunction!(runs::open_run, m)?)?;
    m.add_function(wrap_pyfunction!(runs::open_sweep, m)?)?;
    Ok(())
}
