//! Four `f64` lanes, and the choice of the instruction set that runs them.
//!
//! [`F4`] holds one value of four cells (or vertices) side by side; each of
//! its operations is the scalar operation in every lane (`+ - * /`,
//! `sqrt`, comparisons and selects). These are correctly rounded IEEE
//! operations in every instruction set, and Rust never fuses a multiply
//! and an add, so a kernel written once with [`F4`], in the scalar code's
//! order of operations, gives in lane `l` bit for bit what the scalar code
//! gives for element `l`, whichever instructions carry it out.
//!
//! The kernels are compiled twice ([`dispatch`]): for the target's baseline
//! ([`Path::Portable`]: SSE2 on x86-64, two lanes per instruction; NEON on
//! aarch64; plain scalar code elsewhere) and, on x86-64, with AVX2 enabled
//! ([`Path::Avx2`], four lanes per instruction), taken when the CPU has it
//! (`is_x86_feature_detected!`) unless [`force`]d otherwise. This is
//! function multiversioning by hand (as the `multiversion` and `pulp` crates
//! do it): one source, so the paths cannot drift apart, and no dependency
//! for about thirty lines. Outputs are the same on every path; the test
//! `tests/lanes.rs` runs reference scenes on each path and compares them.
//!
//! Imports nothing of this crate.

use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::atomic::{AtomicU8, Ordering};

/// Lanes per vector.
pub const LANES: usize = 4;

