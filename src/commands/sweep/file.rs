//! The sweep file and the points it resolves to.
//!
//! ```toml
//! base = "../avm.toml"          # the base scene, relative to this file (default: the embedded one)
//! replicas = 2                  # runs per parameter point, seeds derived as for run.replicas
//! set = ["run.duration=300"]    # overrides of every point
//!
//! [[axis]]
//! key = "model.s0"              # any --set key
//! values = [3.7, 3.8, 3.9]
//!
//! [[axis]]
//! key = "model.v0"
//! logspace = { from = 0.01, to = 0.5, count = 4 }   # or linspace
//! zip = "speed"                 # axes with one zip name vary together
//! ```
//!
//! Axes combine as a product, in file order (the last varies fastest); axes
//! that share a `zip` name advance together and must have equal lengths.
//! A *point* is one combination and one replica: one ordinary run directory.

use crate::io::meta::scene_hash;
use crate::scene::{override_argument, Scene, DEFAULT_SCENE};
use crate::stats::replica_seed;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// An axis's key and its values.
type AxisValues = (String, Vec<toml::Value>);

/// A sweep file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Base scene file, relative to the sweep file.
    #[serde(default)]
    pub base: Option<PathBuf>,
    /// Runs per parameter combination (>= 1).
    #[serde(default = "one")]
    pub replicas: u32,
    /// Overrides applied to every point before the axes.
    #[serde(default)]
    pub set: Vec<String>,
    /// The axes.
    #[serde(default)]
    pub axis: Vec<Axis>,
}

fn one() -> u32 {
    1
}

/// One axis: a scene key and its values.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// A dotted scene key, as for `--set`.
    pub key: String,
    /// Explicit values.
    #[serde(default)]
    pub values: Option<Vec<toml::Value>>,
    /// `count` values evenly spaced from `from` to `to`.
    #[serde(default)]
    pub linspace: Option<Range>,
    /// `count` values evenly spaced in log from `from` to `to`.
    #[serde(default)]
    pub logspace: Option<Range>,
    /// Axes with the same name are zipped instead of combined.
    #[serde(default)]
    pub zip: Option<String>,
}

/// A range of an axis.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (>= 1).
    pub count: u32,
}

/// One point of a sweep: its place, its axis values, its replica and the
/// scene it runs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Point {
    /// Index (what `--index` and a Slurm array task take).
    pub index: usize,
    /// Directory name under `points/`.
    pub name: String,
    /// `(key, value)` of every axis, in file order.
    pub values: Vec<(String, toml::Value)>,
    /// Replica number (0 keeps the base seed).
    pub replica: u32,
    /// The point's seed.
    pub seed: u64,
    /// Fingerprint of the point's resolved scene.
    pub scene_hash: String,
    /// The resolved scene (TOML).
    pub scene: String,
}

impl Point {
    /// The point's scene.
    pub fn scene(&self) -> Scene {
        Scene::from_text(&self.scene, &self.name, &[]).expect("a resolved scene reads back")
    }

    /// The value of axis `key` as a number, if it has one.
    pub fn number(&self, key: &str) -> Option<f64> {
        self.values
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| v.as_float().or(v.as_integer().map(|i| i as f64)))
    }
}

/// A resolved sweep: the source text's fingerprint and every point.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The axis keys, in file order.
    pub keys: Vec<String>,
    /// Every point.
    pub points: Vec<Point>,
}

