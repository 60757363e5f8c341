//! Cell cycling through the shared protocol, for the AVM, the TVM and the
//! SPV: invariants after every step of fast-cycling runs, the Poisson
//! schedule, one schedule for every model, the event log and the tracer
//! observables.

mod common;

use common::tissue;
use tissue::cycling::event_times;
use tissue::io::run_dir::read_npy;
use tissue::scene::Scene;
use tissue::simulation::Simulation;
use tissue::tracers::tracer_tags;
use tissue_models::{Counter, Tissue};

/// A cycling scene of 300 cells: the vertex models at the stress
/// rate, `tau_delta = 30` (100 times the paper's fastest, 10 events per
/// time unit), the SPV at `tau_delta = 300` (its dying cells are stiff:
/// about 0.3 s of run time per apoptosis with the displacement cap).
fn scene(kind: &str, seed: u64, duration: f64) -> Scene {
    let (model, tau_delta) = match kind {
        "tvm" => (
            "kind = \"tvm\"\nv0 = 0.0\ntemperature = 1e-3".to_string(),
            30.0,
        ),
        "spv" => ("kind = \"spv\"\nv0 = 0.1".to_string(), 300.0),
        k => (format!("kind = \"{k}\"\nv0 = 0.1"), 30.0),
    };
    let text = format!(
        "seed = {seed}\n[model]\nn_cells = 300\ns0 = 3.9\n{model}\n\
         [run]\nduration = {duration}\nrelax = 5.0\nmax_move = 0.01\n\
         [cycling]\ntau_delta = {tau_delta}\n"
    );
    Scene::from_text(&text, "test", &[]).unwrap()
}

/// After every step: the sum of target areas is N A0, the cells not dying
/// (A0 > 0) number N, every tracer is there with its targets untouched;
/// after every T1 pass the whole state passes its sanity check; every
/// apoptosis ends in a removal or is still dying; the SPV re-triangulates
/// whole seldom. About 200 events per
/// vertex-model run (20 for the SPV), each run a different random sequence
/// of divisions, deaths and T1s.
#[test]
fn invariants_hold_after_every_step_of_fast_cycling() {
    for (kind, seeds) in [("avm", 1..=3), ("tvm", 1..=3), ("spv", 1..=1)] {
        for seed in seeds {
            let scene = scene(kind, seed, 20.0);
            let mut sim = Simulation::new(&scene).unwrap();
            sim.relax(&mut |_| {}).unwrap();
            let tracers = sim.cycling().unwrap().tracers().to_vec();
            assert_eq!(tracers, tracer_tags(seed, 300, 0.1));
            assert_eq!(tracers.len(), 30);
            let (a0, p0) = sim.model().targets(0);
            for step in 1..=scene.steps() {
                sim.step(step)
                    .unwrap_or_else(|e| panic!("{kind} seed {seed} step {step}: {e}"));
                let m = sim.model();
                let targets: Vec<(f64, f64)> = (0..m.n_cells()).map(|a| m.targets(a)).collect();
                let total: f64 = targets.iter().map(|t| t.0).sum();
                assert!(
                    (total - 300.0 * a0).abs() < 1e-9,
                    "{kind} step {step}: {total}"
                );
                let living = targets.iter().filter(|t| t.0 > 0.0).count();
                assert_eq!(living, 300, "{kind} seed {seed} step {step}");
                for t in &tracers {
                    let a = m.cell_tags().iter().position(|x| x == t);
                    let a = a.unwrap_or_else(|| panic!("{kind}: tracer {t} gone at step {step}"));
                    assert_eq!(m.targets(a), (a0, p0), "{kind}: tracer {t} cycled");
                }
                if step % scene.interval_steps(scene.t1.interval) == 0 {
                    m.sanity_check()
                        .unwrap_or_else(|e| panic!("{kind} seed {seed} step {step}: {e}"));
                }
            }
            let log = sim.cycling().unwrap().log();
            let count = |k| log.iter().filter(|r| r.kind == k).count();
            use tissue::cycling::EventKind::*;
            let least = if kind == "spv" { 10 } else { 150 };
            assert!(count(Apoptosis) > least, "{kind}: {}", count(Apoptosis));
            assert_eq!(count(Apoptosis), count(Division), "{kind}");
            let dying = (0..sim.model().n_cells())
                .filter(|&a| sim.model().targets(a).0 == 0.0)
                .count();
            assert_eq!(count(Removal) + dying, count(Apoptosis), "{kind}");
            assert!(count(Removal) > least / 2, "{kind}: {}", count(Removal));
            assert!(log
                .iter()
                .all(|r| r.tag.is_none_or(|t| tracers.binary_search(&t).is_err())));
            if kind == "spv" {
                // A whole re-triangulation is the upkeep's rescue, rare:
                // before the wide circles of the dying cells' needles were
                // tested exactly, this run made one per apoptosis (13 for
                // 14 in the CLI's run of the same scene), now none.
                let rebuilds = sim
                    .model()
                    .counters()
                    .iter()
                    .find(|c| c.0 == Counter::DelaunayRebuilds)
                    .map_or(0, |c| c.1);
                assert!(
                    5 * rebuilds as usize <= count(Apoptosis),
                    "{rebuilds} rebuilds for {} apoptoses",
                    count(Apoptosis)
                );
            }
        }
    }
}