/// The operations of four `f64` lanes on one instruction set: each is the
/// scalar operation of Rust in every lane. Implemented by zero-sized
/// tokens ([`Portable`], and on x86-64 `Avx2`, which exists only where the
/// CPU has AVX2).
pub trait Lanes: Copy {
    /// Four lanes in this instruction set's registers.
    type V: Copy;
    /// `x` in every lane.
    fn splat(self, x: f64) -> Self::V;
    /// The lanes `x[0..4]`.
    fn load(self, x: [f64; LANES]) -> Self::V;
    /// The lanes as an array.
    fn store(self, v: Self::V) -> [f64; LANES];
    /// The x and the y coordinates of four 2-vectors, as two vectors of
    /// lanes (a transposition: no arithmetic).
    fn load_pairs(self, v: [crate::Vec2; LANES]) -> (Self::V, Self::V);
    /// The four 2-vectors `(x[l], y[l])` (the inverse transposition).
    fn store_pairs(self, x: Self::V, y: Self::V) -> [crate::Vec2; LANES];
    /// `a + b`.
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a - b`.
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a * b`.
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a / b`.
    fn div(self, a: Self::V, b: Self::V) -> Self::V;
    /// `sqrt(a)`.
    fn sqrt(self, a: Self::V) -> Self::V;
    /// `-a` (the sign bit flipped, as scalar negation).
    fn neg(self, a: Self::V) -> Self::V;
    /// [`crate::PeriodicBox::min_image`]'s fold of one axis of side
    /// `side`: `d - side` where `d > side / 2`, `d + side` where
    /// `d < -side / 2`, else `d`.
    fn fold(self, d: Self::V, side: f64) -> Self::V;
    /// Whether some lane `l` of `a` fails `0 <= a[l] < hi[l]` (a NaN
    /// fails it): the test of moved points against their box, and of the
    /// upkeep's rare wide circles.
    fn any_outside(self, a: Self::V, hi: Self::V) -> bool;
    /// 1.0 in the lanes where `a < b`, else 0.0 (a NaN: 0.0): a test as
    /// a number, which products (and) and sums (counts) combine exactly.
    fn lt_flag(self, a: Self::V, b: Self::V) -> Self::V;
    /// 1.0 in the lanes where `a <= b`, else 0.0 (a NaN: 0.0).
    fn le_flag(self, a: Self::V, b: Self::V) -> Self::V;
}

/// The target's baseline instructions: plain arrays, one lane after the
/// other (which the compiler may pair into SSE2 or NEON instructions).
#[derive(Clone, Copy, Debug)]
pub struct Portable;

impl Lanes for Portable {
    type V = [f64; LANES];
    #[inline(always)]
    fn splat(self, x: f64) -> Self::V {
        [x; LANES]
    }
    #[inline(always)]
    fn load(self, x: [f64; LANES]) -> Self::V {
        x
    }
    #[inline(always)]
    fn store(self, v: Self::V) -> [f64; LANES] {
        v
    }
    #[inline(always)]
    fn load_pairs(self, v: [crate::Vec2; LANES]) -> (Self::V, Self::V) {
        (
            [v[0].x, v[1].x, v[2].x, v[3].x],
            [v[0].y, v[1].y, v[2].y, v[3].y],
        )
    }
    #[inline(always)]
    fn store_pairs(self, x: Self::V, y: Self::V) -> [crate::Vec2; LANES] {
        each(|l| crate::Vec2::new(x[l], y[l]))
    }
    #[inline(always)]
    fn add(self, a: Self::V, b: Self::V) -> Self::V {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
    }
    #[inline(always)]
    fn sub(self, a: Self::V, b: Self::V) -> Self::V {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]]
    }
    #[inline(always)]
    fn mul(self, a: Self::V, b: Self::V) -> Self::V {
        [a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3]]
    }
    #[inline(always)]
    fn div(self, a: Self::V, b: Self::V) -> Self::V {
        [a[0] / b[0], a[1] / b[1], a[2] / b[2], a[3] / b[3]]
    }
    #[inline(always)]
    fn sqrt(self, a: Self::V) -> Self::V {
        a.map(f64::sqrt)
    }
    #[inline(always)]
    fn neg(self, a: Self::V) -> Self::V {
        a.map(|x| -x)
    }
    #[inline(always)]
    fn fold(self, d: Self::V, side: f64) -> Self::V {
        let half = 0.5 * side;
        d.map(|d| {
            if d > half {
                d - side
            } else if d < -half {
                d + side
            } else {
                d
            }
        })
    }
    #[inline(always)]
    fn any_outside(self, a: Self::V, hi: Self::V) -> bool {
        (0..LANES).any(|l| !((0.0..hi[l]).contains(&a[l])))
    }
    #[inline(always)]
    fn lt_flag(self, a: Self::V, b: Self::V) -> Self::V {
        each(|l| if a[l] < b[l] { 1.0 } else { 0.0 })
    }
    #[inline(always)]
    fn le_flag(self, a: Self::V, b: Self::V) -> Self::V {
        each(|l| if a[l] <= b[l] { 1.0 } else { 0.0 })
    }
}

/// Four lanes of `f64` on the instruction set `L`, with the arithmetic
/// operators (lane-wise, as the scalar operators).
#[derive(Clone, Copy)]
pub struct F4<L: Lanes> {
    v: L::V,
    lanes: L,
}

impl<L: Lanes> F4<L> {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(lanes: L, x: f64) -> Self {
        F4 {
            v: lanes.splat(x),
            lanes,
        }
    }

    /// Lane `l` from `f(l)` (written out, not `std::array::from_fn`, which
    /// the compiler left out of line in the hot loops).
    #[inline(always)]
    pub fn from_fn(lanes: L, f: impl FnMut(usize) -> f64) -> Self {
        F4 {
            v: lanes.load(each(f)),
            lanes,
        }
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; LANES] {
        self.lanes.store(self.v)
    }

    /// Lane-wise square root.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.with(self.lanes.sqrt(self.v))
    }

    /// The periodic fold of [`crate::PeriodicBox::min_image`] for one axis
    /// of side `side` (see [`Lanes::fold`]).
    #[inline(always)]
    pub fn fold(self, side: f64) -> Self {
        self.with(self.lanes.fold(self.v, side))
    }

    /// 1.0 where `self < b`, else 0.0 (see [`Lanes::lt_flag`]).
    #[inline(always)]
    pub fn lt_flag(self, b: Self) -> Self {
        self.with(self.lanes.lt_flag(self.v, b.v))
    }

    /// 1.0 where `self <= b`, else 0.0 (see [`Lanes::le_flag`]).
    #[inline(always)]
    pub fn le_flag(self, b: Self) -> Self {
        self.with(self.lanes.le_flag(self.v, b.v))
    }

    /// Whether some lane fails `0 <= self < hi` (see [`Lanes::any_outside`]).
    #[inline(always)]
    pub fn any_outside(self, hi: Self) -> bool {
        self.lanes.any_outside(self.v, hi.v)
    }

    #[inline(always)]
    fn with(self, v: L::V) -> Self {
        F4 {
            v,
            lanes: self.lanes,
        }
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident) => {
        impl<L: Lanes> $trait for F4<L> {
            type Output = F4<L>;
            #[inline(always)]
            fn $method(self, rhs: F4<L>) -> F4<L> {
                self.with(self.lanes.$method(self.v, rhs.v))
            }
        }
        impl<L: Lanes> $trait<f64> for F4<L> {
            type Output = F4<L>;
            #[inline(always)]
            fn $method(self, rhs: f64) -> F4<L> {
                self.with(self.lanes.$method(self.v, self.lanes.splat(rhs)))
            }
        }
        impl<L: Lanes> $trait<F4<L>> for f64 {
            type Output = F4<L>;
            #[inline(always)]
            fn $method(self, rhs: F4<L>) -> F4<L> {
                rhs.with(rhs.lanes.$method(rhs.lanes.splat(self), rhs.v))
            }
        }
    };
}
lane_op!(Add, add);
lane_op!(Sub, sub);
lane_op!(Mul, mul);
lane_op!(Div, div);

impl<L: Lanes> Neg for F4<L> {
    type Output = F4<L>;
    #[inline(always)]
    fn neg(self) -> F4<L> {
        self.with(self.lanes.neg(self.v))
    }
}

/// A 2-vector in lanes (four 2-vectors side by side).
#[derive(Clone, Copy)]
pub struct V4<L: Lanes> {
    /// The x coordinates.
    pub x: F4<L>,
    /// The y coordinates.
    pub y: F4<L>,
}

impl<L: Lanes> V4<L> {
    /// Four zero vectors.
    #[inline(always)]
    pub fn zero(lanes: L) -> Self {
        V4 {
            x: F4::splat(lanes, 0.0),
            y: F4::splat(lanes, 0.0),
        }
    }

    /// Lane `l` from `f(l)`.
    #[inline(always)]
    pub fn from_fn(lanes: L, f: impl Fn(usize) -> crate::Vec2) -> Self {
        let (x, y) = lanes.load_pairs(each(f));
        V4 {
            x: F4 { v: x, lanes },
            y: F4 { v: y, lanes },
        }
    }

    /// Lane `l` as a 2-vector.
    #[inline(always)]
    pub fn to_array(self) -> [crate::Vec2; LANES] {
        self.x.lanes.store_pairs(self.x.v, self.y.v)
    }

    /// `self + b` (nalgebra's vector sum).
    #[inline(always)]
    pub fn plus(self, b: Self) -> Self {
        V4 {
            x: self.x + b.x,
            y: self.y + b.y,
        }
    }

    /// `self - b`.
    #[inline(always)]
    pub fn minus(self, b: Self) -> Self {
        V4 {
            x: self.x - b.x,
            y: self.y - b.y,
        }
    }

    /// `self * s` (each coordinate times `s`).
    #[inline(always)]
    pub fn scale(self, s: F4<L>) -> Self {
        V4 {
            x: self.x * s,
            y: self.y * s,
        }
    }

    /// `self / s` (each coordinate over `s`, as nalgebra divides).
    #[inline(always)]
    pub fn over(self, s: F4<L>) -> Self {
        V4 {
            x: self.x / s,
            y: self.y / s,
        }
    }

    /// `x^2 + y^2` (nalgebra's `norm_squared`: its sum from zero adds
    /// nothing to this non-negative value).
    #[inline(always)]
    pub fn norm_squared(self) -> F4<L> {
        self.x * self.x + self.y * self.y
    }

    /// `sqrt(x^2 + y^2)` (nalgebra's `norm`).
    #[inline(always)]
    pub fn norm(self) -> F4<L> {
        self.norm_squared().sqrt()
    }

    /// [`crate::PeriodicBox::min_image`] of each lane.
    #[inline(always)]
    pub fn min_image(self, bx: crate::PeriodicBox) -> Self {
        V4 {
            x: self.x.fold(bx.lx()),
            y: self.y.fold(bx.ly()),
        }
    }
}

/// `a.x b.y - a.y b.x` ([`crate::polygon::cross`]).
#[inline(always)]
pub fn cross<L: Lanes>(a: V4<L>, b: V4<L>) -> F4<L> {
    a.x * b.y - a.y * b.x
}

/// `a.x b.x + a.y b.y` (nalgebra's `dot` of two 2-vectors).
#[inline(always)]
pub fn dot<L: Lanes>(a: V4<L>, b: V4<L>) -> F4<L> {
    a.x * b.x + a.y * b.y
}

/// `[f(0), f(1), f(2), f(3)]`: what kernels use instead of
/// `std::array::from_fn` and `array::map`, which the compiler left out of
/// line in hot loops (`try_from_fn` and `try_map` in the profiles).
#[inline(always)]
pub fn each<T>(mut f: impl FnMut(usize) -> T) -> [T; LANES] {
    [f(0), f(1), f(2), f(3)]
}

/// The largest item (cell) [`Groups`] puts in groups of four; larger ones
/// are rare and visited alone.
pub const MAX_GROUPED: usize = 10;

/// Items of a chunk (cells) sorted by their length (number of corners),
/// so that the four lanes of a group run the same loop: reused scratch.
///
/// The sorted lists are kept with the lengths they were sorted from and
/// reused while the lengths stay the same (a vertex mesh's cells keep
/// theirs between topology edits, most of an SPV's chunks between flips):
/// a visit then costs a comparison of the lengths, not a sort, which at N
/// = 3000 took 5% of the thermal vertex model's step by instruction counts
/// and 6-9% by the clock (the pushes wait on each other's stored lengths).
/// The lists are a function of the lengths alone, so a reused sort is the
/// one a new sort makes.
#[derive(Clone, Debug, Default)]
pub struct Groups {
    /// `by_len[n]`: the items of length `n <= MAX_GROUPED`, ascending.
    by_len: Vec<Vec<u32>>,
    /// The items longer than [`MAX_GROUPED`], ascending.
    long: Vec<u32>,
    /// The lengths the lists are sorted from (item `i` of length
    /// `lens[i]`): always `by_len` and `long` are their sort.
    lens: Vec<u32>,
    /// Scratch of [`Groups::visit`]: the lengths of its call.
    fresh: Vec<u32>,
}

/// What [`Groups::visit`] hands over: four items of length `n` each, or
/// one item (by index).
pub enum Visit {
    /// Four items of the same length.
    Four(usize, [usize; LANES]),
    /// One item.
    One(usize),
}

impl Groups {
    /// Visits the items `0..count`, item `i` of length `len(i)`: each item
    /// longer than [`MAX_GROUPED`], then for each length its groups of
    /// four, then its items left over one by one. Every item is visited
    /// once; the order is not the items' order (but the same for the same
    /// lengths).
    #[inline(always)]
    pub fn visit(&mut self, len: impl Fn(usize) -> usize, count: usize, f: impl FnMut(Visit)) {
        let mut fresh = std::mem::take(&mut self.fresh);
        fresh.clear();
        fresh.extend((0..count).map(|i| len(i) as u32));
        self.visit_lens(&fresh, f);
        self.fresh = fresh;
    }

    /// [`Groups::visit`] of the items `0..lens.len()`, item `i` of length
    /// `lens[i]`.
    #[inline(always)]
    pub fn visit_lens(&mut self, lens: &[u32], mut f: impl FnMut(Visit)) {
        if self.lens[..] != *lens {
            self.sort(lens);
        }
        for &local in &self.long {
            f(Visit::One(local as usize));
        }
        for (n, items) in self.by_len.iter().enumerate() {
            let mut four = items.chunks_exact(LANES);
            for group in &mut four {
                f(Visit::Four(n, std::array::from_fn(|l| group[l] as usize)));
            }
            for &local in four.remainder() {
                f(Visit::One(local as usize));
            }
        }
    }

    /// Sorts the items of lengths `lens` into the lists and keeps `lens`.
    #[inline(always)]
    fn sort(&mut self, lens: &[u32]) {
        self.by_len.resize_with(MAX_GROUPED + 1, Vec::new);
        self.by_len.iter_mut().for_each(Vec::clear);
        self.long.clear();
        for (local, &n) in lens.iter().enumerate() {
            match self.by_len.get_mut(n as usize) {
                Some(items) => items.push(local as u32),
                None => self.long.push(local as u32),
            }
        }
        self.lens.clear();
        self.lens.extend_from_slice(lens);
    }
}

/// A computation written once for any [`Lanes`] ([`dispatch`] runs it on
/// the path in use).
///
/// The AVX2 path is fast only where every lane operation is inlined into
/// the AVX2 function: a lane operation inside a closure handed to a
/// standard function (`std::array::from_fn`, `Iterator::map`) may stay in
/// that function, compiled without AVX, and call each intrinsic out of
/// line (same results, several times slower: it happened, and
/// `objdump -d` showed `call ..._mm256_mul_pd`). Kernels keep their lane
/// arithmetic in plain loops and `#[inline(always)]` functions; the
/// closures they pass around only load scalars.
pub trait Kernel {
    /// What it returns.
    type Output;
    /// The computation on instruction set `lanes`; it and what it calls
    /// should be `#[inline(always)]`, so that they are compiled inside the
    /// path's function, with its instruction set.
    fn run<L: Lanes>(self, lanes: L) -> Self::Output;
}

/// An instruction set the kernels run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    /// The target's baseline (SSE2 on x86-64, NEON on aarch64).
    Portable,
    /// AVX2 on x86-64 (four `f64` lanes per instruction).
    Avx2,
}

