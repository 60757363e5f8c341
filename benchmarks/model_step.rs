//! One AVM time step (forces, Euler-Maruyama move, polarity noise, and the T1
//! pass when due) at N = 300 and N = 3000, single-threaded, for both motility
//! rules. Parameters match the cellGPU reference runs: dt = 0.01,
//! p0 = 3.8, v0 = 0.1, Dr = 1, T1 threshold 0.04, t_T1 = 0.05 (a T1 pass
//! every 5th step, as in the real run). Full sanity checks are off, as in
//! cellGPU. Criterion reports time per step and, through the element
//! throughput, cells per second: microseconds per cell-step = 1e6 / that.
//!
//! The TVM step (forces without motility, Brownian noise on every vertex,
//! T1 pass when due) is measured the same way at T = 4.5e-4, the paper's
//! temperature, and the SPV step (forces through the circumcentres,
//! self-propulsion, Delaunay test and rebuild when needed) at v0 = 0.1.
//!
//! Run: `cargo bench --bench model_step`; `MODEL_STEP_SIZES=300,3000,100000`
//! chooses the sizes (default 300 and 3000; the warm-up of N = 100000 takes
//! minutes per model, paid only for the benchmarks a filter keeps).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tissue::scene::Scene;
use tissue::simulation::Simulation;

fn scene(n: usize, motility: &str) -> Scene {
    let mut overrides: Vec<String> = vec![
        format!("model.n_cells={n}"),
        "model.s0=3.8".into(),
        "run.sanity_every=0".into(),
    ];
    if motility == "thermal" {
        overrides.extend([
            "model.kind=tvm".into(),
            "model.v0=0".into(),
            "model.temperature=4.5e-4".into(),
        ]);
    } else if motility == "voronoi" {
        overrides.extend(["model.kind=spv".into(), "model.v0=0.1".into()]);
    } else {
        overrides.extend(["model.v0=0.1".into(), format!("model.motility={motility}")]);
    }
    let mut scene = Scene::from_text(tissue::scene::DEFAULT_SCENE, "benchmark", &overrides)
        .expect("valid benchmark scene");
    // The bare step: no observers (see benchmarks/observers.rs for their cost).
    scene.observe = Default::default();
    scene
}

/// The scene's state after its relaxation and 20 time units of dynamics
/// (the Voronoi start left behind), with the last step taken.
fn warmed_up(n: usize, motility: &str) -> (Simulation, u64) {
    let mut sim = Simulation::new(&scene(n, motility)).expect("initial state");
    sim.relax(&mut |_| {}).expect("relaxation");
    let warm_up_steps = 2000;
    for step in 1..=warm_up_steps {
        sim.step(step).expect("stable warm-up");
    }
    (sim, warm_up_steps)
}

fn model_step(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut group = c.benchmark_group("step_1thread");
    let sizes: Vec<usize> = std::env::var("MODEL_STEP_SIZES")
        .map(|v| {
            v.split(',')
                .map(|n| n.trim().parse().expect("MODEL_STEP_SIZES: cell counts"))
                .collect()
        })
        .unwrap_or_else(|_| vec![300, 3000]);
    for n in sizes {
        for motility in ["vertex-mean", "centroid", "thermal", "voronoi"] {
            let name = match motility {
                "thermal" => format!("tvm/N{n}"),
                "voronoi" => format!("spv/N{n}"),
                _ => format!("avm/N{n}/{motility}"),
            };
            // Built and warmed up on the benchmark's first call, which
            // criterion makes only when its filter keeps the benchmark: a
            // filtered run at N = 100000 pays for the models it measures.
            let mut state: Option<(Simulation, u64)> = None;
            group.throughput(Throughput::Elements(n as u64));
            group.bench_function(name, |b| {
                pool.install(|| {
                    let (sim, step) = state.get_or_insert_with(|| warmed_up(n, motility));
                    b.iter(|| {
                        *step += 1;
                        sim.step(*step).expect("stable step");
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, model_step);
criterion_main!(benches);