/// The schedule is a Poisson process of the stated rate: the count in a
/// long window is within 4 standard deviations (sqrt(mean)) of its mean,
/// and counts in 1000 disjoint windows have variance/mean within
/// 4 standard errors of 1 (for Poisson counts the standard error of the
/// dispersion index over n windows is sqrt(2 / (n - 1)) = 0.045).
#[test]
fn the_schedule_is_poisson_with_rate_n_over_tau_delta() {
    let rate = 300.0 / 3000.0;
    let horizon = 1e6;
    let times = event_times(7, rate, horizon);
    let mean = rate * horizon;
    let n = times.len() as f64;
    assert!(
        (n - mean).abs() < 4.0 * mean.sqrt(),
        "{n} events, {mean} expected"
    );
    assert!(times.windows(2).all(|w| w[0] < w[1]) && times[0] > 0.0);
    let windows = 1000;
    let width = horizon / windows as f64;
    let mut counts = vec![0.0f64; windows];
    for t in &times {
        counts[((t / width) as usize).min(windows - 1)] += 1.0;
    }
    let m = counts.iter().sum::<f64>() / windows as f64;
    let var = counts.iter().map(|c| (c - m).powi(2)).sum::<f64>() / (windows - 1) as f64;
    let se = (2.0 / (windows - 1) as f64).sqrt();
    assert!(((var / m) - 1.0).abs() < 4.0 * se, "dispersion {}", var / m);
}

/// Same seed, same scene: the three models draw the same event times and
/// the same tracers (the cells chosen differ, since the tissues do), and a
/// run applies exactly the scheduled events; `events.csv` reads back.
#[test]
fn every_model_sees_the_same_schedule() {
    let dir = tempfile::tempdir().unwrap();
    let mut schedules = Vec::new();
    for kind in ["avm", "tvm", "spv"] {
        let mut sc = scene(kind, 4, 20.0);
        if let Some(c) = sc.cycling.as_mut() {
            c.tau_delta = 300.0;
        }
        let mut text = sc.to_toml();
        text.push_str("[observe.dynamics]\nevery = 0.1\n");
        let file = dir.path().join(format!("{kind}.toml"));
        std::fs::write(&file, text).unwrap();
        let out = dir.path().join(kind);
        let o = tissue(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_to_string(out.join("events.csv")).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next(),
            Some("event,event_time,step,time,kind,tag,daughter_tag,x,y,axis_x,axis_y")
        );
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert!(rows.iter().all(|r| r.len() == 11));
        let apoptosis_times: Vec<f64> = rows
            .iter()
            .filter(|r| r[4] == "apoptosis")
            .map(|r| r[1].parse().unwrap())
            .collect();
        // Every division row has a unit axis and a new tag.
        for r in rows.iter().filter(|r| r[4] == "division") {
            let (x, y): (f64, f64) = (r[9].parse().unwrap(), r[10].parse().unwrap());
            assert!((x.hypot(y) - 1.0).abs() < 1e-9);
            assert!(r[6].parse::<u64>().unwrap() >= 300);
        }
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let c = &summary["cycling"];
        assert_eq!(c["events"].as_u64(), Some(apoptosis_times.len() as u64));
        assert_eq!(c["tracers"].as_u64(), Some(30));
        assert_eq!(c["target_area_end"].as_f64(), Some(300.0));
        let expected = event_times(4, 300.0 / 300.0, 20.0);
        assert_eq!(apoptosis_times, expected, "{kind}");
        // tau_alpha of the tracers agrees with their Q(t): where it is
        // reported, Q crosses 1/e there; where it is not, Q stays above.
        let (_, lag) = read_npy::<f64>(&out.join("observables/lag.npy")).unwrap();
        let (_, q) = read_npy::<f64>(&out.join("observables/overlap_com_removed.npy")).unwrap();
        let e = (-1.0f64).exp();
        match summary["tau_alpha"].as_f64() {
            Some(tau) => {
                assert!(
                    lag.iter().zip(&q).all(|(l, q)| *l >= tau || *q > e),
                    "{kind}"
                );
                assert!(
                    lag.iter().zip(&q).any(|(l, q)| *l >= tau && *q < e),
                    "{kind}"
                );
            }
            None => {
                assert!(q.iter().all(|q| *q > e), "{kind}: {q:?}");
                let note = summary["tau_alpha_note"].as_str().unwrap();
                assert!(note.starts_with("not reached"), "{kind}: {note}");
            }
        }
        schedules.push(apoptosis_times);
    }
    assert_eq!(schedules[0], schedules[1]);
    assert_eq!(schedules[0], schedules[2]);
}