impl Path {
    /// Every path, slowest first.
    pub const ALL: [Path; 2] = [Path::Portable, Path::Avx2];

    /// The name `TISSUE_SIMD` takes (`portable`, `avx2`).
    pub fn name(self) -> &'static str {
        match self {
            Path::Portable => "portable",
            Path::Avx2 => "avx2",
        }
    }

    /// The path named `name` (see [`Path::name`]).
    pub fn from_name(name: &str) -> Option<Path> {
        Path::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether this CPU can run the path.
    pub fn is_available(self) -> bool {
        match self {
            Path::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Path::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Path::Avx2 => false,
        }
    }

    /// The paths this CPU can run, slowest first.
    pub fn available() -> Vec<Path> {
        Path::ALL.into_iter().filter(|p| p.is_available()).collect()
    }
}

/// The path in use: 0 until chosen, else 1 + its index in [`Path::ALL`].
static CHOSEN: AtomicU8 = AtomicU8::new(0);

/// The path the kernels take: the one [`force`]d, else the fastest this CPU
/// has (chosen on first use).
pub fn path() -> Path {
    match CHOSEN.load(Ordering::Relaxed) {
        0 => {
            let fastest = *Path::available().last().unwrap_or(&Path::Portable);
            CHOSEN.store(1 + fastest as u8, Ordering::Relaxed);
            fastest
        }
        i => Path::ALL[(i - 1) as usize],
    }
}

