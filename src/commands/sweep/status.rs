//! `tissue sweep status DIR`: where each point of a sweep directory stands,
//! read from its files (nothing is written), and how long the rest should
//! take at the pace of the points done.

use super::execute::{point_dir, Manifest};
use crate::runner::{read_summary, Status};
use crate::stats::plain;
use anyhow::Result;
use std::path::Path;

/// The counts of a sweep directory's points by state.
#[derive(Debug, Default, PartialEq)]
pub struct Counts {
    /// Finished.
    pub complete: usize,
    /// Failed (their summary says why).
    pub failed: usize,
    /// Stopped with a checkpoint (a signal, `--stop-after`).
    pub interrupted: usize,
    /// Started and not finished: running now, or killed.
    pub started: usize,
    /// Not started.
    pub pending: usize,
    /// Wall seconds of the complete points, summed.
    pub seconds_done: f64,
}

/// The state of every point of the sweep in `dir`.
pub fn counts(dir: &Path) -> Result<Counts> {
    let m = Manifest::read(dir)?;
    let mut c = Counts::default();
    for e in &m.points {
        let run = point_dir(dir, &e.point);
        match read_summary(&run)? {
            Some(s) if s.status == Status::Complete => {
                c.complete += 1;
                c.seconds_done += s.wall_seconds.unwrap_or(0.0);
            }
            Some(s) if s.status == Status::Failed => c.failed += 1,
            Some(_) => c.interrupted += 1,
            None if run.is_dir() => c.started += 1,
            None => c.pending += 1,
        }
    }
    Ok(c)
}

/// The report: one line of counts, one of the time the rest should take.
pub fn report(c: &Counts) -> String {
    let total = c.complete + c.failed + c.interrupted + c.started + c.pending;
    let mut s = format!(
        "{total} points: {} complete, {} failed, {} interrupted, {} started (running, or killed), {} pending\n",
        c.complete, c.failed, c.interrupted, c.started, c.pending
    );
    let rest = c.interrupted + c.started + c.pending;
    if rest == 0 {
        s.push_str("nothing left to run\n");
    } else if c.complete == 0 {
        s.push_str("no point is complete yet: tissue sweep plan estimates the cost\n");
    } else {
        let mean = c.seconds_done / c.complete as f64;
        s.push_str(&format!(
            "the rest: about {} core-seconds ({rest} points at the {} s of the mean complete one; \
             started ones may take less)\n",
            plain(mean * rest as f64),
            plain(mean)
        ));
    }
    s
}
