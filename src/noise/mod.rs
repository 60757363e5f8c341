//! Counter-based random numbers: every random number is a pure function of
//! (seed, step, stable id, purpose), as in HOOMD-blue's `RandomNumbers.h`.
//!
//! The generator is Philox4x32-10 (Salmon et al., SC'11, "Parallel random
//! numbers: as easy as 1, 2, 3"), checked against the Random123 known-answer
//! vectors. Because no generator state is carried from one draw to the next,
//! results do not depend on the number of threads, on the order in which cells
//! are visited, or on where a run was resumed.

use rand::RngCore;
use tissue_models::Vec2;

mod ziggurat;

/// What a stream of random numbers is for; part of the counter, so two
/// purposes never share numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Purpose {
    /// Initial cell centres (id = cell index).
    InitialCentre = 1,
    /// Initial polarity angles (id = cell tag).
    InitialPolarity = 2,
    /// Rotational diffusion of polarities (id = cell tag).
    PolarityNoise = 3,
    /// Seeds of replicas (id = replica index).
    ReplicaSeed = 4,
    /// Thermal noise on degrees of freedom (id = their index).
    ThermalNoise = 5,
    /// Brownian-bridge splitting of a step's polarity increments (id =
    /// 2 x cell tag + 2; the step counter holds step x 1024 + substep).
    PolarityBridge = 6,
    /// Choice of the tracer cells (id 0; the step counter is unused).
    Tracers = 7,
    /// Waiting time before cell-cycling event `step` (id 0): the schedule,
    /// identical for every model with the same seed.
    CycleTime = 8,
    /// Cells and division choices of cell-cycling event `step` (id = draw).
    CycleChoice = 9,
    /// Brownian-bridge splitting of a step's thermal increments (id = 2 x
    /// degree of freedom + axis; the step counter holds step x 1024 +
    /// substep). Until it had its own purpose it shared `PolarityBridge`'s,
    /// and the x-bridge of degree of freedom t + 1 drew the numbers of the
    /// polarity bridge of tag t.
    ThermalBridge = 10,
}

/// The counter increment from one block of a stream to the next: the top
/// byte of `ctr[1]` counts blocks within the stream.
const BLOCK_STEP: u32 = 1 << 24;

const M0: u32 = 0xD251_1F53;
const M1: u32 = 0xCD9E_8D57;
const W0: u32 = 0x9E37_79B9;
const W1: u32 = 0xBB67_AE85;

/// The Philox4x32-10 bijection of a 128-bit counter under a 64-bit key.
/// Always inlined, like the stream methods below, because the generic
/// samplers of `rand_distr` call them (plain `#[inline]` made stream draws
/// several times slower: `benchmarks/results/speed.md`).
#[inline(always)]
pub fn philox4x32_10(ctr: [u32; 4], key: [u32; 2]) -> [u32; 4] {
    let mul_hi_lo = |c: u32, m: u32| {
        let p = u64::from(c) * u64::from(m);
        (p as u32, (p >> 32) as u32)
    };
    philox_rounds(ctr, key, [M0, M1], mul_hi_lo, |a, b, k| a ^ b ^ k)
}

/// The ten rounds of Philox4x32-10 on the four words of a counter, each
/// word `V` one counter's (`u32`) or a register of several counters'
/// (SSE2, AVX2); `mul_hi_lo(c, m)` is the low and high words of the 64-bit
/// products, `xor(a, b, k)` is `a ^ b ^ k` with `k` in every lane. One
/// round function for every width, so the widths compute the same numbers.
#[inline(always)]
fn philox_rounds<V: Copy>(
    mut c: [V; 4],
    key: [u32; 2],
    m: [V; 2],
    mul_hi_lo: impl Fn(V, V) -> (V, V),
    xor: impl Fn(V, V, u32) -> V,
) -> [V; 4] {
    let (mut k0, mut k1) = (key[0], key[1]);
    for round in 0..10 {
        if round > 0 {
            k0 = k0.wrapping_add(W0);
            k1 = k1.wrapping_add(W1);
        }
        let (lo0, hi0) = mul_hi_lo(c[0], m[0]);
        let (lo1, hi1) = mul_hi_lo(c[2], m[1]);
        c = [xor(hi1, c[1], k0), lo1, xor(hi0, c[3], k1), lo0];
    }
    c
}

/// Streams whose first blocks [`first_normals`] computes together.
pub const LANES: usize = 16;

