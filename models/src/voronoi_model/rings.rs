//! Each cell's ring (its triangles counter-clockwise, the corner it is of
//! each) in one array: per cell a span of 4-byte entries, in cell order,
//! with room after each for a ring that grows.
//!
//! The force passes read every ring twice per step. As a `Vec` per cell of
//! `(u32, u8)` pairs a ring of six took 104 bytes in two places (its
//! `Vec`, and an allocation of eight pairs with the allocator's header);
//! here it takes 40 (an 8-byte span and six entries plus two free ones,
//! beside its neighbours' entries), which at N = 100000 is 6.4 MB less of
//! a step whose data no longer fits the cache.

/// Triangles a ring can name: every slot `3 t + k` fits 32 bits.
const MAX_TRIANGLES: u32 = u32::MAX / 3;

/// Corner `k` of triangle `t` as one index, `3 t + k`: the corner's slot
/// in the force passes' arrays of three per triangle (flattened), which
/// the passes index with it as it is; its triangle is `slot / 3` (one
/// multiply and a shift).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Corner(u32);

impl Corner {
    /// The slot of corner `k` of triangle `t`, or `None` when `k` is not
    /// 0, 1 or 2 or `t` is [`MAX_TRIANGLES`] or more.
    fn new(t: u32, k: u8) -> Option<Self> {
        (t < MAX_TRIANGLES && k < 3).then(|| Corner(3 * t + u32::from(k)))
    }

    /// The triangle.
    #[inline]
    pub fn triangle(self) -> usize {
        (self.0 / 3) as usize
    }

    /// `3 t + k`.
    #[inline]
    pub fn slot(self) -> usize {
        self.0 as usize
    }

    /// `(triangle, corner)`.
    #[inline]
    pub fn get(self) -> (u32, u8) {
        (self.0 / 3, (self.0 % 3) as u8)
    }
}

/// Free entries after each ring when the rings are laid out: a flip makes
/// two of its four cells' rings one longer, which then stay in place.
const ROOM: usize = 2;

/// The longest ring kept (a span's length is 16 bits).
const MAX_LEN: usize = u16::MAX as usize - ROOM;

/// Where a ring's entries are: `len` of them from `start`, `cap` free
/// there before the next ring's.
#[derive(Clone, Copy, Debug, Default)]
struct Span {
    start: u32,
    len: u16,
    cap: u16,
}

/// A ring that cannot be kept: the triangulation cannot be a tissue's.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BadRing {
    /// Longer than [`MAX_LEN`], or more entries in all than 32-bit
    /// offsets reach.
    #[error("a ring of {0} triangles: rings longer than {MAX_LEN} (or 2^32 entries in all) are not kept")]
    TooLong(usize),
    /// A corner not 0, 1 or 2, or a triangle [`MAX_TRIANGLES`] or more.
    #[error("ring entry (triangle {0}, corner {1}): the corner must be 0, 1 or 2 and the triangle below {MAX_TRIANGLES}")]
    Entry(u32, u8),
}

/// The rings of all cells. Invariants: spans (`cap` entries from
/// `start`) do not overlap and lie in `entries`; `dead` counts the entries
/// in no span (the old room of rings moved or removed), at most a quarter
/// of `entries` (a new layout reclaims them).
#[derive(Clone, Debug, Default)]
pub struct Rings {
    spans: Vec<Span>,
    entries: Vec<Corner>,
    dead: usize,
}

impl Rings {
    /// The rings `rings` (cell `p`'s at `rings[p]`), laid out in cell order.
    pub fn from_pairs<R: AsRef<[(u32, u8)]>>(rings: &[R]) -> Result<Self, BadRing> {
        let mut out = Rings::default();
        out.spans.reserve(rings.len());
        for ring in rings {
            out.spans.push(Span::default());
            out.append(out.spans.len() - 1, ring.as_ref())?;
        }
        Ok(out)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.spans.len()
    }

    /// Cell `p`'s ring.
    #[inline]
    pub fn ring(&self, p: usize) -> &[Corner] {
        let s = self.spans[p];
        &self.entries[s.start as usize..s.start as usize + usize::from(s.len)]
    }

