//! The kernels' instruction sets give the same outputs byte for byte: the
//! reference scenes (AVM with both motility rules, TVM, SPV, each with the
//! cycling protocol; a capped step; Heun with noise sub-steps; a
//! single-event experiment) run on every path this CPU has
//! (`TISSUE_SIMD`), their files compared with those of the portable path.

mod common;

use std::path::Path;
use std::process::{Command, Output};

/// `tissue ARGS` on the kernel path `path`.
fn on_path(path: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tissue"))
        .args(args)
        .env("TISSUE_SIMD", path)
        .output()
        .expect("the binary runs")
}

/// The paths this CPU can take, as the binary reports them: `avx2` is
/// refused, with the reason, where the CPU lacks it.
fn paths() -> Vec<&'static str> {
    let mut paths = vec!["portable"];
    let probe = on_path("avx2", &["check"]);
    if probe.status.success() {
        paths.push("avx2");
    } else {
        let err = String::from_utf8_lossy(&probe.stderr);
        assert!(err.contains("cannot take the `avx2` path"), "{err}");
        eprintln!("this CPU has no AVX2: only the portable path is compared");
    }
    paths
}

/// Every file of two output directories, byte for byte, but the timings
/// and dates (`meta.json`, the timing fields of `summary.json`).
fn assert_same(a: &Path, b: &Path, what: &str) {
    let (fa, fb) = (common::files(a), common::files(b));
    assert_eq!(fa, fb, "{what}: different files");
    assert!(fa.len() > 3, "{what}: too few files to compare: {fa:?}");
    for f in &fa {
        let same = std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap();
        assert!(same, "{what}: {} differs between paths", f.display());
    }
    if a.join("summary.json").exists() {
        assert_eq!(untimed_summary(a), untimed_summary(b), "{what}");
    }
}

/// `summary.json` without the top-level fields that hold timings (a run's
/// and a single-event experiment's have different ones).
fn untimed_summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let timings = ["seconds", "per_second", "per_cell_step", "threads"];
    v.as_object_mut()
        .unwrap()
        .retain(|k, _| !timings.iter().any(|t| k.contains(t)));
    v
}

#[test]
fn every_kernel_path_writes_the_same_outputs() {
    let paths = paths();
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("avm", "run --set run.duration=20 --set run.relax=2 --set observe.dynamics.max_lag=10 --set trajectory.every=5"),
        ("avm-vertex-mean-cycling", "run configs/avm-cycling.toml --set model.motility=vertex-mean --set cycling.tau_delta=30 --set run.duration=20 --set run.relax=2 --set observe.dynamics.max_lag=10"),
        ("avm-capped", "run --set cycling.tau_delta=30 --set run.max_move=0.002 --set run.duration=10 --set run.relax=2 --set observe.dynamics.max_lag=5"),
        ("tvm-heun", "run configs/tvm.toml --set run.integrator=heun --set run.noise_substeps=4 --set cycling.tau_delta=50 --set run.duration=20 --set run.relax=2 --set observe.dynamics.max_lag=10"),
        ("spv-cycling", "run configs/spv.toml --set cycling.tau_delta=30 --set run.max_move=0.01 --set run.duration=10 --set run.relax=2 --set observe.dynamics.max_lag=5"),
        ("events", "events --realisations 2 --equilibrate 2 --window 2 --set run.relax=2"),
    ];
    for (name, args) in cases {
        let mut outs = Vec::new();
        for path in &paths {
            let out = dir.path().join(format!("{name}-{path}"));
            let mut full: Vec<&str> = args.split_whitespace().collect();
            full.extend(["--out", out.to_str().unwrap()]);
            let o = on_path(path, &full);
            assert!(
                o.status.success(),
                "{name} on {path}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            outs.push(out);
        }
        for (out, path) in outs.iter().zip(&paths).skip(1) {
            assert_same(&outs[0], out, &format!("{name}, portable against {path}"));
        }
    }
}

#[test]
fn an_unknown_path_is_refused_naming_the_choices() {
    let o = on_path("sse9", &["check"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("TISSUE_SIMD = `sse9` is not allowed: must be auto, portable or avx2"),
        "{err}"
    );
}

/// The AVX2 path is fast only where its lane operations are inlined into
/// the AVX2 functions (`tissue_models::lanes::Kernel`): an intrinsic called
/// out of line means lane arithmetic was left in a function compiled
/// without AVX. Checked in the binary's disassembly where `objdump` is
/// installed (binutils).
#[test]
fn the_avx2_kernels_call_no_intrinsic_out_of_line() {
    let Ok(o) = Command::new("objdump")
        .args([
            "-d",
            "--no-show-raw-insn",
            "-C",
            env!("CARGO_BIN_EXE_tissue"),
        ])
        .output()
    else {
        eprintln!("objdump is not installed: not checked");
        return;
    };
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let calls: Vec<&str> = text
        .lines()
        // Any x86 arithmetic intrinsic (feature detection's `xgetbv` is a
        // call by nature).
        .filter(|l| l.contains("call") && l.contains("core_arch::x86::") && !l.contains("xsave"))
        .collect();
    assert!(calls.is_empty(), "intrinsics called out of line: {calls:?}");
}