/// [`philox4x32_10`] of `LANES` counters under one key, stored word-major
/// (`ctr[w][l]` = word `w` of counter `l`); lane `l` of the result is
/// exactly `philox4x32_10` of counter `l` (`lanes_are_the_single_streams`).
/// On x86-64 the sixteen lanes run in two AVX2 registers per word (two
/// independent chains, so that one multiplication's latency hides behind
/// the other's) where the CPU has AVX2 (the kernels' path,
/// [`tissue_models::lanes::path`]), else four at a time in SSE2 registers;
/// elsewhere one after the other.
#[inline(always)]
#[allow(unsafe_code)]
fn philox4x32_10_lanes(ctr: [[u32; LANES]; 4], key: [u32; 2]) -> [[u32; LANES]; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        use tissue_models::lanes::{path, Path};
        if path() == Path::Avx2 {
            // SAFETY: the one requirement of `avx2::philox` is a CPU with
            // AVX2, which `path()` returns only where
            // `is_x86_feature_detected!("avx2")` said so. The reason for
            // it: sixteen lanes in flight cut the noise's share of a
            // thermal step by half (`benchmarks/results/speed.md`).
            return unsafe { avx2::philox(ctr, key) };
        }
        let mut out = [[0u32; LANES]; 4];
        for quarter in 0..LANES / 4 {
            let part: [[u32; 4]; 4] =
                std::array::from_fn(|w| std::array::from_fn(|l| ctr[w][4 * quarter + l]));
            // SAFETY: the only requirement of `sse2::philox` is the SSE2
            // instruction set, part of the x86-64 baseline. The reason for
            // it: four lanes in SSE2 take fewer instructions than one block
            // at a time or four scalar lanes, which the compiler does not
            // vectorise (callgrind counts in `benchmarks/results/speed.md`).
            let blocks = unsafe { sse2::philox(part, key) };
            for (o, b) in out.iter_mut().zip(blocks) {
                o[4 * quarter..4 * quarter + 4].copy_from_slice(&b);
            }
        }
        out
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let blocks: [[u32; 4]; LANES] =
            std::array::from_fn(|l| philox4x32_10(std::array::from_fn(|w| ctr[w][l]), key));
        std::array::from_fn(|w| std::array::from_fn(|l| blocks[l][w]))
    }
}

/// The first blocks of `LANES` streams and the standard normals the
/// ziggurat's common case reads from their first `P` word pairs
/// ([`first_normals`]).
pub struct FirstNormals<const P: usize> {
    /// `normal[p][l]`: the deviate of words `2p` and `2p + 1` of lane `l`'s
    /// first block, where bit `l` of `common[p]` is set (else not a
    /// deviate: that lane's come from its stream, [`FirstNormals::block`]).
    pub normal: [[f64; LANES]; P],
    /// Bit `l` of `common[p]`: the common case takes deviate `p` of lane `l`.
    common: [u32; P],
    /// The blocks, word-major (`blocks[w][l]`).
    blocks: [[u32; LANES]; 4],
    /// The streams' seed, step, ids and purpose ([`FirstNormals::stream`]).
    seed: u64,
    step: u64,
    ids: [u64; LANES],
    purpose: Purpose,
}

impl<const P: usize> FirstNormals<P> {
    /// The lanes below `n`, in order, where some of the `P` deviates is
    /// not in `normal` (about one in 40 for `P = 2`): all of theirs are to
    /// be drawn from their streams, which give the ones taken here again,
    /// bit for bit.
    #[inline(always)]
    pub fn uncommon(&self, n: usize) -> impl Iterator<Item = usize> {
        let all = self.common.iter().fold(u32::MAX, |m, c| m & c);
        let below = if n >= 32 { u32::MAX } else { (1 << n) - 1 };
        let mut left = !all & below;
        std::iter::from_fn(move || {
            (left != 0).then(|| {
                let l = left.trailing_zeros() as usize;
                left &= left - 1;
                l
            })
        })
    }

    /// Lane `l`'s stream past its first block (for the deviates of an
    /// [`FirstNormals::uncommon`] lane): the stream [`Stream::new`] makes
    /// for its id, without computing the first block again.
    #[inline(always)]
    pub fn stream(&self, l: usize) -> Stream {
        let (seed, step, id, purpose) = (self.seed, self.step, self.ids[l], self.purpose);
        Stream::after_first_block(seed, step, id, purpose, self.block(l))
    }

    /// Lane `l`'s first block.
    #[inline(always)]
    fn block(&self, l: usize) -> [u32; 4] {
        std::array::from_fn(|w| self.blocks[w][l])
    }
}

/// [`Stream::counter`] of every `(step, ids[l], purpose)`, word-major
/// (`words[w][l]`), each word built for all lanes at once (a loop the
/// compiler turns into vector packs; the counters one by one and their
/// transposition took about a third of the instructions of a Philox call
/// of sixteen lanes: `benchmarks/results/speed.md`, session 24).
#[inline(always)]
fn counter_words(step: u64, ids: [u64; LANES], purpose: Purpose) -> [[u32; LANES]; 4] {
    let tag = u32::from(purpose as u8) << 16;
    [
        ids.map(|id| id as u32),
        ids.map(|id| ((id >> 32) as u32 & 0xFFFF) | tag),
        [step as u32; LANES],
        [(step >> 32) as u32; LANES],
    ]
}

/// The first blocks of the streams `(seed, step, ids[l], purpose)`,
/// computed together (lane `l` is the first block of [`Stream::new`]'s
/// stream for `ids[l]`), and the common-case deviates of their first `P`
/// word pairs (at most 2: a block has four words), four lanes at a time in
/// AVX2 registers on that kernel path: bit for bit what
/// [`standard_normal`] draws first from each stream where it takes the
/// common case (`first_normals_are_the_streams`).
#[inline(always)]
pub fn first_normals<const P: usize>(
    seed: u64,
    step: u64,
    ids: [u64; LANES],
    purpose: Purpose,
) -> FirstNormals<P> {
    const { assert!(P <= 2, "a block holds two word pairs") };
    let words = counter_words(step, ids, purpose);
    let blocks = philox4x32_10_lanes(words, Stream::key(seed));
    let mut normal = [[0.0; LANES]; P];
    let mut common = [0; P];
    for p in 0..P {
        (normal[p], common[p]) = common_normals(&blocks[2 * p], &blocks[2 * p + 1]);
    }
    FirstNormals {
        normal,
        common,
        blocks,
        seed,
        step,
        ids,
        purpose,
    }
}

