//! Parallel loops that return what a serial loop would: searches for the
//! first index (in order) that satisfies a predicate, and element-wise
//! updates. Work is split into fixed chunks, each a plain loop: rayon's
//! per-item adaptors cost several times the work of these loops (callgrind
//! counts in `benchmarks/results/scaling.md`). With one thread the
//! searches are one serial scan.

use crate::Vec2;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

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
/// searched in chunks of `chunk` in parallel (with one thread, one serial
/// scan). The scratch is a buffer: `map`'s answer must not depend on what
/// an earlier call left in it, since how many calls share one depends on
/// the chunks and the thread count.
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
    if rayon::current_num_threads() == 1 {
        // The same first hit; `map` only uses its scratch as a buffer.
        let mut scratch = init();
        return (from..to).find_map(|i| map(&mut scratch, i));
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

/// The task length for an element-wise pass over `len` elements, about
/// `chunk` long: the number of tasks a multiple of the pool's threads, so
/// that each thread gets the same share (for the 6000 vertices of an
/// N = 3000 vertex model, three tasks of 2048 left one thread a third of
/// the pass alone: the TVM's Euler move with its noise took 36 us on two
/// threads, balanced halves 28 us, `benchmarks/results/speed.md`). The
/// length is a multiple of [`LANE_ALIGN`]; a pass of at most `chunk`
/// elements, or any pass on one thread, is in tasks of `chunk` (rounded up
/// to a multiple of it).
pub fn balanced_chunk(len: usize, chunk: usize) -> usize {
    let threads = rayon::current_num_threads();
    if threads == 1 || len <= chunk {
        return chunk.max(1).next_multiple_of(LANE_ALIGN);
    }
    let tasks = len.div_ceil(chunk * threads) * threads;
    len.div_ceil(tasks).next_multiple_of(LANE_ALIGN)
}

/// What every task length of [`balanced_chunk`] is a multiple of: a
/// pass that numbers its elements in groups (the thermal noise's lanes of
/// 16) sees whole groups in each task.
pub const LANE_ALIGN: usize = 64;

/// `f(&mut out[i], &input[i])` for every `i` (the shorter length), in
/// parallel over chunks of `chunk` elements, each a plain zipped loop. One
/// writer per element, so the result is the serial loop's for any number
/// of threads.
pub fn zip_apply<A: Send, B: Sync>(
    out: &mut [A],
    input: &[B],
    chunk: usize,
    f: impl Fn(&mut A, &B) + Sync,
) {
    zip_chunks(out, input, chunk, |o, i| {
        o.iter_mut().zip(i).for_each(|(a, b)| f(a, b))
    });
}

/// `f(&mut out[k..k + c], &input[k..k + c])` for the chunks of `c`
/// elements (the last one shorter), in parallel, `c` about `chunk` and
/// the same share for every thread ([`balanced_chunk`]): for a pass that
/// looks at a whole chunk before or after it writes it.
pub fn zip_chunks<A: Send, B: Sync>(
    out: &mut [A],
    input: &[B],
    chunk: usize,
    f: impl Fn(&mut [A], &[B]) + Sync,
) {
    let chunk = balanced_chunk(out.len().min(input.len()), chunk);
    out.par_chunks_mut(chunk)
        .zip(input.par_chunks(chunk))
        .for_each(|(o, i)| f(o, i));
}

/// A 2-vector that parallel tasks write by index, each index by one task
/// within a pass (the Voronoi model's cells at their triangles' corners,
/// then the triangles; the vertex models' scatter, each vertex by the task
/// of its lowest cell): relaxed atomics, plain loads and stores on x86,
/// give safe writes by index into one shared array.
#[derive(Debug, Default)]
#[repr(transparent)]
pub(crate) struct SharedVec2([AtomicU64; 2]);

/// `values` as [`SharedVec2`]s, for tasks that write a caller's array by
/// index (each entry by one task) without a shared array of their own and
/// a copy of it into the caller's: the vertex models' parallel scatter
/// writes the velocities so, where a copy of its sums took about 3% of the
/// two-thread step at N = 100000 (`benchmarks/results/speed.md`, session
/// 31).
#[allow(unsafe_code)]
pub(crate) fn shared_view(values: &mut [Vec2]) -> &[SharedVec2] {
    const {
        assert!(std::mem::size_of::<SharedVec2>() == std::mem::size_of::<Vec2>());
        assert!(std::mem::align_of::<SharedVec2>() <= std::mem::align_of::<Vec2>());
    }
    // SAFETY: `SharedVec2` is `[AtomicU64; 2]` (`repr(transparent)`), which
    // has the layout of `[u64; 2]`; `Vec2` is nalgebra's `repr(C)` matrix
    // over `[[f64; 2]; 1]`, of the same size and at least the alignment
    // (both checked above, at compile time), and every bit pattern is
    // valid for both. The view borrows `values` exclusively for its whole
    // life, so no other access overlaps the atomic ones.
    unsafe { std::slice::from_raw_parts(values.as_mut_ptr().cast::<SharedVec2>(), values.len()) }
}

impl SharedVec2 {
    pub(crate) fn store(&self, v: Vec2) {
        self.0[0].store(v.x.to_bits(), Ordering::Relaxed);
        self.0[1].store(v.y.to_bits(), Ordering::Relaxed);
    }

    pub(crate) fn load(&self) -> Vec2 {
        Vec2::new(
            f64::from_bits(self.0[0].load(Ordering::Relaxed)),
            f64::from_bits(self.0[1].load(Ordering::Relaxed)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pools() -> [rayon::ThreadPool; 2] {
        [1, 2].map(|n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("pool")
        })
    }

    #[test]
    fn the_first_hit_in_order_whatever_the_chunks_and_threads() {
        let hits = [17usize, 18, 600, 4095];
        for pool in pools() {
            for chunk in [1, 7, 64, 5000] {
                let f = |from| {
                    pool.install(|| first_index(from, 5000, chunk, || (), |_, i| hits.contains(&i)))
                };
                assert_eq!(f(0), Some(17), "chunk {chunk}");
                assert_eq!(f(18), Some(18));
                assert_eq!(f(19), Some(600));
                assert_eq!(f(4096), None);
                assert_eq!(f(5000), None);
            }
        }
    }

    #[test]
    fn balanced_tasks_give_every_thread_the_same_share() {
        for threads in 1..=3 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            for len in [1, 64, 600, 2048, 2049, 3000, 6000, 60_001, 200_000] {
                for chunk in [512, 1024, 2048] {
                    let c = pool.install(|| balanced_chunk(len, chunk));
                    if threads == 1 || len <= chunk {
                        assert_eq!(c, chunk);
                        continue;
                    }
                    let tasks = len.div_ceil(c);
                    let busiest = tasks.div_ceil(threads) * c;
                    assert_eq!(c % LANE_ALIGN, 0, "len {len} chunk {chunk}: {c}");
                    assert!(c < chunk + LANE_ALIGN, "len {len} chunk {chunk}: {c}");
                    // The busiest thread's share exceeds an equal one by the
                    // rounding to whole groups at most.
                    assert!(
                        busiest <= len.div_ceil(threads) + LANE_ALIGN * tasks.div_ceil(threads),
                        "len {len} chunk {chunk} threads {threads}: {tasks} tasks of {c}"
                    );
                }
            }
        }
    }

    #[test]
    fn zip_apply_writes_every_element_once() {
        let input: Vec<u64> = (0..1001).collect();
        for pool in pools() {
            for chunk in [1, 7, 1000, 5000] {
                let mut out = vec![1u64; 1001];
                pool.install(|| zip_apply(&mut out, &input, chunk, |o, i| *o += 2 * i));
                assert!(out.iter().enumerate().all(|(i, &o)| o == 2 * i as u64 + 1));
            }
        }
    }
}
