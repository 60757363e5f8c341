//! Machine: what a second core gives on this machine, as a background for
//! the speed-ups of `scaling` (no code of the project runs here).
//!
//! Each test runs on one thread alone, then on two threads at once, each
//! thread on its own data, and prints one Markdown row per round:
//!
//! - arithmetic: twelve independent multiply-add chains of f64 (bound by
//!   the floating-point units' throughput, not by their latency): the
//!   time of two threads for twice the work over one thread's (1.0 if the
//!   two CPUs are two cores; about 2 if they share one core's units);
//! - streaming: a sum over a buffer of `MB` per thread, in GB/s of both
//!   threads together against one thread's (2 if the path to the data
//!   has room for both);
//! - latency: a pointer chase around a random cycle (Sattolo's shuffle)
//!   of `MB` per thread, in ns per hop, each of two threads against one
//!   alone (about 1 where each thread's data stays in its own core's
//!   caches, or where both go to memory anyway; more where the two
//!   threads' data together overflow a cache they share).
//!
//! Run: `cargo bench --bench machine`; sizes in MB per thread with
//! `MACHINE_SIZES=1,4,16,256` (the default), rounds with `MACHINE_ROUNDS`
//! (default 3). Takes about a minute, and 1.3 GB of memory at 256 MB.

use std::hint::black_box;
use std::time::Instant;

/// Multiply-add chains per thread: enough independent ones to keep the
/// floating-point pipes busy (a multiply and an add of a few cycles'
/// latency each, on two or more pipes).
const CHAINS: usize = 12;

/// `iters` rounds of one multiply-add on each of [`CHAINS`] accumulators.
fn arithmetic(iters: u64) -> f64 {
    let mut acc = [1.0f64; CHAINS];
    for _ in 0..iters {
        for (k, a) in acc.iter_mut().enumerate() {
            *a = *a * 1.000_000_1 + 1e-9 * k as f64;
        }
    }
    acc.iter().sum()
}

/// The sum of `buf`, `reps` times over, in eight partial sums.
fn stream(buf: &[f64], reps: usize) -> f64 {
    let mut s = [0.0f64; 8];
    for _ in 0..reps {
        for c in buf.chunks_exact(8) {
            for (si, ci) in s.iter_mut().zip(c) {
                *si += ci;
            }
        }
    }
    s.iter().sum()
}

/// `hops` steps along the cycle `next` from 0.
fn chase(next: &[u32], hops: usize) -> u32 {
    let mut i = 0u32;
    for _ in 0..hops {
        i = next[i as usize];
    }
    i
}

/// One random cycle through `0..n` (Sattolo's shuffle, xorshift64).
fn random_cycle(n: usize, seed: u64) -> Vec<u32> {
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut x = seed;
    for i in (1..n).rev() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        order.swap(i, (x % i as u64) as usize);
    }
    let mut next = vec![0u32; n];
    for k in 0..n {
        next[order[k] as usize] = order[(k + 1) % n];
    }
    next
}

/// Seconds that `f` takes on one thread alone and on two threads at once
/// (`f(0)` and `f(1)`, each on its own data).
fn one_and_two<R: Send>(f: impl Fn(usize) -> R + Sync) -> (f64, f64) {
    let start = Instant::now();
    black_box(f(0));
    let one = start.elapsed().as_secs_f64();
    let start = Instant::now();
    std::thread::scope(|s| {
        let f = &f;
        let other = s.spawn(move || black_box(f(1)));
        black_box(f(0));
        other.join().expect("the second thread");
    });
    (one, start.elapsed().as_secs_f64())
}

fn env_list(name: &str, default: &str) -> Vec<usize> {
    std::env::var(name)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            s.trim()
                .parse()
                .unwrap_or_else(|_| panic!("{name}: whole numbers separated by commas, not {s:?}"))
        })
        .collect()
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is read from the
    // command line.
    let sizes = env_list("MACHINE_SIZES", "1,4,16,256");
    let rounds: usize = std::env::var("MACHINE_ROUNDS").map_or(3, |s| {
        s.trim()
            .parse()
            .unwrap_or_else(|_| panic!("MACHINE_ROUNDS: a whole number, not {s:?}"))
    });

    println!("| test | MB per thread | 1 thread | 2 threads | 2 / 1 |");
    println!("| --- | --- | --- | --- | --- |");
    let iters = 100_000_000;
    for _ in 0..rounds {
        let (one, two) = one_and_two(|_| arithmetic(iters));
        println!(
            "| arithmetic (s, twice the work on two) | | {one:.3} | {two:.3} | {:.2} |",
            two / one
        );
    }
    for &mb in &sizes {
        assert!(mb >= 1, "MACHINE_SIZES: sizes of at least 1 (MB)");
        let n = mb * (1 << 20) / 8;
        let buffers: Vec<Vec<f64>> = (0..2).map(|k| vec![1.0 + k as f64; n]).collect();
        let reps = (4096 / mb).max(1);
        let cycles: Vec<Vec<u32>> = (0..2)
            .map(|k| random_cycle(mb * (1 << 20) / 4, 0x9E37_79B9_7F4A_7C15 + k))
            .collect();
        let hops = 20_000_000;
        for _ in 0..rounds {
            let (one, two) = one_and_two(|t| stream(&buffers[t], reps));
            let bytes = (reps * n * 8) as f64;
            let (g1, g2) = (bytes / one / 1e9, 2.0 * bytes / two / 1e9);
            println!(
                "| streaming (GB/s, both threads) | {mb} | {g1:.1} | {g2:.1} | {:.2} |",
                g2 / g1
            );
            let (one, two) = one_and_two(|t| chase(&cycles[t], hops));
            let (l1, l2) = (1e9 * one / hops as f64, 1e9 * two / hops as f64);
            println!(
                "| latency (ns per hop, each thread) | {mb} | {l1:.1} | {l2:.1} | {:.2} |",
                l2 / l1
            );
        }
    }
}
