//! The cells an event may choose from, without listing them. An event drew
//! from the list of every eligible cell (ascending), taking cells out by
//! swap-removal; building that list (every cell's tag looked up among the
//! tracers and the dying cells, then a vector of every cell) took 84 of the
//! protocol's 147 M instructions per 100 steps of an SPV with cycling at
//! N = 30000 (callgrind). [`Candidates`] lists only the ineligible cells
//! and the positions a removal refilled, and gives at every position the
//! cell the list would hold there, so the draws are the list's (the
//! protocol then took 120 M, most of it the lookups that remain).

/// The eligible cells `0..n_cells` minus the ineligible ones, in ascending
/// order, with [`Candidates::swap_remove`] acting as `Vec::swap_remove`
/// on that list.
#[derive(Debug)]
pub(super) struct Candidates {
    /// The ineligible cells, ascending, distinct.
    excluded: Vec<usize>,
    /// Positions refilled by a swap-removal, with the cell now there.
    moved: Vec<(usize, usize)>,
    /// The list's length.
    len: usize,
}

impl Candidates {
    /// The cells `0..n_cells` whose tag (`cell_tags[a]`) is not among
    /// `ineligible` (sorted, distinct).
    pub(super) fn new(cell_tags: &[u64], ineligible: &[u64]) -> Self {
        let excluded: Vec<usize> = if ineligible.is_empty() {
            Vec::new()
        } else {
            (0..cell_tags.len())
                .filter(|&a| ineligible.binary_search(&cell_tags[a]).is_ok())
                .collect()
        };
        Self {
            len: cell_tags.len() - excluded.len(),
            excluded,
            moved: Vec::new(),
        }
    }

    /// Whether no cell is left.
    pub(super) fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// How many cells are left.
    pub(super) fn len(&self) -> usize {
        self.len
    }

    /// The cell at position `p` of the list.
    fn at(&self, p: usize) -> usize {
        if let Some(&(_, a)) = self.moved.iter().find(|m| m.0 == p) {
            return a;
        }
        // The p-th cell not excluded: each excluded cell at or below the
        // candidate pushes it one further.
        let mut a = p;
        for &e in &self.excluded {
            if e > a {
                break;
            }
            a += 1;
        }
        a
    }

    /// Takes out the cell at position `p < len()` and returns it; the last
    /// cell takes its place.
    pub(super) fn swap_remove(&mut self, p: usize) -> usize {
        let last = self.len - 1;
        let (a, b) = (self.at(p), self.at(last));
        self.moved.retain(|m| m.0 != p && m.0 != last);
        if p != last {
            self.moved.push((p, b));
        }
        self.len = last;
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The draws are those of the listed cells with `Vec::swap_remove`:
        /// any tags, any ineligible set, any sequence of positions, down to
        /// an empty list.
        #[test]
        fn draws_are_the_lists(
            n in 0usize..60,
            ineligible in proptest::collection::btree_set(0u64..80, 0..30),
            draws in proptest::collection::vec(any::<u32>(), 0..70),
        ) {
            // Tags in no particular order, some above the cell count.
            let tags: Vec<u64> = (0..n as u64).map(|a| (a * 37 + 11) % 80).collect();
            let ineligible: Vec<u64> = ineligible.into_iter().collect();
            let mut list: Vec<usize> =
                (0..n).filter(|&a| ineligible.binary_search(&tags[a]).is_err()).collect();
            let mut candidates = Candidates::new(&tags, &ineligible);
            for r in draws {
                prop_assert_eq!(candidates.len(), list.len());
                prop_assert_eq!(candidates.is_empty(), list.is_empty());
                if list.is_empty() {
                    break;
                }
                let p = r as usize % list.len();
                prop_assert_eq!(candidates.swap_remove(p), list.swap_remove(p));
            }
        }
    }
}
