//! The cell-cycling protocol, shared by every model: a constant-number
//! ensemble that preserves the sum of target areas.
//!
//! * **Schedule.** Events form a Poisson process of rate `N / tau_delta`
//!   (`N = model.n_cells`, the ensemble's cell number). Waiting time `i` is
//!   drawn from the counter-based generator keyed by (seed, `i`), so every
//!   model run with the same seed and scene sees the same event times.
//!   An event at time `t` is applied at the end of the first step that
//!   reaches `t`.
//! * **Event.** One random eligible cell (not a tracer, not dying) starts
//!   apoptosis (`A0 = P0 = 0`) and another divides; the daughters both take
//!   the parent's targets, so the sum of `A0` over the tissue stays
//!   `N A0`.
//! * **Removal.** Every step, the model first maintains the topology of the
//!   dying cells and of the daughters younger than [`GROWTH_TIME`] (vertex
//!   models: T1s on their short edges, which move too fast for the T1
//!   schedule); then a dying cell whose area is below `a_min` is removed
//!   (vertex models: made a triangle by T1s on its shortest edges if it is
//!   not one yet, then its three vertices merged into one).
//! * **Tracers.** `round(tracer_fraction N)` cells chosen at the start (by
//!   tag, the same in every model) never cycle; the dynamics observables are
//!   measured on them.
//!
//! * **Single events** ([`Cycling::single`], for `tissue events`): one
//!   apoptosis or one division at a given time, on any cell, and nothing
//!   else; removal and the fast-cell topology upkeep are the same as above.
//!
//! Nothing is dropped silently: a cell that cannot divide (a vertex-model
//! triangle, a division that would fold a cell) is replaced by another
//! eligible cell (`division_redraws`), a division with no dividable cell
//! left is logged as `division_skipped`, an apoptosis with no eligible cell
//! as `apoptosis_skipped`, a ready dying cell whose removal is refused
//! (for example a neighbour is a triangle) stays dying and is tried again
//! every step (`refusals`). A dying cell never ready stays dying; the
//! summary says how many are dying at the end and the oldest one's age.

mod candidates;
mod fast;

use crate::dynamics::drive::ActiveDrive;
use crate::noise::{Purpose, Stream};
use crate::scene::CyclingSection;
use crate::tracers::tracer_tags;
use candidates::Candidates;
use fast::FastCells;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use tissue_models::Tissue;

/// How long the daughters of a division get their topology maintained
/// every step (time units): they start at half the target area and expand
/// fast (measured: vertex speeds up to 10 at kA = kP = 1 in the first tenth
/// of a time unit), too fast for T1s every `t1.interval` only.
pub const GROWTH_TIME: f64 = 1.0;

/// The `i`-th waiting time of the schedule of `seed` at rate `rate`
/// (exponential, mean `1 / rate`).
pub fn waiting_time(seed: u64, rate: f64, i: u64) -> f64 {
    let u: f64 = Stream::new(seed, i, 0, Purpose::CycleTime).random();
    -(1.0 - u).ln() / rate
}

/// The event times of the schedule of `seed` at rate `rate` up to `until`
/// (the times a run applies, bit for bit).
pub fn event_times(seed: u64, rate: f64, until: f64) -> Vec<f64> {
    let mut times = Vec::new();
    let mut t = waiting_time(seed, rate, 0);
    while t <= until {
        times.push(t);
        t += waiting_time(seed, rate, times.len() as u64);
    }
    times
}

/// What happened, in `events.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// A cell started dying.
    Apoptosis,
    /// A cell divided.
    Division,
    /// A dying cell was removed.
    Removal,
    /// No eligible cell was left to die.
    ApoptosisSkipped,
    /// No eligible cell could divide.
    DivisionSkipped,
}

impl EventKind {
    /// The word for the kind in `events.csv`.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Apoptosis => "apoptosis",
            EventKind::Division => "division",
            EventKind::Removal => "removal",
            EventKind::ApoptosisSkipped => "apoptosis_skipped",
            EventKind::DivisionSkipped => "division_skipped",
        }
    }
}

/// One row of the event log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// Index of the scheduled event (for a removal: of its apoptosis).
    pub event: u64,
    /// Its scheduled time.
    pub event_time: f64,
    /// Step at whose end it was applied (0 = start of the run proper).
    pub step: u64,
    /// Time of that step.
    pub time: f64,
    /// What happened.
    pub kind: EventKind,
    /// The cell (the parent for a division, which keeps its tag).
    pub tag: Option<u64>,
    /// The new daughter's tag, for a division.
    pub daughter_tag: Option<u64>,
    /// The cell's centre (wrapped).
    pub position: Option<[f64; 2]>,
    /// The division line's unit vector, for a division.
    pub axis: Option<[f64; 2]>,
}

