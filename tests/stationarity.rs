//! The stationarity verdict of `summary.json` on cases whose answer is known.
//!
//! The verdict's false-alarm rate on a stationary run is small (see
//! `observe::stationarity::Z_LIMIT`), so each stationary case
//! runs three seeds and asserts that every one passes: those seeds were
//! checked, and a change that made the test noisier or biased would show
//! as one of them failing. The ageing case differs by hundreds of standard
//! errors, far from the limit of 4.

mod common;

use common::run_ok;
use std::path::Path;

/// The `stationarity` block of the run `tissue run SCENE --set ...` with
/// `settings` and seed `seed`.
fn stationarity(scene: &str, settings: &[&str], seed: u64) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let seed = format!("seed={seed}");
    let mut extra = vec!["--set", &seed];
    for s in settings {
        extra.extend(["--set", s]);
    }
    run_ok(Path::new(scene), &out, &extra);
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    summary["stationarity"].clone()
}

/// A fluid AVM (s0 = 4.3, v0 = 0.5: tau_alpha about 20) after its
/// relaxation, 1000 time units: each half holds 25 relaxation times.
#[test]
fn a_fluid_avm_after_relaxation_is_stationary() {
    let settings = [
        "model.n_cells=100",
        "model.s0=4.3",
        "model.v0=0.5",
        "run.duration=1000",
        "observe.dynamics.max_lag=200",
    ];
    for seed in 1..=3 {
        let s = stationarity("configs/avm.toml", &settings, seed);
        assert_eq!(s["verdict"], "stationary", "seed {seed}: {s:#}");
        assert_eq!(s["two_time"].as_array().unwrap().len(), 4, "{s:#}");
        assert!(s["energy"]["z"].as_f64().unwrap().abs() < 4.0);
    }
}

/// Self-propelled Voronoi cells without mechanics (moduli 1e-9: free
/// persistent walkers, v0 = 0.5, Dr = 1) are stationary once their
/// start's order is lost, which their first half holds (a cell moves about
/// ten cell sizes in it).
#[test]
fn free_walker_spv_cells_are_stationary() {
    let settings = [
        "model.n_cells=100",
        "model.ka=1e-9",
        "model.kp=1e-9",
        "model.v0=0.5",
        "run.duration=400",
        "run.relax=0",
    ];
    for seed in 1..=3 {
        let s = stationarity("configs/spv.toml", &settings, seed);
        assert_eq!(s["verdict"], "stationary", "seed {seed}: {s:#}");
    }
}

/// A thermal vertex model quenched from a random Voronoi tessellation (no
/// Lloyd iterations, no relaxation: an infinitely hot state) into the
/// glassy s0 = 3.83, T = 4.5e-4 ages: its cells move far more in the first
/// half than in the second.
#[test]
fn a_thermal_quench_into_the_glass_is_ageing() {
    let settings = [
        "model.n_cells=100",
        "model.lloyd_iterations=0",
        "run.relax=0",
        "run.duration=1000",
        "observe.dynamics.max_lag=200",
    ];
    let s = stationarity("configs/tvm.toml", &settings, 1);
    assert_eq!(s["verdict"], "aging", "{s:#}");
    let first = &s["two_time"][0];
    assert!(
        first["msd_second"].as_f64().unwrap() < 0.5 * first["msd_first"].as_f64().unwrap(),
        "{s:#}"
    );
    assert!(first["msd_z"].as_f64().unwrap() < -4.0 * 10.0, "{s:#}");
}

/// A run too short for its tau_alpha says so: the default AVM for 200 time
/// units (tau_alpha is thousands).
#[test]
fn a_glassy_run_shorter_than_its_relaxation_is_too_short_to_tell() {
    let settings = [
        "model.n_cells=100",
        "run.duration=200",
        "observe.dynamics.max_lag=100",
    ];
    let s = stationarity("configs/avm.toml", &settings, 1);
    assert_eq!(s["verdict"], "too short to tell", "{s:#}");
    assert!(s["reason"].as_str().unwrap().contains("tau_alpha"), "{s:#}");
}
