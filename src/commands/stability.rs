//! `tissue stability`: for each model, integrator and stiff or extreme case,
//! the largest stable time step found by bisection, and what breaks first
//! above it.
//!
//! A time step is stable when a run of `DURATION` time units (after the
//! scene's relaxation) completes with a full check at every settled step, no
//! non-finite value and an energy per cell that stays below `BLOW_UP`.
//! The bisection is geometric between `DT_MIN` and `DT_MAX`, `ITERATIONS`
//! times (a final bracket ratio of (DT_MAX / DT_MIN)^(1/2^ITERATIONS) = 1.05).

use super::{fresh_out, input_error, report_table};
use crate::scene::Integrator;
use crate::scene::{ModelKind, Scene};
use crate::simulation::{Control, Failure, RunError, Simulation};
use anyhow::Result;
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;
use tissue_models::{MeshError, ModelError, Tissue};

/// Run length of one trial (time units).
pub const DURATION: f64 = 5.0;
/// Smallest and largest step tried.
pub const DT_MIN: f64 = 1e-3;
/// Largest step tried.
pub const DT_MAX: f64 = 0.5;
/// Bisection steps.
pub const ITERATIONS: u32 = 7;
/// Energy per cell counted as a blow-up.
pub const BLOW_UP: f64 = 100.0;

/// One case: a name and the scene fields it sets.
#[derive(Clone, Debug)]
pub struct Case {
    /// What the case stresses.
    pub name: &'static str,
    /// `--set` overrides on top of the model's base scene.
    pub overrides: Vec<String>,
    /// Whether the case has cell cycling (the SPV then needs its
    /// displacement cap, `run.max_move = 0.01`, which is an Euler scheme).
    pub cycling: bool,
}

/// The stiff and extreme cases (`large`: with N = 30000) whose
/// name contains `filter`, when given.
/// Apoptosis: cycling at `tau_delta = 100` (about 5 collapsing cells in a
/// trial of 100 cells) and at the stress rate `tau_delta = 30` (about 17).
pub fn cases(large: bool, filter: Option<&str>) -> Vec<Case> {
    let c = |name, o: &[&str]| Case {
        name,
        overrides: o.iter().map(|s| s.to_string()).collect(),
        cycling: o.iter().any(|s| s.starts_with("cycling.")),
    };
    let mut v = vec![
        c("reference (N = 100)", &[]),
        c("kA = 100", &["model.ka=100"]),
        c("s0 = 3.0", &["model.s0=3.0"]),
        c("s0 = 4.6", &["model.s0=4.6"]),
        c("v0 = 1", &["model.v0=1"]),
        c("T = 0.1", &["model.temperature=0.1"]),
        c("N = 16", &["model.n_cells=16"]),
        c("apoptosis (tau_delta = 100)", &["cycling.tau_delta=100"]),
        c("tau_delta = 30", &["cycling.tau_delta=30"]),
    ];
    if large {
        // Two time units of relaxation can leave some of 30000 cells
        // folded; ten relax them (benchmarks/results/stability.md).
        v.push(c("N = 30000", &["model.n_cells=30000", "run.relax=10"]));
    }
    v.retain(|case| filter.is_none_or(|f| case.name.contains(f)));
    v
}

/// One row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Model.
    pub model: ModelKind,
    /// Integrator.
    pub integrator: Integrator,
    /// Case name.
    pub case: &'static str,
    /// Largest step found stable (`None`: unstable even at `DT_MIN`, or not
    /// applicable).
    pub largest_stable_dt: Option<f64>,
    /// Smallest step found unstable (`None`: stable up to `DT_MAX`).
    pub smallest_unstable_dt: Option<f64>,
    /// What broke at `smallest_unstable_dt`.
    pub first_failure: Option<String>,
}

