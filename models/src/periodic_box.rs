//! The periodic rectangular box `[0, lx) x [0, ly)`.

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
    pub fn displace_wrapped(&self, points: &mut [Vec2], displacement: &[Vec2]) {
        let bx = *self;
        crate::par::zip_apply(points, displacement, 2048, |r, d| *r = bx.wrap(*r + d));
    }

    /// True when `r` lies in `[0, lx) x [0, ly)`.
    pub fn contains(&self, r: Vec2) -> bool {
        (0.0..self.lx).contains(&r.x) && (0.0..self.ly).contains(&r.y)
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
}