/// `ds[l] += amplitude * (x_l, y_l)` for every `l < ds.len()` (at most
/// `LANES`), `x_l` and `y_l` the first two standard normals of the stream
/// `(seed, step, first_id + l, purpose)` as [`standard_normal`] draws
/// them: bit for bit `*d += amplitude * Vec2::new(x, y)` with the stream's
/// draws (`normal_pairs_are_the_streams`). A full group on the AVX2 path
/// takes the counters, the blocks, the common case and the sums in
/// registers; lanes the common case does not take, and every lane
/// elsewhere, go through [`first_normals`] and the streams.
#[inline(always)]
#[allow(unsafe_code)]
pub fn add_normal_pairs(
    seed: u64,
    step: u64,
    first_id: u64,
    purpose: Purpose,
    amplitude: f64,
    ds: &mut [Vec2],
) {
    let ids = std::array::from_fn(|l| first_id + l as u64);
    #[cfg(target_arch = "x86_64")]
    if let (tissue_models::lanes::Path::Avx2, Ok(ds), Some(_)) = (
        tissue_models::lanes::path(),
        <&mut [Vec2; LANES]>::try_from(&mut *ds),
        (first_id as u32).checked_add(LANES as u32 - 1),
    ) {
        let mut blocks = [[0; LANES]; 4];
        // SAFETY: the one requirement of `avx2::add_consecutive_pairs` is
        // a CPU with AVX2, which `path()` returns only where
        // `is_x86_feature_detected!("avx2")` said so; its counters are
        // those of `ids`, the low words not carrying (checked above). The
        // reason: the deviates and sums in registers, without the blocks'
        // round trip through `FirstNormals`, cut the thermal step by 6-10%
        // (N = 3000, `benchmarks/results/speed.md`, session 24), the
        // counters and blocks in registers too by a further 3-4% (session
        // 25).
        let common = unsafe {
            let ctr = Stream::counter(step, first_id, purpose);
            avx2::add_consecutive_pairs(ctr, Stream::key(seed), amplitude, ds, &mut blocks)
        };
        const ALL: u32 = u32::MAX >> (32 - LANES);
        let mut left = !common & ALL;
        while left != 0 {
            let l = left.trailing_zeros() as usize;
            left &= left - 1;
            let block = std::array::from_fn(|w| blocks[w][l]);
            let mut s = Stream::after_first_block(seed, step, ids[l], purpose, block);
            let (x, y) = (standard_normal(&mut s), standard_normal(&mut s));
            ds[l] += amplitude * Vec2::new(x, y);
        }
        return;
    }
    let normals = first_normals::<2>(seed, step, ids, purpose);
    // Both normals from the first block where the ziggurat's common case
    // takes them, else from the stream itself (the same deviates).
    let [mut x, mut y] = normals.normal;
    for l in normals.uncommon(ds.len()) {
        let mut s = normals.stream(l);
        x[l] = standard_normal(&mut s);
        y[l] = standard_normal(&mut s);
    }
    for ((d, x), y) in ds.iter_mut().zip(x).zip(y) {
        *d += amplitude * Vec2::new(x, y);
    }
}

/// [`ziggurat::fast_normal`] of the bits `lo[l] | hi[l] << 32` of every
/// lane: the deviates and, in bit `l`, whether the fast test took lane
/// `l`'s (entries it did not take are unspecified).
#[inline(always)]
#[allow(unsafe_code)]
fn common_normals(lo: &[u32; LANES], hi: &[u32; LANES]) -> ([f64; LANES], u32) {
    #[cfg(target_arch = "x86_64")]
    if tissue_models::lanes::path() == tissue_models::lanes::Path::Avx2 {
        // SAFETY: the one requirement of `avx2::common_normals` is a CPU
        // with AVX2, which `path()` returns only where
        // `is_x86_feature_detected!("avx2")` said so. The reason for it:
        // the scalar test below takes 19 M more of a thermal step's 222 M
        // instructions (N = 3000, 100 steps: `benchmarks/results/speed.md`,
        // session 22, which also says the wall clock did not show it).
        return unsafe { avx2::common_normals(lo, hi) };
    }
    let mut x = [0.0; LANES];
    let mut taken = 0;
    for (l, x) in x.iter_mut().enumerate() {
        if let Some(v) = ziggurat::fast_normal(u64::from(lo[l]) | (u64::from(hi[l]) << 32)) {
            *x = v;
            taken |= 1 << l;
        }
    }
    (x, taken)
}