    /// Cell `p`'s triangles, in ring order.
    pub fn triangles(&self, p: usize) -> impl Iterator<Item = u32> + '_ {
        self.ring(p).iter().map(|c| c.triangle() as u32)
    }

    /// Cell `p`'s ring as `(triangle, corner)` pairs.
    pub fn pairs(&self, p: usize) -> impl Iterator<Item = (u32, u8)> + '_ {
        self.ring(p).iter().map(|c| c.get())
    }

    /// Every ring as pairs (the form of checkpoints and of
    /// `PeriodicDelaunay::corners_around_points`).
    #[cfg(test)]
    pub fn to_pairs(&self) -> Vec<Vec<(u32, u8)>> {
        (0..self.len()).map(|p| self.pairs(p).collect()).collect()
    }

    /// Cell `p`'s ring replaced by `ring`: in place when it fits its room,
    /// else at the end. On an error `p`'s ring may be left part-written:
    /// the caller makes all rings afresh from a new triangulation.
    pub fn set(&mut self, p: usize, ring: &[(u32, u8)]) -> Result<(), BadRing> {
        let s = self.spans[p];
        if ring.len() <= usize::from(s.cap) {
            let start = s.start as usize;
            for (e, &(t, k)) in self.entries[start..start + ring.len()].iter_mut().zip(ring) {
                *e = Corner::new(t, k).ok_or(BadRing::Entry(t, k))?;
            }
            self.spans[p].len = ring.len() as u16;
            return Ok(());
        }
        self.dead += usize::from(s.cap);
        self.append(p, ring)?;
        self.reclaim();
        Ok(())
    }

    /// A new last cell with an empty ring (to be set).
    pub fn push_empty(&mut self) {
        let start = self.entries.len() as u32;
        self.spans.push(Span {
            start,
            len: 0,
            cap: 0,
        });
    }

    /// Cell `p`'s ring removed, the last cell's taking its number.
    pub fn swap_remove(&mut self, p: usize) {
        self.dead += usize::from(self.spans[p].cap);
        self.spans.swap_remove(p);
        self.reclaim();
    }

    /// Cell `p`'s ring emptied (its room kept), its pairs returned.
    pub fn take(&mut self, p: usize) -> Vec<(u32, u8)> {
        let ring = self.pairs(p).collect();
        self.spans[p].len = 0;
        ring
    }

    /// `ring` at the end, with [`ROOM`] after it, as cell `p`'s ring (on
    /// an error the entries may have grown; the span is as it was).
    fn append(&mut self, p: usize, ring: &[(u32, u8)]) -> Result<(), BadRing> {
        let (start, len) = (self.entries.len(), ring.len());
        if len > MAX_LEN || start + len + ROOM > u32::MAX as usize {
            return Err(BadRing::TooLong(len));
        }
        for &(t, k) in ring {
            self.entries
                .push(Corner::new(t, k).ok_or(BadRing::Entry(t, k))?);
        }
        self.entries.extend(std::iter::repeat_n(Corner(0), ROOM));
        self.spans[p] = Span {
            start: start as u32,
            len: len as u16,
            cap: (len + ROOM) as u16,
        };
        Ok(())
    }

    /// The rings laid out again when a quarter of the entries are dead.
    fn reclaim(&mut self) {
        if 4 * self.dead > self.entries.len() {
            self.lay_out();
        }
    }

    /// The rings laid out again in cell order, each with [`ROOM`] after it.
    fn lay_out(&mut self) {
        let mut entries = Vec::with_capacity(self.entries.len() - self.dead);
        for s in &mut self.spans {
            let start = entries.len();
            let old = s.start as usize;
            entries.extend_from_slice(&self.entries[old..old + usize::from(s.len)]);
            entries.extend(std::iter::repeat_n(Corner(0), ROOM));
            *s = Span {
                start: start as u32,
                len: s.len,
                cap: s.len + ROOM as u16,
            };
        }
        self.entries = entries;
        self.dead = 0;
    }
}

/// Equal rings, whatever their layout.
impl PartialEq for Rings {
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len() && (0..self.len()).all(|p| self.ring(p) == other.ring(p))
    }
}

