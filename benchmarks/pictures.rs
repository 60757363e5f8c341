//! What a picture of the tissue costs: the default scene's relaxed state
//! (N = 300, and N = 3000) drawn into an RGB buffer (the frame of
//! `tissue render`), its PNG and GIF encodings, and the run's snapshot
//! (`plots/tissue.png` and `.svg`, as written at the end of a run).
//!
//! Run: `cargo bench --bench pictures`.

use criterion::{criterion_group, criterion_main, Criterion};
use tissue::io::colours::shape_fills;
use tissue::io::frames::{RunMarks, TissueFrame};
use tissue::io::movie::{gif_frame, png_bytes};
use tissue::io::picture::{render_rgb, Picture, BOX_PIXELS};
use tissue::io::plot::write_pictures;
use tissue::scene::Scene;
use tissue::simulation::Simulation;
use tissue_models::Tissue;

fn frame(n: u64) -> TissueFrame {
    let scene = Scene::from_text(
        tissue::scene::DEFAULT_SCENE,
        "benchmark",
        &[format!("model.n_cells={n}")],
    )
    .expect("valid benchmark scene");
    let mut sim = Simulation::new(&scene).expect("initial state");
    sim.relax(&mut |_| {}).expect("relaxation");
    let bx = sim.model().periodic_box();
    TissueFrame::new(
        0.0,
        [bx.lx(), bx.ly()],
        &sim.snapshot(),
        sim.polarity().as_deref(),
        &RunMarks::default(),
    )
    .expect("a valid frame")
}

fn pictures(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("scratch directory");
    for n in [300, 3000] {
        let frame = frame(n);
        let picture = || {
            let (fills, legend) = shape_fills(&frame, 3.95);
            Picture {
                frame: &frame,
                title: "benchmark".into(),
                fills,
                legend,
                events: Vec::new(),
                arrows: Vec::new(),
                box_pixels: BOX_PIXELS,
            }
        };
        let mut group = c.benchmark_group(format!("picture_N{n}"));
        group.sample_size(20);
        group.bench_function("draw", |b| {
            b.iter(|| render_rgb(&picture()).expect("drawn"))
        });
        let (layout, rgb) = render_rgb(&picture()).expect("drawn");
        group.bench_function("png", |b| {
            b.iter(|| png_bytes(layout.size, &rgb).expect("png"))
        });
        let size = (layout.size.0 as u16, layout.size.1 as u16);
        group.bench_function("gif_frame", |b| {
            b.iter(|| {
                let mut bytes = Vec::new();
                let mut e = gif::Encoder::new(&mut bytes, size.0, size.1, &[]).expect("gif");
                e.write_frame(&gif_frame(size, &rgb, 10))
                    .expect("gif frame");
            })
        });
        let stem = dir.path().join(format!("tissue{n}"));
        group.bench_function("snapshot_png_svg", |b| {
            b.iter(|| write_pictures(&stem, &[picture()]).expect("written"))
        });
        group.finish();
    }
}

criterion_group!(benches, pictures);
criterion_main!(benches);
