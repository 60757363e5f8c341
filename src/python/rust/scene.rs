//! `tissue.Scene`: a validated scene, edited field by field with the same
//! checks as `--set`.

use crate::convert::{from_toml, override_of, scene_error};
use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::PathBuf;
use tissue::scene::{Scene as CoreScene, DEFAULT_SCENE};

/// A scene: the description of one run, every default filled in and every
/// field validated. Build one with `Scene.from_file`, `Scene.from_toml` or
/// `Scene.default`; change it with `scene.set(key, value)`. A refusal
/// raises `tissue.SceneError` with the command line's message.
#[pyclass(module = "tissue._tissue")]
pub struct Scene {
    pub(crate) inner: CoreScene,
    /// Where it came from, for `meta.json` and messages.
    pub(crate) source: String,
}

impl Scene {
    /// A Python scene of `scene`.
    pub fn of(scene: CoreScene, source: &str) -> Self {
        Self {
            inner: scene,
            source: source.to_string(),
        }
    }
}

/// Says, as Python `UserWarning`s, what `text` with `overrides` sets that
/// `scene` will not use (the command line's `warning:` lines).
fn warn(py: Python<'_>, scene: &CoreScene, text: &str, overrides: &[String]) -> PyResult<()> {
    for w in scene.warnings(text, overrides) {
        let message = std::ffi::CString::new(w).unwrap_or_default();
        PyErr::warn(
            py,
            &py.get_type::<pyo3::exceptions::PyUserWarning>(),
            &message,
            1,
        )?;
    }
    Ok(())
}

/// `--set` arguments of a dict of `key: value`.
fn overrides(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    for (k, v) in set.iter().flat_map(|d| d.iter()) {
        out.push(override_of(&k.extract::<String>()?, &v)?);
    }
    Ok(out)
}

#[pymethods]
impl Scene {
    /// The scene file at `path`, with `set` (a dict of dotted keys to
    /// values, as `--set KEY=VALUE`) applied.
    #[staticmethod]
    #[pyo3(signature = (path, set = None))]
    fn from_file(py: Python<'_>, path: PathBuf, set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let o = overrides(set)?;
        let scene = CoreScene::from_file(&path, &o).map_err(scene_error)?;
        warn(
            py,
            &scene,
            &std::fs::read_to_string(&path).unwrap_or_default(),
            &o,
        )?;
        Ok(Self::of(scene, &path.display().to_string()))
    }

    /// The scene written in `text` (TOML), with `set` applied.
    #[staticmethod]
    #[pyo3(signature = (text, set = None))]
    fn from_toml(py: Python<'_>, text: &str, set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let o = overrides(set)?;
        let scene = CoreScene::from_text(text, "scene text", &o).map_err(scene_error)?;
        warn(py, &scene, text, &o)?;
        Ok(Self::of(scene, "scene text"))
    }

    /// The embedded default scene (`configs/avm.toml`: AVM, N = 300), with
    /// `set` applied.
    #[staticmethod]
    #[pyo3(signature = (set = None))]
    fn default(py: Python<'_>, set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let name = "embedded default scene";
        let o = overrides(set)?;
        let scene = CoreScene::from_text(DEFAULT_SCENE, name, &o).map_err(scene_error)?;
        warn(py, &scene, DEFAULT_SCENE, &o)?;
        Ok(Self::of(scene, name))
    }

    /// Sets the field `key` (a dotted path, `"model.s0"`) to `value`, or
    /// removes it (its default again; a table: the scene goes without it)
    /// when `value` is None. Validated as `--set` is: on a refusal the
    /// scene is unchanged.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner = if value.is_none() {
            self.inner.without("scene.set", key)
        } else {
            self.inner
                .with_override("scene.set", &override_of(key, value)?)
        }
        .map_err(scene_error)?;
        Ok(())
    }

    /// The scene as TOML, every default written out (what `scene.toml` of
    /// a run directory holds).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The scene as nested dicts (tables) of values.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let table: toml::Value = toml::from_str(&self.to_toml())
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        from_toml(py, &table)
    }

    /// `scene["model.s0"]`: the value of a dotted key.
    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let mut cur = self.to_dict(py)?;
        for part in key.split('.') {
            cur = cur
                .cast::<PyDict>()
                .ok()
                .and_then(|d| d.get_item(part).ok().flatten())
                .ok_or_else(|| PyKeyError::new_err(format!("the scene has no field `{key}`")))?;
        }
        Ok(cur)
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        let m = &s.model;
        let drive = if m.kind.is_active() {
            format!("v0={}", m.v0)
        } else {
            format!("temperature={}", m.temperature)
        };
        format!(
            "Scene({}, n_cells={}, s0={}, {drive}, duration={}, seed={})",
            m.kind.name(),
            m.n_cells,
            m.s0,
            s.run.duration,
            s.seed
        )
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.to_toml() == other.to_toml()
    }

    /// A scene's own resolved TOML read back (what pickling uses; no
    /// warnings: every field of a resolved scene is written out).
    #[staticmethod]
    fn _from_resolved(text: &str) -> PyResult<Self> {
        let scene = CoreScene::from_text(text, "scene text", &[]).map_err(scene_error)?;
        Ok(Self::of(scene, "scene text"))
    }

    /// Pickles as its TOML.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let from_toml = py.get_type::<Self>().getattr("_from_resolved")?;
        PyTuple::new(
            py,
            [
                from_toml,
                PyTuple::new(py, [slf.borrow().inner.to_toml()])?.into_any(),
            ],
        )
    }

    /// The source the scene came from (a path, `scene text` or the
    /// embedded default).
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }
}
