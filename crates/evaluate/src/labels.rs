//! Segment labels: counting segments and renumbering them densely.

/// Number of distinct labels (segments) in `labels`; 0 for an empty slice.
/// Label values are arbitrary; a label covering several disconnected patches is one segment.
pub fn segment_count(labels: &[u32]) -> usize {
    compact_labels(labels).1
}

/// Renumbers labels densely as `numpy.unique(labels, return_inverse=True)` does: the
/// smallest label becomes 0, the next 1, ... Returns `(dense label per entry, number of
/// distinct labels)`. O(n) for labels below 4n (a lookup table), O(n log n) otherwise.
pub fn compact_labels(labels: &[u32]) -> (Vec<u32>, usize) {
    let max = labels.iter().copied().max().unwrap_or(0) as usize;
    if max < 4 * labels.len().max(1) {
        // labels below 4 N (always, for labels written by a segmenter): a lookup table
        // in value order instead of a sort, the same numbering
        let mut table = vec![u32::MAX; max + 1];
        for &l in labels {
            table[l as usize] = 0;
        }
        let mut k = 0u32;
        for t in table.iter_mut().filter(|t| **t == 0) {
            *t = k;
            k += 1;
        }
        let dense = labels.iter().map(|&l| table[l as usize]).collect();
        return (dense, k as usize);
    }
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
        // the table path (labels below 4 N) and the sorted path (a label far above)
        let (d, k) = compact_labels(&[4, 9, 4, 0, 9, 2, 2, 2, 0, 9]);
        assert_eq!((d, k), (vec![2, 3, 2, 0, 3, 1, 1, 1, 0, 3], 4));
        let (d, k) = compact_labels(&[4, 9, 4, 0, 9, 2, 2, 2, 0, 1 << 30]);
        assert_eq!((d, k), (vec![2, 3, 2, 0, 3, 1, 1, 1, 0, 4], 5));
        assert_eq!(segment_count(&[]), 0);
        assert_eq!(segment_count(&[5, 5, 5]), 1);
    }
}