/// The noise's AVX2 kernels: Philox4x32-10 on sixteen counters (two
/// registers of eight per counter word, lane `l` = counter `l`), the
/// ziggurat's common case four lanes at a time, and the thermal sums of a
/// full group of consecutive streams, from their counters to the sums
/// without leaving the registers.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{philox_rounds, ziggurat::ZIG_NORM_X, Vec2, LANES, M0, M1};
    use std::arch::x86_64::*;

    /// A counter word of the sixteen lanes: lanes 0-7 and 8-15.
    type Word = [__m256i; 2];

    /// The Philox rounds; see [`super::philox4x32_10`] for one counter.
    /// Each word is two registers of eight lanes, two chains in flight.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn rounds(ctr: [Word; 4], key: [u32; 2]) -> [Word; 4] {
        let m = [M0, M1].map(|m| [_mm256_set1_epi32(m as i32); 2]);
        let xor = |a: Word, b: Word, k: u32| {
            let k = _mm256_set1_epi32(k as i32);
            [
                _mm256_xor_si256(_mm256_xor_si256(a[0], b[0]), k),
                _mm256_xor_si256(_mm256_xor_si256(a[1], b[1]), k),
            ]
        };
        let mul = |c: Word, m: Word| {
            let ((lo0, hi0), (lo1, hi1)) = (mul_hi_lo(c[0], m[0]), mul_hi_lo(c[1], m[1]));
            ([lo0, lo1], [hi0, hi1])
        };
        philox_rounds(ctr, key, m, mul, xor)
    }

    /// [`rounds`] of counters stored word-major (`ctr[w][l]`), the blocks
    /// stored so too.
    #[target_feature(enable = "avx2")]
    pub(super) fn philox(ctr: [[u32; LANES]; 4], key: [u32; 2]) -> [[u32; LANES]; 4] {
        let load = |w: [u32; LANES]| {
            let w = w.map(|x| x as i32);
            [
                _mm256_set_epi32(w[7], w[6], w[5], w[4], w[3], w[2], w[1], w[0]),
                _mm256_set_epi32(w[15], w[14], w[13], w[12], w[11], w[10], w[9], w[8]),
            ]
        };
        let mut blocks = [[0; LANES]; 4];
        store_blocks(rounds(ctr.map(load), key), &mut blocks);
        blocks
    }

    /// The blocks of [`rounds`] word-major into `blocks` (`blocks[w][l]`).
    #[inline]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    fn store_blocks(words: [Word; 4], blocks: &mut [[u32; LANES]; 4]) {
        for (b, w) in blocks.iter_mut().zip(words) {
            // SAFETY: two unaligned 32-byte stores into the 64 bytes of `b`.
            unsafe {
                _mm256_storeu_si256(b.as_mut_ptr().cast(), w[0]);
                _mm256_storeu_si256(b.as_mut_ptr().add(8).cast(), w[1]);
            }
        }
    }

    /// `ds[l] += amplitude * (x_l, y_l)` for the lanes `l` of the streams
    /// whose first counter is `ctr` plus `l` in its low word (consecutive
    /// ids without a carry into the next word) and whose two deviates
    /// (`x_l` from words 0 and 1 of block `l`, `y_l` from words 2 and 3)
    /// the ziggurat's common case takes, as the scalar
    /// `*d += amplitude * Vec2::new(x, y)` computes it (a product, then a
    /// sum, each correctly rounded); returns the mask of those lanes and
    /// leaves the others' entries of `ds` as they are. The blocks, which
    /// the other lanes draw from, go to `blocks`. Counters, blocks,
    /// deviates and sums stay in registers: built in memory and handed from
    /// one kernel to the next, the same work took 1217 instructions per
    /// group of a thermal step instead of 1099 (`benchmarks/results/speed.md`,
    /// session 25).
    #[inline]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    pub(super) fn add_consecutive_pairs(
        ctr: [u32; 4],
        key: [u32; 2],
        amplitude: f64,
        ds: &mut [Vec2; LANES],
        blocks: &mut [[u32; LANES]; 4],
    ) -> u32 {
        let splat = |w: u32| [_mm256_set1_epi32(w as i32); 2];
        let first = _mm256_set1_epi32(ctr[0] as i32);
        let ids = [
            _mm256_add_epi32(first, _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)),
            _mm256_add_epi32(first, _mm256_setr_epi32(8, 9, 10, 11, 12, 13, 14, 15)),
        ];
        let words = rounds([ids, splat(ctr[1]), splat(ctr[2]), splat(ctr[3])], key);
        store_blocks(words, blocks);
        let amp = _mm256_set1_pd(amplitude);
        let d = ds.as_mut_ptr().cast::<f64>();
        let mut both = 0;
        // The bits of x and y by halves (lanes 0-7, 8-15) and quarters.
        let halves = |lo: Word, hi: Word| [bits(lo[0], hi[0]), bits(lo[1], hi[1])];
        let (x, y) = (halves(words[0], words[1]), halves(words[2], words[3]));
        for (half, (x, y)) in x.into_iter().zip(y).enumerate() {
            for (q, (x, y)) in x.into_iter().zip(y).enumerate() {
                let l = 8 * half + 4 * q;
                let (vx, okx) = fast_normals(x, &blocks[0][l..l + 4]);
                let (vy, oky) = fast_normals(y, &blocks[2][l..l + 4]);
                let ok = _mm256_and_pd(okx, oky);
                // (x0 y0 | x2 y2) and (x1 y1 | x3 y3), then points 0, 1 and
                // 2, 3; the mask likewise.
                let (ax, ay) = (_mm256_mul_pd(amp, vx), _mm256_mul_pd(amp, vy));
                let (lo, hi) = (_mm256_unpacklo_pd(ax, ay), _mm256_unpackhi_pd(ax, ay));
                let (mlo, mhi) = (_mm256_unpacklo_pd(ok, ok), _mm256_unpackhi_pd(ok, ok));
                let pairs = [
                    (
                        _mm256_permute2f128_pd::<0x20>(lo, hi),
                        _mm256_permute2f128_pd::<0x20>(mlo, mhi),
                    ),
                    (
                        _mm256_permute2f128_pd::<0x31>(lo, hi),
                        _mm256_permute2f128_pd::<0x31>(mlo, mhi),
                    ),
                ];
                for (h, (pair, mask)) in pairs.into_iter().enumerate() {
                    // SAFETY: points l + 2h and l + 2h + 1 < LANES of `ds`
                    // are the four f64 at 2 (l + 2h)..2 (l + 2h) + 4 (a
                    // `Vec2` is two f64, x then y).
                    unsafe {
                        let at = d.add(2 * (l + 2 * h));
                        let old = _mm256_loadu_pd(at);
                        let new = _mm256_add_pd(old, pair);
                        _mm256_storeu_pd(at, _mm256_blendv_pd(old, new, mask));
                    }
                }
                both |= (_mm256_movemask_pd(ok) as u32) << l;
            }
        }
        both
    }

    /// The 64-bit words `lo[l] | hi[l] << 32` of the eight lanes of `lo`
    /// and `hi`, lanes 0-3 and 4-7: the 64-bit pairs of lanes put in the
    /// order (0, 1), (4, 5), (2, 3), (6, 7), so that the unpacks within
    /// each half of the register give the lanes in order.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn bits(lo: __m256i, hi: __m256i) -> [__m256i; 2] {
        let lo = _mm256_permute4x64_epi64::<0b11_01_10_00>(lo);
        let hi = _mm256_permute4x64_epi64::<0b11_01_10_00>(hi);
        [_mm256_unpacklo_epi32(lo, hi), _mm256_unpackhi_epi32(lo, hi)]
    }

    /// [`super::ziggurat::fast_normal`] of the four lanes of `bits`
    /// (`layers[l]`: lane `l`'s low word, whose low byte is its layer),
    /// as the deviates and the mask of the lanes the test took: each lane's
    /// layer edge and the next one read from the table as one pair (two
    /// adjacent entries, one 16-byte load) and sorted into an edges and a
    /// nexts register, `u` from the top 52 bits as there, the product and
    /// the test in `f64` lanes (correctly rounded, so bit for bit the
    /// scalar ones). The pairs' loads replaced two gathers per four lanes,
    /// which took about a tenth of a thermal step on this machine's cores
    /// (`benchmarks/results/speed.md`, session 24).
    #[inline]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    fn fast_normals(bits: __m256i, layers: &[u32]) -> (__m256d, __m256d) {
        let table = ZIG_NORM_X.as_ptr();
        // (x_i, x_{i+1}) of lane l's layer i.
        // SAFETY: the layers are 0..=255 and the table has 257 entries, so
        // each pair (entries i and i + 1) lies inside it.
        let pair = |l: usize| unsafe { _mm_loadu_pd(table.add((layers[l] & 0xff) as usize)) };
        let (p02, p13) = (
            _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(pair(0)), pair(2)),
            _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(pair(1)), pair(3)),
        );
        let (edge, next) = (_mm256_unpacklo_pd(p02, p13), _mm256_unpackhi_pd(p02, p13));
        let exponent = _mm256_set1_epi64x((1023 + 1) << 52);
        let u = _mm256_sub_pd(
            _mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64::<12>(bits), exponent)),
            _mm256_set1_pd(3.0),
        );
        let v = _mm256_mul_pd(u, edge);
        let ok = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_andnot_pd(_mm256_set1_pd(-0.0), v), next);
        (v, ok)
    }

    /// [`fast_normals`] of `lo[l] | hi[l] << 32` in every lane: the
    /// deviates and, in bit `l`, whether the fast test took lane `l`'s.
    #[inline]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    pub(super) fn common_normals(lo: &[u32; LANES], hi: &[u32; LANES]) -> ([f64; LANES], u32) {
        let mut x = [0.0; LANES];
        let mut taken = 0;
        for q in 0..LANES / 4 {
            let wide = |w: &[u32; LANES]| {
                let w = &w[4 * q..4 * q + 4];
                _mm256_set_epi64x(
                    i64::from(w[3]),
                    i64::from(w[2]),
                    i64::from(w[1]),
                    i64::from(w[0]),
                )
            };
            let bits = _mm256_or_si256(wide(lo), _mm256_slli_epi64::<32>(wide(hi)));
            let (v, ok) = fast_normals(bits, &lo[4 * q..4 * q + 4]);
            // SAFETY: four f64 stores at 4q..4q + 4 < LANES of `x`.
            unsafe { _mm256_storeu_pd(x.as_mut_ptr().add(4 * q), v) };
            taken |= (_mm256_movemask_pd(ok) as u32) << (4 * q);
        }
        (x, taken)
    }

    /// Lane-wise 32 x 32 -> 64-bit products of `c` and `m`, as (low words,
    /// high words), lanes in place.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn mul_hi_lo(c: __m256i, m: __m256i) -> (__m256i, __m256i) {
        let even = _mm256_mul_epu32(c, m); // lo0 hi0 lo2 hi2 | lo4 hi4 lo6 hi6
        let odd = _mm256_mul_epu32(_mm256_srli_epi64::<32>(c), m); // lo1 hi1 ... lo7 hi7
        let lo = _mm256_blend_epi32::<0b1010_1010>(even, _mm256_slli_epi64::<32>(odd));
        let hi = _mm256_blend_epi32::<0b1010_1010>(_mm256_srli_epi64::<32>(even), odd);
        (lo, hi)
    }
}

