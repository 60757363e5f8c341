"""Reads a `tissue export --vtk` directory back with VTK itself (the library
ParaView is built on) and checks it against the run's trajectory (numpy):
as many polygons as cells in every frame, the polygons' areas from the
file's points summing to the box area, the cell data arrays, the tags and
the tracer count, and the .pvd collection's times and files.

usage: python3 check.py RUN_DIR EXPORT_DIR
"""
import glob
import sys
import xml.etree.ElementTree as ET

import numpy as np
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
from vtkmodules.util.numpy_support import vtk_to_numpy

run, export = sys.argv[1], sys.argv[2]

# The trajectory, frame by frame.
times, cells, tags = [], [], []
for chunk in sorted(glob.glob(f"{run}/trajectory/chunk_*[0-9]")):
    t = np.load(f"{chunk}/time.npy")
    fc = np.load(f"{chunk}/frame_cells.npy")
    tg = np.load(f"{chunk}/tags.npy")
    for f in range(len(t)):
        times.append(t[f])
        cells.append(int(fc[f + 1] - fc[f]))
        tags.append(tg[fc[f]:fc[f + 1]])
    box = np.load(f"{chunk}/box.npy")
box_area = box[0] * box[1]

datasets = ET.parse(f"{export}/tissue.pvd").getroot().find("Collection").findall("DataSet")
assert len(datasets) == len(times), (len(datasets), len(times))
expected = {"tag", "shape_index", "area", "sides", "tracer", "dying"}
for k, ds in enumerate(datasets):
    assert float(ds.get("timestep")) == times[k], (ds.get("timestep"), times[k])
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(f"{export}/{ds.get('file')}")
    reader.Update()
    poly = reader.GetOutput()
    assert poly.GetNumberOfPolys() == cells[k], (poly.GetNumberOfPolys(), cells[k])
    points = vtk_to_numpy(poly.GetPoints().GetData())
    offsets = vtk_to_numpy(poly.GetPolys().GetOffsetsArray())
    conn = vtk_to_numpy(poly.GetPolys().GetConnectivityArray())
    areas = []
    for a in range(cells[k]):
        p = points[conn[offsets[a]:offsets[a + 1]], :2]
        x, y = p[:, 0], p[:, 1]
        areas.append(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    areas = np.array(areas)
    assert abs(areas.sum() - box_area) < 1e-9 * box_area, (areas.sum(), box_area)
    data = poly.GetCellData()
    names = {data.GetArrayName(i) for i in range(data.GetNumberOfArrays())}
    assert expected <= names, names
    assert np.allclose(vtk_to_numpy(data.GetArray("area")), areas, rtol=1e-12, atol=1e-14)
    assert (vtk_to_numpy(data.GetArray("tag")) == tags[k]).all()
    assert poly.GetPointData().GetArray("vertex").GetNumberOfTuples() == len(points)
    if "polarity" in names:
        n = vtk_to_numpy(data.GetArray("polarity"))
        assert n.shape == (cells[k], 3) and np.allclose(np.hypot(n[:, 0], n[:, 1]), 1.0)
    if k == 0:
        tracers = int(vtk_to_numpy(data.GetArray("tracer")).sum())
print(f"vtk: {len(datasets)} frames read back, {cells[0]} to {max(cells)} polygons, "
      f"areas sum to the box area {box_area:.6g}, {tracers} tracers")
