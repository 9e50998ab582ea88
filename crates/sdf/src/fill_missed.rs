//! Values for mesh elements (faces or vertices) none of whose rays counted.
//!
//! Breadth-first propagation over an adjacency graph in CSR form: the missed elements
//! adjacent to a valid element form layer 1 and each gets the mean of its valid
//! neighbours; layer `k + 1` (missed elements adjacent to layer `k`) gets the mean of its
//! neighbours in layers `< k + 1`, and so on. This extends CGAL's
//! `Postprocess_sdf_values::check_missing_sdf_values` (mean of valid edge neighbours) to
//! missed regions wider than one element. Elements in connected components without any
//! valid element get the mean of all valid values, or 0 when there is none.

/// Fills `values[i]` for every `i` with `!valid[i]` (module docs); valid entries are left
/// untouched. `offsets` (length `n + 1`) and `neighbors` are a CSR adjacency over the
/// `n = values.len()` elements.
///
/// Returns the number of elements that were filled. Entries of `neighbors` that are
/// `>= n` and inconsistent lengths are ignored (treated as missing adjacency), never a
/// panic.
pub fn fill_missed(
    values: &mut [f64],
    valid: &[bool],
    offsets: &[usize],
    neighbors: &[u32],
) -> usize {
    let n = values.len();
    let valid_at = |i: usize| valid.get(i).copied().unwrap_or(false);
    let adj = |i: usize| -> &[u32] {
        match (offsets.get(i), offsets.get(i + 1)) {
            (Some(&a), Some(&b)) if a <= b && b <= neighbors.len() => &neighbors[a..b],
            _ => &[],
        }
    };
    let mut known: Vec<bool> = (0..n).map(valid_at).collect();
    let n_missed = known.iter().filter(|k| !**k).count();
    if n_missed == 0 {
        return 0;
    }
    let mut in_layer = vec![false; n];
    let mut layer: Vec<usize> = Vec::new();
    for i in 0..n {
        if !known[i]
            && adj(i)
                .iter()
                .any(|&j| (j as usize) < n && known[j as usize])
        {
            in_layer[i] = true;
            layer.push(i);
        }
    }
    let mut new_vals: Vec<f64> = Vec::new();
    while !layer.is_empty() {
        new_vals.clear();
        for &i in &layer {
            let (mut s, mut c) = (0.0, 0usize);
            for &j in adj(i) {
                let j = j as usize;
                if j < n && known[j] {
                    s += values[j];
                    c += 1;
                }
            }
            new_vals.push(if c > 0 { s / c as f64 } else { 0.0 });
        }
        for (&i, &v) in layer.iter().zip(&new_vals) {
            values[i] = v;
            known[i] = true;
        }
        let mut next = Vec::new();
        for &i in &layer {
            for &j in adj(i) {
                let j = j as usize;
                if j < n && !known[j] && !in_layer[j] {
                    in_layer[j] = true;
                    next.push(j);
                }
            }
        }
        layer = next;
    }
    if known.iter().any(|k| !*k) {
        let (mut s, mut c) = (0.0, 0usize);
        for i in 0..n {
            if valid_at(i) {
                s += values[i];
                c += 1;
            }
        }
        let fallback = if c > 0 { s / c as f64 } else { 0.0 };
        for i in 0..n {
            if !known[i] {
                values[i] = fallback;
            }
        }
    }
    n_missed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Path graph 0 - 1 - 2 - 3 - 4 plus an isolated element 5.
    fn path() -> (Vec<usize>, Vec<u32>) {
        (vec![0, 1, 3, 5, 7, 8, 8], vec![1, 0, 2, 1, 3, 2, 4, 3])
    }

    #[test]
    fn propagates_layer_by_layer_and_falls_back_to_mean() {
        let (o, nb) = path();
        let mut v = [1.0, f64::NAN, f64::NAN, f64::NAN, 5.0, f64::NAN];
        let valid = [true, false, false, false, true, false];
        assert_eq!(fill_missed(&mut v, &valid, &o, &nb), 4);
        // layer 1: {1, 3} from their valid neighbours; layer 2: {2} = mean(1, 3)
        assert_eq!(v, [1.0, 1.0, 3.0, 5.0, 5.0, 3.0]);
    }

    #[test]
    fn nothing_valid_gives_zero() {
        let (o, nb) = path();
        let mut v = [f64::NAN; 6];
        assert_eq!(fill_missed(&mut v, &[false; 6], &o, &nb), 6);
        assert!(v.iter().all(|x| *x == 0.0));
    }
}
