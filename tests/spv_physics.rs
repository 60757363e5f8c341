//! The self-propelled Voronoi model through the shared layer (run with
//! `cargo test --release`).

use tissue::scene::{Scene, DEFAULT_SCENE};
use tissue::simulation::Simulation;
use tissue_models::{Counter, Tissue};

fn scene(overrides: &[&str]) -> Scene {
    let mut o: Vec<String> = vec!["model.kind=spv".into()];
    o.extend(overrides.iter().map(|s| s.to_string()));
    let mut scene = Scene::from_text(DEFAULT_SCENE, "test", &o).expect("valid test scene");
    scene.observe = Default::default();
    scene
}

/// Empty circumcircles checked from the written state alone (Voronoi vertices
/// and which cells share them), not with the triangulation code: no centre
/// is closer to a Voronoi vertex than the centres of the cells around it.
fn check_empty_circles(model: &dyn Tissue) {
    let snap = model.snapshot();
    let bx = model.periodic_box();
    let mut owners: Vec<Vec<usize>> = vec![Vec::new(); snap.vertices.len()];
    for a in 0..snap.tags.len() {
        for k in snap.cell_offsets[a]..snap.cell_offsets[a + 1] {
            owners[snap.cell_vertices[k as usize] as usize].push(a);
        }
    }
    for (v, cells) in owners.iter().enumerate() {
        assert_eq!(
            cells.len(),
            3,
            "Voronoi vertex {v} is shared by {} cells",
            cells.len()
        );
        let h = snap.vertices[v];
        let r = bx.delta(h, snap.centres[cells[0]]).norm();
        for &a in cells {
            let d = bx.delta(h, snap.centres[a]).norm();
            assert!(
                (d - r).abs() < 1e-9 * (1.0 + r),
                "vertex {v} is not equidistant"
            );
        }
        for (b, c) in snap.centres.iter().enumerate() {
            if !cells.contains(&b) {
                assert!(
                    bx.delta(h, *c).norm() > r * (1.0 - 1e-9),
                    "centre {b} inside the circle of vertex {v}"
                );
            }
        }
    }
}

/// After every step of a motile run the triangulation is Delaunay and the
/// Voronoi areas sum to the box area (the model's own check, then the
/// independent one), with neighbour changes happening.
#[test]
fn triangulation_stays_delaunay_after_every_step() {
    let mut sim = Simulation::new(&scene(&[
        "model.n_cells=64",
        "model.v0=0.5",
        "model.s0=3.9",
        "run.relax=1",
    ]))
    .unwrap();
    sim.relax(&mut |_| {}).unwrap();
    for step in 1..=400 {
        sim.step(step).unwrap();
        sim.model()
            .sanity_check()
            .unwrap_or_else(|e| panic!("step {step}: {e}"));
        check_empty_circles(sim.model());
    }
    let changes: u64 = sim
        .model()
        .counters()
        .iter()
        .filter(|(k, _)| matches!(k, Counter::DelaunayFlips | Counter::DelaunayRebuilds))
        .map(|c| c.1)
        .sum();
    assert!(
        changes > 20,
        "only {changes} neighbour changes: the test does not exercise them"
    );
}

/// At v0 = 0 the SPV is a gradient descent: the energy never increases at a
/// small dt, neighbour changes included (the Voronoi energy is continuous).
#[test]
fn energy_never_increases_without_motility() {
    let mut sim = Simulation::new(&scene(&["model.v0=0", "model.s0=3.7", "run.dt=0.002"])).unwrap();
    let mut e = sim.model().shape_energy();
    let e0 = e;
    for step in 1..=1000 {
        sim.step(step).unwrap();
        let next = sim.model().shape_energy();
        assert!(
            next <= e * (1.0 + 1e-12),
            "step {step}: energy rose from {e} to {next}"
        );
        e = next;
    }
    assert!(e < 0.9 * e0, "relaxation barely moved ({e0} -> {e})");
}