/// Philox4x32-10 on four counters at once in SSE2 registers: one register
/// per counter word, lane `l` = counter `l`. The compiler does not find this
/// vectorisation by itself (checked in its assembly: scalar `mul` only).
#[cfg(target_arch = "x86_64")]
mod sse2 {
    use super::{philox_rounds, M0, M1};
    use std::arch::x86_64::{
        __m128i, _mm_cvtsi128_si32, _mm_mul_epu32, _mm_set1_epi32, _mm_set_epi32,
        _mm_shuffle_epi32, _mm_srli_epi64, _mm_unpackhi_epi32, _mm_unpackhi_epi64,
        _mm_unpacklo_epi32, _mm_unpacklo_epi64, _mm_xor_si128,
    };

    /// The Philox rounds; see [`super::philox4x32_10`] for one counter.
    #[inline]
    #[target_feature(enable = "sse2")]
    pub(super) fn philox(ctr: [[u32; 4]; 4], key: [u32; 2]) -> [[u32; 4]; 4] {
        let load = |w: [u32; 4]| _mm_set_epi32(w[3] as i32, w[2] as i32, w[1] as i32, w[0] as i32);
        let m = [M0, M1].map(|m| _mm_set1_epi32(m as i32));
        let xor = |a, b, k: u32| _mm_xor_si128(_mm_xor_si128(a, b), _mm_set1_epi32(k as i32));
        let [c0, c1, c2, c3] = philox_rounds(ctr.map(load), key, m, |c, m| mul_hi_lo(c, m), xor);
        [words(c0), words(c1), words(c2), words(c3)]
    }