fn base(model: ModelKind) -> Vec<String> {
    let mut o = vec![
        format!("model.kind={}", model.name()),
        "model.n_cells=100".into(),
        format!("run.duration={DURATION}"),
        "run.relax=2".into(),
        "run.sanity_every=1".into(),
        // Valid at every step: a fold the repair leaves counts at once,
        // and no untangling mends what the integrator broke.
        "run.fold_grace=0".into(),
        "run.untangle=false".into(),
    ];
    if model == ModelKind::Tvm {
        o.extend(["model.v0=0".into(), "model.temperature=4.5e-4".into()]);
    }
    o
}

/// The outcome of one trial: `None` if stable, else what broke.
fn trial(model: ModelKind, integrator: Integrator, case: &Case, dt: f64) -> Option<String> {
    let mut o = base(model);
    o.extend(case.overrides.iter().cloned());
    o.push(format!("run.dt={dt}"));
    o.push(format!("t1.interval={}", dt.max(0.05)));
    o.push(format!("run.integrator={integrator}"));
    if case.cycling && model == ModelKind::Spv {
        o.push("run.max_move=0.01".into());
    }
    let mut scene = match Scene::from_text(crate::scene::DEFAULT_SCENE, "stability", &o) {
        Ok(s) => s,
        Err(e) => return Some(format!("scene: {e}")),
    };
    scene.observe = Default::default();
    let mut sim = match Simulation::new(&scene) {
        Ok(s) => s,
        Err(e) => return Some(format!("initial state: {e}")),
    };
    if let Err(e) = sim.relax(&mut |_| {}) {
        return Some(classify(&e));
    }
    let n = sim.model().n_cells() as f64;
    if let Err(e) = sim.run(&mut |_| Control::Continue) {
        return Some(classify(&e));
    }
    let e = sim.model().shape_energy() / n;
    (!(e.is_finite() && e < BLOW_UP)).then(|| format!("energy blow-up: {e:.3e} per cell"))
}

/// A short cause of a failure, by its kind, followed by its message.
fn classify(e: &RunError) -> String {
    let kind = match &e.source {
        Failure::Model(ModelError::NonFinite { .. }) => "NaN",
        Failure::Model(ModelError::Mesh(m)) => match m {
            MeshError::SpansHalfBox { .. } => "cell stretched over half the box",
            MeshError::NotSimple { .. } | MeshError::EdgesCross { .. } => "crossing or folded cell",
            MeshError::NonPositiveArea { .. } | MeshError::AreaSum { .. } => {
                "negative or degenerate area"
            }
            MeshError::NotDelaunay { .. } => "triangulation not Delaunay",
            MeshError::Topology(_) | MeshError::Triangulation(_) | MeshError::OutsideBox { .. } => {
                "invalid state"
            }
        },
        Failure::Observer(_) | Failure::Output(_) => "invalid state",
    };
    format!("{kind} ({e})")
}

/// Bisection for one model, integrator and case.
pub fn bisect(model: ModelKind, integrator: Integrator, case: &Case) -> Row {
    let mut row = Row {
        model,
        integrator,
        case: case.name,
        largest_stable_dt: None,
        smallest_unstable_dt: None,
        first_failure: None,
    };
    if !model.is_active() && case.name == "v0 = 1" {
        row.first_failure = Some("not applicable: the TVM has no self-propulsion".into());
        return row;
    }
    if model == ModelKind::Spv && case.cycling && integrator == Integrator::Heun {
        row.first_failure =
            Some("not applicable: SPV cycling needs the displacement cap, an Euler scheme".into());
        return row;
    }
    if let Some(f) = trial(model, integrator, case, DT_MIN) {
        row.smallest_unstable_dt = Some(DT_MIN);
        row.first_failure = Some(f);
        return row;
    }
    let Some(f) = trial(model, integrator, case, DT_MAX) else {
        row.largest_stable_dt = Some(DT_MAX);
        return row;
    };
    let (mut lo, mut hi, mut failure) = (DT_MIN, DT_MAX, f);
    for _ in 0..ITERATIONS {
        let mid = (lo * hi).sqrt();
        match trial(model, integrator, case, mid) {
            None => lo = mid,
            Some(f) => {
                hi = mid;
                failure = f;
            }
        }
    }
    row.largest_stable_dt = Some(lo);
    row.smallest_unstable_dt = Some(hi);
    row.first_failure = Some(failure);
    row
}