impl Axis {
    /// The axis's values (a bad axis is a one-line error naming it).
    fn resolve(&self) -> Result<Vec<toml::Value>, String> {
        let name = &self.key;
        let ranges = [&self.linspace, &self.logspace];
        let given =
            usize::from(self.values.is_some()) + ranges.iter().filter(|r| r.is_some()).count();
        if given != 1 {
            return Err(format!(
                "axis {name}: give exactly one of values, linspace or logspace"
            ));
        }
        if let Some(v) = &self.values {
            if v.is_empty() {
                return Err(format!("axis {name}: values is empty"));
            }
            return Ok(v.clone());
        }
        let (r, log) = match (&self.linspace, &self.logspace) {
            (Some(r), _) => (*r, false),
            (_, Some(r)) => (*r, true),
            _ => unreachable!("one range is given"),
        };
        if r.count == 0 || !r.from.is_finite() || !r.to.is_finite() {
            return Err(format!(
                "axis {name}: a range needs finite from and to and count >= 1"
            ));
        }
        if log && (r.from <= 0.0 || r.to <= 0.0) {
            return Err(format!("axis {name}: logspace needs from > 0 and to > 0"));
        }
        let at = |i: u32| {
            let f = if r.count == 1 {
                0.0
            } else {
                f64::from(i) / f64::from(r.count - 1)
            };
            if log {
                (r.from.ln() + f * (r.to.ln() - r.from.ln())).exp()
            } else {
                r.from + f * (r.to - r.from)
            }
        };
        // Twelve significant digits: 0.1, not the 0.10000000000000002 of
        // exp(ln 0.01 + ln 10), in names, tables and scenes.
        let clean = |x: f64| format!("{x:.11e}").parse::<f64>().unwrap_or(x);
        Ok((0..r.count)
            .map(|i| toml::Value::Float(clean(at(i))))
            .collect())
    }
}

/// A value as it stands in a directory name.
fn label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(x) => format!("{x}"),
        other => other.to_string(),
    }
}

