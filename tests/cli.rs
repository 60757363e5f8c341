//! The `tissue` command line: bad input, determinism, run directory.

mod common;

use common::{summary_without_timings, tissue_with_threads as tissue};
use std::path::{Path, PathBuf};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temporary directory")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write scene");
    p
}

/// A short scene for CLI tests. T1 passes every step and a relaxation of 10
/// time units keep the mesh valid at every check (with the paper's
/// t_T1 = 5 dt, early twisted cells are possible: see the README).
const SHORT: &str = "[model]\nn_cells = 64\nv0 = 0.1\n[t1]\ninterval = 0.01\n\
    [run]\nduration = 5.0\nrelax = 10.0\nsanity_every = 100\n";

#[test]
fn bad_input_gets_one_line_exit_2_and_no_output() {
    let dir = tmp();
    let cases: Vec<(String, Vec<String>, Vec<&str>)> = vec![
        (
            "[model]\nfoo = 1\n".into(),
            vec![],
            vec!["model.foo", "unknown field"],
        ),
        (
            "[model]\nka = -1.0\n".into(),
            vec![],
            vec!["model.ka", "-1", "> 0"],
        ),
        (
            "[model]\nkp = -2.0\n".into(),
            vec![],
            vec!["model.kp", "-2", ">= 0"],
        ),
        (
            "[run]\ndt = 0.0\n".into(),
            vec![],
            vec!["run.dt", "0", "> 0"],
        ),
        (
            "[model]\nn_cells = 3\n".into(),
            vec![],
            vec!["model.n_cells", "3", "16"],
        ),
        (
            "[model]\ns0 = nan\n".into(),
            vec![],
            vec!["model.s0", "NaN", "finite"],
        ),
        (
            "[model]\nkind = \"tvm\"\n".into(),
            vec![],
            vec!["model.v0", "0.05", "tvm"],
        ),
        (
            "[observe.stress]\np = 15\n".into(),
            vec![],
            vec!["observe.stress.p", "15", "even"],
        ),
        (
            "".into(),
            vec!["--set".into(), "run.replicas=0".into()],
            vec!["run.replicas", "0"],
        ),
        (
            "[model\n".into(),
            vec![],
            vec!["TOML syntax error", "line 1"],
        ),
        (
            "".into(),
            vec!["--set".into(), "model.s0".into()],
            vec!["--set", "KEY=VALUE"],
        ),
        (
            "".into(),
            vec!["--set".into(), "run.dt=-1".into()],
            vec!["run.dt", "-1"],
        ),
        (
            "".into(),
            vec!["--set".into(), "model.nope=1".into()],
            vec!["model.nope"],
        ),
        (
            "".into(),
            vec!["--set".into(), "run.fold_grace=-0.5".into()],
            vec!["run.fold_grace", "-0.5"],
        ),
    ];
    for (i, (text, extra, needles)) in cases.iter().enumerate() {
        let scene = write(dir.path(), &format!("s{i}.toml"), text);
        let out = dir.path().join(format!("out{i}"));
        let mut args = vec![
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra.iter().map(String::as_str));
        let o = tissue(&args, None);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        assert_eq!(
            err.trim().lines().count(),
            1,
            "case {i}: not one line: {err}"
        );
        for n in needles {
            assert!(err.contains(n), "case {i}: `{err}` lacks `{n}`");
        }
        assert!(!out.exists(), "case {i}: output written");
        // `check` agrees.
        let mut args = vec!["check", scene.to_str().unwrap()];
        args.extend(extra.iter().map(String::as_str));
        assert_eq!(
            tissue(&args, None).status.code(),
            Some(2),
            "check, case {i}"
        );
    }
    let o = tissue(
        &[
            "run",
            "/no/such/scene.toml",
            "--out",
            dir.path().join("x").to_str().unwrap(),
        ],
        None,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err.contains("/no/such/scene.toml") && err.contains("cannot read"),
        "{err}"
    );
    assert!(!dir.path().join("x").exists());
}

#[test]
fn existing_output_is_never_overwritten() {
    let dir = tmp();
    let scene = write(dir.path(), "s.toml", SHORT);
    let out = dir.path().join("run");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("precious.txt"), "keep").unwrap();
    let o = tissue(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(out.join("precious.txt")).unwrap(),
        "keep"
    );
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
}

