//! Parallel searches that return what a serial scan would: the first index
//! (in order) that satisfies a predicate. Work is split into fixed chunks,
//! each scanned by a plain loop (a per-item parallel search costs several
//! times the test itself: measured 33 M against 10 M instructions for the
//! finiteness check of 100 AVM steps at N = 3000).

use rayon::prelude::*;

/// The first `i` in `from..to` with `found(scratch, i)`, searched in
/// chunks of `chunk` in parallel; `init` makes one scratch per chunk.
pub(crate) fn first_index<S>(
    from: usize,
    to: usize,
    chunk: usize,
    init: impl Fn() -> S + Sync,
    found: impl Fn(&mut S, usize) -> bool + Sync,
) -> Option<usize> {
    first_map(from, to, chunk, init, |s, i| found(s, i).then_some(i))
}

/// The first `Some(map(scratch, i))` for `i` in `from..to`, in order,
/// searched in chunks of `chunk` in parallel.
pub(crate) fn first_map<S, T: Send>(
    from: usize,
    to: usize,
    chunk: usize,
    init: impl Fn() -> S + Sync,
    map: impl Fn(&mut S, usize) -> Option<T> + Sync,
) -> Option<T> {
    if from >= to {
        return None;
    }
    let chunk = chunk.max(1);
    (0..(to - from).div_ceil(chunk))
        .into_par_iter()
        .find_map_first(|c| {
            let lo = from + c * chunk;
            let mut scratch = init();
            (lo..(lo + chunk).min(to)).find_map(|i| map(&mut scratch, i))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_hit_in_order_whatever_the_chunks() {
        let hits = [17usize, 18, 600, 4095];
        for chunk in [1, 7, 64, 5000] {
            let f = |from| first_index(from, 5000, chunk, || (), |_, i| hits.contains(&i));
            assert_eq!(f(0), Some(17), "chunk {chunk}");
            assert_eq!(f(18), Some(18));
            assert_eq!(f(19), Some(600));
            assert_eq!(f(4096), None);
            assert_eq!(f(5000), None);
        }
    }
}