/// Bad `[cycling]` values are named with what is allowed.
#[test]
fn bad_cycling_tables_are_refused() {
    let base = "[model]\nn_cells = 300\n[run]\nmax_move = 0.01\n[cycling]\n";
    for (body, field) in [
        ("tau_delta = 0.0\n", "cycling.tau_delta"),
        (
            "tau_delta = 10.0\ntracer_fraction = 0.9\n",
            "cycling.tracer_fraction",
        ),
        ("tau_delta = 10.0\na_min = -1.0\n", "cycling.a_min"),
        (
            "tau_delta = 10.0\ndivision_distance = 2.0\n",
            "cycling.division_distance",
        ),
        ("tracer_fraction = 0.1\n", "tau_delta"),
    ] {
        let e = Scene::from_text(&format!("{base}{body}"), "test", &[]).unwrap_err();
        assert!(e.to_string().contains(field), "{body}: {e}");
    }
    let spv = "[model]\nkind = \"spv\"\n[cycling]\ntau_delta = 10.0\n";
    let e = Scene::from_text(spv, "test", &[]).unwrap_err();
    assert!(e.to_string().contains("run.max_move"), "{e}");
}

/// With cycling, the trajectory holds a varying number of cells per frame,
/// and `tissue analyze` follows the same tracers with the same whole-tissue
/// drift as the run: its MSD and Q(t) equal the run's, byte for byte.
#[test]
fn analyze_follows_the_tracers_of_a_cycling_run() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = scene("avm", 2, 20.0).to_toml();
    text.push_str(
        "[observe.dynamics]\nevery = 0.1\norigin_every = 1.0\n\
         [trajectory]\nevery = 0.1\nchunk_frames = 50\n",
    );
    let file = dir.path().join("s.toml");
    std::fs::write(&file, text).unwrap();
    let run = dir.path().join("run");
    let o = tissue(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let analysis = run.join("analysis");
    let o = tissue(&["analyze", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["lag", "msd", "msd_com_removed", "overlap_com_removed"] {
        let a = std::fs::read(run.join("observables").join(format!("{f}.npy"))).unwrap();
        let b = std::fs::read(analysis.join("observables").join(format!("{f}.npy"))).unwrap();
        assert!(a == b, "{f}.npy differs between the run and tissue analyze");
    }
    let sizes = tissue::io::trajectory::chunk_dirs(&run)
        .unwrap()
        .iter()
        .flat_map(|c| tissue::io::trajectory::read_chunk(c).unwrap())
        .map(|f| f.tags.len())
        .collect::<std::collections::BTreeSet<_>>();
    assert!(sizes.len() > 1, "every frame has {sizes:?} cells");
}

/// The README's stress case: `configs/{config}.toml` at tau_delta = 30
/// with full checks every 100 steps, for `duration` time units from
/// `seed`, relaxed, without observers.
fn stress_case(config: &str, duration: f64, seed: u64) -> Simulation {
    let mut scene = Scene::from_file(
        std::path::Path::new(&format!("configs/{config}.toml")),
        &[
            "cycling.tau_delta=30".into(),
            format!("run.duration={duration}"),
            "run.sanity_every=100".into(),
            format!("seed={seed}"),
        ],
    )
    .unwrap();
    scene.observe = Default::default();
    let mut sim = Simulation::new(&scene).unwrap();
    sim.relax(&mut |_| {}).unwrap();
    sim
}

/// Runs `sim` to its last step and fails the test with the run's error,
/// if any.
fn run_to_the_end(sim: &mut Simulation) {
    let outcome = sim.run(&mut |_| tissue::simulation::Control::Continue);
    assert!(
        outcome.is_ok(),
        "{:?}",
        outcome.err().map(|e| e.to_string())
    );
}

/// A regression on a state the protocol meets: `configs/tvm.toml` at
/// tau_delta = 30, seed 6, failed at step 1805 (t = 18.05) when the run's
/// fold repair flipped an edge of a folded cell and turned its folded
/// neighbour, a daughter born 14 steps before, inside out (a quadrilateral
/// of area -0.006 that no T1 reaches). The repair refuses flips that
/// invert a cell that is not dying, so the run passes that step with full
/// checks every 100 steps and at the end. (Any change of this trajectory
/// can make it pass for other reasons: the hand-built test of two adjacent
/// folds in `tissue_models` is the general check.)
#[test]
fn the_tvm_at_tau_delta_30_seed_6_passes_the_step_that_inverted_a_daughter() {
    let mut sim = stress_case("tvm", 19.0, 6);
    run_to_the_end(&mut sim);
    assert!(sim.cycling().unwrap().log().len() > 300);
}

/// The state the untangling exists for: `configs/avm.toml` at
/// tau_delta = 30, seed 4, where daughter 5888, born a quadrilateral of
/// area 0.18, twists within two steps into a bow-tie whose opposite edges
/// cross; no exchange mends it and the fold outlives `run.fold_grace` at
/// step 57005 (t = 570.05), which stopped the run. Now the run reaches that
/// step untouched (nothing untangled before it), untangles there, once,
/// and goes on valid, with full checks every 100 steps and at the end.
/// (Any change of this trajectory can move or remove the state: the
/// hand-built tangles in `tissue_models` are the general check.)
#[test]
fn the_avm_at_tau_delta_30_seed_4_untangles_the_twisted_daughter_once() {
    let mut sim = stress_case("avm", 571.0, 4);
    let stop_before = |sim: &Simulation| match sim.steps_done() < 57004 {
        true => tissue::simulation::Control::Continue,
        false => tissue::simulation::Control::Stop,
    };
    sim.run(&mut { stop_before }).unwrap();
    assert_eq!(sim.steps_done(), 57004);
    assert_eq!(sim.counter(Counter::Untangles), Some(0));
    run_to_the_end(&mut sim);
    assert_eq!(sim.counter(Counter::Untangles), Some(1));
}

/// A blow-up the untangling mends: `configs/avm-cycling.toml` at
/// tau_delta = 30, seed 24. Around step 8855, with several dying cells
/// side by side, the vertices of daughter 1069 and its neighbours
/// oscillate with growing amplitude (edges of 4 length units at step
/// 8870), five cells are invalid when the fold outlives the grace at step
/// 8900, and some vertices have been flung so far that their edges'
/// minimum images point the wrong way round the torus (the reason the
/// rim, not the tangle, sets the untangling's frame). One untangling of
/// the five cells and the run goes on valid.
#[test]
fn the_avm_cycling_at_tau_delta_30_seed_24_untangles_a_blow_up() {
    let mut sim = stress_case("avm-cycling", 90.0, 24);
    run_to_the_end(&mut sim);
    assert_eq!(sim.counter(Counter::Untangles), Some(1));
    assert_eq!(sim.counter(Counter::UntangledCells), Some(5));
}
