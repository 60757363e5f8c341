//! Convergence orders of the integrators on a small smooth case: the
//! deterministic relaxation of a thermal vertex model at T = 0 with T1s
//! disabled (threshold 0), so nothing but the ODE is integrated. Theory:
//! Euler's global error is O(dt), Heun's O(dt^2).

use tissue::scene::{Scene, DEFAULT_SCENE};
use tissue::simulation::{Simulation, State};
use tissue_models::{Tissue, Vec2};

fn scene(integrator: &str, dt: f64, horizon: f64) -> Scene {
    let o: Vec<String> = [
        "model.kind=tvm".to_string(),
        "model.v0=0".into(),
        "model.temperature=0".into(),
        "model.n_cells=36".into(),
        "model.s0=3.7".into(),
        "model.lloyd_iterations=10".into(),
        "t1.threshold=0".into(),
        format!("t1.interval={dt}"),
        format!("run.dt={dt}"),
        format!("run.duration={horizon}"),
        "run.relax=0.5".into(),
        "run.sanity_every=0".into(),
        format!("run.integrator={integrator}"),
    ]
    .into();
    let mut scene = Scene::from_text(DEFAULT_SCENE, "test", &o).unwrap();
    scene.observe = Default::default();
    scene
}

/// Vertex positions after `horizon` with step `dt` and `integrator`, all
/// from one state: a Voronoi start (10 Lloyd steps) relaxed for 0.5 time
/// units, so that no edge is near zero length, its state cloned.
fn positions(start: &State, integrator: &str, dt: f64, horizon: f64) -> Vec<Vec2> {
    let sc = scene(integrator, dt, horizon);
    let mut sim = Simulation::resume(&sc, start.clone(), None);
    for step in 1..=sc.steps() {
        sim.step(step).unwrap();
    }
    let repairs = sim
        .model()
        .counters()
        .iter()
        .filter(|(k, _)| k.is_t1())
        .map(|c| c.1)
        .sum::<u64>();
    assert_eq!(repairs, 0, "a topology change in the horizon");
    sim.snapshot().vertices
}

fn distance(a: &[Vec2], b: &[Vec2], l: f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let mut d = p - q;
            d.x -= l * (d.x / l).round();
            d.y -= l * (d.y / l).round();
            d.norm_squared()
        })
        .sum::<f64>()
        .sqrt()
}

/// Fitted orders from errors at dt, dt/2, dt/4 against a Heun reference
/// at dt/64: within 0.2 of 1 (Euler) and 2 (Heun). The tolerance allows
/// the next term of the error expansion at these step sizes; the measured
/// orders are printed on failure.
#[test]
fn euler_is_first_order_and_heun_second_order() {
    let horizon = 0.2;
    let l = 6.0;
    let mut sim = Simulation::new(&scene("euler", 0.01, horizon)).unwrap();
    sim.relax(&mut |_| {}).unwrap();
    let start = sim.checkpoint().clone();
    let positions = |integrator: &str, dt: f64| positions(&start, integrator, dt, horizon);
    let reference = positions("heun", 0.02 / 64.0);
    for (integrator, expected) in [("euler", 1.0), ("heun", 2.0)] {
        let errors: Vec<f64> = [0.02, 0.01, 0.005]
            .iter()
            .map(|&dt| distance(&positions(integrator, dt), &reference, l))
            .collect();
        let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
        eprintln!("{integrator}: errors {errors:?}, orders {orders:?}");
        for o in &orders {
            assert!(
                (o - expected).abs() < 0.2,
                "{integrator}: errors {errors:?}, orders {orders:?}"
            );
        }
    }
}

/// With the active drive's polarity noise (the default scene at N = 64),
/// both schemes converge strongly with order 1 when the coarse runs follow
/// the reference's Brownian path (`tissue accuracy`): the noise enters the
/// positions additively through n(theta). Tolerance 0.25 on the fitted
/// order over dt = 2 .. 32 reference steps (the strong error of one path is
/// itself random, so the fit scatters around its expectation).
#[test]
fn strong_order_one_with_noise_on_a_shared_path() {
    let o: Vec<String> = [
        "model.n_cells=64".to_string(),
        "model.v0=0.2".into(),
        "run.relax=2".into(),
    ]
    .into();
    let scene = Scene::from_text(DEFAULT_SCENE, "test", &o).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let report =
        tissue::commands::accuracy::transient::report(&scene, 0.5, 4, &dir.path().join("acc"))
            .unwrap();
    for (integrator, order) in &report.orders {
        assert!(
            (order - 1.0).abs() < 0.25,
            "{integrator}: order {order}; {report:?}"
        );
    }
    assert!(
        dir.path().join("acc/accuracy.png").is_file()
            && dir.path().join("acc/accuracy.json").is_file()
    );
}

