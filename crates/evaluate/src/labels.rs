//! Segment labels: counting segments and renumbering them densely.

/// Number of distinct labels (segments) in `labels`; 0 for an empty slice.
/// Label values are arbitrary; a label covering several disconnected patches is one segment.
pub fn segment_count(labels: &[u32]) -> usize {
    compact_labels(labels).1
}

/// Renumbers labels densely as `numpy.unique(labels, return_inverse=True)` does: the
/// smallest label becomes 0, the next 1, ... Returns `(dense label per entry, number of
/// distinct labels)`. O(n log n).
pub fn compact_labels(labels: &[u32]) -> (Vec<u32>, usize) {
    let mut uniq: Vec<u32> = labels.to_vec();
    uniq.sort_unstable();
    uniq.dedup();
    let dense = labels
        .iter()
        .map(|l| uniq.binary_search(l).map_or(0, |i| i as u32))
        .collect();
    (dense, uniq.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_renumbering_keeps_value_order() {
        let (d, k) = compact_labels(&[7, 3, 7, 100, 3]);
        assert_eq!(k, 3);
        assert_eq!(d, vec![1, 0, 1, 2, 0]);
        assert_eq!(segment_count(&[]), 0);
        assert_eq!(segment_count(&[5, 5, 5]), 1);
    }
}
