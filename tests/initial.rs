//! A run started from another run's saved state (`run.initial`): it begins
//! in exactly that state (its first trajectory frame's arrays are the other
//! run's `final/` arrays), its clock and observers start at zero, it is as
//! reproducible as any run (1 and 2 threads, stopped and resumed), and a
//! state that does not fit the scene is refused with one line.

mod common;

use common::{assert_same_outputs, run_ok, tissue, tissue_with_threads};
use std::path::Path;
use tissue::io::run_dir::read_npy;

fn scene(kind: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{kind}.toml"))
}

const SMALL: [&str; 8] = [
    "--set",
    "model.n_cells=64",
    "--set",
    "run.duration=3",
    "--set",
    "run.relax=1",
    "--set",
    "observe.dynamics.max_lag=1",
];

fn f64s(p: &Path) -> Vec<f64> {
    read_npy::<f64>(p).unwrap().1
}

fn u64s(p: &Path) -> Vec<u64> {
    read_npy::<u64>(p).unwrap().1
}

/// `tissue run` of `kind` from the saved state in `dir/saved` (made first
/// when missing) into `dir/out`: no relaxation, a frame every time unit,
/// another seed, `extra` arguments, with `threads`.
fn from_saved(dir: &Path, kind: &str, threads: Option<&str>, out: &str, extra: &[&str]) {
    let saved = dir.join("saved");
    if !saved.exists() {
        run_ok(&scene(kind), &saved, &SMALL);
    }
    let mut args: Vec<String> = vec!["run".into(), scene(kind).display().to_string()];
    args.extend(["--out".into(), dir.join(out).display().to_string()]);
    args.extend(SMALL.map(String::from));
    for s in [
        format!("run.initial={:?}", saved.display().to_string()),
        "run.relax=0".into(),
        "trajectory.every=1".into(),
        "seed=7".into(),
    ] {
        args.extend(["--set".into(), s]);
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = tissue_with_threads(&refs, threads);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_run_begins_in_the_saved_state_and_is_reproducible() {
    for kind in ["avm", "spv"] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        from_saved(dir, kind, Some("1"), "one", &[]);
        let (fin, chunk) = (
            dir.join("saved/final"),
            dir.join("one/trajectory/chunk_000000"),
        );
        let cells = u64s(&chunk.join("frame_cells.npy"));
        let n = cells[1] as usize;
        let first = |name: &str, width: usize| f64s(&chunk.join(name))[..width * n].to_vec();
        assert_eq!(
            first("centres.npy", 2),
            f64s(&fin.join("centres.npy")),
            "{kind}"
        );
        assert_eq!(
            u64s(&chunk.join("tags.npy"))[..n],
            u64s(&fin.join("tags.npy"))[..],
            "{kind}"
        );
        // final/ keeps polarity angles; the run's unit vectors are their
        // cosine and sine, whose angle is the saved one to within an ulp
        // or two (2.2e-16 rad is the spacing of doubles near pi).
        let (p0, p) = (f64s(&fin.join("polarity.npy")), first("polarity.npy", 1));
        assert!(
            p0.iter().zip(&p).all(|(a, b)| (a - b).abs() <= 4.5e-16),
            "{kind}"
        );
        if kind == "avm" {
            // The vertex mesh is the saved one, numbering and all.
            let verts = u64s(&chunk.join("frame_vertices.npy"));
            let v = f64s(&chunk.join("vertices.npy"))[..2 * verts[1] as usize].to_vec();
            assert_eq!(v, f64s(&fin.join("vertices.npy")));
            let offsets = u64s(&chunk.join("cell_offsets.npy"));
            let corners = offsets[n] as usize;
            assert_eq!(offsets[..=n], u64s(&fin.join("cell_offsets.npy"))[..]);
            assert_eq!(
                u64s(&chunk.join("cell_vertices.npy"))[..corners],
                u64s(&fin.join("cell_vertices.npy"))[..]
            );
        }
        // Its clock and observers start at zero.
        assert_eq!(f64s(&chunk.join("time.npy"))[0], 0.0);
        let lag = f64s(&dir.join("one/observables/lag.npy"));
        let msd = f64s(&dir.join("one/observables/msd.npy"));
        assert!(
            lag[0] > 0.0 && msd[0] > 0.0 && msd[0] < 0.01,
            "{kind}: {msd:?}"
        );
        // Two threads, and a run stopped and resumed, give the same run.
        from_saved(dir, kind, Some("2"), "two", &[]);
        assert_same_outputs(&dir.join("one"), &dir.join("two"));
    }
}

#[test]
fn a_run_from_a_saved_state_resumes_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    from_saved(dir, "avm", None, "whole", &[]);
    from_saved(dir, "avm", None, "part", &["--stop-after", "123"]);
    let part = dir.join("part").display().to_string();
    assert!(tissue(&["run", "--resume", &part]).status.success());
    assert_same_outputs(&dir.join("whole"), &dir.join("part"));
}

#[test]
fn a_state_that_does_not_fit_is_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    run_ok(&scene("avm"), &dir.join("saved"), &SMALL);
    let mut cyc = SMALL.to_vec();
    cyc.extend(["--set", "cycling.tau_delta=3"]);
    run_ok(&scene("avm"), &dir.join("cycled"), &cyc);
    let at = |d: &str| format!("run.initial={:?}", dir.join(d).display().to_string());
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![at("saved"), "model.n_cells=100".into()],
            "must be a state of model.n_cells = 100 cells (it holds 64)",
        ),
        (
            vec![at("saved"), "model.kind=spv".into()],
            "must be the state of a Voronoi model",
        ),
        (
            vec![at("saved"), "model.aspect=1.5".into()],
            "must be a state in this scene's box",
        ),
        (vec![at("nothere")], "must be a run directory"),
        (
            vec![at("cycled"), "cycling.tau_delta=30".into()],
            "this one comes from a cycling run",
        ),
    ];
    for (sets, needle) in cases {
        let mut args = vec!["check".to_string(), scene("avm").display().to_string()];
        for s in SMALL.iter().skip(1).step_by(2) {
            args.extend(["--set".into(), s.to_string()]);
        }
        for s in &sets {
            args.extend(["--set".into(), s.clone()]);
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = tissue(&refs);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{sets:?}: {err}");
        assert!(
            err.contains("field `run.initial`") && err.contains(needle),
            "{sets:?}: {err}"
        );
        assert_eq!(
            err.trim_end()
                .lines()
                .filter(|l| l.starts_with("error"))
                .count(),
            1,
            "{err}"
        );
    }
}
