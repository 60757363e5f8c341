//! Run and sweep directories read back without trust. Every file of a
//! small complete run directory (its trajectory chunks included), of a
//! stopped run and of a complete sweep directory is damaged in four ways
//! (deleted, truncated to half, 16 bytes flipped in the middle, replaced by
//! the same file of another run), and each command that reads such a
//! directory runs on the result. Every case must end in exit status 0, 1 or
//! 2 (never a panic or a signal); a refusal is one line that names the
//! damaged file; no file outside the command's own output is changed
//! (nothing a user wrote is lost); a deleted or truncated file that the
//! command needs is refused; and a resumed run that accepted its damaged
//! directory ends exactly where an undamaged resume ends.

mod common;

use common::{run_ok, summary_without_timings, tissue, walk};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A small AVM run with cycling (an event log), observers and a trajectory
/// of three chunks.
const SCENE: &str = "seed = SEED\n[model]\nn_cells = 36\nv0 = 0.1\n[run]\nduration = 3.0\n\
    relax = 1.0\ncheckpoint_every = 100\n[cycling]\ntau_delta = 10.0\n\
    [observe.dynamics]\nevery = 0.1\norigin_every = 0.5\nmax_lag = 1.0\n\
    [trajectory]\nevery = 0.5\nchunk_frames = 3\n";

/// Two points of one replica each.
const SWEEP: &str = "set = [\"seed=SEED\", \"model.n_cells=36\", \"run.duration=3\", \
    \"run.relax=1\", \"observe.dynamics.max_lag=1\"]\n[[axis]]\nkey = \"model.s0\"\n\
    values = [3.8, 3.95]\n";

#[derive(Clone, Copy, Debug, PartialEq)]
enum Damage {
    Delete,
    Truncate,
    Flip,
    Replace,
}

const DAMAGES: [Damage; 4] = [
    Damage::Delete,
    Damage::Truncate,
    Damage::Flip,
    Damage::Replace,
];

/// Every file under `dir`, relative, with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    walk(dir)
        .into_iter()
        .map(|rel| {
            let bytes = std::fs::read(dir.join(&rel)).unwrap();
            (rel, bytes)
        })
        .collect()
}

fn copy_dir(from: &Path, to: &Path) {
    for (rel, bytes) in snapshot(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

/// Applies `damage` to `file` of the copy `dir` (`other`: the same file of
/// another run). False where the damage does not apply (nothing to flip in
/// an empty file, no such file in the other run, the same bytes there).
fn damage(dir: &Path, file: &Path, how: Damage, other: &Path) -> bool {
    let p = dir.join(file);
    let bytes = std::fs::read(&p).unwrap();
    match how {
        Damage::Delete => std::fs::remove_file(&p).unwrap(),
        Damage::Truncate => {
            if bytes.is_empty() {
                return false;
            }
            std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        }
        Damage::Flip => {
            if bytes.is_empty() {
                return false;
            }
            let mut b = bytes.clone();
            let mid = b.len() / 2;
            let (lo, hi) = (mid.saturating_sub(8), (mid + 8).min(b.len()));
            for x in &mut b[lo..hi] {
                *x ^= 0xff;
            }
            std::fs::write(&p, b).unwrap();
        }
        Damage::Replace => match std::fs::read(other.join(file)) {
            Ok(o) if o != bytes => std::fs::write(&p, o).unwrap(),
            _ => return false,
        },
    }
    true
}

/// A command to try on a damaged copy: its arguments (`DIR` stands for the
/// copy), the output paths it may write (relative to the copy), and the
/// files it needs (prefixes: a deleted or truncated one must be refused).
struct Command {
    name: &'static str,
    args: Vec<String>,
    writes: Vec<&'static str>,
    needs: Vec<&'static str>,
    /// A refusal that does not depend on the damage (resuming a complete
    /// run): a line holding this text need not name the damaged file.
    refusal: Option<&'static str>,
}

/// One case's outcome.
#[derive(Default)]
struct Tally {
    cases: usize,
    refused: usize,
    accepted: usize,
    problems: Vec<String>,
}

fn args_for(c: &Command, dir: &Path) -> Vec<String> {
    c.args
        .iter()
        .map(|a| a.replace("DIR", dir.to_str().unwrap()))
        .collect()
}

/// Tries every damage of every file of `fixture` under every command;
/// `check_accepted` judges a case that exited 0.
fn try_all(
    fixture: &Path,
    other: &Path,
    commands: &[Command],
    scratch: &Path,
    check_accepted: &(dyn Fn(&Path, &Command) -> Option<String> + Sync),
) -> Tally {
    let files: Vec<PathBuf> = snapshot(fixture).into_keys().collect();
    let mut jobs = Vec::new();
    for f in &files {
        for how in DAMAGES {
            for (k, _) in commands.iter().enumerate() {
                jobs.push((f.clone(), how, k));
            }
        }
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let tally = std::sync::Mutex::new(Tally::default());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((file, how, k)) = jobs.get(i) else {
                    break;
                };
                let dir = scratch.join(format!("case{i}"));
                copy_dir(fixture, &dir);
                if !damage(&dir, file, *how, other) {
                    let _ = std::fs::remove_dir_all(&dir);
                    continue;
                }
                let c = &commands[*k];
                let before = snapshot(&dir);
                let args = args_for(c, &dir);
                let o = tissue(&args.iter().map(String::as_str).collect::<Vec<_>>());
                let after = snapshot(&dir);
                let what = format!("{} of {} / {how:?}", c.name, file.display());
                let mut problems = Vec::new();
                let stderr = String::from_utf8_lossy(&o.stderr);
                let code = o.status.code();
                let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
                match code {
                    Some(0) => {
                        let needed = c.needs.iter().any(|n| file.starts_with(n));
                        if needed && matches!(how, Damage::Delete | Damage::Truncate) {
                            problems.push(format!("{what}: accepted a needed file damaged"));
                        } else if let Some(p) = check_accepted(&dir, c) {
                            problems.push(format!("{what}: {p}"));
                        }
                    }
                    Some(1 | 2) => {
                        let name = file.file_name().unwrap().to_string_lossy();
                        let unrelated = c.refusal.is_some_and(|r| lines.concat().contains(r));
                        if lines.len() != 1 {
                            problems.push(format!("{what}: {} lines: {stderr}", lines.len()));
                        } else if !lines[0].contains(name.as_ref()) && !unrelated {
                            problems.push(format!("{what}: does not name {name}: {}", lines[0]));
                        }
                    }
                    other => problems.push(format!("{what}: exit {other:?}: {stderr}")),
                }
                // Nothing outside the command's own output changed.
                for (rel, bytes) in &before {
                    if c.writes.iter().any(|w| rel.starts_with(w)) {
                        continue;
                    }
                    if after.get(rel) != Some(bytes) {
                        problems.push(format!("{what}: changed {}", rel.display()));
                    }
                }
                let mut t = tally.lock().unwrap();
                t.cases += 1;
                if code == Some(0) {
                    t.accepted += 1;
                } else {
                    t.refused += 1;
                }
                t.problems.extend(problems);
                drop(t);
                let _ = std::fs::remove_dir_all(&dir);
            });
        }
    });
    tally.into_inner().unwrap()
}