/// The one kind of event of a single-event protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SingleKind {
    /// One cell divides.
    Mitosis,
    /// One cell dies.
    Apoptosis,
}

impl SingleKind {
    /// The name used in output paths and tables.
    pub fn name(self) -> &'static str {
        match self {
            SingleKind::Mitosis => "mitosis",
            SingleKind::Apoptosis => "apoptosis",
        }
    }
}

/// A dying cell: its tag, its apoptosis event and when it started.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Dying {
    tag: u64,
    event: u64,
    since: f64,
}

/// Counts for `summary.json`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CyclingCounts {
    /// Scheduled events applied.
    pub events: u64,
    /// Apoptoses started.
    pub apoptoses: u64,
    /// Divisions performed.
    pub divisions: u64,
    /// Dying cells removed.
    pub removals: u64,
    /// Events with no eligible cell to die.
    pub apoptoses_skipped: u64,
    /// Events with no eligible cell able to divide.
    pub divisions_skipped: u64,
    /// Cells drawn to divide that could not (another one was drawn).
    pub division_redraws: u64,
    /// Edge pairs refused (a fold) before a vertex division succeeded.
    pub division_pair_retries: u64,
    /// Refusals by operation and reason (a removal refused at several steps
    /// counts at each).
    pub refusals: BTreeMap<String, u64>,
    /// Sum over removed cells of the time they spent dying.
    pub dying_time_total: f64,
}

/// The protocol's state (part of a checkpoint).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cycling {
    config: CyclingSection,
    seed: u64,
    rate: f64,
    a_min: f64,
    tracers: Vec<u64>,
    dying: Vec<Dying>,
    /// Daughters younger than [`GROWTH_TIME`]: `(tag, birth time)`.
    young: Vec<(u64, f64)>,
    /// Index and time of the next scheduled event.
    next_event: u64,
    next_time: f64,
    next_tag: u64,
    counts: CyclingCounts,
    log: Vec<EventRecord>,
    /// Sum of the target areas at the start.
    target_area_start: f64,
    /// Only this half of an event, for a single-event protocol (then the
    /// rate is 0: one event, no other).
    #[serde(default)]
    only: Option<SingleKind>,
    /// Where the fast cells are, kept between steps (not state: found
    /// again after a resume).
    #[serde(skip)]
    fast: FastCells,
}

/// The protocol's scalars in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct CyclingSummary {
    /// `tau_delta` of the scene.
    pub tau_delta: f64,
    /// Global event rate `N / tau_delta`.
    pub rate: f64,
    /// Events expected by the end (`rate x duration`).
    pub expected_events: f64,
    /// Counts.
    #[serde(flatten)]
    pub counts: CyclingCounts,
    /// Mean time from apoptosis to removal, when any cell was removed.
    pub mean_dying_time: Option<f64>,
    /// Cells dying at the end.
    pub dying_at_end: usize,
    /// Age of the oldest of them.
    pub oldest_dying_age: Option<f64>,
    /// Number of tracer cells.
    pub tracers: usize,
    /// Cells at the end (the ensemble's N plus the dying ones).
    pub n_cells_end: usize,
    /// Sum of target areas at the start and at the end (equal: the
    /// protocol preserves it).
    pub target_area_start: f64,
    /// See `target_area_start`.
    pub target_area_end: f64,
}

impl Cycling {
    /// The protocol of `config` for a run of `model` (cell tags `0..N`,
    /// next tag `N`) with `seed`.
    pub fn new(config: &CyclingSection, seed: u64, model: &dyn Tissue, a0: f64) -> Self {
        let n = model.n_cells() as u64;
        let rate = n as f64 / config.tau_delta;
        let mut cycling = Self {
            config: config.clone(),
            seed,
            rate,
            a_min: config.a_min * a0,
            tracers: tracer_tags(seed, n, config.tracer_fraction),
            dying: Vec::new(),
            young: Vec::new(),
            next_event: 0,
            next_time: 0.0,
            next_tag: model.cell_tags().iter().max().map_or(0, |t| t + 1),
            counts: CyclingCounts::default(),
            log: Vec::new(),
            target_area_start: target_area(model),
            only: None,
            fast: FastCells::default(),
        };
        cycling.next_time = waiting_time(seed, rate, 0);
        cycling
    }

    /// One `kind` event at `time` on a random cell (any cell: no tracers),
    /// with the removal threshold and division distance of `config`; no
    /// other event follows (the rate is 0).
    pub fn single(
        config: &CyclingSection,
        seed: u64,
        model: &dyn Tissue,
        a0: f64,
        kind: SingleKind,
        time: f64,
    ) -> Self {
        let mut config = config.clone();
        config.tracer_fraction = 0.0;
        let mut cycling = Self::new(&config, seed, model, a0);
        cycling.rate = 0.0;
        cycling.next_time = time;
        cycling.only = Some(kind);
        cycling
    }

