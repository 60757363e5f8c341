//! The run directory: resolved scene, metadata, summary and final state.
//!
//! Every file is written to a temporary name in the same directory and then
//! renamed, so a reader never sees half a file. Arrays are `.npy` files
//! (NumPy's own format, version 1.0), which `numpy.load` reads with no other
//! package.

use anyhow::{Context, Result};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use tissue_models::tissue::Snapshot;
use tissue_models::Vec2;

/// Checks that `dir` may receive a new run: it must not exist, or be an empty
/// directory, so that no earlier result is overwritten. The error is the
/// one-line message for the user.
pub fn check_fresh_run_dir(dir: &Path) -> std::result::Result<(), String> {
    let empty = !dir.exists()
        || (dir.is_dir()
            && std::fs::read_dir(dir)
                .map(|mut d| d.next().is_none())
                .unwrap_or(false));
    if empty {
        Ok(())
    } else if !dir.is_dir() {
        Err(format!(
            "output directory {} is a file, not a directory; choose another --out",
            dir.display()
        ))
    } else {
        Err(format!(
            "output directory {} already exists and is not empty; choose another --out (or \
             --force to replace an earlier output of the same command)",
            dir.display()
        ))
    }
}

/// Whether `name` is an entry a run writes into its directory (for
/// `--force`): the files and folders listed in [`crate::runner`]'s layout.
pub fn owns_run_entry(name: &str) -> bool {
    matches!(
        name,
        "scene.toml"
            | "meta.json"
            | "summary.json"
            | "checkpoint.json"
            | "final"
            | "last_valid"
            | "observables"
            | "plots"
            | "trajectory"
            | "events.csv"
            | "replicas"
    ) || name.contains(".partial.")
}

/// Creates `dir` for a new run (see [`check_fresh_run_dir`]).
pub fn create_run_dir(dir: &Path) -> Result<()> {
    check_fresh_run_dir(dir).map_err(anyhow::Error::msg)?;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))
}

/// An output directory assembled under a hidden name beside it
/// (`.NAME.partial.PID`) and renamed to its name when complete, so a reader
/// (or a user after a failure) never finds half of it.
pub struct PartialDir {
    work: PathBuf,
    out: PathBuf,
}

impl PartialDir {
    /// Starts `out`, which must be fresh (see [`check_fresh_run_dir`]).
    pub fn new(out: &Path) -> Result<Self> {
        check_fresh_run_dir(out).map_err(anyhow::Error::msg)?;
        let name = out
            .file_name()
            .map_or("out".into(), |n| n.to_string_lossy().to_string());
        let work = out.with_file_name(format!(".{name}.partial.{}", std::process::id()));
        if work.exists() {
            std::fs::remove_dir_all(&work)?;
        }
        std::fs::create_dir_all(&work)
            .with_context(|| format!("cannot create {}", work.display()))?;
        Ok(Self {
            work,
            out: out.to_path_buf(),
        })
    }

    /// Where the files go until [`PartialDir::finish`].
    pub fn path(&self) -> &Path {
        &self.work
    }

    /// Renames the directory to its name.
    pub fn finish(self) -> Result<()> {
        if self.out.exists() {
            // Checked empty when started.
            std::fs::remove_dir(&self.out)
                .with_context(|| format!("cannot replace {}", self.out.display()))?;
        }
        std::fs::rename(&self.work, &self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))
    }
}

/// Writes `bytes` to `path` atomically (temporary file + rename): `path`
/// holds either its previous content or the new one, never part of it. On
/// a failed write (a full disk) the temporary file is removed, so it takes
/// no space, and the error names `path` and the cause.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = tmp_name(path);
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", path.display()));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        anyhow::Error::new(e).context(format!("cannot write {}", path.display()))
    })
}

/// `NAME.partial.PID.K`: unique to this process and call, so that two
/// processes (sweep tasks on a shared file system) writing the same file
/// never write into one temporary file; the rename decides.
fn tmp_name(path: &Path) -> PathBuf {
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let k = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".partial.{}.{k}", std::process::id()));
    path.with_file_name(name)
}

/// Writes a value as pretty JSON, atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// An array element type that `.npy` can describe.
pub trait NpyElement: Copy {
    /// NumPy dtype string, little-endian.
    const DESCR: &'static str;
    /// Little-endian bytes of the value.
    fn put(self, out: &mut Vec<u8>);
    /// The value of little-endian bytes.
    fn get(bytes: [u8; 8]) -> Self;
}

impl NpyElement for f64 {
    const DESCR: &'static str = "<f8";
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn get(bytes: [u8; 8]) -> Self {
        f64::from_le_bytes(bytes)
    }
}

impl NpyElement for u64 {
    const DESCR: &'static str = "<u8";
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn get(bytes: [u8; 8]) -> Self {
        u64::from_le_bytes(bytes)
    }
}

