//! ParaView files: one VTK XML PolyData file (`.vtp`) per frame and a `.pvd`
//! collection that lists them with their times, written from the format's
//! documentation (docs.vtk.org, "VTK File Formats": XML PolyData and the
//! ParaView Data collection) as ASCII data arrays.
//!
//! Each cell is one polygon with its own copies of its corners, unwrapped
//! around its centre (a cell across the box edge stays whole and sticks out
//! of the box; the polygons' areas sum to the box area). Point data: the
//! corner's vertex index in the frame (equal indices are one mesh vertex).
//! Cell data: tag, shape index, area, sides, tracer, dying, and for active
//! models the polarity as a 3-vector (z = 0).
//!
//! No crate is used: the maintained-looking one (vtkio) has had no stable
//! release since 2021 and brings a parser stack for what is a hundred lines
//! of writing.

use crate::io::frames::TissueFrame;
use std::fmt::Write;

/// The `.vtp` text of one frame.
pub fn polydata(frame: &TissueFrame) -> String {
    let cells = &frame.cells;
    let n_points: usize = cells.iter().map(|c| c.corners.len()).sum();
    let mut s = String::with_capacity(200 * n_points);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
    s.push_str("  <PolyData>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n_points}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        cells.len()
    );
    s.push_str("      <PointData Scalars=\"vertex\">\n");
    array(
        &mut s,
        "Int64",
        "vertex",
        1,
        cells
            .iter()
            .flat_map(|c| c.corner_ids.iter().map(|v| v.to_string())),
    );
    s.push_str("      </PointData>\n");
    let vectors = if cells.iter().all(|c| c.polarity.is_some()) && !cells.is_empty() {
        " Vectors=\"polarity\""
    } else {
        ""
    };
    let _ = writeln!(s, "      <CellData Scalars=\"shape_index\"{vectors}>");
    array(
        &mut s,
        "Int64",
        "tag",
        1,
        cells.iter().map(|c| c.tag.to_string()),
    );
    array(
        &mut s,
        "Float64",
        "shape_index",
        1,
        cells.iter().map(|c| number(c.shape_index())),
    );
    array(
        &mut s,
        "Float64",
        "area",
        1,
        cells.iter().map(|c| number(c.area())),
    );
    array(
        &mut s,
        "Int32",
        "sides",
        1,
        cells.iter().map(|c| c.corners.len().to_string()),
    );
    let flag = |b: bool| if b { "1" } else { "0" }.to_string();
    array(
        &mut s,
        "UInt8",
        "tracer",
        1,
        cells.iter().map(|c| flag(c.tracer)),
    );
    array(
        &mut s,
        "UInt8",
        "dying",
        1,
        cells.iter().map(|c| flag(c.dying)),
    );
    if !vectors.is_empty() {
        array(
            &mut s,
            "Float64",
            "polarity",
            3,
            cells.iter().map(|c| {
                let (sin, cos) = c.polarity.unwrap_or(0.0).sin_cos();
                format!("{} {} 0", number(cos), number(sin))
            }),
        );
    }
    s.push_str("      </CellData>\n      <Points>\n");
    array(
        &mut s,
        "Float64",
        "Points",
        3,
        cells.iter().flat_map(|c| {
            c.corners
                .iter()
                .map(|p| format!("{} {} 0", number(p.x), number(p.y)))
        }),
    );
    s.push_str("      </Points>\n      <Polys>\n");
    array(
        &mut s,
        "Int64",
        "connectivity",
        1,
        (0..n_points).map(|i| i.to_string()),
    );
    let mut end = 0;
    array(
        &mut s,
        "Int64",
        "offsets",
        1,
        cells.iter().map(|c| {
            end += c.corners.len();
            end.to_string()
        }),
    );
    s.push_str("      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}

/// The `.pvd` collection of `(time, file name)` frames.
pub fn collection(frames: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" \
         byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, file) in frames {
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{file}\"/>",
            number(*t)
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

/// A finite number exactly (shortest round trip); NaN as VTK reads it.
fn number(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        "nan".into()
    }
}

fn array(
    s: &mut String,
    kind: &str,
    name: &str,
    components: usize,
    values: impl Iterator<Item = String>,
) {
    let _ = writeln!(
        s,
        "        <DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{components}\" \
         format=\"ascii\">"
    );
    let mut line = 0;
    for v in values {
        s.push_str(if line == 0 { "          " } else { " " });
        s.push_str(&v);
        line += 1;
        if line == 8 {
            s.push('\n');
            line = 0;
        }
    }
    if line != 0 {
        s.push('\n');
    }
    s.push_str("        </DataArray>\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::frames::tests::corner_square;
    use crate::io::frames::RunMarks;

    #[test]
    fn a_frame_lists_its_polygons_and_arrays() {
        let snap = corner_square();
        let f =
            TissueFrame::new(2.0, [4.0, 4.0], &snap, Some(&[0.0]), &RunMarks::default()).unwrap();
        let text = polydata(&f);
        assert!(text.contains("NumberOfPoints=\"4\""));
        assert!(text.contains("NumberOfPolys=\"1\""));
        for name in [
            "tag",
            "shape_index",
            "area",
            "sides",
            "tracer",
            "dying",
            "polarity",
        ] {
            assert!(text.contains(&format!("Name=\"{name}\"")), "{name}");
        }
        assert!(text.contains("-5e-1 -5e-1 0"), "{text}");
        let pvd = collection(&[(2.0, "frame_000000.vtp".into())]);
        assert!(pvd.contains("timestep=\"2e0\""));
    }
}