    /// Lane-wise 32 x 32 -> 64-bit products of `c` and `m`, as (low words,
    /// high words).
    #[inline]
    #[target_feature(enable = "sse2")]
    fn mul_hi_lo(c: __m128i, m: __m128i) -> (__m128i, __m128i) {
        let even = _mm_mul_epu32(c, m); // lo0 hi0 lo2 hi2
        let odd = _mm_mul_epu32(_mm_srli_epi64::<32>(c), m); // lo1 hi1 lo3 hi3
        let a = _mm_unpacklo_epi32(even, odd); // lo0 lo1 hi0 hi1
        let b = _mm_unpackhi_epi32(even, odd); // lo2 lo3 hi2 hi3
        (_mm_unpacklo_epi64(a, b), _mm_unpackhi_epi64(a, b))
    }

    /// The four lanes of `v`.
    #[inline]
    #[target_feature(enable = "sse2")]
    fn words(v: __m128i) -> [u32; 4] {
        [
            _mm_cvtsi128_si32(v) as u32,
            _mm_cvtsi128_si32(_mm_shuffle_epi32::<1>(v)) as u32,
            _mm_cvtsi128_si32(_mm_shuffle_epi32::<2>(v)) as u32,
            _mm_cvtsi128_si32(_mm_shuffle_epi32::<3>(v)) as u32,
        ]
    }
}

/// A short stream of random numbers for one (seed, step, id, purpose),
/// usable with any `rand` distribution. It yields 256 blocks of 128 bits
/// (enough for hundreds of normal deviates); a stream is meant for a handful
/// of draws.
#[derive(Clone, Debug)]
pub struct Stream {
    key: [u32; 2],
    ctr: [u32; 4],
    block: [u32; 4],
    used: usize,
}

impl Stream {
    /// The stream for `(seed, step, id, purpose)`; `id` up to 2^48.
    #[inline]
    pub fn new(seed: u64, step: u64, id: u64, purpose: Purpose) -> Self {
        Self {
            key: Self::key(seed),
            ctr: Self::counter(step, id, purpose),
            block: [0; 4],
            used: 4,
        }
    }

    /// The stream `(seed, step, id, purpose)` as [`Stream::new`] makes it,
    /// given its first block (from [`first_normals`]) so as not to compute
    /// it again.
    #[inline]
    fn after_first_block(seed: u64, step: u64, id: u64, purpose: Purpose, block: [u32; 4]) -> Self {
        let mut ctr = Self::counter(step, id, purpose);
        ctr[1] = ctr[1].wrapping_add(BLOCK_STEP);
        Self {
            key: Self::key(seed),
            ctr,
            block,
            used: 0,
        }
    }

    /// The Philox key of `seed`.
    #[inline]
    fn key(seed: u64) -> [u32; 2] {
        [seed as u32, (seed >> 32) as u32]
    }

    /// The first counter of the stream `(step, id, purpose)`.
    #[inline]
    fn counter(step: u64, id: u64, purpose: Purpose) -> [u32; 4] {
        [
            id as u32,
            ((id >> 32) as u32 & 0xFFFF) | (u32::from(purpose as u8) << 16),
            step as u32,
            (step >> 32) as u32,
        ]
    }

