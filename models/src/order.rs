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

/// Whether `order` is a permutation of `0..n`.
pub fn is_permutation(order: &[u32], n: usize) -> bool {
    let mut seen = vec![false; n];
    order.len() == n
        && order
            .iter()
            .all(|&o| (o as usize) < n && !std::mem::replace(&mut seen[o as usize], true))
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
        assert!(is_permutation(&order, 4));
        assert!(!is_permutation(&[0, 0, 1, 2], 4));
        assert!(!is_permutation(&[0, 1, 4, 2], 4));
        assert!(!is_permutation(&[0, 1, 2], 4));
    }
}