/// Reads a `.npy` file of 8-byte elements written by [`write_npy`] (format
/// 1.0, C order, the dtype of `T`): returns its shape and data.
pub fn read_npy<T: NpyElement>(path: &Path) -> Result<(Vec<usize>, Vec<T>)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let bad =
        |why: &str| anyhow::anyhow!("{}: not a .npy file of {}: {why}", path.display(), T::DESCR);
    if bytes.len() < 10 || &bytes[..8] != b"\x93NUMPY\x01\x00" {
        return Err(bad("bad magic or version"));
    }
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(
        bytes
            .get(10..10 + header_len)
            .ok_or_else(|| bad("short header"))?,
    )
    .map_err(|_| bad("header is not text"))?;
    if !header.contains(&format!("'descr': '{}'", T::DESCR))
        || !header.contains("'fortran_order': False")
    {
        return Err(bad("other dtype or Fortran order"));
    }
    let shape_text = header
        .split("'shape': (")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .ok_or_else(|| bad("no shape"))?;
    let shape: Vec<usize> = shape_text
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().map_err(|_| bad("bad shape")))
        .collect::<Result<_>>()?;
    let n: usize = shape.iter().product();
    let body = &bytes[10 + header_len..];
    if body.len() != 8 * n {
        return Err(bad("data length does not match the shape"));
    }
    let data = body
        .chunks_exact(8)
        .map(|c| T::get(c.try_into().expect("chunks of 8")))
        .collect();
    Ok((shape, data))
}

/// Encodes a C-ordered array of the given shape as `.npy` (format 1.0).
pub fn npy_bytes<T: NpyElement>(shape: &[usize], data: &[T]) -> Vec<u8> {
    debug_assert_eq!(shape.iter().product::<usize>(), data.len());
    let dims = match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {dims}, }}",
        T::DESCR
    );
    // Magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
    let total = 10 + header.len() + 1;
    header.extend(std::iter::repeat_n(' ', (64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for &x in data {
        x.put(&mut out);
    }
    out
}

/// Writes a `.npy` file atomically.
pub fn write_npy<T: NpyElement>(path: &Path, shape: &[usize], data: &[T]) -> Result<()> {
    write_atomic(path, &npy_bytes(shape, data))
}

fn flatten(points: &[Vec2]) -> Vec<f64> {
    points.iter().flat_map(|p| [p.x, p.y]).collect()
}

/// The inverse of the layout of an `(n, 2)` array: consecutive pairs as
/// points (a trailing odd value is dropped).
pub fn unflatten(xy: &[f64]) -> Vec<Vec2> {
    xy.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect()
}

/// The values of one named array.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// `<f8`.
    F64(Vec<f64>),
    /// `<u8`.
    U64(Vec<u64>),
}

/// An array as a run directory holds it: `NAME.npy` of this shape (C
/// order). The one list of what a directory's arrays are, for the files
/// and for the Python module alike.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedArray {
    /// The file name without `.npy`.
    pub name: &'static str,
    /// The shape.
    pub shape: Vec<usize>,
    /// The values, `shape`'s product of them.
    pub values: Values,
}

impl NamedArray {
    /// A one-dimensional array of floats.
    pub fn vector(name: &'static str, v: &[f64]) -> Self {
        Self {
            name,
            shape: vec![v.len()],
            values: Values::F64(v.to_vec()),
        }
    }

    /// Points as an `(n, 2)` array.
    pub fn points(name: &'static str, p: &[Vec2]) -> Self {
        Self {
            name,
            shape: vec![p.len(), 2],
            values: Values::F64(flatten(p)),
        }
    }

    /// A one-dimensional array of whole numbers.
    pub fn indices(name: &'static str, v: &[u64]) -> Self {
        Self {
            name,
            shape: vec![v.len()],
            values: Values::U64(v.to_vec()),
        }
    }

    /// Writes `dir/NAME.npy` atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(format!("{}.npy", self.name));
        match &self.values {
            Values::F64(v) => write_npy(&path, &self.shape, v),
            Values::U64(v) => write_npy(&path, &self.shape, v),
        }
    }
}

/// The arrays of a state: `vertices` (V x 2), `cell_offsets` (N + 1),
/// `cell_vertices`, `centres` (N x 2), `tags` (N), `box` ([Lx, Ly]) and,
/// when given, `polarity` (N).
pub fn state_arrays(
    snap: &Snapshot,
    box_sides: [f64; 2],
    polarity: Option<&[f64]>,
) -> Vec<NamedArray> {
    let mut arrays = vec![
        NamedArray::points("vertices", &snap.vertices),
        NamedArray::indices("cell_offsets", &snap.cell_offsets),
        NamedArray::indices("cell_vertices", &snap.cell_vertices),
        NamedArray::points("centres", &snap.centres),
        NamedArray::indices("tags", &snap.tags),
        NamedArray::vector("box", &box_sides),
    ];
    if let Some(p) = polarity {
        arrays.push(NamedArray::vector("polarity", p));
    }
    arrays
}

/// Writes a state's arrays ([`state_arrays`]) into `dir` (created if
/// needed), one `.npy` file each.
pub fn write_state(
    dir: &Path,
    snap: &Snapshot,
    box_sides: [f64; 2],
    polarity: Option<&[f64]>,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for a in state_arrays(snap, box_sides, polarity) {
        a.write(dir)?;
    }
    Ok(())
}

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil-from-days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_aligned_and_parsable() {
        let b = npy_bytes(&[2, 2], &[1.0f64, 2.0, 3.0, 4.0]);
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
        assert!(header.contains("'shape': (2, 2)") && header.ends_with('\n'));
        assert_eq!(b.len(), 10 + hlen + 32);
        let one = npy_bytes(&[3], &[1u64, 2, 3]);
        assert!(std::str::from_utf8(&one[10..74]).unwrap().contains("(3,)"));
    }

    #[test]
    fn utc_now_is_plausible() {
        let t = utc_now();
        assert_eq!(t.len(), 20);
        assert!(t.starts_with("20") && t.ends_with('Z'));
    }
}
