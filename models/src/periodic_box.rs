//! The periodic rectangular box `[0, lx) x [0, ly)`.

use crate::lanes::{Kernel, Lanes, F4};
use crate::Vec2;

/// A periodic rectangular box with sides `lx` and `ly` (lengths in units of
/// `1/sqrt(density)`), lower-left corner at the origin.
/// A box read back from a file goes through [`PeriodicBox::try_new`], so a
/// checkpoint with a damaged box is refused when it is parsed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "BoxSides")]
pub struct PeriodicBox {
    lx: f64,
    ly: f64,
}

/// The serialised form of a box, checked on the way in.
#[derive(serde::Deserialize)]
struct BoxSides {
    lx: f64,
    ly: f64,
}

impl TryFrom<BoxSides> for PeriodicBox {
    type Error = String;
    fn try_from(b: BoxSides) -> Result<Self, String> {
        PeriodicBox::try_new(b.lx, b.ly)
    }
}

impl PeriodicBox {
    /// A box with sides `lx`, `ly`, which must be finite and positive; for
    /// sides that are known to be (a validated scene's). Panics otherwise:
    /// sides read from a file go through [`PeriodicBox::try_new`].
    pub fn new(lx: f64, ly: f64) -> Self {
        Self::try_new(lx, ly).unwrap_or_else(|e| panic!("{e}"))
    }

    /// A box with sides `lx`, `ly`, or why there is none (a side that is
    /// not a finite positive number).
    pub fn try_new(lx: f64, ly: f64) -> Result<Self, String> {
        if lx.is_finite() && ly.is_finite() && lx > 0.0 && ly > 0.0 {
            Ok(Self { lx, ly })
        } else {
            Err(format!(
                "box sides must be positive and finite, got {lx} x {ly}"
            ))
        }
    }

    /// Side along x.
    pub fn lx(&self) -> f64 {
        self.lx
    }

    /// Side along y.
    pub fn ly(&self) -> f64 {
        self.ly
    }

    /// Box area `lx * ly`.
    pub fn area(&self) -> f64 {
        self.lx * self.ly
    }

    /// The minimum-image representative of a difference vector `d`.
    ///
    /// Exact for `|d.x| < 1.5 lx` and `|d.y| < 1.5 ly`, which always holds for
    /// the difference of two wrapped positions. Implemented with compares
    /// rather than `round()` because this sits in the innermost force loop and
    /// `round` is a library call on baseline x86-64.
    #[inline(always)]
    pub fn min_image(&self, d: Vec2) -> Vec2 {
        Vec2::new(fold(d.x, self.lx), fold(d.y, self.ly))
    }

    /// The minimum-image vector from `from` to `to`.
    #[inline(always)]
    pub fn delta(&self, from: Vec2, to: Vec2) -> Vec2 {
        self.min_image(to - from)
    }

    /// Wraps any finite position into `[0, lx) x [0, ly)`.
    #[inline]
    pub fn wrap(&self, r: Vec2) -> Vec2 {
        Vec2::new(wrap1(r.x, self.lx), wrap1(r.y, self.ly))
    }

    /// Moves every point by its displacement and wraps it into the box (in
    /// parallel: each point alone, so the result is the serial one).
    ///
    /// Each chunk is moved in one sweep that also notes whether every moved
    /// point is still in the box ([`MoveChunk`], two points per four
    /// lanes); only a chunk where one left it is swept again to wrap
    /// (`wrap` keeps a point in the box as it is), so every point ends as
    /// `wrap(r + d)`.
    pub fn displace_wrapped(&self, points: &mut [Vec2], displacement: &[Vec2]) {
        let bx = *self;
        crate::par::zip_chunks(points, displacement, 2048, |points, moves| {
            let left = crate::lanes::dispatch(MoveChunk { points, moves, bx });
            if left {
                for r in points {
                    *r = bx.wrap(*r);
                }
            }
        });
    }

    /// True when `r` lies in `[0, lx) x [0, ly)`.
    pub fn contains(&self, r: Vec2) -> bool {
        (0.0..self.lx).contains(&r.x) && (0.0..self.ly).contains(&r.y)
    }
}

/// `points[i] += moves[i]` for every point, as a [`Kernel`]: the x and y
/// of two points in four lanes; returns whether some moved point is not in
/// the box `[0, lx) x [0, ly)`.
struct MoveChunk<'a> {
    points: &'a mut [Vec2],
    moves: &'a [Vec2],
    bx: PeriodicBox,
}

