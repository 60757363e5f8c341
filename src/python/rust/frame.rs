//! `tissue.Frame`: one state of a tissue (a simulation's now, a run's final
//! state, a trajectory frame) as numpy arrays, and as the picture
//! `plots/tissue.png` shows.

use crate::convert::{arrays_dict, run_error};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use tissue::io::frames::TissueFrame;
use tissue::io::movie::png_bytes;
use tissue::io::picture::render_rgb;
use tissue::io::run_dir::{state_arrays, NamedArray};
use tissue::io::snapshot::snapshot_picture;
use tissue::scene::Scene as CoreScene;
use tissue_models::{Snapshot, Vec2};

/// One state of a tissue, copied out: the arrays of a run's `final/`
/// (vertices, corner lists as offsets + indices, centres, tags, polarity,
/// box) and per cell its area, perimeter, shape index and side count, all
/// in the model's cell order. For the SPV the vertices are the Voronoi
/// vertices and the corner lists its polygons. In Jupyter it shows itself
/// as the run's snapshot picture.
#[pyclass(module = "tissue._tissue", frozen)]
pub struct Frame {
    snap: Snapshot,
    polarity: Option<Vec<f64>>,
    shapes: TissueFrame,
    scene: CoreScene,
}

impl Frame {
    /// The frame of `snap` (with `polarity`), whose whole polygons are
    /// `shapes`, of a run of `scene`.
    pub fn new(
        snap: Snapshot,
        polarity: Option<Vec<f64>>,
        shapes: TissueFrame,
        scene: CoreScene,
    ) -> Self {
        Self {
            snap,
            polarity,
            shapes,
            scene,
        }
    }

    fn named(&self) -> Vec<NamedArray> {
        state_arrays(&self.snap, self.shapes.box_sides, self.polarity.as_deref())
    }

    fn per_cell<'py>(
        &self,
        py: Python<'py>,
        f: impl Fn(usize) -> f64,
    ) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, (0..self.shapes.cells.len()).map(f).collect())
    }
}

/// The PNG bytes of the snapshot picture of `frame` of a run of `scene`.
fn picture_png(scene: &CoreScene, frame: &TissueFrame) -> PyResult<Vec<u8>> {
    let picture = snapshot_picture(scene, frame);
    let (layout, rgb) = render_rgb(&picture).map_err(run_error)?;
    png_bytes(layout.size, &rgb).map_err(run_error)
}

fn points<'py>(py: Python<'py>, p: &[Vec2]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = p.iter().flat_map(|q| [q.x, q.y]).collect();
    Ok(PyArray1::from_vec(py, flat)
        .reshape([p.len(), 2])?
        .into_any())
}

#[pymethods]
impl Frame {
    /// Time of the state (of the run proper).
    #[getter]
    fn time(&self) -> f64 {
        self.shapes.time
    }

    /// Box sides `[Lx, Ly]`.
    #[getter]
    fn r#box<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.shapes.box_sides.to_vec())
    }

    /// Polygon corners `(V, 2)`, wrapped into the box.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        points(py, &self.snap.vertices)
    }

    /// `cell_offsets[a]:cell_offsets[a+1]` indexes `cell_vertices` for cell
    /// `a` (N + 1 entries).
    #[getter]
    fn cell_offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.snap.cell_offsets.clone())
    }

    /// Every cell's corner indices into `vertices`, counter-clockwise,
    /// concatenated.
    #[getter]
    fn cell_vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.snap.cell_vertices.clone())
    }

    /// Cell centres `(N, 2)` (centroids, or the SPV's generators), wrapped.
    #[getter]
    fn centres<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        points(py, &self.snap.centres)
    }

    /// Stable cell tags (N).
    #[getter]
    fn tags<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.snap.tags.clone())
    }

    /// Polarity angles in radians (N), or None for a model without them.
    #[getter]
    fn polarity<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.polarity.clone().map(|p| PyArray1::from_vec(py, p))
    }

    /// Cell areas (N).
    #[getter]
    fn area<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.per_cell(py, |a| self.shapes.cells[a].area())
    }

    /// Cell perimeters (N).
    #[getter]
    fn perimeter<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.per_cell(py, |a| self.shapes.cells[a].perimeter())
    }

    /// Shape indices `P / sqrt(A)` (N).
    #[getter]
    fn shape_index<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.per_cell(py, |a| self.shapes.cells[a].shape_index())
    }

    /// Side counts (N).
    #[getter]
    fn sides<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        let n = self.shapes.cells.iter().map(|c| c.corners.len() as u64);
        PyArray1::from_vec(py, n.collect())
    }

    /// Whether each cell is a tracer of a cycling run (never divides or
    /// dies); all False without cycling.
    #[getter]
    fn tracer<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(py, self.shapes.cells.iter().map(|c| c.tracer).collect())
    }

    /// Whether each cell is dying (apoptosis started, not yet removed).
    #[getter]
    fn dying<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(py, self.shapes.cells.iter().map(|c| c.dying).collect())
    }

    /// Every cell as one whole polygon: a list of `(k, 2)` arrays of its
    /// corners, unwrapped around its centre (a cell across the box edge is
    /// not torn; draw it with matplotlib's `Polygon`).
    #[getter]
    fn polygons<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items = self
            .shapes
            .cells
            .iter()
            .map(|c| points(py, &c.corners))
            .collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }

    /// The arrays a run directory's `final/` holds, by file name.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        arrays_dict(py, &self.named())
    }

    /// The snapshot picture (`plots/tissue.png`'s drawing) as PNG bytes.
    pub(crate) fn _repr_png_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = py.detach(|| picture_png(&self.scene, &self.shapes))?;
        Ok(PyBytes::new(py, &bytes))
    }

    fn __len__(&self) -> usize {
        self.shapes.cells.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Frame({}, t={}, n_cells={})",
            self.scene.model.kind.name(),
            self.shapes.time,
            self.shapes.cells.len()
        )
    }
}