    /// Sets `tau_delta` at `time` (a change of `cycling.tau_delta` between
    /// two steps): the rate becomes `N / tau_delta` (N at the start, as
    /// before), and the wait for the next event, which from `time` on is
    /// exponential at the old rate (the process has no memory), is scaled
    /// by the ratio of the rates, so that from `time` on the schedule is a
    /// Poisson process of the new rate; the waits after it are drawn at
    /// the new rate. A single-event protocol has no rate and is left alone.
    pub fn set_tau_delta(&mut self, tau_delta: f64, time: f64) {
        if self.only.is_some() || self.rate == 0.0 || tau_delta == self.config.tau_delta {
            return;
        }
        let rate = self.rate * self.config.tau_delta / tau_delta;
        if self.next_time > time && self.next_time < f64::MAX {
            self.next_time = time + (self.next_time - time) * (self.rate / rate);
        }
        self.rate = rate;
        self.config.tau_delta = tau_delta;
    }

    /// The time of the next scheduled event (`f64::MAX` when none is).
    pub fn next_time(&self) -> f64 {
        self.next_time
    }

    /// The tracer tags, sorted.
    pub fn tracers(&self) -> &[u64] {
        &self.tracers
    }

    /// The event log so far.
    pub fn log(&self) -> &[EventRecord] {
        &self.log
    }

    fn refused(&mut self, what: &str, reason: impl std::fmt::Display) {
        *self
            .counts
            .refusals
            .entry(format!("{what}: {reason}"))
            .or_default() += 1;
    }

    /// The protocol at the end of step `step` (time `time`): removes the
    /// dying cells that are ready, then applies every event scheduled up to
    /// `time`. Returns whether the cells changed. Per-cell arrays of the
    /// active drive follow the models' order changes.
    pub fn apply(
        &mut self,
        step: u64,
        time: f64,
        model: &mut dyn Tissue,
        mut drive: Option<&mut ActiveDrive>,
    ) -> bool {
        let mut changed = self.remove_ready(step, time, model, drive.as_deref_mut());
        while self.next_time <= time {
            self.event(step, time, model, drive.as_deref_mut());
            self.next_event += 1;
            if self.only.is_some() {
                // A single event: none follows.
                self.next_time = f64::MAX;
            } else {
                self.next_time += waiting_time(self.seed, self.rate, self.next_event);
            }
            changed = true;
        }
        changed
    }

    fn remove_ready(
        &mut self,
        step: u64,
        time: f64,
        model: &mut dyn Tissue,
        mut drive: Option<&mut ActiveDrive>,
    ) -> bool {
        let mut changed = false;
        self.young.retain(|&(_, born)| time - born < GROWTH_TIME);
        if !self.dying.is_empty() || !self.young.is_empty() {
            let tags = self.dying.iter().map(|d| d.tag);
            let cells = self.fast.update(
                tags.chain(self.young.iter().map(|y| y.0)),
                model.cell_tags(),
            );
            model.maintain_cells(cells);
        }
        let mut k = 0;
        while k < self.dying.len() {
            let tag = self.dying[k].tag;
            let tags = model.cell_tags();
            let found = self.fast.index_of(tag, tags);
            let Some(index) = found.or_else(|| tags.iter().position(|&t| t == tag)) else {
                k += 1;
                continue;
            };
            if !model.removable(index, self.a_min) {
                k += 1;
                continue;
            }
            match model.remove(index) {
                Ok(centre) => {
                    if let Some(d) = drive.as_deref_mut() {
                        d.remove_cell(index);
                    }
                    let dying = self.dying.swap_remove(k);
                    self.counts.removals += 1;
                    self.counts.dying_time_total += time - dying.since;
                    self.log.push(EventRecord {
                        event: dying.event,
                        event_time: dying.since,
                        step,
                        time,
                        kind: EventKind::Removal,
                        tag: Some(tag),
                        daughter_tag: None,
                        position: Some([centre.x, centre.y]),
                        axis: None,
                    });
                    changed = true;
                }
                Err(e) => {
                    self.refused("removal", e);
                    k += 1;
                }
            }
        }
        changed
    }

    /// The tags of the cells an event may not choose (tracers and dying
    /// cells), sorted, distinct.
    fn ineligible_tags(&self) -> Vec<u64> {
        let mut tags: Vec<u64> = self.tracers.clone();
        tags.extend(self.dying.iter().map(|d| d.tag));
        tags.sort_unstable();
        tags.dedup();
        tags
    }