    #[inline(always)]
    fn refill(&mut self) {
        self.block = philox4x32_10(self.ctr, self.key);
        self.ctr[1] = self.ctr[1].wrapping_add(BLOCK_STEP);
        self.used = 0;
    }
}

impl RngCore for Stream {
    #[inline(always)]
    fn next_u32(&mut self) -> u32 {
        if self.used == 4 {
            self.refill();
        }
        self.used += 1;
        self.block[self.used - 1]
    }

    #[inline(always)]
    fn next_u64(&mut self) -> u64 {
        if self.used > 2 {
            self.refill();
        }
        let v = u64::from(self.block[self.used]) | (u64::from(self.block[self.used + 1]) << 32);
        self.used += 2;
        v
    }

    fn fill_bytes(&mut self, dest: &mut [u8]) {
        for chunk in dest.chunks_mut(4) {
            let w = self.next_u32().to_le_bytes();
            chunk.copy_from_slice(&w[..chunk.len()]);
        }
    }
}

/// A standard normal deviate from `stream` (rand_distr's ziggurat): the
/// common case read directly from the stream's block ([`ziggurat`]), the
/// others by the sampler from the same state, so the deviate and the state
/// after it are the sampler's, bit for bit. Inlined into the noise loops;
/// the sampler, one draw in 80, stays out of line.
#[inline(always)]
pub fn standard_normal(stream: &mut Stream) -> f64 {
    // `next_u64` without a refill reads these two words.
    if stream.used <= 2 {
        let bits =
            u64::from(stream.block[stream.used]) | (u64::from(stream.block[stream.used + 1]) << 32);
        if let Some(x) = ziggurat::fast_normal(bits) {
            stream.used += 2;
            return x;
        }
    }
    sampled_normal(stream)
}

