//! Checkpoints and resume: a run stopped part-way (at a step, or by SIGTERM)
//! and resumed gives exactly the outputs of an uninterrupted run, for the
//! AVM, the TVM and the SPV, with and without cell cycling (cells re-sorted
//! along a Hilbert curve every 700 steps, before and after each stop).

mod common;

use common::{assert_same_outputs, summary_without_timings, tissue};
use std::path::Path;
use std::process::{Command, Output};

fn ok(o: Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

const SCENE: &str =
    "[model]\nn_cells = 64\nv0 = 0.1\n[run]\nduration = 30.0\nrelax = 5.0\nsort_every = 700\n\
    [observe.dynamics]\nevery = 0.1\norigin_every = 1.0\n[observe.stress]\nevery = 0.1\n\
    [trajectory]\nevery = 0.5\nchunk_frames = 7\n";

/// Runs `scene` into `out` in a child process, sends it `signal` as soon as
/// `out/trajectory/<chunk>` exists, and returns its exit status.
#[cfg(unix)]
fn run_and_signal(scene: &Path, out: &Path, chunk: &str, signal: &str) -> std::process::ExitStatus {
    let child = Command::new(env!("CARGO_BIN_EXE_tissue"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !out.join("trajectory").join(chunk).exists() {
        assert!(start.elapsed().as_secs() < 60, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    child.wait_with_output().unwrap().status
}

#[test]
fn stopped_and_resumed_runs_equal_uninterrupted_ones() {
    let dir = tempfile::tempdir().unwrap();
    for kind in [
        "avm",
        "tvm",
        "spv",
        "avm-cycling",
        "tvm-cycling",
        "spv-cycling",
    ] {
        let (model, cycling) = kind.split_once('-').unwrap_or((kind, ""));
        let mut text = match model {
            "tvm" => SCENE.replace("v0 = 0.1", "kind = \"tvm\"\nv0 = 0.0\ntemperature = 1e-3"),
            k => SCENE.replace("[model]\n", &format!("[model]\nkind = \"{k}\"\n")),
        };
        if !cycling.is_empty() {
            // About 100 events in 30 time units: the protocol's state
            // (schedule, dying cells, log) is part of the checkpoint.
            text = text.replace("relax = 5.0\n", "relax = 5.0\nmax_move = 0.01\n")
                + "[cycling]\ntau_delta = 20.0\ntracer_fraction = 0.2\n";
        }
        let scene = dir.path().join(format!("{kind}.toml"));
        std::fs::write(&scene, text).unwrap();
        let whole = dir.path().join(format!("{kind}-whole"));
        let pieces = dir.path().join(format!("{kind}-pieces"));
        ok(tissue(&[
            "run",
            scene.to_str().unwrap(),
            "--out",
            whole.to_str().unwrap(),
        ]));
        ok(tissue(&[
            "run",
            scene.to_str().unwrap(),
            "--out",
            pieces.to_str().unwrap(),
            "--stop-after",
            "1234",
        ]));
        let s = summary_without_timings(&pieces);
        assert_eq!(
            (s["status"].as_str(), s["steps"].as_u64()),
            (Some("incomplete"), Some(1234))
        );
        assert!(pieces.join("checkpoint.json").is_file());
        // A step the run has passed is refused (it would never come),
        // the run left as it was.
        let checkpoint = std::fs::read(pieces.join("checkpoint.json")).unwrap();
        for passed in ["1234", "17"] {
            let o = tissue(&[
                "run",
                "--resume",
                pieces.to_str().unwrap(),
                "--stop-after",
                passed,
            ]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{kind}: {err}");
            assert!(err.contains(&format!("--stop-after {passed}")), "{err}");
            assert!(err.contains("at step 1234 already"), "{err}");
        }
        assert_eq!(
            std::fs::read(pieces.join("checkpoint.json")).unwrap(),
            checkpoint
        );
        if kind == "avm" {
            // Steps count from 1: step 0 never comes either.
            let never = dir.path().join("never");
            let args = [
                "run",
                scene.to_str().unwrap(),
                "--out",
                never.to_str().unwrap(),
            ];
            let o = tissue(&[&args[..], &["--stop-after", "0"]].concat());
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{err}");
            assert!(err.contains("--stop-after") && err.contains("0"), "{err}");
            assert!(!never.exists(), "a refused run wrote {}", never.display());
        }
        ok(tissue(&[
            "run",
            "--resume",
            pieces.to_str().unwrap(),
            "--stop-after",
            "2001",
        ]));
        ok(tissue(&["run", "--resume", pieces.to_str().unwrap()]));
        assert!(
            !pieces.join("checkpoint.json").exists(),
            "{kind}: stale checkpoint left"
        );
        assert_same_outputs(&whole, &pieces);
        assert_eq!(cycling.is_empty(), !whole.join("events.csv").exists());
        // A complete run is not resumed again, and says why.
        let o = tissue(&["run", "--resume", pieces.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains("complete"));
    }
}

/// SIGTERM checkpoints and stops the run (`interrupted`, exit 130); the
/// resumed run equals an uninterrupted one.
#[cfg(unix)]
#[test]
fn sigterm_checkpoints_and_the_run_resumes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, SCENE.replace("duration = 30.0", "duration = 600.0")).unwrap();
    let whole = dir.path().join("whole");
    let killed = dir.path().join("killed");
    ok(tissue(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
    ]));
    // Signalled once the run proper has written its first chunk (7 frames).
    let status = run_and_signal(&scene, &killed, "chunk_000000", "-TERM");
    let s = summary_without_timings(&killed);
    // The signal must arrive before the run's end (600 time units; the
    // first chunk is written after 7): a run that completed has not tested
    // the signal, and fails here.
    assert_eq!(
        (status.code(), s["status"].as_str()),
        (Some(130), Some("interrupted"))
    );
    let steps = s["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 60000, "{steps}");
    ok(tissue(&["run", "--resume", killed.to_str().unwrap()]));
    assert_same_outputs(&whole, &killed);
}

/// A run killed outright (SIGKILL, no chance to flush) leaves every
/// completed trajectory chunk readable: `tissue analyze` reads them all, and
/// each chunk's arrays are whole.
#[cfg(unix)]
#[test]
fn sigkill_leaves_every_complete_chunk_readable() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    let text = SCENE
        .replace("duration = 30.0", "duration = 600.0")
        .replace(
            "every = 0.5\nchunk_frames = 7",
            "every = 0.1\nchunk_frames = 20",
        );
    std::fs::write(&scene, text).unwrap();
    let run = dir.path().join("killed");
    let status = run_and_signal(&scene, &run, "chunk_000003", "-KILL");
    // The kill must land before the run's end (600 time units; the fourth
    // chunk is written after 8): a run that completed tested nothing.
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(
        status.signal(),
        Some(9),
        "the run was not killed: {status:?}"
    );
    let chunks: Vec<_> = std::fs::read_dir(run.join("trajectory"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(chunks.len() >= 4);
    for c in &chunks {
        for f in [
            "time",
            "frame_cells",
            "tags",
            "centres",
            "frame_vertices",
            "vertices",
            "cell_offsets",
            "cell_vertices",
            "box",
        ] {
            let p = c.join(format!("{f}.npy"));
            assert!(p.is_file(), "{} missing", p.display());
        }
    }
    let o = tissue(&["analyze", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("analysis/analysis.json")).unwrap())
            .unwrap();
    assert_eq!(a["chunks"].as_u64(), Some(chunks.len() as u64));
    assert_eq!(a["frames"].as_u64(), Some(20 * chunks.len() as u64));
}

/// A run killed after it wrote trajectory chunks and before its next
/// checkpoint (here: a checkpoint and summary put back after the run went
/// on to its end, which is what such a kill leaves) resumes over those
/// chunks, rewriting them, to the outputs of an uninterrupted run.
#[test]
fn a_resumed_run_replaces_the_chunks_written_after_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let (whole, run) = (dir.path().join("whole"), dir.path().join("run"));
    let path = |d: &Path| d.to_str().unwrap().to_string();
    ok(tissue(&["run", &path(&scene), "--out", &path(&whole)]));
    ok(tissue(&[
        "run",
        &path(&scene),
        "--out",
        &path(&run),
        "--stop-after",
        "1000",
    ]));
    let saved = ["checkpoint.json", "summary.json"].map(|f| std::fs::read(run.join(f)).unwrap());
    ok(tissue(&["run", "--resume", &path(&run)]));
    for (f, bytes) in ["checkpoint.json", "summary.json"].iter().zip(&saved) {
        std::fs::write(run.join(f), bytes).unwrap();
    }
    ok(tissue(&["run", "--resume", &path(&run)]));
    assert_same_outputs(&whole, &run);
}
