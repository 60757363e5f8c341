//! One realisation: the bare model equilibrated, one event made through
//! the shared protocol, the other cells followed over the window, their
//! positions and displacements in the event's frame.

use super::options::EventsOptions;
use crate::cycling::{Cycling, SingleKind};
use crate::observe::unwrap::Unwrapper;
use crate::scene::{CyclingSection, Scene};
use crate::simulation::Simulation;
use crate::stats::replica_seed;
use tissue_models::{Tissue, Vec2};

/// One realisation: positions relative to the event and displacements,
/// both in the event's frame, of the cells followed.
#[derive(Clone, Debug, Default)]
pub struct Realisation {
    /// Minimum-image position relative to the event centre at the event.
    pub rel: Vec<Vec2>,
    /// Displacement over the window, drift removed.
    pub disp: Vec<Vec2>,
}

/// Runs realisation `r` of `kind`.
pub fn realise(
    scene: &Scene,
    config: &CyclingSection,
    kind: SingleKind,
    r: u32,
    options: &EventsOptions,
) -> std::result::Result<Realisation, String> {
    let mut scene = scene.clone();
    scene.seed = replica_seed(scene.seed, r);
    let mut sim = Simulation::new(&scene).map_err(|e| e.to_string())?;
    sim.relax(&mut |_| {}).map_err(|e| e.to_string())?;
    sim.replace_cycling(Cycling::single(
        config,
        scene.seed,
        sim.model(),
        scene.model.a0,
        kind,
        options.equilibrate,
    ));
    let bx = sim.model().periodic_box();
    let sample = scene.interval_steps(options.sample_every);
    let window = scene.interval_steps(options.window);
    let mut centres = Vec::new();
    let mut step = 0;
    // Up to the event.
    let event = loop {
        step += 1;
        sim.step(step).map_err(|e| format!("step {step}: {e}"))?;
        let log = sim.cycling().map_or(&[][..], |c| c.log());
        if let Some(record) = log.first() {
            break record.clone();
        }
        if step > scene.steps() {
            return Err("the event was not applied".into());
        }
    };
    let (Some(position), Some(tag)) = (event.position, event.tag) else {
        return Err(format!(
            "the {} was skipped: no cell could take it",
            kind.name()
        ));
    };
    let excluded: Vec<u64> = [Some(tag), event.daughter_tag]
        .into_iter()
        .flatten()
        .collect();
    let centre = Vec2::new(position[0], position[1]);
    let axis = event
        .axis
        .map_or(Vec2::new(1.0, 0.0), |a| Vec2::new(a[0], a[1]));
    let to_frame = |v: Vec2| Vec2::new(v.x * axis.x + v.y * axis.y, v.y * axis.x - v.x * axis.y);

    sim.model().cell_centres(&mut centres);
    let start_tags = sim.model().cell_tags().to_vec();
    let start = centres.clone();
    let mut unwrapper = Unwrapper::new(bx, &start_tags, &start);
    for k in 1..=window {
        step += 1;
        sim.step(step).map_err(|e| format!("step {step}: {e}"))?;
        if k % sample == 0 || k == window {
            sim.model().cell_centres(&mut centres);
            unwrapper.update(sim.model().cell_tags(), &centres)?;
        }
    }
    // A realisation that ends invalid is reported, not binned.
    sim.model()
        .sanity_check()
        .map_err(|e| format!("at the end (step {step}): {e}"))?;
    let mut end_tags = sim.model().cell_tags().to_vec();
    end_tags.sort_unstable();
    let mut out = Realisation::default();
    for (i, t) in start_tags.iter().enumerate() {
        if excluded.contains(t) || end_tags.binary_search(t).is_err() {
            continue;
        }
        out.rel.push(to_frame(bx.delta(centre, start[i])));
        out.disp.push(to_frame(unwrapper.positions()[i] - start[i]));
    }
    if out.disp.is_empty() {
        return Err("no cell was followed".into());
    }
    let drift = out.disp.iter().sum::<Vec2>() / out.disp.len() as f64;
    for d in &mut out.disp {
        *d -= drift;
    }
    Ok(out)
}