/// `rand_distr`'s standard normal sampler on `stream`.
#[cold]
#[inline(never)]
fn sampled_normal(stream: &mut Stream) -> f64 {
    use rand_distr::Distribution;
    rand_distr::StandardNormal.sample(stream)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Known-answer vectors of Random123 (`kat_vectors`, philox4x32 10).
    #[test]
    fn philox_known_answers() {
        assert_eq!(
            philox4x32_10([0; 4], [0; 2]),
            [0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8]
        );
        assert_eq!(
            philox4x32_10([u32::MAX; 4], [u32::MAX; 2]),
            [0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd]
        );
        assert_eq!(
            philox4x32_10(
                [0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344],
                [0xa4093822, 0x299f31d0]
            ),
            [0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1]
        );
    }

    #[test]
    fn streams_differ_by_every_key_part() {
        let first = |s, t, i, p| Stream::new(s, t, i, p).next_u64();
        let base = first(1, 2, 3, Purpose::PolarityNoise);
        assert_ne!(base, first(2, 2, 3, Purpose::PolarityNoise));
        assert_ne!(base, first(1, 3, 3, Purpose::PolarityNoise));
        assert_ne!(base, first(1, 2, 4, Purpose::PolarityNoise));
        assert_ne!(base, first(1, 2, 3, Purpose::InitialPolarity));
        assert_eq!(base, first(1, 2, 3, Purpose::PolarityNoise));
    }

    /// Every lane of `first_normals` starts the stream `Stream::new` makes,
    /// and `after_first_block` continues it, past
    /// its first block too, on every kernel path (AVX2's two registers of
    /// eight lanes, SSE2's four at a time, or one by one).
    #[test]
    fn lanes_are_the_single_streams() {
        let ids = [
            3,
            1 << 40,
            17,
            3,
            0,
            u32::MAX as u64,
            (1 << 48) - 1,
            99,
            5,
            6,
            7,
            8,
            9,
            10,
            1 << 33,
            12,
        ];
        for path in tissue_models::lanes::Path::available() {
            tissue_models::lanes::force(path).unwrap();
            let first = first_normals::<2>(11, 5, ids, Purpose::ThermalNoise);
            let mut lanes: Vec<Stream> = (0..LANES).map(|l| first.stream(l)).collect();
            for (l, &id) in ids.iter().enumerate() {
                let mut single = Stream::new(11, 5, id, Purpose::ThermalNoise);
                for _ in 0..20 {
                    assert_eq!(lanes[l].next_u32(), single.next_u32(), "lane {l}, {path:?}");
                }
            }
        }
    }

    /// On every kernel path, each lane's common-case deviates of
    /// `first_normals` are the first draws of its stream, bit for bit, and
    /// a lane is marked common exactly where the scalar fast test takes its
    /// words: 40000 streams, both word pairs (about 960 rejected pairs, 1.2%
    /// of 80000).
    #[test]
    fn first_normals_are_the_streams() {
        let purpose = Purpose::ThermalNoise;
        let bit = |mask: u32, l: usize| (mask >> l) & 1 == 1;
        for path in tissue_models::lanes::Path::available() {
            tissue_models::lanes::force(path).unwrap();
            let mut rejected = 0;
            for group in 0..2500u64 {
                let first_id = group * LANES as u64;
                let ids: [u64; LANES] = std::array::from_fn(|l| first_id + l as u64);
                let first = first_normals::<2>(7, 3, ids, purpose);
                for (l, &id) in ids.iter().enumerate() {
                    let block = philox4x32_10(Stream::counter(3, id, purpose), Stream::key(7));
                    assert_eq!(first.block(l), block, "{path:?} {id}");
                    for p in 0..2 {
                        let bits = u64::from(block[2 * p]) | (u64::from(block[2 * p + 1]) << 32);
                        let fast = ziggurat::fast_normal(bits);
                        assert_eq!(bit(first.common[p], l), fast.is_some(), "{path:?} {id}");
                        match fast {
                            Some(x) => assert_eq!(first.normal[p][l].to_bits(), x.to_bits()),
                            None => rejected += 1,
                        }
                    }
                    // The stream's own draws are these where they are common.
                    let mut stream = Stream::new(7, 3, id, purpose);
                    let x = standard_normal(&mut stream);
                    if bit(first.common[0], l) {
                        assert_eq!(x.to_bits(), first.normal[0][l].to_bits(), "{path:?} {id}");
                        let y = standard_normal(&mut stream);
                        if first.uncommon(LANES).all(|u| u != l) {
                            assert_eq!(y.to_bits(), first.normal[1][l].to_bits(), "{path:?} {id}");
                        }
                    }
                }
            }
            assert!(rejected > 500, "{path:?}: only {rejected} rejections");
        }
    }

    /// On every kernel path, `add_normal_pairs` adds to each point its
    /// stream's first two draws scaled, bit for bit as the scalar sum:
    /// 4000 groups of sixteen streams (about a third of them with a lane
    /// the common case does not take), full groups and a group's first
    /// `n` points for every `n`, then groups whose ids cross a multiple of
    /// 2^32 (the high counter word differs between lanes: not the AVX2
    /// path's case) or come close to one (it is), with high words that are
    /// not 0.
    #[test]
    fn normal_pairs_are_the_streams() {
        let purpose = Purpose::ThermalNoise;
        let amplitude = 0.0123;
        let near_words = (1..400u64).flat_map(|k| {
            let edge = k << 32;
            [edge - 8, edge - 16, edge - 17, edge + 3 * k]
        });
        let groups = (0..4000u64)
            .map(|g| (g * LANES as u64, g))
            .chain(near_words.map(|id| (id, 0)));
        for path in tissue_models::lanes::Path::available() {
            tissue_models::lanes::force(path).unwrap();
            let mut uncommon = 0;
            for (first_id, group) in groups.clone() {
                let ids: [u64; LANES] = std::array::from_fn(|l| first_id + l as u64);
                let n = if group < 2000 {
                    LANES
                } else {
                    group as usize % (LANES + 1)
                };
                let start: Vec<Vec2> = (0..n)
                    .map(|l| Vec2::new(0.1 * l as f64 - 0.7, 1e-3 * group as f64))
                    .collect();
                let mut ds = start.clone();
                add_normal_pairs(9, 4, first_id, purpose, amplitude, &mut ds);
                uncommon += first_normals::<2>(9, 4, ids, purpose).uncommon(n).count();
                for (l, (d, s)) in ds.iter().zip(&start).enumerate() {
                    let mut stream = Stream::new(9, 4, ids[l], purpose);
                    let (x, y) = (standard_normal(&mut stream), standard_normal(&mut stream));
                    let want = s + amplitude * Vec2::new(x, y);
                    assert_eq!(d.x.to_bits(), want.x.to_bits(), "{path:?} {} {n}", ids[l]);
                    assert_eq!(d.y.to_bits(), want.y.to_bits(), "{path:?} {} {n}", ids[l]);
                }
            }
            assert!(uncommon > 500, "{path:?}: only {uncommon} uncommon lanes");
        }
    }

    /// The direct common case gives the sampler's deviates and leaves the
    /// stream as the sampler does: 200k streams, four deviates each and a
    /// word after them (which reads the state), compared bit for bit; the
    /// cases the fast test rejects (about 1.2% of draws, so thousands here,
    /// the tail layer among them) go through the sampler in both.
    #[test]
    fn fast_normals_are_the_samplers() {
        let mut rejected = 0;
        for i in 0..200_000 {
            let mut fast = Stream::new(3, i, 11, Purpose::ThermalNoise);
            let mut sampler = fast.clone();
            for _ in 0..4 {
                let before = fast.used;
                let x = standard_normal(&mut fast);
                let y = sampled_normal(&mut sampler);
                assert_eq!(x.to_bits(), y.to_bits(), "stream {i}");
                rejected += usize::from(before <= 2 && fast.used != before + 2);
            }
            assert_eq!(fast.next_u32(), sampler.next_u32(), "stream {i}");
        }
        assert!(
            rejected > 1000,
            "only {rejected} draws took the sampler's slow path"
        );
    }

    /// Mean and variance of 200k normals from distinct streams: the standard
    /// errors are 1/sqrt(n) = 0.0022 and sqrt(2/n) = 0.0032; 5 of them bound
    /// the tolerance, so a correct generator fails with probability < 1e-6.
    #[test]
    fn normals_have_unit_variance() {
        let n = 200_000;
        let xs: Vec<f64> = (0..n)
            .map(|i| standard_normal(&mut Stream::new(9, i, 7, Purpose::PolarityNoise)))
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 5.0 * 0.0023, "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * 0.0032, "variance {var}");
    }
}
