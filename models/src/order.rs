//! Renumberings of per-item arrays (imports nothing of this crate).
//!
//! A renumbering is given as `order`: new item `i` is old item `order[i]`,
//! a permutation of `0..n` (the shared layer's periodic sort of the cells
//! along a Hilbert curve, `run.sort_every`).

/// `values` in the new numbering: entry `i` is `values[order[i]]`.
pub fn gather<T: Clone>(values: &[T], order: &[u32]) -> Vec<T> {
    order.iter().map(|&o| values[o as usize].clone()).collect()
}

/// The inverse renumbering: entry `old` is the new index of old item `old`.
pub fn inverse(order: &[u32]) -> Vec<u32> {
    let mut new = vec![0; order.len()];
    for (i, &o) in order.iter().enumerate() {
        new[o as usize] = i as u32;
    }
    new
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_and_inverse_undo_each_other() {
        let order = [2, 0, 3, 1];
        let values = ['a', 'b', 'c', 'd'];
        let new = gather(&values, &order);
        assert_eq!(new, ['c', 'a', 'd', 'b']);
        assert_eq!(gather(&new, &inverse(&order)), values);
        assert_eq!(inverse(&order), [1, 3, 0, 2]);
    }
}
