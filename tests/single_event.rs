//! Single-event experiments (`tissue events`): the displacement field of one
//! division or death points the right way in every model, and bad options
//! are refused before anything is written.

mod common;

use common::tissue;
use tissue::commands::events::{event_scene, realise, run_events, EventsOptions, Field};
use tissue::cycling::SingleKind;
use tissue::scene::Scene;

fn options(kinds: Vec<SingleKind>, realisations: u32) -> EventsOptions {
    EventsOptions {
        kinds,
        realisations,
        equilibrate: 2.0,
        window: 5.0,
        bin_width: 0.5,
        angle_bins: 4,
        map_spacing: 1.5,
        sample_every: 0.1,
        far_field: 0.35,
    }
}

fn scene(kind: &str) -> Scene {
    let text = format!(
        "seed = 3\n[model]\nkind = \"{kind}\"\nn_cells = 100\ns0 = 3.8\nv0 = 0.05\n\
         [run]\nrelax = 5.0\nmax_move = 0.01\n"
    );
    Scene::from_text(&text, "test", &[]).unwrap()
}

/// Cells next to a dying cell move towards it (it leaves a hole of area 1),
/// cells next to a dividing one move away (the daughters grow to area 1
/// each): the signed radial mean displacement u_r of the two innermost
/// occupied rings, over 6 realisations of 100 cells, has the sign of the
/// area change and is well above its noise. For an incompressible medium
/// u_r = dA / (2 pi r), 0.16 at r = 1; the bound asked is 0.04, while the
/// noise of u_r there (per-cell scatter ~0.05 in 5 time units at
/// v0 = 0.05, over ~40 cells) is ~0.01.
#[test]
fn mean_field_points_out_for_mitosis_and_in_for_apoptosis() {
    for model in ["avm", "spv"] {
        let s = scene(model);
        let (lx, ly) = s.box_sides();
        let opts = options(vec![SingleKind::Mitosis, SingleKind::Apoptosis], 6);
        let (bare, config) = event_scene(&s, &opts).unwrap();
        for kind in [SingleKind::Mitosis, SingleKind::Apoptosis] {
            let mut field = Field::new(0.5 * lx.min(ly), 0.5, 4, 1.5);
            for r in 0..6 {
                let real = realise(&bare, &config, kind, r, &opts)
                    .unwrap_or_else(|e| panic!("{model} {kind:?} realisation {r}: {e}"));
                // The event's own cells are not followed: about N - 1 cells.
                assert!(real.disp.len() >= 95, "{model}: {} cells", real.disp.len());
                field.add_realisation(&real);
            }
            let rep = field.finish(lx * ly, 100.0, 0.35 * lx.min(ly));
            let inner: Vec<f64> = rep
                .u_radial
                .iter()
                .copied()
                .filter(|u| u.is_finite())
                .take(2)
                .collect();
            assert_eq!(
                inner.len(),
                2,
                "{model} {kind:?}: fewer than two radial bins with a value: {:?}",
                rep.u_radial
            );
            let sign = if kind == SingleKind::Mitosis {
                1.0
            } else {
                -1.0
            };
            for u in &inner {
                assert!(sign * u > 0.04, "{model} {kind:?}: inner u_r = {inner:?}");
            }
        }
    }
}

/// The whole command through the library: every file is written and the
/// summary adds the four terms.
#[test]
fn run_events_writes_fields_and_summary() {
    let dir = std::env::temp_dir().join(format!("tissue-events-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let s = scene("avm");
    let opts = options(vec![SingleKind::Mitosis, SingleKind::Apoptosis], 2);
    let summary = run_events(&s, &opts, &dir).unwrap();
    for kind in ["mitosis", "apoptosis"] {
        for f in [
            "r.npy",
            "count.npy",
            "u.npy",
            "w2.npy",
            "u_abs.npy",
            "u_radial.npy",
            "w2_r.npy",
            "du2.npy",
            "u_abs.png",
            "du2.svg",
        ] {
            assert!(dir.join(kind).join(f).exists(), "{kind}/{f} missing");
        }
    }
    // The summary on disk is the one returned, and every term is a number.
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(written["d_delta_tau"].as_f64(), Some(summary.d_delta_tau));
    assert!(summary
        .kinds
        .iter()
        .all(|k| k.d_tau_mean.is_finite() && k.d_tau_fluc.is_some_and(f64::is_finite)));
    assert!(summary
        .kinds
        .iter()
        .all(|k| k.realisations == 2 && k.failed.is_empty()));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad options and scenes are refused with the name of what is wrong, exit
/// status 2, and nothing written.
#[test]
fn bad_options_are_refused_before_anything_is_written() {
    let dir = std::env::temp_dir().join(format!("tissue-events-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&["--realisations", "0"], "--realisations"),
        (&["--bin-width", "100"], "--bin-width"),
        (&["--window", "0"], "--window"),
        (&["--map-spacing", "0"], "--map-spacing"),
        // The SPV's events need the displacement cap, as its cycling does.
        (&["--set", "model.kind=spv"], "run.max_move"),
    ];
    for (args, named) in cases {
        let mut all = vec!["events", "--out", out];
        all.extend_from_slice(args);
        let o = tissue(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(named), "{args:?}: {err}");
        assert!(!dir.exists(), "{args:?} wrote {out}");
    }
}
