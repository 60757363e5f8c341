//! What observers cost: one AVM step at N = 300, single-threaded, driven
//! (a) through the model trait alone (the bare model: forces, move, T1s),
//! (b) by the simulation with no `[observe]` table,
//! (c) with `[observe.dynamics]` (centroids every 10 steps),
//! (d) with dynamics and `[observe.stress]` (stress every 10 steps).
//! (a) and (b) should be equal: a scene pays nothing for what it leaves out.
//!
//! Run: `cargo bench --bench observers`.

use criterion::{criterion_group, criterion_main, Criterion};
use tissue::integrator::euler_displacement;
use tissue::scene::{DynamicsSection, Scene, StressSection};
use tissue::simulation::Simulation;
use tissue_models::Vec2;

fn scene(dynamics: bool, stress: bool) -> Scene {
    let mut scene = Scene::from_text(tissue::scene::DEFAULT_SCENE, "benchmark", &[])
        .expect("valid benchmark scene");
    scene.run.sanity_every = 0;
    scene.observe.dynamics =
        dynamics.then(|| toml::from_str::<DynamicsSection>("").expect("defaults"));
    scene.observe.stress = stress.then(|| toml::from_str::<StressSection>("").expect("defaults"));
    scene
}

fn observers(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut group = c.benchmark_group("observers_N300_1thread");
    for (name, dynamics, stress) in [
        ("none", false, false),
        ("dynamics", true, false),
        ("dynamics+stress", true, true),
    ] {
        let mut sim = Simulation::new(&scene(dynamics, stress)).expect("initial state");
        pool.install(|| sim.relax(&mut |_| {}).expect("relaxation"));
        let mut step = 0u64;
        group.bench_function(name, |b| {
            pool.install(|| {
                b.iter(|| {
                    step += 1;
                    sim.step(step).expect("stable step");
                })
            })
        });
    }
    // The bare model, stepped through the trait without the simulation
    // (constant propulsion: the polarity update is the drive's, measured in
    // the runs above).
    let mut sim = Simulation::new(&scene(false, false)).expect("initial state");
    pool.install(|| sim.relax(&mut |_| {}).expect("relaxation"));
    let mut model = sim.into_model();
    let n = model.n_dof();
    let propulsion: Vec<Vec2> = (0..model.n_cells())
        .map(|a| 0.05 * Vec2::new((a as f64).cos(), (a as f64).sin()))
        .collect();
    let (mut v, mut d) = (vec![Vec2::zeros(); n], vec![Vec2::zeros(); n]);
    let mut step = 0u64;
    group.bench_function("bare model (trait only)", |b| {
        pool.install(|| {
            b.iter(|| {
                step += 1;
                model.velocities(Some(&propulsion), &mut v);
                euler_displacement(&v, 0.01, &mut d);
                model.displace(&d).expect("finite");
                model.after_step(step);
            })
        })
    });
    group.finish();
}

criterion_group!(benches, observers);
criterion_main!(benches);