    fn event(
        &mut self,
        step: u64,
        time: f64,
        model: &mut dyn Tissue,
        mut drive: Option<&mut ActiveDrive>,
    ) {
        let i = self.next_event;
        let event_time = self.next_time;
        let mut stream = Stream::new(self.seed, i, 0, Purpose::CycleChoice);
        let mut candidates = Candidates::new(model.cell_tags(), &self.ineligible_tags());
        let record = |kind, tag, daughter_tag, position, axis| EventRecord {
            event: i,
            event_time,
            step,
            time,
            kind,
            tag,
            daughter_tag,
            position,
            axis,
        };
        self.counts.events += 1;
        // A single-event protocol does only its own half of an event.
        let (apoptosis, division) = match self.only {
            None => (true, true),
            Some(SingleKind::Mitosis) => (false, true),
            Some(SingleKind::Apoptosis) => (true, false),
        };
        if apoptosis && candidates.is_empty() {
            self.counts.apoptoses_skipped += 1;
            self.log
                .push(record(EventKind::ApoptosisSkipped, None, None, None, None));
        } else if apoptosis {
            let a = candidates.swap_remove(stream.random_range(0..candidates.len()));
            let tag = model.cell_tags()[a];
            let c = model.cell_centre(a);
            model.set_targets(a, 0.0, 0.0);
            self.dying.push(Dying {
                tag,
                event: i,
                since: event_time,
            });
            self.counts.apoptoses += 1;
            self.log.push(record(
                EventKind::Apoptosis,
                Some(tag),
                None,
                Some([c.x, c.y]),
                None,
            ));
        }
        if !division {
            return;
        }
        while !candidates.is_empty() {
            let a = candidates.swap_remove(stream.random_range(0..candidates.len()));
            let choice: f64 = stream.random();
            let tag = model.cell_tags()[a];
            let daughter = self.next_tag;
            match model.divide(a, choice, daughter) {
                Ok(div) => {
                    self.next_tag += 1;
                    self.young.extend([(tag, time), (daughter, time)]);
                    if let Some(d) = drive.as_deref_mut() {
                        d.add_cell(daughter);
                    }
                    self.counts.divisions += 1;
                    self.counts.division_pair_retries += u64::from(div.retries);
                    self.log.push(record(
                        EventKind::Division,
                        Some(tag),
                        Some(daughter),
                        Some([div.centre.x, div.centre.y]),
                        Some([div.axis.x, div.axis.y]),
                    ));
                    return;
                }
                Err(e) => {
                    self.counts.division_redraws += 1;
                    self.refused("division", e);
                }
            }
        }
        self.counts.divisions_skipped += 1;
        self.log
            .push(record(EventKind::DivisionSkipped, None, None, None, None));
    }

    /// The scalars for `summary.json` at time `time`.
    pub fn summary(&self, time: f64, model: &dyn Tissue) -> CyclingSummary {
        CyclingSummary {
            tau_delta: self.config.tau_delta,
            rate: self.rate,
            expected_events: self.rate * time,
            counts: self.counts.clone(),
            mean_dying_time: (self.counts.removals > 0)
                .then(|| self.counts.dying_time_total / self.counts.removals as f64),
            dying_at_end: self.dying.len(),
            oldest_dying_age: self.dying.iter().map(|d| time - d.since).reduce(f64::max),
            tracers: self.tracers.len(),
            n_cells_end: model.n_cells(),
            target_area_start: self.target_area_start,
            target_area_end: target_area(model),
        }
    }

    /// Writes the event log as `events.csv` in `dir` (through a temporary
    /// file, so a half-written log never appears). Empty fields: not
    /// applicable (numpy and pandas read them as NaN).
    pub fn write_log(&self, dir: &Path) -> std::io::Result<()> {
        let tmp = dir.join("events.csv.partial");
        let mut out = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        writeln!(
            out,
            "event,event_time,step,time,kind,tag,daughter_tag,x,y,axis_x,axis_y"
        )?;
        let opt = |x: Option<u64>| x.map_or(String::new(), |v| v.to_string());
        let pair = |x: Option<[f64; 2]>| x.map_or(",".to_string(), |[a, b]| format!("{a:?},{b:?}"));
        for r in &self.log {
            writeln!(
                out,
                "{},{:?},{},{:?},{},{},{},{},{}",
                r.event,
                r.event_time,
                r.step,
                r.time,
                r.kind.name(),
                opt(r.tag),
                opt(r.daughter_tag),
                pair(r.position),
                pair(r.axis)
            )?;
        }
        out.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(tmp, dir.join("events.csv"))
    }
}

/// Sum of the target areas of all cells.
fn target_area(model: &dyn Tissue) -> f64 {
    (0..model.n_cells()).map(|a| model.targets(a).0).sum()
}