impl Kernel for MoveChunk<'_> {
    type Output = bool;
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) -> bool {
        let (lx, ly) = (self.bx.lx, self.bx.ly);
        let sides = F4::from_fn(lanes, |l| if l % 2 == 0 { lx } else { ly });
        let mut left = false;
        let mut points = self.points.chunks_exact_mut(2);
        let mut moves = self.moves.chunks_exact(2);
        for (r, d) in (&mut points).zip(&mut moves) {
            let flat = |p: &[Vec2]| [p[0].x, p[0].y, p[1].x, p[1].y];
            let (rs, ds) = (flat(r), flat(d));
            let moved = F4::from_fn(lanes, |l| rs[l]) + F4::from_fn(lanes, |l| ds[l]);
            left |= moved.any_outside(sides);
            let m = moved.to_array();
            r[0] = Vec2::new(m[0], m[1]);
            r[1] = Vec2::new(m[2], m[3]);
        }
        for (r, d) in points.into_remainder().iter_mut().zip(moves.remainder()) {
            *r += d;
            left |= !self.bx.contains(*r);
        }
        left
    }
}

#[inline(always)]
fn fold(d: f64, l: f64) -> f64 {
    let half = 0.5 * l;
    if d > half {
        d - l
    } else if d < -half {
        d + l
    } else {
        d
    }
}

#[inline]
fn wrap1(x: f64, l: f64) -> f64 {
    // A moved position is almost always within one box of the box: fold it
    // with compares (floor is a library call on baseline x86-64).
    if (0.0..l).contains(&x) {
        return x;
    }
    let folded = if x < 0.0 { x + l } else { x - l };
    if (0.0..l).contains(&folded) {
        return folded;
    }
    let mut w = x - l * (x / l).floor();
    // floor can leave w == l when x is a tiny negative number.
    if w >= l {
        w -= l;
    }
    if w < 0.0 {
        w = 0.0;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_image_is_shortest_representative() {
        let b = PeriodicBox::new(10.0, 6.0);
        let cases = [(9.0, 0.5), (-9.0, -5.5), (4.9, 2.9), (-14.0, 8.0)];
        for (x, y) in cases {
            let m = b.min_image(Vec2::new(x, y));
            assert!(m.x.abs() <= 5.0 && m.y.abs() <= 3.0, "{m:?}");
            assert!(((x - m.x) / 10.0 - ((x - m.x) / 10.0).round()).abs() < 1e-12);
            assert!(((y - m.y) / 6.0 - ((y - m.y) / 6.0).round()).abs() < 1e-12);
        }
    }

    #[test]
    fn wrap_lands_in_box() {
        let b = PeriodicBox::new(3.0, 2.0);
        assert!(PeriodicBox::try_new(0.0, 2.0).is_err());
        assert!(PeriodicBox::try_new(3.0, f64::NAN).is_err());
        let back: Result<PeriodicBox, _> = serde_json::from_str(r#"{"lx": -1.0, "ly": 2.0}"#);
        assert!(back.is_err());
        assert_eq!(
            serde_json::from_str::<PeriodicBox>(&serde_json::to_string(&b).unwrap()).unwrap(),
            b
        );
        for r in [
            Vec2::new(-1e-17, 2.0),
            Vec2::new(3.0, -0.5),
            Vec2::new(-7.25, 9.5),
        ] {
            assert!(b.contains(b.wrap(r)), "{r:?} -> {:?}", b.wrap(r));
        }
    }

    /// The chunked move ends every point at `wrap(r + d)`, bit for bit, in
    /// chunks where every point stays in the box, where one or several
    /// leave it (across either side, by more than a box, by a tiny step
    /// below zero), and where a move is not finite; one or two threads.
    #[test]
    fn displace_wrapped_is_the_wrap_of_every_move() {
        let b = PeriodicBox::new(3.0, 2.0);
        let n = 5000;
        let points: Vec<Vec2> = (0..n)
            .map(|i| Vec2::new((i as f64 * 0.618) % 3.0, (i as f64 * 0.377) % 2.0))
            .collect();
        let small: Vec<Vec2> = (0..n)
            .map(|i| Vec2::new(1e-9 * (i % 7) as f64, -1e-9 * (i % 5) as f64))
            .collect();
        let mut leaving = small.clone();
        for (i, d) in [
            (3, Vec2::new(2.9, 0.0)),
            (2050, Vec2::new(-7.5, 5.25)),
            (4999, Vec2::new(0.0, f64::NAN)),
        ] {
            leaving[i] = d;
        }
        let mut at_zero = points.clone();
        at_zero[10] = Vec2::new(0.0, 0.0);
        let mut tiny = small.clone();
        tiny[10] = Vec2::new(-1e-17, -1e-300);
        for pool in [1, 2].map(|t| rayon::ThreadPoolBuilder::new().num_threads(t).build()) {
            let pool = pool.unwrap();
            for (start, moves) in [(&points, &small), (&points, &leaving), (&at_zero, &tiny)] {
                let mut moved = start.clone();
                pool.install(|| b.displace_wrapped(&mut moved, moves));
                for ((m, r), d) in moved.iter().zip(start).zip(moves) {
                    let want = b.wrap(r + d);
                    assert_eq!(m.x.to_bits(), want.x.to_bits(), "{r:?} + {d:?}");
                    assert_eq!(m.y.to_bits(), want.y.to_bits(), "{r:?} + {d:?}");
                }
            }
        }
    }
}