/// The displacement cap survives a stiff case that plain Euler does not:
/// kA = 100 at dt = 0.01 (its stability limit is near 0.003, see
/// `tissue stability`) folds a cell without the cap and runs valid with
/// moves capped at 0.002, taking sub-steps only where needed.
#[test]
fn displacement_cap_survives_a_stiff_case() {
    let run = |cap: &str| {
        let o: Vec<String> = [
            "model.n_cells=100".to_string(),
            "model.ka=100".into(),
            "run.duration=5".into(),
            "run.relax=2".into(),
            "run.sanity_every=1".into(),
            format!("run.max_move={cap}"),
        ]
        .into();
        let mut scene = Scene::from_text(DEFAULT_SCENE, "test", &o).unwrap();
        scene.observe = Default::default();
        let mut sim = Simulation::new(&scene).unwrap();
        sim.relax(&mut |_| {}).unwrap();
        let r = sim.run(&mut |_| tissue::simulation::Control::Continue);
        (r.is_ok(), sim.split_steps(), scene.steps())
    };
    let (plain_ok, _, _) = run("0");
    assert!(
        !plain_ok,
        "plain Euler survived: the case is not stiff enough to test the cap"
    );
    let (capped_ok, split, steps) = run("0.002");
    let (capped, substeps) = (split.capped_steps, split.substeps);
    assert!(capped_ok, "the capped run failed");
    assert!(
        capped > 0 && substeps > capped,
        "{capped} capped steps, {substeps} sub-steps"
    );
    assert!(capped < steps, "every step was split: {capped} of {steps}");
}

/// A step whose moves leave the finite numbers (a self-propulsion of
/// 1e300, or for the TVM a temperature of 1e300) is refused: the error
/// names a degree of freedom whose move is not finite, and the cells and
/// their corners are where they were before the step, for each model and
/// with one and two threads (the Euler pass scans the moves as it writes
/// them; a refused step goes through the model's checked move).
#[test]
fn a_step_to_non_finite_positions_is_refused_and_moves_nothing() {
    let cases = [
        ("avm", "model.v0=1e300"),
        ("tvm", "model.temperature=1e300"),
        ("spv", "model.v0=1e300"),
    ];
    for (kind, extreme) in cases {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut o = vec![
                format!("model.kind={kind}"),
                "model.n_cells=100".to_string(),
                extreme.to_string(),
            ];
            if kind == "tvm" {
                o.push("model.v0=0".into());
            }
            let sc = Scene::from_text(DEFAULT_SCENE, "test", &o).unwrap();
            let mut sim = Simulation::new(&sc).unwrap();
            let refused = pool.install(|| {
                (1..=5).find_map(|step| {
                    let before = sim.snapshot();
                    match sim.step(step) {
                        Ok(()) => None,
                        Err(e) => Some((e, before)),
                    }
                })
            });
            let (e, before) = refused.unwrap_or_else(|| panic!("{kind}: no step refused"));
            match e {
                tissue_models::ModelError::NonFinite { index, x, y } => {
                    assert!(index < sim.model().n_dof(), "{kind}: index {index}");
                    assert!(!(x.is_finite() && y.is_finite()), "{kind}: ({x}, {y})");
                }
                other => panic!("{kind}: {other}"),
            }
            // Bit for bit (the step before can leave centroids that are
            // NaN already: cells stretched across the box).
            let bits = |v: &[Vec2]| -> Vec<[u64; 2]> {
                v.iter().map(|p| [p.x.to_bits(), p.y.to_bits()]).collect()
            };
            let after = sim.snapshot();
            for (what, a, b) in [
                ("centres", &after.centres, &before.centres),
                ("corners", &after.vertices, &before.vertices),
            ] {
                assert!(
                    bits(a) == bits(b),
                    "{kind}, {threads} threads: {what} moved"
                );
            }
        }
    }
}