/// Every model x integrator x case of `cases`, in parallel.
pub fn table(cases: &[Case]) -> Vec<Row> {
    let mut jobs = Vec::new();
    for model in ModelKind::ALL {
        for integrator in Integrator::ALL {
            for case in cases {
                jobs.push((model, integrator, case.clone()));
            }
        }
    }
    jobs.into_par_iter()
        .map(|(m, i, c)| bisect(m, i, &c))
        .collect()
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let dt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
    let mut t = String::from(
        "| model | integrator | case | largest stable dt | smallest unstable dt | what breaks first |\n\
         | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let f = r.first_failure.as_deref().unwrap_or("-");
        let short = f.split(" (").next().unwrap_or(f);
        t.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            r.model.name(),
            r.integrator,
            r.case,
            dt(r.largest_stable_dt),
            dt(r.smallest_unstable_dt),
            short
        ));
    }
    t
}

/// Runs the table of `cases` and writes `stability.json` and
/// `stability.md` into `out`.
pub fn write(out: &std::path::Path, cases: &[Case]) -> Result<Vec<Row>> {
    crate::io::run_dir::create_run_dir(out)?;
    let rows = table(cases);
    crate::io::run_dir::write_json(&out.join("stability.json"), &rows)?;
    crate::io::run_dir::write_atomic(&out.join("stability.md"), markdown(&rows).as_bytes())?;
    Ok(rows)
}

/// Arguments of `tissue stability`.
#[derive(clap::Args)]
pub struct Args {
    /// Output directory (must not exist or be empty); default runs/stability-<UTC time>.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Include N = 30000 (slow).
    #[arg(long)]
    large: bool,
    /// Only the cases whose name contains this text (for example
    /// "tau_delta"); all cases when absent.
    #[arg(long)]
    case: Option<String>,
    /// Replace the output of an earlier `tissue stability` in --out.
    #[arg(long)]
    force: bool,
}

/// What `tissue stability` writes into its directory (for `--force`).
fn owns(name: &str) -> bool {
    matches!(name, "stability.json" | "stability.md" | "plots") || name.contains(".partial.")
}

/// Runs `tissue stability`.
pub fn main(args: Args) -> ExitCode {
    let out = match fresh_out(args.out, "stability", args.force, owns) {
        Ok(o) => o,
        Err(code) => return code,
    };
    let selected = cases(args.large, args.case.as_deref());
    if selected.is_empty() {
        return input_error(format!(
            "--case {:?} matches no case; the cases are: {}",
            args.case.unwrap_or_default(),
            cases(true, None)
                .iter()
                .map(|c| c.name)
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    report_table(&out, write(&out, &selected), |rows| markdown(rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bisection brackets the stability limit of the reference AVM case:
    /// stable at the lower end, unstable at the upper, with a named cause.
    #[test]
    fn bisection_brackets_the_limit() {
        let case = &cases(false, Some("reference"))[0];
        let row = bisect(ModelKind::Avm, Integrator::Euler, case);
        let (lo, hi) = (
            row.largest_stable_dt.unwrap(),
            row.smallest_unstable_dt.unwrap(),
        );
        assert!(DT_MIN <= lo && lo < hi && hi <= DT_MAX, "{lo} {hi}");
        assert!(hi / lo < 1.06, "bracket {lo}..{hi} too wide");
        assert!(trial(ModelKind::Avm, Integrator::Euler, case, lo).is_none());
        assert!(trial(ModelKind::Avm, Integrator::Euler, case, hi).is_some());
        assert!(row.first_failure.is_some());
    }
}