/// Written to and read from checkpoints as a list of lists of `(triangle,
/// corner)` pairs, the form of earlier versions.
impl serde::Serialize for Rings {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq((0..self.len()).map(|p| Pairs(self.ring(p))))
    }
}

/// A ring written as its pairs.
struct Pairs<'a>(&'a [Corner]);

impl serde::Serialize for Pairs<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.0.iter().map(|c| c.get()))
    }
}

impl<'de> serde::Deserialize<'de> for Rings {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let pairs = Vec::<Vec<(u32, u8)>>::deserialize(deserializer)?;
        Rings::from_pairs(&pairs).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Edits in any order (rings set longer, shorter, cells added and
    /// removed) leave the rings a plain `Vec` per cell would hold, through
    /// the new layouts they cause; and the checkpoint form is that `Vec`'s.
    #[derive(Clone, Debug)]
    enum Edit {
        Set(usize, Vec<(u32, u8)>),
        Push(Vec<(u32, u8)>),
        Remove(usize),
        Take(usize),
    }

    fn ring() -> impl Strategy<Value = Vec<(u32, u8)>> {
        proptest::collection::vec((0u32..1000, 0u8..3), 0..12)
    }

    fn edit() -> impl Strategy<Value = Edit> {
        prop_oneof![
            (0usize..64, ring()).prop_map(|(p, r)| Edit::Set(p, r)),
            ring().prop_map(Edit::Push),
            (0usize..64).prop_map(Edit::Remove),
            (0usize..64).prop_map(Edit::Take),
        ]
    }

    proptest! {
        #[test]
        fn edits_keep_the_rings_of_a_vec_per_cell(
            start in proptest::collection::vec(ring(), 1..20),
            edits in proptest::collection::vec(edit(), 0..200),
        ) {
            let mut plain = start.clone();
            let mut rings = Rings::from_pairs(&start).unwrap();
            for e in edits {
                if plain.is_empty() {
                    break;
                }
                match e {
                    Edit::Set(p, r) => {
                        let p = p % plain.len();
                        rings.set(p, &r).unwrap();
                        plain[p] = r;
                    }
                    Edit::Push(r) => {
                        rings.push_empty();
                        let p = plain.len();
                        plain.push(Vec::new());
                        rings.set(p, &r).unwrap();
                        plain[p] = r;
                    }
                    Edit::Remove(p) => {
                        let p = p % plain.len();
                        rings.swap_remove(p);
                        plain.swap_remove(p);
                    }
                    Edit::Take(p) => {
                        let p = p % plain.len();
                        prop_assert_eq!(rings.take(p), std::mem::take(&mut plain[p]));
                    }
                }
                prop_assert_eq!(rings.to_pairs(), plain.clone());
                prop_assert!(4 * rings.dead <= rings.entries.len());
            }
            let text = serde_json::to_string(&rings).unwrap();
            prop_assert_eq!(&text, &serde_json::to_string(&plain).unwrap());
            let back: Rings = serde_json::from_str(&text).unwrap();
            prop_assert_eq!(back.to_pairs(), plain);
        }
    }

    #[test]
    fn a_bad_ring_read_back_is_refused() {
        for (bad, why) in [
            ("[[[1, 3]]]", "(triangle 1, corner 3)"),
            ("[[[1431655765, 0]]]", "(triangle 1431655765, corner 0)"),
        ] {
            let e = serde_json::from_str::<Rings>(bad).unwrap_err().to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
        let edge = Corner::new(1431655764, 2).unwrap();
        assert_eq!(edge.get(), (1431655764, 2));
        assert_eq!(edge.slot(), u32::MAX as usize - 1);
        let long = vec![vec![(1u32, 0u8); MAX_LEN + 1]];
        assert_eq!(Rings::from_pairs(&long), Err(BadRing::TooLong(MAX_LEN + 1)));
        let mut rings = Rings::from_pairs(&[vec![(4u32, 1u8)]]).unwrap();
        assert_eq!(rings.set(0, &[(2, 5)]), Err(BadRing::Entry(2, 5)));
    }
}
