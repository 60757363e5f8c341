//! Physics and invariants of the vertex models (AVM, TVM) through the shared layer (run with
//! `cargo test --release`).

use tissue::scene::{Scene, DEFAULT_SCENE};
use tissue::simulation::Simulation;
use tissue_models::{Counter, Tissue};

fn scene(overrides: &[&str]) -> Scene {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::from_text(DEFAULT_SCENE, "test", &o).expect("valid test scene")
}

fn counter(sim: &Simulation, which: Counter) -> u64 {
    sim.counter(which).unwrap_or(0)
}

/// At v0 = 0 the dynamics are gradient descent on the shape energy, so with a
/// small dt the energy never increases between T1s. T1s (and fold repairs,
/// which are T1s) may raise it, so steps with one are not compared; T1 passes run every step so that no edge can
/// shrink through zero length (where |edge| has a kink and the descent would
/// overshoot) between passes.
/// The same holds for the thermal vertex model at T = 0.
#[test]
fn energy_never_increases_without_motility() {
    for (kind, s0) in [("avm", "3.6"), ("avm", "3.9"), ("tvm", "3.8")] {
        let mut sim = Simulation::new(&scene(&[
            &format!("model.kind={kind}"),
            "model.temperature=0",
            "model.v0=0",
            &format!("model.s0={s0}"),
            "run.dt=0.0005",
            "t1.interval=0.0005",
            "run.sanity_every=0",
        ]))
        .unwrap();
        let mut e = sim.model().shape_energy();
        let e0 = e;
        let mut compared = 0;
        for step in 1..=3000 {
            let flips = |sim: &Simulation| {
                counter(sim, Counter::T1Count) + counter(sim, Counter::T1Repairs)
            };
            let flips_before = flips(&sim);
            sim.step(step).unwrap();
            let next = sim.model().shape_energy();
            if flips(&sim) == flips_before {
                compared += 1;
                assert!(
                    next <= e * (1.0 + 1e-12),
                    "s0 = {s0}, step {step}: energy rose from {e} to {next}"
                );
            }
            e = next;
        }
        assert!(
            compared > 1000,
            "s0 = {s0}: only {compared} steps without T1s"
        );
        assert!(
            e < 0.9 * e0,
            "s0 = {s0}: relaxation barely moved ({e0} -> {e})"
        );
    }
}

/// The full sanity check after every single step of a motile run with T1s,
/// for both motility rules. T1 passes run every step: with the paper's
/// t_T1 = 5 dt an edge may shrink through zero length and sit inverted until
/// the next pass repairs it (cellGPU does not look), so a per-step check
/// needs per-step passes.
#[test]
fn mesh_stays_valid_after_every_step_with_motility() {
    for rule in ["centroid", "vertex-mean"] {
        let mut sim = Simulation::new(&scene(&[
            "model.n_cells=120",
            "model.s0=3.85",
            "model.v0=0.2",
            &format!("model.motility={rule}"),
            "t1.interval=0.01",
            "run.relax=10",
        ]))
        .unwrap();
        sim.relax(&mut |_| {}).unwrap();
        for step in 1..=3000 {
            sim.step(step).unwrap();
            if let Err(e) = sim.model().sanity_check() {
                panic!("{rule}, step {step}: {e}");
            }
        }
        assert!(
            counter(&sim, Counter::T1Count) > 20,
            "{rule}: too few T1s to exercise them"
        );
    }
}

/// With the centroid rule the motility forces on each cell's vertices sum to
/// v0 n_a, so over the whole tissue the motility part of the vertex
/// velocities sums to the total self-propulsion.
#[test]
fn total_vertex_velocity_equals_total_propulsion() {
    use tissue_models::Vec2;
    let sim = Simulation::new(&scene(&["model.v0=0.3"])).unwrap();
    let mut model = sim.into_model();
    let n_dof = model.n_dof();
    let mut with = vec![Vec2::zeros(); n_dof];
    let mut without = vec![Vec2::zeros(); n_dof];
    let prop: Vec<Vec2> = (0..model.n_cells())
        .map(|a| Vec2::new((a as f64).cos(), (a as f64).sin()) * 0.3)
        .collect();
    model.velocities(Some(&prop), &mut with);
    model.velocities(None, &mut without);
    let motility: Vec2 = with.iter().zip(&without).map(|(a, b)| a - b).sum();
    let total: Vec2 = prop.iter().sum();
    assert!(
        (motility - total).norm() < 1e-10,
        "{motility:?} vs {total:?}"
    );
}
