//! Faults other than a kill, on real file systems: a run whose output
//! cannot be written (a full tmpfs, a file system remounted read-only) stops
//! with one line naming the file and the cause, exit status 1, no partial
//! file left, the last complete checkpoint intact; once the space is back it
//! resumes to exactly the outputs of an uninterrupted run.
//!
//! Each test mounts its own small tmpfs in a private mount namespace
//! (`unshare -rm`, Linux). Where namespaces are not allowed the tests fail,
//! unless the skip is asked for explicitly with `TISSUE_SKIP_FAULT_TESTS=1`:
//! then each prints that it was skipped and why.

mod common;

use common::{assert_same_outputs, files, run_ok};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A small AVM run with observers and a trajectory.
const SCENE: &str = "[model]\nn_cells = 100\nv0 = 0.1\n[run]\nduration = 40.0\nrelax = 5.0\n\
    checkpoint_every = 1000\n[observe.dynamics]\nevery = 0.1\norigin_every = 1.0\n";

/// Whether a private mount namespace can be made here; panics if it cannot
/// and the skip was not asked for.
fn namespaces() -> bool {
    let ok = Command::new("unshare")
        .args(["-rm", "true"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var_os("TISSUE_SKIP_FAULT_TESTS").is_some_and(|v| v == "1"),
            "unshare -rm failed: no private mount namespace here, so the fault tests cannot \
             run (set TISSUE_SKIP_FAULT_TESTS=1 to skip them)"
        );
        eprintln!("SKIPPED (TISSUE_SKIP_FAULT_TESTS=1): no private mount namespace here");
    }
    ok
}

