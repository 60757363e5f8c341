//! `DIR/submit.sbatch`: a Slurm job array with one task per point, one CPU
//! each, whose task K runs `tissue sweep run SWEEP --out DIR --index K`. A
//! complete point's task does nothing, so resubmitting the same script after
//! some tasks died runs only what is missing.

use super::clock;
use super::file::Sweep;
use crate::io::run_dir::write_atomic;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The job's settings.
pub struct Job {
    /// `--partition`, when given.
    pub partition: Option<String>,
    /// `--mem` per task (`500M`, `4G`), when given.
    pub mem: Option<String>,
    /// `--account`, when given.
    pub account: Option<String>,
    /// `--qos`, when given.
    pub qos: Option<String>,
    /// Further `#SBATCH` lines, each an sbatch option (`--constraint=avx512`).
    pub extra: Vec<String>,
    /// Time limit = the costliest point's estimate times this.
    pub time_margin: f64,
    /// Tasks at once (`%M`).
    pub max_parallel: usize,
    /// The costliest point's estimated seconds (`super::cost`).
    pub longest: f64,
}

impl Job {
    /// The job's options checked: each a single word (no space or line
    /// break, which would break the script), `mem` a size as sbatch takes
    /// it (a whole number with an optional K, M, G or T), every extra line
    /// an option (`--name=value` or `-x value`). The message names the
    /// option, the value and what is allowed.
    pub fn check(&self) -> Result<(), String> {
        for (option, value) in [
            ("--partition", &self.partition),
            ("--mem", &self.mem),
            ("--account", &self.account),
            ("--qos", &self.qos),
        ] {
            if let Some(v) = value {
                if v.is_empty() || v.chars().any(|c| c.is_whitespace() || c == '#') {
                    return Err(format!(
                        "{option} {v:?} is not allowed: must be one word (no spaces, line breaks or #)"
                    ));
                }
            }
        }
        if let Some(m) = &self.mem {
            let digits = m.trim_end_matches(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't']);
            if digits.is_empty()
                || !digits.chars().all(|c| c.is_ascii_digit())
                || m.len() - digits.len() > 1
            {
                return Err(format!(
                    "--mem {m} is not allowed: must be a size as sbatch takes it, a whole number \
                     of megabytes with an optional unit K, M, G or T (500M, 4G)"
                ));
            }
        }
        for line in &self.extra {
            if !line.starts_with('-') || line.contains(['\n', '\r']) {
                return Err(format!(
                    "--sbatch-line {line:?} is not allowed: must be one sbatch option on one line, \
                     such as --constraint=avx512 (it is written as #SBATCH LINE)"
                ));
            }
        }
        Ok(())
    }
}

/// The shortest time limit written (seconds): start-up and output of a
/// point take a few seconds whatever its estimate.
const MIN_LIMIT: f64 = 120.0;

/// Writes `out/submit.sbatch` for `sweep` (its file at `sweep_file`) and
/// returns its path.
pub fn write(sweep_file: &Path, out: &Path, sweep: &Sweep, job: &Job) -> Result<PathBuf> {
    let abs = |p: &Path| std::path::absolute(p).with_context(|| format!("{}", p.display()));
    let (sweep_file, out_abs) = (abs(sweep_file)?, abs(out)?);
    let exe = std::env::current_exe().context("the path of this program")?;
    let longest = job.longest;
    let limit = (longest * job.time_margin).max(MIN_LIMIT);
    let n = sweep.points.len();
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!(
        "#SBATCH --job-name=tissue-sweep\n#SBATCH --array=0-{}%{}\n",
        n - 1,
        job.max_parallel
    ));
    s.push_str("#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n");
    s.push_str(&format!("#SBATCH --time={}\n", clock(limit)));
    s.push_str(&format!(
        "#SBATCH --output={0}/slurm/%A_%a.out\n#SBATCH --error={0}/slurm/%A_%a.err\n",
        out_abs.display()
    ));
    for (option, value) in [
        ("partition", &job.partition),
        ("mem", &job.mem),
        ("account", &job.account),
        ("qos", &job.qos),
    ] {
        if let Some(v) = value {
            s.push_str(&format!("#SBATCH --{option}={v}\n"));
        }
    }
    for line in &job.extra {
        s.push_str(&format!("#SBATCH {line}\n"));
    }
    s.push_str(&format!(
        "# {n} points; the costliest is estimated at {} (x {} margin).\n\
         # Resubmitting runs only the points that are not complete.\n\
         export RAYON_NUM_THREADS=1\n\
         exec '{}' sweep run '{}' --out '{}' --index \"$SLURM_ARRAY_TASK_ID\"\n",
        clock(longest),
        job.time_margin,
        exe.display(),
        sweep_file.display(),
        out_abs.display()
    ));
    let path = out.join("submit.sbatch");
    write_atomic(&path, s.as_bytes())?;
    Ok(path)
}
