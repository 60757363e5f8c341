//! Pictures of the tissue: the snapshot's pixels, `tissue render` (PNG
//! frames and a GIF decoded back), `tissue export --vtk`, and their bad
//! input. The `.vtp` files are also read back by VTK itself in
//! `tests/vtk/check.sh` (run by `.ci/run`).

mod common;

use common::tissue;
use std::path::Path;
use tissue::io::colours::{shape_fills, SHAPE_RANGE};
use tissue::io::frames::{RunMarks, TissueFrame};
use tissue::io::picture::{render_rgb, Picture, BACKGROUND};
use tissue::io::plot::write_pictures;
use tissue_models::{Snapshot, Vec2};

/// Four cells placed by hand in a 6 x 4 box, not tiling it: a unit square
/// (p = 4), a 2 x 1 rectangle (p = 4.24), a regular hexagon (p = 3.72) and
/// a unit square across the box's left/right edge (centre (0, 3), corners
/// wrapped). Cell 1 is a tracer.
fn hand_made() -> TissueFrame {
    let hex: Vec<Vec2> = (0..6)
        .map(|k| {
            let a = std::f64::consts::PI / 3.0 * k as f64;
            Vec2::new(2.2 + 0.6 * a.cos(), 3.0 + 0.6 * a.sin())
        })
        .collect();
    let mut vertices = vec![
        // square
        Vec2::new(1.0, 1.0),
        Vec2::new(2.0, 1.0),
        Vec2::new(2.0, 2.0),
        Vec2::new(1.0, 2.0),
        // rectangle
        Vec2::new(3.0, 1.0),
        Vec2::new(5.0, 1.0),
        Vec2::new(5.0, 2.0),
        Vec2::new(3.0, 2.0),
        // across the edge, wrapped into the box
        Vec2::new(5.5, 2.5),
        Vec2::new(0.5, 2.5),
        Vec2::new(0.5, 3.5),
        Vec2::new(5.5, 3.5),
    ];
    vertices.extend(hex.iter().copied());
    let snap = Snapshot {
        vertices,
        cell_offsets: vec![0, 4, 8, 12, 18],
        cell_vertices: (0..18).collect(),
        centres: vec![
            Vec2::new(1.5, 1.5),
            Vec2::new(4.0, 1.5),
            Vec2::new(0.0, 3.0),
            Vec2::new(2.2, 3.0),
        ],
        tags: vec![10, 11, 12, 13],
    };
    let marks = RunMarks {
        tracers: vec![11],
        events: Vec::new(),
    };
    TissueFrame::new(0.0, [6.0, 4.0], &snap, None, &marks).unwrap()
}

fn pixel(rgb: &[u8], width: u32, (x, y): (i32, i32)) -> [u8; 3] {
    let i = 3 * (y as usize * width as usize + x as usize);
    [rgb[i], rgb[i + 1], rgb[i + 2]]
}

#[test]
fn each_cell_has_its_shape_colour_at_its_centroid_and_the_rest_is_background() {
    let frame = hand_made();
    let p: Vec<f64> = frame.cells.iter().map(|c| c.shape_index()).collect();
    let expected = [
        4.0,
        6.0 / 2f64.sqrt(),
        4.0,
        6.0 / (1.5 * 3f64.sqrt()).sqrt(),
    ];
    for (a, b) in p.iter().zip(expected) {
        assert!((a - b).abs() < 1e-9, "{p:?}");
    }
    let (fills, legend) = shape_fills(&frame, 3.9);
    let picture = Picture {
        frame: &frame,
        title: "hand-made".into(),
        fills,
        legend,
        events: Vec::new(),
        arrows: Vec::new(),
        box_pixels: 600,
    };
    let (layout, rgb) = render_rgb(&picture).unwrap();
    assert_eq!(rgb.len(), 3 * (layout.size.0 * layout.size.1) as usize);
    // The expected fills, worked out by hand from the nine viridis stops
    // of `colours::viridis` on the shape bar 3.7-4.3 (not by the code under
    // test): p = 4 is the middle stop (33, 144, 141); p = 6 / sqrt(2) =
    // 4.2426 is 0.235 of the way from (170, 220, 50) to (253, 231, 37);
    // p = 3.7224 is 0.299 of the way from (68, 1, 84) to (71, 44, 122).
    assert_eq!(SHAPE_RANGE, (3.7, 4.3));
    let expected_fill = [[33, 144, 141], [190, 223, 47], [33, 144, 141], [69, 14, 95]];
    let colour = |i: usize| expected_fill[i];
    let at = |x: f64, y: f64| pixel(&rgb, layout.size.0, layout.pixel(x, y));
    for (i, c) in frame.cells.iter().enumerate().filter(|(i, _)| *i != 2) {
        let m = c.centroid();
        assert_eq!(at(m.x, m.y), colour(i), "cell {i} at its centroid {m:?}");
    }
    // The cell across the edge shows on both sides of the box.
    assert_eq!(at(0.25, 3.0), colour(2));
    assert_eq!(at(5.75, 3.0), colour(2));
    // Where no cell is: the background, inside the box and outside it.
    let bg = [BACKGROUND.0, BACKGROUND.1, BACKGROUND.2];
    for (x, y) in [(3.0, 0.5), (4.0, 3.0), (1.5, 0.3)] {
        assert_eq!(at(x, y), bg, "({x}, {y})");
    }
    // The colours differ (the test is not passing on one flat fill).
    assert_ne!(colour(0), colour(1));
    assert_ne!(colour(0), colour(3));
    // The tracer's outline is black and thick: the pixel just inside its
    // left edge is black.
    assert_eq!(at(3.01, 1.5), [0, 0, 0]);
    // PNG and SVG files of the same picture.
    let dir = tempfile::tempdir().unwrap();
    write_pictures(&dir.path().join("tissue"), &[picture]).unwrap();
    let decoder = png::Decoder::new(std::fs::File::open(dir.path().join("tissue.png")).unwrap());
    let reader = decoder.read_info().unwrap();
    assert_eq!((reader.info().width, reader.info().height), layout.size);
    let svg = std::fs::read_to_string(dir.path().join("tissue.svg")).unwrap();
    assert!(svg.contains("<polygon") && svg.contains("hand-made"));
}

