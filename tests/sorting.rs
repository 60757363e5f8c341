//! The periodic re-sort of the cells along a Hilbert curve
//! (`run.sort_every`) renumbers cells, vertices and triangles and nothing
//! else: a re-sorted run follows the unsorted one to rounding, and the
//! polarities travel with their cells.

mod common;

use common::tissue;
use std::path::Path;
use tissue::io::run_dir::read_npy;

/// The final centres of run `dir`, ordered by cell tag.
fn centres_by_tag(dir: &Path) -> Vec<[f64; 2]> {
    let (_, tags) = read_npy::<u64>(&dir.join("final/tags.npy")).unwrap();
    let (_, xy) = read_npy::<f64>(&dir.join("final/centres.npy")).unwrap();
    let mut cells: Vec<(u64, [f64; 2])> = tags
        .iter()
        .enumerate()
        .map(|(a, &t)| (t, [xy[2 * a], xy[2 * a + 1]]))
        .collect();
    cells.sort_by_key(|c| c.0);
    cells.into_iter().map(|c| c.1).collect()
}

/// AVM and SPV (whose noise is keyed by cell tag, so a renumbering does
/// not change it), 20 time units, re-sorted every 100 steps: the final
/// centres by tag equal the unsorted run's within 1e-9. Only the order of
/// sums differs, so the runs part at rounding level (measured 4e-14 after
/// 2000 steps) and grow apart only as fast as the dynamics amplify it; a
/// cell or polarity left behind by the renumbering moves it by order v0
/// dt per step, 1e-3 or more. The run re-sorted and tags came out in
/// another order, so the test is not of a no-op.
#[test]
fn a_re_sorted_run_follows_the_unsorted_one_to_rounding() {
    let dir = tempfile::tempdir().unwrap();
    for model in ["avm", "spv"] {
        let config = format!("{}/configs/{model}.toml", env!("CARGO_MANIFEST_DIR"));
        let run = |sort_every: u64| {
            let out = dir.path().join(format!("{model}-{sort_every}"));
            let o = tissue(&[
                "run",
                &config,
                "--set",
                "run.duration=20",
                "--set",
                "run.relax=5",
                "--set",
                &format!("run.sort_every={sort_every}"),
                "--set",
                "run.sanity_every=100",
                "--out",
                out.to_str().unwrap(),
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            out
        };
        let (plain, sorted) = (run(0), run(100));
        let summary = common::summary_without_timings(&sorted);
        assert!(
            summary["cell_sorts"].as_u64().unwrap() >= 10,
            "{model}: {summary}"
        );
        let (_, plain_tags) = read_npy::<u64>(&plain.join("final/tags.npy")).unwrap();
        let (_, sorted_tags) = read_npy::<u64>(&sorted.join("final/tags.npy")).unwrap();
        assert_ne!(
            plain_tags, sorted_tags,
            "{model}: cells were not renumbered"
        );
        let (a, b) = (centres_by_tag(&plain), centres_by_tag(&sorted));
        assert_eq!(a.len(), b.len());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{model}: centres differ by {worst:e}");
    }
}
