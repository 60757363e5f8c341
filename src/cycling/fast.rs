//! Where the protocol's fast cells (dying and young ones) are in the
//! model's arrays, kept from step to step: finding them by their tags
//! scanned every cell every step (at N = 30000 about 8% of an SPV step with
//! cycling, by callgrind), while the set changes only at an event, a
//! removal or when a young cell grows up, and the cells' numbers only at a
//! division, a removal or a re-sort. A kept number is used only after
//! checking that the cell there still has the tag (tags are unique and
//! never reused), so the answer is always the scan's.

/// The fast cells' numbers, by tag.
#[derive(Clone, Debug, Default)]
pub(super) struct FastCells {
    /// The fast tags, sorted, distinct (scratch).
    tags: Vec<u64>,
    /// Each fast tag and its cell's number, sorted by tag; `None` for a
    /// tag no cell has any more (a young cell that died: it stays young
    /// until its growth time is over; tags are never reused, so it stays
    /// so).
    at: Vec<(u64, Option<usize>)>,
    /// The fast cells' numbers, ascending (what the scan gave).
    cells: Vec<usize>,
}

impl FastCells {
    /// The numbers, ascending, of the cells whose tags `fast` lists (any
    /// order, repeats allowed), given the model's `cell_tags`.
    pub(super) fn update(
        &mut self,
        fast: impl Iterator<Item = u64>,
        cell_tags: &[u64],
    ) -> &[usize] {
        self.tags.clear();
        self.tags.extend(fast);
        self.tags.sort_unstable();
        self.tags.dedup();
        let kept = self.at.len() == self.tags.len()
            && self
                .at
                .iter()
                .zip(&self.tags)
                .all(|(&e, &f)| e.0 == f && still_right(e, cell_tags));
        if !kept {
            self.find(cell_tags);
        }
        &self.cells
    }

    /// The number of the cell of fast tag `tag` now, if it is a fast tag
    /// whose kept number is right; `None` otherwise (the caller scans).
    pub(super) fn index_of(&self, tag: u64, cell_tags: &[u64]) -> Option<usize> {
        let k = self.at.binary_search_by_key(&tag, |&(t, _)| t).ok()?;
        self.at[k].1.filter(|&i| cell_tags.get(i) == Some(&tag))
    }

    /// `at` and `cells` for `tags`: kept entries that are still right, the
    /// others found by one scan of the cells (only when one is missing).
    fn find(&mut self, cell_tags: &[u64]) {
        let old = std::mem::take(&mut self.at);
        let mut missing = false;
        self.at = self
            .tags
            .iter()
            .map(|&t| {
                let kept = old
                    .binary_search_by_key(&t, |&(u, _)| u)
                    .ok()
                    .map(|k| old[k])
                    .filter(|&e| still_right(e, cell_tags));
                missing |= kept.is_none();
                kept.unwrap_or((t, None))
            })
            .collect();
        if missing {
            for (a, t) in cell_tags.iter().enumerate() {
                if let Ok(k) = self.at.binary_search_by_key(t, |&(u, _)| u) {
                    self.at[k].1 = Some(a);
                }
            }
        }
        self.cells.clear();
        self.cells.extend(self.at.iter().filter_map(|e| e.1));
        self.cells.sort_unstable();
    }
}

/// Whether a kept entry `(tag, number)` still holds: the cell there has
/// the tag, or the tag had no cell (and, never reused, still has none).
fn still_right((tag, at): (u64, Option<usize>), cell_tags: &[u64]) -> bool {
    at.is_none_or(|i| cell_tags.get(i) == Some(&tag))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cells found from the kept numbers are the scan's, through
    /// removals (the last cell takes the removed one's number), divisions
    /// (a new last cell), re-sorts and tags that no cell has any more.
    #[test]
    fn kept_numbers_give_the_scan() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut cells: Vec<u64> = (0..200).collect();
        let mut next = 200;
        let mut fast: Vec<u64> = Vec::new();
        let mut kept = FastCells::default();
        for _ in 0..500 {
            match rng.random_range(0..5) {
                0 => {
                    let a = rng.random_range(0..cells.len());
                    cells.swap_remove(a);
                }
                1 => {
                    fast.push(next);
                    cells.push(next);
                    next += 1;
                }
                2 => fast.push(cells[rng.random_range(0..cells.len())]),
                3 if !fast.is_empty() => {
                    fast.remove(rng.random_range(0..fast.len()));
                }
                _ => {
                    let (a, b) = (
                        rng.random_range(0..cells.len()),
                        rng.random_range(0..cells.len()),
                    );
                    cells.swap(a, b);
                }
            }
            let scan: Vec<usize> = (0..cells.len())
                .filter(|&a| fast.contains(&cells[a]))
                .collect();
            assert_eq!(kept.update(fast.iter().copied(), &cells), scan.as_slice());
            for &t in &fast {
                if let Some(i) = kept.index_of(t, &cells) {
                    assert_eq!(cells[i], t);
                }
            }
        }
    }
}
