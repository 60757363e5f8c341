//! ParaView files: one VTK XML PolyData file (`.vtp`) per frame and a `.pvd`
//! collection that lists them with their times, written from the format's
//! documentation (docs.vtk.org, "VTK File Formats": XML PolyData, appended
//! data, the zlib compressor; the ParaView Data collection).
//!
//! The arrays are binary, appended after the XML as raw bytes
//! (`<AppendedData encoding="raw">`), each compressed with zlib in one block
//! (`compressor="vtkZLibDataCompressor"`, `header_type="UInt64"`: a header
//! of the block count, the block size, the last block's size and the
//! compressed size, then the compressed bytes); values are little-endian,
//! exact. What that saves against ASCII: `benchmarks/results/pictures.md`.
//!
//! Each cell is one polygon with its own copies of its corners, unwrapped
//! around its centre (a cell across the box edge stays whole and sticks out
//! of the box; the polygons' areas sum to the box area). Point data: the
//! corner's vertex index in the frame (equal indices are one mesh vertex).
//! Cell data: tag, shape index, area, sides, tracer, dying, and for active
//! models the polarity as a 3-vector (z = 0).
//!
//! No VTK crate is used: the maintained-looking one (vtkio) has had no
//! stable release since 2021 and brings a parser stack for what is a
//! hundred lines of writing; flate2 (pure Rust) compresses.

use crate::io::frames::TissueFrame;
use flate2::write::ZlibEncoder;
use flate2::Compression;
use std::fmt::Write as _;
use std::io::Write as _;

/// The XML of a file being written and the appended bytes of its arrays.
struct Appended {
    xml: String,
    data: Vec<u8>,
}

impl Appended {
    /// Declares an array of `components`-vectors of VTK type `kind` whose
    /// little-endian bytes are `bytes`, and appends them compressed.
    fn array(&mut self, kind: &str, name: &str, components: usize, bytes: &[u8]) {
        let _ = writeln!(
            self.xml,
            "        <DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{components}\" \
             format=\"appended\" offset=\"{}\"/>",
            self.data.len()
        );
        let mut z = ZlibEncoder::new(Vec::new(), Compression::default());
        // Writing into a Vec cannot fail.
        let _ = z.write_all(bytes);
        let compressed = z.finish().unwrap_or_default();
        let n = bytes.len() as u64;
        // One block of all the bytes: count, block size, last block's size
        // (0: the last block is full), compressed size.
        for h in [u64::from(n > 0), n, 0, compressed.len() as u64] {
            self.data.extend_from_slice(&h.to_le_bytes());
        }
        self.data.extend_from_slice(&compressed);
    }
}

fn f64s(values: impl Iterator<Item = f64>) -> Vec<u8> {
    values.flat_map(f64::to_le_bytes).collect()
}

fn i64s(values: impl Iterator<Item = i64>) -> Vec<u8> {
    values.flat_map(i64::to_le_bytes).collect()
}

/// The `.vtp` file of one frame.
pub fn polydata(frame: &TissueFrame) -> Vec<u8> {
    let cells = &frame.cells;
    let n_points: usize = cells.iter().map(|c| c.corners.len()).sum();
    let mut f = Appended {
        xml: String::with_capacity(4096),
        data: Vec::with_capacity(40 * n_points),
    };
    f.xml.push_str("<?xml version=\"1.0\"?>\n");
    f.xml.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n",
    );
    f.xml.push_str("  <PolyData>\n");
    let _ = writeln!(
        f.xml,
        "    <Piece NumberOfPoints=\"{n_points}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        cells.len()
    );
    f.xml.push_str("      <PointData Scalars=\"vertex\">\n");
    let ids = i64s(
        cells
            .iter()
            .flat_map(|c| c.corner_ids.iter().map(|&v| v as i64)),
    );
    f.array("Int64", "vertex", 1, &ids);
    f.xml.push_str("      </PointData>\n");
    let polar = cells.iter().all(|c| c.polarity.is_some()) && !cells.is_empty();
    let vectors = if polar { " Vectors=\"polarity\"" } else { "" };
    let _ = writeln!(f.xml, "      <CellData Scalars=\"shape_index\"{vectors}>");
    f.array("Int64", "tag", 1, &i64s(cells.iter().map(|c| c.tag as i64)));
    let shape = f64s(cells.iter().map(|c| c.shape_index()));
    f.array("Float64", "shape_index", 1, &shape);
    f.array("Float64", "area", 1, &f64s(cells.iter().map(|c| c.area())));
    let sides: Vec<u8> = cells
        .iter()
        .flat_map(|c| (c.corners.len() as i32).to_le_bytes())
        .collect();
    f.array("Int32", "sides", 1, &sides);
    let tracer: Vec<u8> = cells.iter().map(|c| u8::from(c.tracer)).collect();
    f.array("UInt8", "tracer", 1, &tracer);
    let dying: Vec<u8> = cells.iter().map(|c| u8::from(c.dying)).collect();
    f.array("UInt8", "dying", 1, &dying);
    if polar {
        let p = f64s(cells.iter().flat_map(|c| {
            let (sin, cos) = c.polarity.unwrap_or(0.0).sin_cos();
            [cos, sin, 0.0]
        }));
        f.array("Float64", "polarity", 3, &p);
    }
    f.xml.push_str("      </CellData>\n      <Points>\n");
    let points = f64s(
        cells
            .iter()
            .flat_map(|c| c.corners.iter().flat_map(|p| [p.x, p.y, 0.0])),
    );
    f.array("Float64", "Points", 3, &points);
    f.xml.push_str("      </Points>\n      <Polys>\n");
    f.array("Int64", "connectivity", 1, &i64s(0..n_points as i64));
    let mut end = 0i64;
    let offsets = i64s(cells.iter().map(|c| {
        end += c.corners.len() as i64;
        end
    }));
    f.array("Int64", "offsets", 1, &offsets);
    f.xml
        .push_str("      </Polys>\n    </Piece>\n  </PolyData>\n");
    f.xml.push_str("  <AppendedData encoding=\"raw\">\n   _");
    let mut out = f.xml.into_bytes();
    out.extend_from_slice(&f.data);
    out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    out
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
        let bytes = polydata(&f);
        let xml_end = bytes.windows(4).position(|w| w == b"   _").unwrap();
        let text = String::from_utf8_lossy(&bytes[..xml_end]).to_string();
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
        // The Points array decompresses to the unwrapped corners.
        let offset: usize = text
            .split("Name=\"Points\"")
            .nth(1)
            .and_then(|t| t.split("offset=\"").nth(1))
            .and_then(|t| t.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        let data = &bytes[xml_end + 4..];
        let word = |k: usize| {
            u64::from_le_bytes(data[offset + 8 * k..offset + 8 * k + 8].try_into().unwrap())
        };
        assert_eq!((word(0), word(1), word(2)), (1, 4 * 3 * 8, 0));
        let z = &data[offset + 32..offset + 32 + word(3) as usize];
        let mut raw = Vec::new();
        std::io::Read::read_to_end(&mut flate2::read::ZlibDecoder::new(z), &mut raw).unwrap();
        let first: Vec<f64> = raw[..24]
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(first, vec![-0.5, -0.5, 0.0], "{text}");
        let pvd = collection(&[(2.0, "frame_000000.vtp".into())]);
        assert!(pvd.contains("timestep=\"2e0\""));
    }
}