/// Everything in summary.json except the timing fields.
#[test]
fn same_seed_same_results_with_one_or_two_threads() {
    // Every model, with the cycling protocol on and the cells re-sorted
    // every 100 steps, sanity checks only at the end; every run must
    // complete (a failed run ends early and would compare less). The sizes make every
    // parallel loop split: 1200 cells (2400 vertices) for the vertex
    // models, whose vertex passes take 2048 per task, 600 for the SPV
    // (1200 triangles, 512 per task).
    let dir = tmp();
    let base = SHORT
        .replace(
            "sanity_every = 100",
            "sanity_every = 0\nmax_move = 0.01\nsort_every = 100",
        )
        .replace("v0 = 0.1", "v0 = 0.1\nkind = \"KIND\"")
        + "[cycling]\ntau_delta = 100.0\n";
    for (kind, n) in [("avm", 1200), ("tvm", 1200), ("spv", 600)] {
        let mut text = base
            .replace("KIND", kind)
            .replace("n_cells = 64", &format!("n_cells = {n}"));
        if kind == "tvm" {
            text = text.replace("v0 = 0.1", "v0 = 0.0\ntemperature = 1e-3");
        }
        if kind == "spv" {
            // Dying Voronoi cells need the displacement cap's sub-steps:
            // fewer events and a shorter run keep the test short.
            text = text
                .replace("[t1]\ninterval = 0.01\n", "")
                .replace("duration = 5.0", "duration = 2.0")
                .replace("tau_delta = 100.0", "tau_delta = 200.0");
        }
        let scene = write(dir.path(), &format!("{kind}.toml"), &text);
        let mut outs = Vec::new();
        for threads in ["1", "2"] {
            let out = dir.path().join(format!("{kind}-t{threads}"));
            let o = tissue(
                &[
                    "run",
                    scene.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                ],
                Some(threads),
            );
            assert!(
                o.status.success(),
                "{kind}, {threads} threads: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            outs.push(out);
        }
        let (a, b) = (
            summary_without_timings(&outs[0]),
            summary_without_timings(&outs[1]),
        );
        assert_eq!(a, b, "{kind}");
        assert_eq!(a["status"].as_str(), Some("complete"), "{kind}");
        let events = a["cycling"]["divisions"].as_u64().unwrap_or(0);
        assert!(events > 0, "{kind}: the run should include divisions: {a}");
        if kind != "spv" {
            assert!(a["t1_count"].as_u64().unwrap() > 0, "{kind}: no T1");
        }
        let mut files = vec![
            "final/vertices.npy",
            "final/cell_offsets.npy",
            "final/cell_vertices.npy",
            "final/centres.npy",
            "final/tags.npy",
            "events.csv",
        ];
        if kind != "tvm" {
            files.push("final/polarity.npy");
        }
        for f in files {
            let x = std::fs::read(outs[0].join(f)).unwrap();
            let y = std::fs::read(outs[1].join(f)).unwrap();
            assert!(x == y, "{kind}: {f} differs between 1 and 2 threads");
        }
    }
}

#[test]
fn run_directory_holds_scene_meta_summary_and_state() {
    let dir = tmp();
    let scene = write(dir.path(), "s.toml", SHORT);
    let out = dir.path().join("run");
    let o = tissue(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "model.s0=3.9",
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("avm: 64 cells") && stdout.contains("results in"),
        "{stdout}"
    );
    // The resolved scene has the override and every default.
    let resolved = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    assert!(
        resolved.contains("s0 = 3.9") && resolved.contains("threshold = 0.04"),
        "{resolved}"
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["seed"], 1);
    assert!(meta["version"].is_string() && meta["date_utc"].is_string());
    assert_eq!(meta["scene_hash"].as_str().map(str::len), Some(16));
    for c in ["rand", "rand_distr", "spade"] {
        assert!(
            meta["crates"][c].is_string(),
            "meta.json lacks the version of {c}"
        );
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "model",
        "n_cells",
        "dt",
        "steps",
        "duration",
        "wall_seconds",
        "loop_seconds",
        "steps_per_second",
        "t1_count",
        "energy_per_cell",
        "mean_shape_index",
    ] {
        assert!(!s[k].is_null(), "summary lacks {k}");
    }
    assert_eq!(
        (
            s["status"].as_str(),
            s["steps"].as_u64(),
            s["n_cells"].as_u64()
        ),
        (Some("complete"), Some(500), Some(64))
    );
    let msi = s["mean_shape_index"].as_f64().unwrap();
    assert!((3.5..4.5).contains(&msi), "{msi}");
    // The final state: .npy files with consistent shapes.
    let npy_shape = |name: &str| {
        let b = std::fs::read(out.join("final").join(name)).unwrap();
        assert_eq!(&b[..6], b"\x93NUMPY");
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        let header = String::from_utf8_lossy(&b[10..10 + hlen]).to_string();
        (header, (b.len() - 10 - hlen) / 8)
    };
    let (h, n) = npy_shape("cell_offsets.npy");
    assert!(h.contains("(65,)") && n == 65, "{h}");
    let (h, n) = npy_shape("vertices.npy");
    assert!(h.contains("(128, 2)") && n == 256, "{h}");
    assert!(!std::fs::read_dir(out.join("final")).unwrap().any(|e| e
        .unwrap()
        .path()
        .extension()
        .is_some_and(|x| x == "partial")));
}

#[test]
fn check_validates_without_writing() {
    let dir = tmp();
    let scene = write(dir.path(), "s.toml", SHORT);
    let o = tissue(&["check", scene.to_str().unwrap()], None);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("ok: avm with 64 cells"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

/// A deliberately too-large time step is caught by the checks: exit 1, the
/// error names the step and the cell, the invalid state is not written, the
/// last checked one is (`last_valid/`), and no array holds a NaN.
#[test]
fn too_large_a_time_step_is_caught_and_nothing_invalid_is_written() {
    let dir = tmp();
    let out = dir.path().join("run");
    let o = tissue(
        &[
            "run",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "run.dt=0.2",
            "--set",
            "t1.interval=0.2",
            "--set",
            "run.sanity_every=1",
            "--set",
            "run.duration=100",
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("run step") && err.contains("cell"), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "failed");
    let last = s["last_valid_step"].as_u64().unwrap();
    assert!(!out.join("final").exists());
    let (_, step) = tissue::io::run_dir::read_npy::<u64>(&out.join("last_valid/step.npy")).unwrap();
    assert_eq!(step, vec![last]);
    let mut stack = vec![out.clone()];
    let mut checked = 0;
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if let Ok((_, x)) = tissue::io::run_dir::read_npy::<f64>(&p) {
                assert!(
                    x.iter().all(|v| v.is_finite()),
                    "{} holds a non-finite value",
                    p.display()
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 4, "only {checked} float arrays");
}