/// Runs the shell `script` in a private mount namespace, with `$TISSUE` the
/// binary and `$DIR` = `dir`; `$M` is `dir/mnt`, made for the mount.
fn in_namespace(dir: &Path, script: &str) {
    std::fs::create_dir_all(dir.join("mnt")).unwrap();
    let out = Command::new("unshare")
        .args(["-rm", "sh", "-uc", script])
        .env("TISSUE", env!("CARGO_BIN_EXE_tissue"))
        .env("DIR", dir)
        .env("M", dir.join("mnt"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The exit status and stderr a script saved as `NAME.rc` and `NAME.err`.
fn result(dir: &Path, name: &str) -> (i32, String) {
    let rc = std::fs::read_to_string(dir.join(format!("{name}.rc"))).unwrap();
    let err = std::fs::read_to_string(dir.join(format!("{name}.err"))).unwrap();
    (rc.trim().parse().unwrap(), err)
}

/// Asserts that `err` is one line naming a file under `run` and `cause`.
fn one_line_naming(err: &str, run: &Path, cause: &str) {
    assert_eq!(err.lines().count(), 1, "not one line: {err}");
    let names = |verb: &str| err.starts_with(&format!("error: cannot {verb} {}/", run.display()));
    assert!(names("write") || names("create"), "{err}");
    assert!(err.contains(cause), "{err}");
}

fn no_partial_files(run: &Path) {
    let partial: Vec<_> = files(run)
        .into_iter()
        .filter(|f| f.to_string_lossy().contains(".partial"))
        .collect();
    assert!(partial.is_empty(), "partial files left: {partial:?}");
}

/// The simulation state in a run directory's `checkpoint.json` (which
/// also holds timings).
fn checkpoint_state(run: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(run.join("checkpoint.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).expect("a whole checkpoint");
    v["state"].clone()
}

/// A scene in a fresh directory (`scene.toml`: `SCENE` with the
/// `[run]` line `checkpoint` and the `[trajectory]` table `trajectory`) and
/// its uninterrupted run (`whole/`); None where namespaces are not allowed.
fn setup(checkpoint: &str, trajectory: &str) -> Option<(tempfile::TempDir, PathBuf, PathBuf)> {
    if !namespaces() {
        return None;
    }
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("scene.toml");
    let text = SCENE.replace("checkpoint_every = 1000\n", checkpoint);
    std::fs::write(&scene, format!("{text}[trajectory]\n{trajectory}")).unwrap();
    let whole = tmp.path().join("whole");
    run_ok(&scene, &whole, &[]);
    Some((tmp, scene, whole))
}

/// Runs `$DIR/scene.toml` into `$M/run` on an 8 MiB tmpfs with `room`
/// bytes left free (`full.rc`, `full.err`, the run copied to `faulted/`),
/// then frees the space and resumes it (`resumed.*`, `resumed/`).
fn run_with_room(dir: &Path, room: u64) {
    let fill = 8 * 1024 * 1024 - room;
    in_namespace(
        dir,
        &format!(
            "mount -t tmpfs -o size=8m tissue-faults $M
             head -c {fill} /dev/zero > $M/filler
             $TISSUE run $DIR/scene.toml --out $M/run >/dev/null 2>$DIR/full.err; echo $? > $DIR/full.rc
             cp -a $M/run $DIR/faulted
             rm $M/filler
             $TISSUE run --resume $M/run >/dev/null 2>$DIR/resumed.err; echo $? > $DIR/resumed.rc
             cp -a $M/run $DIR/resumed"
        ),
    );
}

/// Runs the scene of `setup` on a tmpfs with room for `room(size)` bytes,
/// `size` that of its checkpoint at step `kept` (taken from a run stopped
/// there, in `first/`), then frees the space and resumes. Asserts what both
/// full-disk cases share: exit 1, one line naming `cause` under the run
/// and the step it stopped at with the checkpoint of step `kept` intact;
/// that checkpoint whole and equal to `first/`'s state; no summary and no
/// partial file; the resumed run byte-identical to `whole`. Returns the
/// error line.
fn full_disk_then_resume(
    dir: &Path,
    scene: &Path,
    whole: &Path,
    kept: u64,
    room: impl Fn(u64) -> u64,
    stopped: u64,
    cause: &str,
) -> String {
    let first = dir.join("first");
    run_ok(scene, &first, &["--stop-after", &kept.to_string()]);
    let size = std::fs::metadata(first.join("checkpoint.json"))
        .unwrap()
        .len();
    run_with_room(dir, room(size));
    let (rc, err) = result(dir, "full");
    assert_eq!(rc, 1, "{err}");
    one_line_naming(&err, &dir.join("mnt/run"), cause);
    let stop =
        format!("the run stopped at step {stopped}; the checkpoint of step {kept} is intact");
    assert!(err.contains(&stop), "{err}");
    let faulted = dir.join("faulted");
    let state = checkpoint_state(&faulted);
    assert_eq!(state["steps_done"], kept);
    assert!(
        state == checkpoint_state(&first),
        "the checkpoint left is not the one of step {kept}"
    );
    assert!(!faulted.join("summary.json").exists());
    no_partial_files(&faulted);
    let (rc, resumed_err) = result(dir, "resumed");
    assert_eq!(rc, 0, "{resumed_err}");
    assert_same_outputs(whole, &dir.join("resumed"));
    err
}

/// The second checkpoint does not fit beside the first (room is left for
/// one and a half): its write fails halfway, the first stays whole, and the
/// run resumes from it once the space is back.
#[test]
fn a_checkpoint_write_that_fails_leaves_the_previous_one() {
    // A trajectory written at the end only: each checkpoint carries its
    // buffered frames, so the second is larger than the first.
    let checkpoint = "checkpoint_every = 1000\n";
    let Some((tmp, scene, whole)) = setup(checkpoint, "every = 10.0\nchunk_frames = 100\n") else {
        return;
    };
    let dir = tmp.path();
    let room = |size| size * 3 / 2 + 64 * 1024;
    let cause = "checkpoint.json: No space left on device";
    let err = full_disk_then_resume(dir, &scene, &whole, 1000, room, 2000, cause);
    let run_dir = dir.join("mnt/run");
    assert!(err.contains(&format!("tissue run --resume {}", run_dir.display())));
}

/// A disk that fills at the end, with the final state and the
/// observables (room for one checkpoint, taken at the last step but one):
/// the run says which checkpoint is intact and resumes from it.
#[test]
fn a_disk_full_at_the_end_leaves_the_run_resumable() {
    let checkpoint = "checkpoint_every = 3999\n";
    let Some((tmp, scene, whole)) = setup(checkpoint, "every = 10.0\nchunk_frames = 100\n") else {
        return;
    };
    let room = |size| size + 48 * 1024;
    let cause = "No space left on device";
    full_disk_then_resume(tmp.path(), &scene, &whole, 3999, room, 4000, cause);
}

/// A disk that fills with trajectory chunks and no checkpoint: the run
/// stops on the chunk that does not fit, removes it, and every chunk left
/// is whole and equal to the uninterrupted run's.
#[test]
fn a_full_disk_leaves_only_whole_trajectory_chunks() {
    let checkpoint = "checkpoint_seconds = 0\n";
    let Some((tmp, _, whole)) = setup(checkpoint, "every = 0.5\nchunk_frames = 4\n") else {
        return;
    };
    let dir = tmp.path();
    in_namespace(
        dir,
        "mount -t tmpfs -o size=512k tissue-faults $M
         $TISSUE run $DIR/scene.toml --out $M/run >/dev/null 2>$DIR/full.err; echo $? > $DIR/full.rc
         cp -a $M/run $DIR/faulted",
    );
    let (rc, err) = result(dir, "full");
    assert_eq!(rc, 1, "{err}");
    one_line_naming(
        &err,
        &dir.join("mnt/run/trajectory"),
        "No space left on device",
    );
    assert!(err.contains("no checkpoint was written yet"), "{err}");
    let faulted = dir.join("faulted");
    no_partial_files(&faulted);
    assert!(!faulted.join("checkpoint.json").exists());
    let chunks: Vec<_> = std::fs::read_dir(faulted.join("trajectory"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(chunks.len() >= 2, "{chunks:?}");
    assert!(chunks.len() < files(&whole.join("trajectory")).len() / 10);
    for c in chunks {
        let (a, b) = (
            whole.join("trajectory").join(&c),
            faulted.join("trajectory").join(&c),
        );
        assert_eq!(files(&a), files(&b), "{c:?} is not whole");
        for f in files(&a) {
            let same = std::fs::read(a.join(&f)).unwrap() == std::fs::read(b.join(&f)).unwrap();
            assert!(same, "{c:?}/{} differs", f.display());
        }
    }
}

/// The output file system turns read-only while a run continues: the
/// first write fails, the checkpoint is untouched, and once the file system
/// is writable again the run completes as if nothing had happened.
#[test]
fn a_read_only_output_stops_the_run_and_it_resumes() {
    let checkpoint = "checkpoint_every = 1000\n";
    let Some((tmp, _, whole)) = setup(checkpoint, "every = 0.5\nchunk_frames = 7\n") else {
        return;
    };
    let dir = tmp.path();
    in_namespace(
        dir,
        "mount -t tmpfs -o size=64m tissue-faults $M
         $TISSUE run $DIR/scene.toml --out $M/run --stop-after 1000 >/dev/null 2>&1
         cp $M/run/checkpoint.json $DIR/checkpoint.before
         mount -o remount,ro $M
         $TISSUE run --resume $M/run >/dev/null 2>$DIR/ro.err; echo $? > $DIR/ro.rc
         cp -a $M/run $DIR/faulted
         mount -o remount,rw $M
         $TISSUE run --resume $M/run >/dev/null 2>$DIR/resumed.err; echo $? > $DIR/resumed.rc
         cp -a $M/run $DIR/resumed",
    );
    let (rc, err) = result(dir, "ro");
    assert_eq!(rc, 1, "{err}");
    one_line_naming(&err, &dir.join("mnt/run"), "Read-only file system");
    assert!(
        err.contains("the checkpoint of step 1000 is intact"),
        "{err}"
    );
    assert!(
        std::fs::read(dir.join("faulted/checkpoint.json")).unwrap()
            == std::fs::read(dir.join("checkpoint.before")).unwrap(),
        "the checkpoint changed"
    );
    let (rc, err) = result(dir, "resumed");
    assert_eq!(rc, 0, "{err}");
    assert_same_outputs(&whole, &dir.join("resumed"));
}
