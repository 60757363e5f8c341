//! Observers, trajectories, `tissue analyze` and replicas through the
//! command line.

mod common;

use common::{run_ok, tissue};
use std::path::Path;

/// `tissue run SCENE --out OUT --set ...`, asserting success.
fn run(scene: &Path, out: &Path, sets: &[&str]) {
    let extra: Vec<&str> = sets.iter().flat_map(|s| ["--set", s]).collect();
    run_ok(scene, out, &extra);
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// 64 cells, 20 time units, T1 passes every step.
const SCENE: &str = "[model]\nn_cells = 64\nv0 = 0.1\n[t1]\ninterval = 0.01\n\
    [run]\nduration = 20.0\nrelax = 10.0\nsanity_every = 100\n";

const OBSERVED: &str = "[observe.dynamics]\nevery = 0.1\norigin_every = 1.0\n\
    [observe.stress]\nevery = 0.1\n[trajectory]\nevery = 0.1\nchunk_frames = 50\n";

#[test]
fn observers_write_arrays_plots_summary_and_analyze_reproduces_them() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, format!("{SCENE}{OBSERVED}")).unwrap();
    let run = dir.path().join("run");
    let o = tissue(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "lag",
        "msd",
        "msd_com_removed",
        "overlap",
        "overlap_com_removed",
        "origins",
        "alpha",
        "alpha_time",
        "stress",
        "c_sigma",
        "c_sigma_lag",
    ] {
        assert!(
            run.join("observables").join(format!("{f}.npy")).is_file(),
            "{f}"
        );
    }
    for p in ["msd", "overlap", "c_sigma"] {
        for ext in ["png", "svg"] {
            let f = run.join("plots").join(format!("{p}.{ext}"));
            assert!(
                std::fs::metadata(&f).unwrap().len() > 1000,
                "{}",
                f.display()
            );
        }
    }
    let s = json(&run.join("summary.json"));
    assert_eq!(s["headline"], "com_removed");
    assert!(s.get("tau_alpha").is_some() && s.get("tau_alpha_raw").is_some());
    assert!(s["diffusion_fit"]["diffusion"].as_f64().unwrap() > 0.0);
    assert!((s["brownian_tau_alpha_d"].as_f64().unwrap() - 0.13626).abs() < 1e-5);
    // One stress sample every 10 steps of 2000, and one at step 0.
    assert_eq!(s["stress_samples"], 201);
    // 201 frames in chunks of 50.
    let chunks = std::fs::read_dir(run.join("trajectory")).unwrap().count();
    assert_eq!(chunks, 5);

    // A chunk left half-written by a killed run is skipped.
    std::fs::create_dir(run.join("trajectory").join("chunk_000005.partial")).unwrap();
    let o = tissue(&["analyze", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["msd", "overlap_com_removed", "lag"] {
        let a = std::fs::read(run.join("observables").join(format!("{f}.npy"))).unwrap();
        let b = std::fs::read(run.join("analysis/observables").join(format!("{f}.npy"))).unwrap();
        assert!(a == b, "{f} differs between the run and its analysis");
    }
    let a = json(&run.join("analysis/analysis.json"));
    assert_eq!(
        (a["frames"].as_u64(), a["chunks"].as_u64()),
        (Some(201), Some(5))
    );
    // A second analysis into the same place is refused, nothing lost.
    let o = tissue(&["analyze", run.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_scene_without_observers_writes_no_observables() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let run = dir.path().join("run");
    let o = tissue(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert!(!run.join("observables").exists() && !run.join("trajectory").exists());
    assert!(json(&run.join("summary.json")).get("tau_alpha").is_none());
}

/// Replicas run in parallel; each is exactly the single run with its seed.
#[test]
fn replicas_average_and_each_equals_its_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        format!("{SCENE}[observe.dynamics]\nevery = 0.1\norigin_every = 1.0\n"),
    )
    .unwrap();
    let reps = dir.path().join("reps");
    run(&scene, &reps, &["run.replicas=3"]);
    let run_dir = reps;
    let s = json(&run_dir.join("summary.json"));
    let per = s["per_replica"].as_array().unwrap();
    assert_eq!(per.len(), 3);
    assert_eq!(per[0]["seed"], 1);
    assert!(per[1]["seed"] != per[2]["seed"] && per[1]["seed"] != 1);
    assert_eq!(s["diffusion"]["n"], 3);
    assert!(s["diffusion"]["se"].as_f64().unwrap() > 0.0);
    assert!(run_dir
        .join("observables/msd_com_removed_mean.npy")
        .is_file());
    assert!(run_dir.join("observables/msd_com_removed_se.npy").is_file());

    let seed = per[2]["seed"].as_u64().unwrap().to_string();
    let single = dir.path().join("single");
    run(&scene, &single, &[&format!("seed={seed}")]);
    for f in ["final/vertices.npy", "observables/msd.npy"] {
        let a = std::fs::read(run_dir.join("replicas/r002").join(f)).unwrap();
        let b = std::fs::read(single.join(f)).unwrap();
        assert!(
            a == b,
            "{f}: replica 2 differs from the single run with its seed"
        );
    }
}

/// `tissue compare` runs each scene into its own directory and writes one
/// table and overlaid plots; a bad scene among them stops it before
/// anything is written.
#[test]
fn compare_writes_one_table_and_overlaid_plots() {
    let dir = tempfile::tempdir().unwrap();
    let avm = dir.path().join("avm.toml");
    let spv = dir.path().join("spv.toml");
    let observed = format!("{SCENE}[observe.dynamics]\nevery = 0.1\norigin_every = 1.0\n");
    std::fs::write(&avm, &observed).unwrap();
    std::fs::write(
        &spv,
        observed.replace("[model]\n", "[model]\nkind = \"spv\"\n"),
    )
    .unwrap();
    let out = dir.path().join("cmp");
    let o = tissue(&[
        "compare",
        avm.to_str().unwrap(),
        spv.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = json(&out.join("compare.json"));
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(
        (rows[0]["model"].as_str(), rows[1]["model"].as_str()),
        (Some("avm"), Some("spv"))
    );
    for r in rows {
        assert!(
            r["diffusion"].as_f64().unwrap() > 0.0 && r["steps_per_second"].as_f64().unwrap() > 0.0
        );
    }
    assert!(out.join("00-avm/summary.json").is_file() && out.join("01-spv/summary.json").is_file());
    assert!(std::fs::read_to_string(out.join("compare.md"))
        .unwrap()
        .contains("| spv | spv | complete |"));
    for p in ["msd.png", "msd.svg", "overlap.png", "overlap.svg"] {
        assert!(out.join("plots").join(p).is_file(), "{p}");
    }
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[model]\nka = -1.0\n").unwrap();
    let out2 = dir.path().join("cmp2");
    let o = tissue(&[
        "compare",
        avm.to_str().unwrap(),
        bad.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out2.exists());
}
