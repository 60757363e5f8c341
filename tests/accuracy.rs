//! `tissue accuracy`'s stationary report: the measured energy bias of
//! Euler-Maruyama against its harmonic theory, the budget against its own
//! target, identical numbers with one and two threads, and bad input.

mod common;

use common::tissue;
use tissue::commands::accuracy::config::{Config, Request};
use tissue::commands::accuracy::report;
use tissue::scene::Scene;

/// The thermal vertex model of `configs/tvm.toml` at N = 64.
fn small_tvm() -> Scene {
    let text = std::fs::read_to_string("configs/tvm.toml").unwrap();
    Scene::from_text(&text, "tvm", &["model.n_cells=64".to_string()]).unwrap()
}

fn request(horizon: f64, durations: Vec<f64>, target: Option<f64>) -> Request {
    Request {
        horizon,
        replicas: 4,
        equilibrate: 5.0,
        lags: Vec::new(),
        integrators: vec![tissue::scene::Integrator::Euler],
        durations,
        weak: true,
        target,
        min_replicas: 2,
    }
}

/// The slope in dt of Euler's stationary energy bias is `T tr H / 4`
/// (harmonic theory, `accuracy::theory`), with tr H measured on the
/// equilibrated states. Tolerance: four standard errors of the fitted
/// slope plus 10% of the prediction for what the harmonic order leaves out
/// (T1s, the perimeter term's nonlinearity; 2% at N = 300). A wrong noise
/// amplitude (a factor 2 in T) or a bias of the wrong sign fails it.
#[test]
fn euler_energy_bias_has_the_harmonic_slope() {
    let scene = small_tvm();
    let config = Config::new(&scene, request(10.0, Vec::new(), None)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let r = report(&scene, &config, &dir.path().join("acc")).unwrap();
    let theory = r.weak.as_ref().unwrap().theory.as_ref().unwrap();
    let (s, se) = theory.euler_slope.unwrap();
    let p = theory.predicted_slope;
    assert!(p > 0.0 && theory.trace_per_cell > 0.0);
    assert!(
        (s - p).abs() <= 4.0 * se + 0.1 * p,
        "slope {s} +- {se} against {p}: {theory:?}"
    );
    assert!(dir.path().join("acc/accuracy.json").is_file());
    assert!(dir.path().join("acc/accuracy.md").is_file());
}

/// Every quantity the budget plans for reaches its target: bias and
/// predicted standard error in quadrature below it, at least the minimum
/// replicas, and only from ladder points whose bias is below the target.
#[test]
fn the_budget_meets_its_target() {
    let scene = small_tvm();
    let config = Config::new(&scene, request(10.0, vec![10.0, 20.0], Some(0.1))).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let r = report(&scene, &config, &dir.path().join("acc")).unwrap();
    let b = r.budget.unwrap();
    assert!(b.plans.iter().any(|p| p.choice.is_some()), "{b:?}");
    for p in &b.plans {
        if let Some(c) = &p.choice {
            assert!(c.bias < 0.1 && c.replicas >= 2, "{p:?}");
            assert!(
                (c.bias.powi(2) + c.standard_error.powi(2)).sqrt() <= 0.1 + 1e-12,
                "{p:?}"
            );
            assert!(c.cpu_seconds > 0.0 && c.wall_seconds <= c.cpu_seconds + 1e-12);
        }
    }
}

/// The report's numbers (all but timings) do not depend on the thread count.
#[test]
fn the_report_is_the_same_with_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let json = |threads: &str| {
        let out = dir.path().join(threads);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tissue"))
            .env("RAYON_NUM_THREADS", threads)
            .args(["accuracy", "configs/tvm.toml", "--set", "model.n_cells=64"])
            .args(["--horizon", "2", "--replicas", "3", "--equilibrate", "1"])
            .args(["--durations", "2", "--lags", "0.2,0.5"])
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("accuracy.json")).unwrap())
                .unwrap();
        strip_timings(&mut v);
        v
    };
    assert_eq!(json("1"), json("2"));
}

/// `--equilibrate 0` forks the relaxed states themselves.
#[test]
fn no_equilibration_is_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("acc");
    let o = tissue(&[
        "accuracy",
        "configs/tvm.toml",
        "--set",
        "model.n_cells=64",
        "--horizon",
        "1",
        "--replicas",
        "2",
        "--equilibrate",
        "0",
        "--integrators",
        "euler",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("accuracy.json").is_file());
}

/// Removes every field measured in seconds.
fn strip_timings(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| !k.contains("seconds"));
            m.values_mut().for_each(strip_timings);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_timings),
        _ => {}
    }
}

/// Bad options: one line naming the option, exit status 2, nothing written.
#[test]
fn bad_options_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("acc");
    for (args, needle) in [
        (vec!["--target", "5%"], "--target needs"),
        (vec!["--target", "150%"], "--target 150%"),
        (
            vec!["--transient", "--durations", "10"],
            "--durations is not allowed with --transient",
        ),
        (vec!["--horizon", "10", "--lags", "6"], "--lags 6"),
        (vec!["--durations", "0"], "--durations 0"),
        (
            vec!["--lags", "0.01"],
            "--lags 0.01 is not allowed: the lags must be at least",
        ),
        (vec!["--skip-weak"], "--skip-weak leaves nothing"),
        (vec!["--integrators", "rk4"], "unknown integrator"),
    ] {
        let mut all = vec!["accuracy", "--out", out.to_str().unwrap()];
        all.extend(args.iter());
        let o = tissue(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}
