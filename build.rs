//! Records the git revision of the source tree, when there is one, and the
//! locked versions of the crates that change numbers (rand, rand_distr,
//! spade), for `meta.json`. No network, no download: a missing git or
//! Cargo.lock just leaves them unset.
use std::process::Command;

/// The version of `name` locked in Cargo.lock's text that starts with
/// `series` (several series of one crate can be locked: proptest brings an
/// older rand).
fn locked_version(lock: &str, name: &str, series: &str) -> Option<String> {
    lock.split("[[package]]").find_map(|block| {
        let mut lines = block.lines().map(str::trim);
        let has_name = lines.clone().any(|l| l == format!("name = \"{name}\""));
        has_name
            .then(|| {
                lines.find_map(|l| {
                    l.strip_prefix("version = \"")
                        .map(|v| v.trim_end_matches('"').to_string())
                })
            })
            .flatten()
            .filter(|v| v.starts_with(series))
    })
}

fn main() {
    println!("cargo:rerun-if-changed=Cargo.lock");
    let lock = std::fs::read_to_string("Cargo.lock").unwrap_or_default();
    // The series are those of the workspace's Cargo.toml.
    for (name, var, series) in [
        ("rand", "RAND", "0.9."),
        ("rand_distr", "RAND_DISTR", "0.5."),
        ("spade", "SPADE", "2."),
    ] {
        let v = locked_version(&lock, name, series).unwrap_or_default();
        println!("cargo:rustc-env=TISSUE_LOCKED_{var}={v}");
    }
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    let rev = Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=TISSUE_GIT_REVISION={rev}");
}
