//! The tracer cells of a cycling run: `round(tracer_fraction N)` cells,
//! chosen by tag at the start and the same in every model, that never
//! cycle; the dynamics observables are measured on them. A leaf: the scene's
//! validation, the cycling protocol, the observers and the frame readers all
//! ask it which cells are tracers.

use crate::noise::{Purpose, Stream};
use rand::Rng;

/// Number of tracers among `n` cells.
pub fn tracer_count(n: u64, fraction: f64) -> u64 {
    ((fraction * n as f64).round() as u64).min(n)
}

/// The tags of the tracer cells among the initial tags `0..n`, sorted: a
/// uniform random subset of size [`tracer_count`], drawn for `seed`.
pub fn tracer_tags(seed: u64, n: u64, fraction: f64) -> Vec<u64> {
    let k = tracer_count(n, fraction) as usize;
    let mut tags: Vec<u64> = (0..n).collect();
    let mut stream = Stream::new(seed, 0, 0, Purpose::Tracers);
    for i in 0..k {
        let j = stream.random_range(i..tags.len());
        tags.swap(i, j);
    }
    tags.truncate(k);
    tags.sort_unstable();
    tags
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracers_are_a_fixed_random_subset() {
        let t = tracer_tags(5, 300, 0.1);
        assert_eq!(t.len(), 30);
        assert!(t.windows(2).all(|w| w[0] < w[1]) && t.iter().all(|&x| x < 300));
        assert_eq!(t, tracer_tags(5, 300, 0.1));
        assert_ne!(t, tracer_tags(6, 300, 0.1));
        assert!(tracer_tags(5, 300, 0.0).is_empty());
    }
}
