//! `meta.json`: what produced a run directory (program, version, git
//! revision, locked crate versions, seed, scene hash, date, command line).

use crate::io::run_dir::{utc_now, write_json};
use crate::scene::Scene;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Serialize)]
struct Meta<'a> {
    program: &'static str,
    version: &'static str,
    git_revision: Option<&'static str>,
    /// Locked versions of the crates whose updates change the numbers.
    crates: BTreeMap<&'static str, &'static str>,
    seed: u64,
    /// FNV-1a 64 hash of the resolved scene (`scene.toml`), in hex.
    scene_hash: String,
    date_utc: String,
    scene_source: &'a str,
    command_line: Vec<String>,
}

/// FNV-1a, 64 bits: a stable fingerprint of a scene's text (not a
/// cryptographic hash).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Writes `meta.json`: program, version, git revision, locked crate
/// versions, seed, scene hash, date, source, command line.
pub fn write_meta(out: &Path, scene: &Scene, scene_source: &str) -> Result<()> {
    let rev = option_env!("TISSUE_GIT_REVISION").filter(|r| !r.is_empty());
    write_json(
        &out.join("meta.json"),
        &Meta {
            program: "tissue",
            version: env!("CARGO_PKG_VERSION"),
            git_revision: rev,
            crates: [
                ("rand", env!("TISSUE_LOCKED_RAND")),
                ("rand_distr", env!("TISSUE_LOCKED_RAND_DISTR")),
                ("spade", env!("TISSUE_LOCKED_SPADE")),
            ]
            .into_iter()
            .filter(|(_, v)| !v.is_empty())
            .collect(),
            seed: scene.seed,
            scene_hash: scene_hash(scene),
            date_utc: utc_now(),
            scene_source,
            command_line: std::env::args().collect(),
        },
    )
}

/// The scene's fingerprint: FNV-1a 64 of its resolved text, in hex (what
/// `meta.json` records and a sweep's manifest compares).
pub fn scene_hash(scene: &Scene) -> String {
    format!("{:016x}", fnv1a(scene.to_toml().as_bytes()))
}
