//! What observers cost: one AVM step at N = 300, single-threaded, driven
//! (a) through the model trait and the drive alone (forces, move, polarity
//!     noise, T1s: the bare model),
//! (b) by the simulation with no `[observe]` table,
//! (c) with `[observe.dynamics]` (centroids every 10 steps),
//! (d) with dynamics and `[observe.stress]` (stress every 10 steps).
//! (a) and (b) should be equal: a scene pays nothing for what it leaves out.
//!
//! Run: `cargo bench --bench observers`.

use criterion::{criterion_group, criterion_main, Criterion};
use tissue::dynamics::drive::ActiveDrive;
use tissue::dynamics::integrator::euler_displacement;
use tissue::scene::{DynamicsSection, Scene, StressSection};
use tissue::simulation::Simulation;
use tissue::trigger::Trigger;
use tissue_models::Tissue;
use tissue_models::Vec2;

fn scene(dynamics: bool, stress: bool) -> Scene {
    let mut scene = Scene::from_text(tissue::scene::DEFAULT_SCENE, "benchmark", &[])
        .expect("valid benchmark scene");
    scene.run.sanity_every = 0;
    scene.observe.dynamics = dynamics.then(DynamicsSection::default);
    scene.observe.stress = stress.then(StressSection::default);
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
    // The bare model and drive, stepped through their own interfaces
    // without the simulation (what the step loop does, minus its checks).
    let sc = scene(false, false);
    let mut sim = Simulation::new(&sc).expect("initial state");
    pool.install(|| sim.relax(&mut |_| {}).expect("relaxation"));
    let mut model = sim.into_model();
    let mut drive = ActiveDrive::new(sc.model.v0, sc.model.dr, sc.seed, model.cell_tags());
    let n = model.n_dof();
    let (mut v, mut d) = (vec![Vec2::zeros(); n], vec![Vec2::zeros(); n]);
    let topology = Trigger::every_time(sc.t1.interval, sc.run.dt);
    let mut step = 0u64;
    group.bench_function("bare model and drive", |b| {
        pool.install(|| {
            b.iter(|| {
                step += 1;
                model.velocities(Some(drive.propulsion()), &mut v);
                euler_displacement(&v, sc.run.dt, &mut d);
                model.displace(&d).expect("finite");
                drive.advance(step, sc.run.dt, 1, model.cell_tags());
                model.after_step(topology.fires(step));
            })
        })
    });
    group.finish();
}

criterion_group!(benches, observers);
criterion_main!(benches);