fn run_fixture(dir: &Path, name: &str, seed: u64, extra: &[&str]) -> PathBuf {
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, SCENE.replace("SEED", &seed.to_string())).unwrap();
    let out = dir.join(name);
    run_ok(&scene, &out, extra);
    out
}

fn command(
    name: &'static str,
    args: &[&str],
    writes: &[&'static str],
    needs: &[&'static str],
) -> Command {
    Command {
        name,
        args: args.iter().map(|s| s.to_string()).collect(),
        writes: writes.to_vec(),
        needs: needs.to_vec(),
        refusal: None,
    }
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

fn report(label: &str, t: &Tally) {
    eprintln!(
        "{label}: {} cases, {} refused, {} accepted, {} problems",
        t.cases,
        t.refused,
        t.accepted,
        t.problems.len()
    );
}

#[test]
fn a_damaged_run_directory_is_refused_by_name_and_never_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let a = run_fixture(tmp.path(), "a", 1, &[]);
    let b = run_fixture(tmp.path(), "b", 2, &[]);
    // analyze reads the frames' times, tags and centres; the pictures and
    // exports every array of a frame, and the event log of a cycling run.
    let mut needs_centres = vec!["scene.toml"];
    let mut needs_shapes = vec!["scene.toml", "events.csv"];
    for k in 0..3 {
        for f in ["time", "frame_cells", "tags", "centres"] {
            needs_centres.push(leak(format!("trajectory/chunk_{k:06}/{f}.npy")));
        }
        needs_shapes.push(leak(format!("trajectory/chunk_{k:06}")));
    }
    let mut resume = command("run --resume", &["run", "--resume", "DIR"], &[], &[]);
    resume.refusal = Some("the run is complete, there is nothing to resume");
    let commands = [
        command(
            "analyze",
            &["analyze", "DIR"],
            &["analysis"],
            &needs_centres,
        ),
        command("render", &["render", "DIR"], &["render"], &needs_shapes),
        command(
            "export",
            &["export", "DIR", "--vtk"],
            &["vtk"],
            &needs_shapes,
        ),
        resume,
    ];
    let scratch = tmp.path().join("cases");
    let t = try_all(&a, &b, &commands, &scratch, &|_, _| None);
    report("complete run", &t);
    assert!(t.cases > 400 && t.refused > 0, "{} cases", t.cases);
    assert!(t.problems.is_empty(), "{}", t.problems.join("\n"));
}

#[test]
fn a_damaged_stopped_run_is_refused_by_name_or_resumes_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let stop = ["--stop-after", "150"];
    let s = run_fixture(tmp.path(), "s", 1, &stop);
    let other = run_fixture(tmp.path(), "o", 2, &stop);
    // The undamaged resume's outputs, and which files it writes.
    let clean = tmp.path().join("clean");
    copy_dir(&s, &clean);
    let o = tissue(&["run", "--resume", clean.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stopped = snapshot(&s);
    let expected = snapshot(&clean);
    let expected_summary = summary_without_timings(&clean);
    let written: Vec<PathBuf> = expected
        .iter()
        .filter(|(rel, bytes)| stopped.get(*rel) != Some(bytes))
        .map(|(rel, _)| rel.clone())
        .filter(|rel| !rel.ends_with("summary.json") && !rel.ends_with("meta.json"))
        .collect();
    assert!(written.iter().any(|f| f.starts_with("final")));
    // What the resume may change: what it writes, the summary and meta,
    // and the checkpoint it removes at the end.
    let mut writes: Vec<&'static str> = written
        .iter()
        .map(|f| leak(f.to_string_lossy().to_string()))
        .collect();
    writes.extend(["summary.json", "meta.json", "checkpoint.json"]);
    let commands = [command(
        "run --resume",
        &["run", "--resume", "DIR"],
        &writes,
        &["scene.toml", "checkpoint.json"],
    )];
    let scratch = tmp.path().join("cases");
    // An accepted case must end where the undamaged resume ends, in every
    // file the resume writes (the files it does not write are checked
    // unchanged, below, by the damaged copy's own snapshot).
    let t = try_all(&s, &other, &commands, &scratch, &|dir, _| {
        if summary_without_timings(dir) != expected_summary {
            return Some("resumed to another summary".into());
        }
        let got = snapshot(dir);
        written
            .iter()
            .find(|rel| got.get(*rel) != expected.get(*rel))
            .map(|rel| format!("resumed to another {}", rel.display()))
    });
    report("stopped run", &t);
    assert!(t.cases > 40 && t.refused > 0, "{} cases", t.cases);
    assert!(t.problems.is_empty(), "{}", t.problems.join("\n"));
}

#[test]
fn a_damaged_sweep_directory_is_refused_by_name_and_never_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let mut dirs = Vec::new();
    for seed in [1, 2] {
        let file = tmp.path().join(format!("sweep{seed}.toml"));
        std::fs::write(&file, SWEEP.replace("SEED", &seed.to_string())).unwrap();
        let out = tmp.path().join(format!("w{seed}"));
        for action in ["run", "collect"] {
            let mut args = vec!["sweep", action];
            if action == "run" {
                args.extend([file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
            } else {
                args.push(out.to_str().unwrap());
            }
            let o = tissue(&args);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        dirs.push((file, out));
    }
    let sweep = dirs[0].0.to_str().unwrap().to_string();
    let commands = [
        command(
            "sweep run",
            &["sweep", "run", &sweep, "--out", "DIR", "--jobs", "1"],
            &[],
            &["manifest.json"],
        ),
        command(
            "sweep collect",
            &["sweep", "collect", "DIR"],
            &["table.csv", "points.csv", "plots"],
            &["manifest.json"],
        ),
    ];
    let scratch = tmp.path().join("cases");
    let t = try_all(&dirs[0].1, &dirs[1].1, &commands, &scratch, &|_, _| None);
    report("sweep", &t);
    assert!(t.cases > 100 && t.refused > 0, "{} cases", t.cases);
    assert!(t.problems.is_empty(), "{}", t.problems.join("\n"));
}

/// The case a user meets by copying the wrong file: a run directory whose
/// scene says 36 cells, given the checkpoint of a 64-cell run, is refused
/// before a step with one line naming both files, and left as it was.
#[test]
fn a_checkpoint_of_another_run_is_refused_naming_both_files() {
    let tmp = tempfile::tempdir().unwrap();
    let stop = ["--stop-after", "150"];
    let small = run_fixture(tmp.path(), "small", 1, &stop);
    let scene = tmp.path().join("large.toml");
    std::fs::write(
        &scene,
        SCENE
            .replace("SEED", "1")
            .replace("n_cells = 36", "n_cells = 64"),
    )
    .unwrap();
    let large = tmp.path().join("large");
    let o = tissue(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        large.to_str().unwrap(),
        "--stop-after",
        "150",
    ]);
    assert!(o.status.success());
    std::fs::copy(large.join("checkpoint.json"), small.join("checkpoint.json")).unwrap();
    let before = snapshot(&small);
    let o = tissue(&["run", "--resume", small.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("checkpoint.json") && err.contains("scene.toml"),
        "{err}"
    );
    assert_eq!(snapshot(&small), before);
    // Without the scene hash (a checkpoint of an older binary), the state's
    // own check still refuses it: the box is another.
    let text = std::fs::read_to_string(small.join("checkpoint.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(v.as_object_mut().unwrap().remove("scene_hash").is_some());
    std::fs::write(small.join("checkpoint.json"), v.to_string()).unwrap();
    let o = tissue(&["run", "--resume", small.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("does not fit") && err.contains("box"), "{err}");
}