/// Runs a small default-scene run (N = 60 or less, short) into
/// `dir/name` with the extra `--set` overrides; returns its directory.
fn small_run(dir: &Path, name: &str, sets: &[&str]) -> std::path::PathBuf {
    let run = dir.join(name);
    let mut args = vec!["run", "--out", run.to_str().unwrap()];
    for s in ["model.n_cells=60", "run.relax=2"].iter().chain(sets) {
        args.extend(["--set", s]);
    }
    let o = tissue(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    run
}

/// A small cycling run with a trajectory of 11 frames (t = 0 to 10).
fn traj_run(dir: &Path) -> std::path::PathBuf {
    small_run(
        dir,
        "run",
        &[
            "run.duration=10",
            "trajectory.every=1",
            "cycling.tau_delta=20",
            "observe.dynamics.max_lag=5",
            "observe.dynamics.origin_every=1",
        ],
    )
}

#[test]
fn render_writes_png_frames_and_a_gif_that_decodes_to_them() {
    let dir = tempfile::tempdir().unwrap();
    let run = traj_run(dir.path());
    // The run's own snapshot is there.
    assert!(run.join("plots/tissue.png").is_file() && run.join("plots/tissue.svg").is_file());
    let out = dir.path().join("movie");
    let o = tissue(&[
        "render",
        run.to_str().unwrap(),
        "--every",
        "3",
        "--colour",
        "displacement",
        "--arrows",
        "--size",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Frames 0, 3, 6, 9 of the 11 (t = 0 to 10).
    let mut pngs: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".png"))
        .collect();
    pngs.sort();
    assert_eq!(
        pngs,
        [
            "frame_000000.png",
            "frame_000003.png",
            "frame_000006.png",
            "frame_000009.png"
        ]
    );
    let size = {
        let d = png::Decoder::new(std::fs::File::open(out.join(&pngs[0])).unwrap());
        let r = d.read_info().unwrap();
        (r.info().width, r.info().height)
    };
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(out.join("tissue.gif")).unwrap())
        .unwrap();
    assert_eq!((decoder.width() as u32, decoder.height() as u32), size);
    let mut frames = 0;
    while let Some(f) = decoder.read_next_frame().unwrap() {
        assert_eq!((f.width as u32, f.height as u32), size);
        frames += 1;
    }
    assert_eq!(frames, 4);
    // Nothing is left under a partial name beside the output.
    assert!(!std::fs::read_dir(dir.path()).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains("partial")));
}

#[test]
fn export_writes_one_vtp_per_frame_and_a_collection_with_the_times() {
    let dir = tempfile::tempdir().unwrap();
    let run = traj_run(dir.path());
    let o = tissue(&["export", run.to_str().unwrap(), "--vtk", "--every", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pvd = std::fs::read_to_string(run.join("vtk/tissue.pvd")).unwrap();
    for (t, f) in [("0e0", 0), ("5e0", 5), ("1e1", 10)] {
        let line = format!("timestep=\"{t}\" group=\"\" part=\"0\" file=\"frame_{f:06}.vtp\"");
        assert!(pvd.contains(&line), "{pvd}");
        assert!(run.join(format!("vtk/frame_{f:06}.vtp")).is_file());
    }
}

#[test]
fn render_and_export_refuse_runs_without_frames_and_bad_keys() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path(), "bare", &["run.duration=1"]);
    for (command, extra) in [("render", None), ("export", Some("--vtk"))] {
        let mut args = vec![command, run.to_str().unwrap()];
        args.extend(extra);
        let o = tissue(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("[trajectory]") && err.contains(&format!("tissue {command}")),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
        // A directory that is not a run.
        let mut args = vec![command, dir.path().to_str().unwrap()];
        args.extend(extra);
        let o = tissue(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("is not a run directory"), "{err}");
    }
    assert!(!run.join("render").exists() && !run.join("vtk").exists());
    let o = tissue(&["render", run.to_str().unwrap(), "--colour", "pink"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err.contains("shape") && err.contains("neighbours") && err.contains("displacement"),
        "{err}"
    );
    // The snapshot can be switched off.
    let quiet = small_run(
        dir.path(),
        "quiet",
        &["run.duration=1", "output.snapshot=false"],
    );
    assert!(run.join("plots/tissue.png").is_file());
    assert!(!quiet.join("plots/tissue.png").exists());
}