/// Makes every later kernel take `path` (for the whole process); refused,
/// naming what the CPU has, when it cannot run it.
pub fn force(path: Path) -> Result<(), String> {
    if !path.is_available() {
        let have: Vec<&str> = Path::available().iter().map(|p| p.name()).collect();
        return Err(format!(
            "this CPU cannot take the `{}` path; it has: {}",
            path.name(),
            have.join(", ")
        ));
    }
    CHOSEN.store(1 + path as u8, Ordering::Relaxed);
    Ok(())
}

/// Runs `kernel` compiled for the path in use.
#[inline(always)]
pub fn dispatch<K: Kernel>(kernel: K) -> K::Output {
    match path() {
        #[cfg(target_arch = "x86_64")]
        Path::Avx2 => avx2::run(kernel),
        _ => kernel.run(Portable),
    }
}

/// The AVX2 lanes: `__m256d` registers, four lanes per instruction. Every
/// `unsafe` block here calls an intrinsic whose one requirement is a CPU
/// with AVX; the token [`avx2::Avx2`] is made only by [`avx2::run`] after
/// [`path`] chose this path, which it does only when
/// `is_x86_feature_detected!("avx2")` says so (or [`force`] checked the
/// same). The reason for it: the vertex models' force pass in four lanes
/// per instruction instead of one (`benchmarks/results/speed.md`); the
/// compiler does not vectorise the portable lanes by itself (checked in
/// its assembly: scalar `vmulsd` and shuffles).
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::{Kernel, Lanes, LANES};
    use std::arch::x86_64::*;

    /// Proof that the CPU has AVX2 (made only in [`run`]).
    #[derive(Clone, Copy, Debug)]
    pub(super) struct Avx2(());

    /// `kernel` compiled with AVX2, on the [`Avx2`] lanes.
    #[inline(always)]
    pub(super) fn run<K: Kernel>(kernel: K) -> K::Output {
        debug_assert!(std::is_x86_feature_detected!("avx2"));
        // SAFETY: see the module: `dispatch` calls this only on the AVX2 path.
        unsafe { with_avx2(kernel) }
    }

    #[target_feature(enable = "avx2")]
    unsafe fn with_avx2<K: Kernel>(kernel: K) -> K::Output {
        kernel.run(Avx2(()))
    }

    // SAFETY (every block below): an `Avx2` exists only on a CPU with AVX2
    // (see the module), and these intrinsics need AVX.
    impl Lanes for Avx2 {
        type V = __m256d;
        #[inline(always)]
        fn splat(self, x: f64) -> __m256d {
            unsafe { _mm256_set1_pd(x) }
        }
        #[inline(always)]
        fn load(self, x: [f64; LANES]) -> __m256d {
            unsafe { _mm256_loadu_pd(x.as_ptr()) }
        }
        #[inline(always)]
        fn store(self, v: __m256d) -> [f64; LANES] {
            let mut x = [0.0; LANES];
            unsafe { _mm256_storeu_pd(x.as_mut_ptr(), v) };
            x
        }
        #[inline(always)]
        fn load_pairs(self, v: [crate::Vec2; LANES]) -> (__m256d, __m256d) {
            unsafe {
                let pair = |p: &crate::Vec2| _mm_set_pd(p.y, p.x);
                // [x0 y0 x1 y1] and [x2 y2 x3 y3] ...
                let a = _mm256_set_m128d(pair(&v[1]), pair(&v[0]));
                let b = _mm256_set_m128d(pair(&v[3]), pair(&v[2]));
                // ... [x0 x2 x1 x3] and [y0 y2 y1 y3], then in lane order.
                let x = _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpacklo_pd(a, b));
                let y = _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpackhi_pd(a, b));
                (x, y)
            }
        }
        #[inline(always)]
        fn store_pairs(self, x: __m256d, y: __m256d) -> [crate::Vec2; LANES] {
            unsafe {
                // [x0 x2 x1 x3] and [y0 y2 y1 y3] ...
                let x = _mm256_permute4x64_pd::<0b11_01_10_00>(x);
                let y = _mm256_permute4x64_pd::<0b11_01_10_00>(y);
                // ... [x0 y0 x1 y1] and [x2 y2 x3 y3].
                let (a, b) = (_mm256_unpacklo_pd(x, y), _mm256_unpackhi_pd(x, y));
                let mut out = [[0.0; 2]; LANES];
                _mm_storeu_pd(out[0].as_mut_ptr(), _mm256_castpd256_pd128(a));
                _mm_storeu_pd(out[1].as_mut_ptr(), _mm256_extractf128_pd::<1>(a));
                _mm_storeu_pd(out[2].as_mut_ptr(), _mm256_castpd256_pd128(b));
                _mm_storeu_pd(out[3].as_mut_ptr(), _mm256_extractf128_pd::<1>(b));
                super::each(|l| crate::Vec2::new(out[l][0], out[l][1]))
            }
        }
        #[inline(always)]
        fn add(self, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_add_pd(a, b) }
        }
        #[inline(always)]
        fn sub(self, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_sub_pd(a, b) }
        }
        #[inline(always)]
        fn mul(self, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_mul_pd(a, b) }
        }
        #[inline(always)]
        fn div(self, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_div_pd(a, b) }
        }
        #[inline(always)]
        fn sqrt(self, a: __m256d) -> __m256d {
            unsafe { _mm256_sqrt_pd(a) }
        }
        #[inline(always)]
        fn neg(self, a: __m256d) -> __m256d {
            unsafe { _mm256_xor_pd(a, _mm256_set1_pd(-0.0)) }
        }
        #[inline(always)]
        fn fold(self, d: __m256d, side: f64) -> __m256d {
            unsafe {
                let half = _mm256_set1_pd(0.5 * side);
                let minus_half = _mm256_xor_pd(half, _mm256_set1_pd(-0.0));
                let l = _mm256_set1_pd(side);
                // Ordered comparisons: false for NaN, as `>` and `<` are.
                let above = _mm256_cmp_pd::<_CMP_GT_OQ>(d, half);
                let below = _mm256_cmp_pd::<_CMP_LT_OQ>(d, minus_half);
                let folded = _mm256_blendv_pd(d, _mm256_add_pd(d, l), below);
                _mm256_blendv_pd(folded, _mm256_sub_pd(d, l), above)
            }
        }
        #[inline(always)]
        fn any_outside(self, a: __m256d, hi: __m256d) -> bool {
            unsafe {
                // Unordered negations: true for NaN, as `!(0 <= a < hi)` is.
                let below = _mm256_cmp_pd::<_CMP_NGE_UQ>(a, _mm256_setzero_pd());
                let above = _mm256_cmp_pd::<_CMP_NLT_UQ>(a, hi);
                _mm256_movemask_pd(_mm256_or_pd(below, above)) != 0
            }
        }
        #[inline(always)]
        fn lt_flag(self, a: __m256d, b: __m256d) -> __m256d {
            // Ordered: false for NaN, as `<` is; the mask keeps 1.0.
            unsafe { _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(a, b), _mm256_set1_pd(1.0)) }
        }
        #[inline(always)]
        fn le_flag(self, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_and_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(a, b), _mm256_set1_pd(1.0)) }
        }
    }
}

