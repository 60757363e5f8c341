//! Conversions between Python values, TOML values, JSON text and numpy
//! arrays, and the exceptions the program's errors become.

use crate::{RunDirError, RunError, SceneError};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::Path;
use tissue::io::run_dir::{read_npy, NamedArray, Values};

/// A refused scene or change as `tissue.SceneError`, with the program's
/// one-line message.
pub fn scene_error(e: tissue::scene::SceneError) -> PyErr {
    SceneError::new_err(e.to_string())
}

/// A directory or file that cannot be read as `tissue.RunDirError`, with
/// the whole chain of causes on one line.
pub fn dir_error(e: anyhow::Error) -> PyErr {
    RunDirError::new_err(format!("{e:#}"))
}

/// A run that failed, or whose output could not be written, as
/// `tissue.RunError`.
pub fn run_error(e: impl std::fmt::Display) -> PyErr {
    RunError::new_err(e.to_string())
}

/// A Python value as the TOML value a scene field takes: bool, int, float,
/// str, a list of them, or a dict (a table).
pub fn to_toml(value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return value
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| {
                PyTypeError::new_err(format!("{value} does not fit a 64-bit whole number"))
            });
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            table.insert(k.extract::<String>()?, to_toml(&v)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = value.extract()?;
        return items
            .iter()
            .map(to_toml)
            .collect::<PyResult<_>>()
            .map(toml::Value::Array);
    }
    // numpy scalars and other numbers: as a float when they say they are one.
    if let Ok(x) = value.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err(PyTypeError::new_err(format!(
        "a scene value must be a bool, int, float, str, list or dict, not {}",
        value.get_type().name()?
    )))
}

/// `key=value` as `--set` takes it, the Python value written as TOML.
pub fn override_of(key: &str, value: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(tissue::scene::override_argument(key, &to_toml(value)?))
}

/// A TOML value as the Python value of the same meaning.
pub fn from_toml<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(x) => x.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(a) => {
            let items = a
                .iter()
                .map(|v| from_toml(py, v))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, v) in t {
                d.set_item(k, from_toml(py, v)?)?;
            }
            d.into_any()
        }
    })
}

/// JSON text as Python values (through Python's own `json`, so that a
/// summary reads as `json.load` of its file would).
pub fn from_json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// An array's values as a numpy array of its shape (a copy).
pub fn to_numpy<'py>(
    py: Python<'py>,
    shape: &[usize],
    values: &Values,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match values {
        Values::F64(v) => PyArray1::from_vec(py, v.clone())
            .reshape(shape.to_vec())?
            .into_any(),
        Values::U64(v) => PyArray1::from_vec(py, v.clone())
            .reshape(shape.to_vec())?
            .into_any(),
    })
}

/// Named arrays as a dict of numpy arrays, in their order.
pub fn arrays_dict<'py>(py: Python<'py>, arrays: &[NamedArray]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for a in arrays {
        d.set_item(a.name, to_numpy(py, &a.shape, &a.values)?)?;
    }
    Ok(d)
}

/// A `.npy` file the program wrote (`<f8` or `<u8`), as a numpy array;
/// an error naming the file otherwise.
pub fn read_array<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyAny>> {
    let (shape, values) = match read_npy::<f64>(path) {
        Ok((s, v)) => (s, Values::F64(v)),
        Err(e) => match read_npy::<u64>(path) {
            Ok((s, v)) => (s, Values::U64(v)),
            Err(_) => return Err(dir_error(e)),
        },
    };
    to_numpy(py, &shape, &values)
}

/// A time span in whole steps of `dt`: finite and >= 0, refused with a
/// message naming `what` otherwise.
pub fn steps_of(what: &str, span: f64, dt: f64) -> PyResult<u64> {
    if !span.is_finite() || span < 0.0 {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "{what} = {span} is not allowed: must be a finite number >= 0 (time units)"
        )));
    }
    Ok((span / dt).round() as u64)
}
