//! Scaling: microseconds per cell-step of each model (AVM, TVM, SPV; the
//! bare step of `model_step`: s0 = 3.8, v0 = 0.1 or T = 4.5e-4, dt = 0.01,
//! no observers, no sanity checks) at N = 300, 3000, 30000 and 100000, with
//! one and two threads, and the speed-up.
//!
//! The machine is shared and noisy, so one and two threads are measured
//! alternately on the same state: each round runs a block of steps with one
//! thread, then the same block from the same state with two, and the table
//! gives the medians over rounds of the per-step times and of the per-round
//! ratios (a ratio measured within one round sees the same machine), and
//! the speed-up of the best blocks (the fastest one-thread block over the
//! fastest two-thread one: the noise of other tenants only ever adds time,
//! so the minima are the least disturbed estimate of each). Each
//! size is warmed up first (`SCALING_WARMUP` time units of motion after the
//! relaxation, default 20) so that the step is the steady one.
//!
//! Run: `cargo bench --bench scaling` (prints a Markdown table). Sizes can
//! be chosen with `SCALING_SIZES=300,3000`, models with
//! `SCALING_MODELS=avm,spv`, rounds with `SCALING_ROUNDS` (default 7).
//! With `--features pass-clock` a second table gives each pass's time per
//! step (medians over the same rounds, `tissue_models::pass_clock`).

use std::time::Instant;
use tissue::scene::Scene;
use tissue::simulation::Simulation;
use tissue_models::pass_clock;

fn scene(kind: &str, n: usize) -> Scene {
    let mut o: Vec<String> = vec![
        format!("model.n_cells={n}"),
        "model.s0=3.8".into(),
        "run.sanity_every=0".into(),
        "run.relax=5".into(),
        format!("model.kind={kind}"),
    ];
    if kind == "tvm" {
        o.extend(["model.v0=0".into(), "model.temperature=4.5e-4".into()]);
    } else {
        o.push("model.v0=0.1".into());
    }
    let mut scene =
        Scene::from_text(tissue::scene::DEFAULT_SCENE, "scaling", &o).expect("valid scene");
    scene.observe = Default::default();
    scene
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// Seconds per step of `steps` steps from `sim` (a clone), in `pool`.
fn time_block(pool: &rayon::ThreadPool, sim: &Simulation, first: u64, steps: u64) -> f64 {
    let mut sim = sim.clone();
    pool.install(|| {
        let start = Instant::now();
        for s in first..first + steps {
            sim.step(s).expect("stable step");
        }
        start.elapsed().as_secs_f64() / steps as f64
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn env_list(name: &str, default: &str) -> Vec<String> {
    std::env::var(name)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is read from the
    // command line.
    let sizes: Vec<usize> = env_list("SCALING_SIZES", "300,3000,30000,100000")
        .iter()
        .map(|s| s.parse().expect("SCALING_SIZES: numbers"))
        .collect();
    let models = env_list("SCALING_MODELS", "avm,tvm,spv");
    let rounds: usize = std::env::var("SCALING_ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    let warmup: f64 = std::env::var("SCALING_WARMUP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20.0);
    let (one, two) = (pool(1), pool(2));
    let mut pass_rows = Vec::new();
    println!(
        "| model | N | 1 thread (us/cell-step) | 2 threads | speed-up (median of rounds) | speed-up (best blocks) |"
    );
    println!("| --- | --- | --- | --- | --- | --- |");
    for kind in &models {
        for &n in &sizes {
            let sc = scene(kind, n);
            let mut sim = Simulation::new(&sc).expect("initial state");
            two.install(|| sim.relax(&mut |_| {}).expect("relaxation"));
            let warm = (warmup / sc.run.dt).round() as u64;
            two.install(|| {
                for s in 1..=warm {
                    sim.step(s).expect("stable warm-up");
                }
            });
            // A block of about 0.3 s single-threaded (0.1 us per cell-step).
            let steps = ((3e6 / n as f64).round() as u64).clamp(10, 2000);
            let (mut t1, mut t2, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
            // Each pass's us per step in each round, one and two threads.
            let mut passes = vec![(Vec::new(), Vec::new()); pass_clock::COUNT];
            let per_step = |totals: [(pass_clock::Pass, std::time::Duration);
                                pass_clock::COUNT]| {
                totals.map(|(_, d)| 1e6 * d.as_secs_f64() / steps as f64)
            };
            for r in 0..rounds {
                let first = warm + 1 + (r as u64) * steps;
                pass_clock::take();
                let a = time_block(&one, &sim, first, steps);
                let pa = per_step(pass_clock::take());
                let b = time_block(&two, &sim, first, steps);
                let pb = per_step(pass_clock::take());
                for (p, (x, y)) in passes.iter_mut().enumerate() {
                    x.push(pa[p]);
                    y.push(pb[p]);
                }
                t1.push(a);
                t2.push(b);
                ratio.push(a / b);
            }
            if pass_clock::ENABLED {
                pass_rows.push((kind.clone(), n, passes));
            }
            let per_cell = |t: f64| 1e6 * t / n as f64;
            let best = |t: &[f64]| t.iter().copied().fold(f64::INFINITY, f64::min);
            let best_speed_up = best(&t1) / best(&t2);
            println!(
                "| {kind} | {n} | {:.3} | {:.3} | {:.2} | {best_speed_up:.2} |",
                per_cell(median(t1)),
                per_cell(median(t2)),
                median(ratio)
            );
        }
    }
    if !pass_rows.is_empty() {
        println!();
        println!("| model | N | pass | 1 thread (us/step) | 2 threads | ratio |");
        println!("| --- | --- | --- | --- | --- | --- |");
        for (kind, n, passes) in pass_rows {
            for (pass, (x, y)) in pass_clock::Pass::ALL.iter().zip(passes) {
                let (x, y) = (median(x), median(y));
                if x > 0.0 || y > 0.0 {
                    println!(
                        "| {kind} | {n} | {} | {x:.1} | {y:.1} | {:.2} |",
                        pass.name(),
                        x / y
                    );
                }
            }
        }
    }
}