/// Asks the CPU to bring the cache line at `p` into its L2 cache
/// (`prefetcht1` on x86-64; nothing elsewhere, where stable Rust has no
/// prefetch instruction). A hint: it reads no value, changes none and
/// never faults, whatever `p` points to, so any pointer may be given (one
/// past an array's end included).
#[inline(always)]
pub(crate) fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    // SAFETY: `_mm_prefetch` is `unsafe` only as a function of the `sse`
    // target feature, which every x86-64 CPU has (the target's baseline);
    // the instruction dereferences nothing architecturally and cannot
    // fault, so no requirement on `p` exists. Measured reason for it: the
    // vertex models' scatter and fold-candidate passes at N = 100000 (see
    // `VertexMesh::scatter_chunks` and `VertexMesh::fold_candidates`).
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
        _mm_prefetch::<_MM_HINT_T1>(p.cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every path's lanes against the scalar operators, bit for bit, on
    /// values that include the fold's edges, signed zeros and NaN.
    #[test]
    fn every_path_is_the_scalar_arithmetic() {
        struct Ops([f64; LANES], [f64; LANES]);
        impl Kernel for Ops {
            type Output = Vec<[f64; LANES]>;
            fn run<L: Lanes>(self, l: L) -> Self::Output {
                let (a, b) = (F4::from_fn(l, |i| self.0[i]), F4::from_fn(l, |i| self.1[i]));
                [
                    a + b,
                    a - b,
                    a * b,
                    a / b,
                    a.sqrt(),
                    -a,
                    a.fold(10.0),
                    2.0 * a - b * 0.5,
                    a.lt_flag(b),
                    a.le_flag(b),
                    a.le_flag(a),
                ]
                .map(F4::to_array)
                .to_vec()
            }
        }
        let bx = crate::PeriodicBox::new(10.0, 6.0);
        let xs = [
            -7.0,
            -5.0,
            -4.999,
            0.0,
            -0.0,
            5.0,
            5.0001,
            9.0,
            f64::NAN,
            1e-300,
            3.0,
            -2.5,
        ];
        let ys = [
            3.0,
            -0.0,
            7.0,
            1e-3,
            2.0,
            -5.0,
            0.3,
            f64::INFINITY,
            1.0,
            3.0,
            0.0,
            1e300,
        ];
        for (a, b) in xs.chunks(LANES).zip(ys.chunks(LANES)) {
            let (a, b): ([f64; LANES], [f64; LANES]) =
                (a.try_into().unwrap(), b.try_into().unwrap());
            let scalar: Vec<[f64; LANES]> = vec![
                std::array::from_fn(|i| a[i] + b[i]),
                std::array::from_fn(|i| a[i] - b[i]),
                std::array::from_fn(|i| a[i] * b[i]),
                std::array::from_fn(|i| a[i] / b[i]),
                a.map(f64::sqrt),
                a.map(|x| -x),
                a.map(|x| bx.min_image(crate::Vec2::new(x, 0.0)).x),
                std::array::from_fn(|i| 2.0 * a[i] - b[i] * 0.5),
                std::array::from_fn(|i| f64::from(u8::from(a[i] < b[i]))),
                std::array::from_fn(|i| f64::from(u8::from(a[i] <= b[i]))),
                a.map(|x| f64::from(u8::from(x <= x))),
            ];
            let bits = |v: &[[f64; LANES]]| -> Vec<u64> {
                v.iter().flatten().map(|x| x.to_bits()).collect()
            };
            for p in Path::available() {
                force(p).unwrap();
                assert_eq!(bits(&dispatch(Ops(a, b))), bits(&scalar), "{p:?}");
            }
        }
    }

    /// `any_outside` on every path against the scalar test, lane by lane
    /// (each value alone in lane `l`, the other lanes inside), at the
    /// bounds, for signed zeros, NaN and infinities.
    #[test]
    fn every_path_tests_the_box_as_the_scalar_code() {
        struct Outside([f64; LANES], [f64; LANES]);
        impl Kernel for Outside {
            type Output = bool;
            fn run<L: Lanes>(self, l: L) -> bool {
                F4::from_fn(l, |i| self.0[i]).any_outside(F4::from_fn(l, |i| self.1[i]))
            }
        }
        let hi = [3.0, 2.0, 3.0, 2.0];
        let values = [
            0.0,
            -0.0,
            -1e-300,
            1e-300,
            1.0,
            2.0,
            1.9999999999999998,
            3.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in Path::available() {
            force(p).unwrap();
            assert!(!dispatch(Outside([0.5; LANES], hi)), "{p:?}");
            for l in 0..LANES {
                for &x in &values {
                    let mut a = [0.5; LANES];
                    a[l] = x;
                    let scalar = !(0.0..hi[l]).contains(&x);
                    assert_eq!(dispatch(Outside(a, hi)), scalar, "{p:?} lane {l}: {x}");
                }
            }
        }
    }

    /// What a visit hands over, in order.
    fn visits(run: impl FnOnce(&mut dyn FnMut(Visit))) -> Vec<(usize, Vec<usize>)> {
        let mut seen = Vec::new();
        run(&mut |v| match v {
            Visit::Four(n, items) => seen.push((n, items.to_vec())),
            Visit::One(i) => seen.push((usize::MAX, vec![i])),
        });
        seen
    }

    proptest::proptest! {
        /// Visits over a sequence of length lists (each the one before
        /// with a few entries changed, or the same), on one `Groups`
        /// that also serves visits of other lengths in between: every
        /// call hands over what a fresh `Groups` hands over for those
        /// lengths, in the same order, and every item once, in groups of
        /// its length. (Checked to fail when the lists are reused after
        /// a change of lengths.)
        #[test]
        fn kept_groups_are_fresh_groups(
            start in proptest::collection::vec(3u32..14, 0..40),
            edits in proptest::collection::vec(
                (proptest::collection::vec((0usize..40, 3u32..14), 0..3), proptest::bool::ANY),
                1..8,
            ),
        ) {
            let mut kept = Groups::default();
            let mut lens = start;
            for (changes, other_between) in edits {
                for (i, n) in changes {
                    if let Some(x) = lens.get_mut(i) {
                        *x = n;
                    }
                }
                let got = visits(|f| kept.visit_lens(&lens, f));
                let fresh = visits(|f| Groups::default().visit(|i| lens[i] as usize, lens.len(), f));
                proptest::prop_assert_eq!(&got, &fresh);
                let mut once: Vec<usize> = got.iter().flat_map(|(_, v)| v.clone()).collect();
                once.sort_unstable();
                proptest::prop_assert_eq!(once, (0..lens.len()).collect::<Vec<_>>());
                for (n, items) in &got {
                    if *n != usize::MAX {
                        proptest::prop_assert!(items.iter().all(|&i| lens[i] as usize == *n));
                    }
                }
                if other_between {
                    visits(|f| kept.visit(|i| lens[i] as usize + 1, lens.len(), f));
                }
            }
        }
    }

    #[test]
    fn names_round_trip_and_portable_is_always_there() {
        for p in Path::ALL {
            assert_eq!(Path::from_name(p.name()), Some(p));
        }
        assert!(Path::available().contains(&Path::Portable));
        assert_eq!(Path::from_name("sse9"), None);
    }
}