impl Sweep {
    /// Reads and resolves the sweep file at `path`; every point is
    /// validated with the scene's own validation. The error is one line
    /// naming the file, the point, the key and the value.
    pub fn from_file(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read sweep file {}: {e}", path.display()))?;
        let file: SweepFile =
            toml::from_str(&text).map_err(|e| format!("{}: {}", path.display(), e.message()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let (base_text, source) = match &file.base {
            Some(b) => {
                let p = dir.join(b);
                let t = std::fs::read_to_string(&p).map_err(|e| {
                    format!(
                        "{}: base = {}: cannot read {}: {e}",
                        path.display(),
                        b.display(),
                        p.display()
                    )
                })?;
                (t, p.display().to_string())
            }
            None => (DEFAULT_SCENE.to_string(), "embedded default scene".into()),
        };
        Self::resolve(&file, &base_text, &source).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The points of `file` on the base scene `base_text`.
    pub fn resolve(file: &SweepFile, base_text: &str, source: &str) -> Result<Self, String> {
        if file.replicas == 0 {
            return Err("replicas = 0 is not allowed: at least 1".into());
        }
        // The base and fixed overrides must be a valid scene themselves.
        Scene::from_text(base_text, source, &file.set).map_err(|e| e.to_string())?;
        // A key on two axes, or on an axis and in `set`, has no one value
        // per point.
        for (i, axis) in file.axis.iter().enumerate() {
            if file.axis[..i].iter().any(|a| a.key == axis.key) {
                return Err(format!(
                    "axis {} appears twice: each key may be one axis (zip two axes with zip = \"NAME\" to vary them together)",
                    axis.key
                ));
            }
            let fixed = |o: &String| o.split_once('=').is_some_and(|(k, _)| k.trim() == axis.key);
            if file.set.iter().any(fixed) {
                return Err(format!(
                    "{} is both an axis and in set: remove it from one of them",
                    axis.key
                ));
            }
        }
        // Groups: an unzipped axis alone, zipped axes together, in the
        // order of their first axis.
        let mut groups: Vec<(Option<String>, Vec<AxisValues>)> = Vec::new();
        for axis in &file.axis {
            let values = axis.resolve()?;
            match groups
                .iter_mut()
                .find(|(z, _)| z.is_some() && *z == axis.zip)
            {
                Some((_, members)) => {
                    if members[0].1.len() != values.len() {
                        return Err(format!(
                            "zipped axes {} and {} have {} and {} values; zipped axes need equal lengths",
                            members[0].0,
                            axis.key,
                            members[0].1.len(),
                            values.len()
                        ));
                    }
                    members.push((axis.key.clone(), values));
                }
                None => groups.push((axis.zip.clone(), vec![(axis.key.clone(), values)])),
            }
        }
        let keys: Vec<String> = groups
            .iter()
            .flat_map(|(_, m)| m.iter().map(|(k, _)| k.clone()))
            .collect();
        // The product over groups, the last group varying fastest.
        let mut combos: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
        for (_, members) in &groups {
            let n = members[0].1.len();
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    (0..n).map(move |i| {
                        let mut c = c.clone();
                        c.extend(members.iter().map(|(k, v)| (k.clone(), v[i].clone())));
                        c
                    })
                })
                .collect();
        }
        let mut points = Vec::new();
        for combo in combos {
            for replica in 0..file.replicas {
                let index = points.len();
                let mut overrides = file.set.clone();
                overrides.extend(combo.iter().map(|(k, v)| override_argument(k, v)));
                overrides.push("run.replicas=1".into());
                let what = || {
                    combo
                        .iter()
                        .map(|(k, v)| override_argument(k, v))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                let mut scene = Scene::from_text_as(base_text, source, &overrides, "")
                    .map_err(|e| format!("point {index} ({}): {e}", what()))?;
                scene.seed = replica_seed(scene.seed, replica);
                let mut name = format!("{index:04}");
                for (k, v) in &combo {
                    let short = k.rsplit('.').next().unwrap_or(k);
                    name.push_str(&format!("-{short}={}", label(v)));
                }
                name.push_str(&format!("-r{replica}"));
                points.push(Point {
                    index,
                    name: name.replace(['/', ' '], "_"),
                    values: combo.clone(),
                    replica,
                    seed: scene.seed,
                    scene_hash: scene_hash(&scene),
                    scene: scene.to_toml(),
                });
            }
        }
        Ok(Self { keys, points })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Result<Sweep, String> {
        let file: SweepFile = toml::from_str(text).map_err(|e| e.to_string())?;
        Sweep::resolve(&file, DEFAULT_SCENE, "test")
    }

    #[test]
    fn axes_combine_as_a_product_and_zipped_axes_together() {
        let s = sweep(
            r#"
            replicas = 2
            [[axis]]
            key = "model.s0"
            values = [3.7, 3.8]
            [[axis]]
            key = "model.v0"
            logspace = { from = 0.01, to = 1.0, count = 3 }
            zip = "a"
            [[axis]]
            key = "model.dr"
            linspace = { from = 1.0, to = 3.0, count = 3 }
            zip = "a"
            "#,
        )
        .unwrap();
        assert_eq!(s.points.len(), 2 * 3 * 2);
        assert_eq!(s.keys, ["model.s0", "model.v0", "model.dr"]);
        let p = &s.points[3];
        assert_eq!((p.number("model.s0"), p.replica), (Some(3.7), 1));
        assert!((p.number("model.v0").unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(p.number("model.dr"), Some(2.0));
        assert_eq!(p.scene().model.dr, 2.0);
        assert_ne!(s.points[0].seed, s.points[1].seed);
        assert_eq!(s.points[0].seed, s.points[2].seed);
        assert_eq!(s.points[3].name, "0003-s0=3.7-v0=0.1-dr=2-r1");
    }

    #[test]
    fn bad_axes_are_refused_naming_what_is_wrong() {
        let cases = [
            ("[[axis]]\nkey = \"model.s0\"\nvalues = []", "values is empty"),
            (
                "[[axis]]\nkey = \"model.s0\"\nvalues = [1]\nzip = \"z\"\n[[axis]]\nkey = \"model.v0\"\nvalues = [1, 2]\nzip = \"z\"",
                "equal lengths",
            ),
            ("[[axis]]\nkey = \"model.nope\"\nvalues = [1]", "nope"),
            ("[[axis]]\nkey = \"model.s0\"\nvalues = [-1.0]", "point 0 (model.s0=-1.0): field `model.s0`"),
            ("[[axis]]\nkey = \"model.s0\"\nvalue = [1]", "unknown field"),
            ("[[axis]]\nkey = \"model.s0\"", "exactly one of"),
            ("replicas = 0", "replicas = 0"),
        ];
        for (text, needle) in cases {
            let e = sweep(text).unwrap_err();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
