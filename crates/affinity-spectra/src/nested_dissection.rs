//! Fill-reducing nested-dissection ordering of a symmetric sparsity pattern.
//!
//! METIS's `METIS_NodeND` (Karypis & Kumar, "A fast and high quality multilevel scheme
//! for partitioning irregular graphs", SIAM J. Sci. Comput. 20(1), 1998; George 1973 for
//! nested dissection): the graph of the off-diagonal pattern is split recursively by
//! small vertex separators found on a coarsened graph, the separators numbered last, and
//! the small leaf subgraphs ordered by multiple minimum degree. On planar-like graphs
//! (triangle-mesh Laplacians) this gives `O(n log n)` Cholesky fill against the
//! approximate minimum degree ordering's larger constant: at 1.77M rows (mesh 317
//! subdivided three times) 112M factor values against AMD's 224M.
//!
//! METIS is deterministic for a fixed seed (its default one is used), so the ordering
//! and everything computed from it depend on the pattern only. Its random number
//! generator (GKlib's Mersenne twister) is one process-wide static, so calls are
//! serialised by [`METIS_LOCK`]: two threads ordering at once would otherwise draw from
//! each other's stream and the orderings would depend on timing.

use crate::error::Error;
use metis_sys as m;
use std::sync::Mutex;

/// Serialises METIS calls (its random number state is shared by the process).
static METIS_LOCK: Mutex<()> = Mutex::new(());

/// The fill-reducing permutation of the symmetric `n x n` pattern given by its lower
/// triangle in compressed sparse column form (`col_ptr`: `n + 1` offsets into `rows`,
/// row indices `>= j` in column `j`; the diagonal may be present and is ignored).
///
/// Returns `(fwd, inv)`: `fwd[k]` is the original index of the `k`-th row in elimination
/// order and `inv[fwd[k]] = k` (faer's [`PermRef`](faer::perm::PermRef) convention, and
/// METIS's `perm` / `iperm`).
///
/// Fails when the pattern has more than `i32::MAX` off-diagonal entries counted in both
/// triangles (METIS's 32-bit indices), when an index is out of range, or when METIS
/// reports an error (out of memory).
pub(crate) fn nested_dissection(
    n: usize,
    col_ptr: &[u32],
    rows: &[u32],
) -> Result<(Vec<u32>, Vec<u32>), Error> {
    if col_ptr.len() != n + 1 || col_ptr[n] as usize != rows.len() {
        return Err(Error::invalid("nested dissection: inconsistent pattern"));
    }
    let too_big =
        || Error::invalid("nested dissection: pattern too large for METIS's 32-bit indices");
    // full symmetric adjacency without the diagonal (METIS rejects self-loops)
    let mut deg = vec![0usize; n];
    for j in 0..n {
        for &i in &rows[col_ptr[j] as usize..col_ptr[j + 1] as usize] {
            let i = i as usize;
            if i >= n || i < j {
                return Err(Error::invalid(
                    "nested dissection: row index outside the lower triangle",
                ));
            }
            if i != j {
                deg[i] += 1;
                deg[j] += 1;
            }
        }
    }
    let mut xadj: Vec<i32> = Vec::with_capacity(n + 1);
    xadj.push(0i32);
    let mut total = 0usize;
    for &d in &deg {
        total += d;
        xadj.push(i32::try_from(total).map_err(|_| too_big())?);
    }
    let mut fill: Vec<usize> = xadj[..n].iter().map(|&x| x as usize).collect();
    let mut adjncy = vec![0i32; total];
    for j in 0..n {
        for &i in &rows[col_ptr[j] as usize..col_ptr[j + 1] as usize] {
            let i = i as usize;
            if i != j {
                adjncy[fill[i]] = j as i32;
                fill[i] += 1;
                adjncy[fill[j]] = i as i32;
                fill[j] += 1;
            }
        }
    }
    drop(fill);
    drop(deg);

    let perm = if n == 0 {
        Vec::new()
    } else {
        metis_node_nd(&mut xadj, &mut adjncy)?
    };
    drop(adjncy);
    // check it is a permutation before handing it to the factorisation
    let mut seen = vec![false; n];
    for &p in &perm {
        let p = Some(p as usize).filter(|&p| p < n && !seen[p]);
        match p {
            Some(p) => seen[p] = true,
            None => {
                return Err(Error::numerical(
                    "nested dissection: METIS returned no permutation",
                ))
            }
        }
    }
    let fwd = perm;
    let mut inv = vec![0u32; n];
    for (k, &p) in fwd.iter().enumerate() {
        inv[p as usize] = k as u32;
    }
    Ok((fwd, inv))
}

/// METIS_NodeND of the graph with adjacency offsets `xadj` (`n + 1`, `n >= 1`) into the
/// lists `adjncy` (both directions, no loops), METIS's default options and 0-based
/// numbering; returns the elimination order (`perm`: original index of each position).
fn metis_node_nd(xadj: &mut [i32], adjncy: &mut [i32]) -> Result<Vec<u32>, Error> {
    let n = xadj.len() - 1;
    let mut options = [0 as m::idx_t; m::METIS_NOPTIONS as usize];
    let mut perm = vec![0 as m::idx_t; n];
    let mut iperm = vec![0 as m::idx_t; n];
    let mut nvtxs = i32::try_from(n).map_err(|_| {
        Error::invalid("nested dissection: pattern too large for METIS's 32-bit indices")
    })?;
    // a poisoned lock only means another ordering panicked; METIS keeps no state we rely
    // on across calls besides the seeded generator, which each call re-seeds
    let guard = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    // SAFETY: `xadj` has n + 1 offsets into `adjncy`, every adjacency index is in 0..n
    // and no vertex lists itself, `options` has METIS_NOPTIONS entries and `perm`, `iperm`
    // have n; METIS reads the graph and writes only `perm` and `iperm` (and `options` in
    // SetDefaultOptions). No vertex weights (null).
    let status = unsafe {
        m::METIS_SetDefaultOptions(options.as_mut_ptr());
        options[m::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
        m::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            std::ptr::null_mut(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    drop(guard);
    if status != m::rstatus_et_METIS_OK {
        return Err(Error::numerical(format!(
            "nested dissection: METIS_NodeND failed (status {status})"
        )));
    }
    Ok(perm.into_iter().map(|p| p as u32).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lower-triangle CSC pattern (with diagonal) of the graph with the given edges.
    fn lower_pattern(n: usize, edges: &[(usize, usize)]) -> (Vec<u32>, Vec<u32>) {
        let mut cols: Vec<Vec<u32>> = (0..n).map(|j| vec![j as u32]).collect();
        for &(a, b) in edges {
            let (i, j) = (a.max(b), a.min(b));
            cols[j].push(i as u32);
        }
        let mut col_ptr = vec![0u32];
        let mut rows = Vec::new();
        for mut c in cols {
            c.sort_unstable();
            rows.extend(c);
            col_ptr.push(rows.len() as u32);
        }
        (col_ptr, rows)
    }

    fn grid_edges(w: usize, h: usize) -> Vec<(usize, usize)> {
        let mut e = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let v = y * w + x;
                if x + 1 < w {
                    e.push((v, v + 1));
                }
                if y + 1 < h {
                    e.push((v, v + w));
                }
            }
        }
        e
    }

    #[test]
    fn returns_a_permutation_and_its_inverse() {
        // a grid, a second component and an isolated vertex
        let (w, h) = (60, 50);
        let mut edges = grid_edges(w, h);
        let n = w * h + 4;
        edges.extend([(w * h, w * h + 1), (w * h + 1, w * h + 2)]);
        let (cp, rows) = lower_pattern(n, &edges);
        let (fwd, inv) = nested_dissection(n, &cp, &rows).unwrap();
        let mut sorted = fwd.clone();
        sorted.sort_unstable();
        assert!(sorted.iter().enumerate().all(|(k, &p)| p as usize == k));
        for (k, &p) in fwd.iter().enumerate() {
            assert_eq!(inv[p as usize] as usize, k);
        }
        // deterministic: the same pattern gives the same ordering
        assert_eq!(nested_dissection(n, &cp, &rows).unwrap().0, fwd);
        assert_eq!(nested_dissection(0, &[0], &[]).unwrap(), (vec![], vec![]));
    }

    /// Fill of the elimination in order `fwd` (symbolic Cholesky by elimination sets).
    fn fill_count(n: usize, edges: &[(usize, usize)], inv: &[u32]) -> usize {
        use std::collections::BTreeSet;
        let mut adj: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
        for &(a, b) in edges {
            let (a, b) = (inv[a] as usize, inv[b] as usize);
            adj[a].insert(b);
            adj[b].insert(a);
        }
        let mut nnz = 0;
        for k in 0..n {
            let later: Vec<usize> = adj[k].iter().copied().filter(|&j| j > k).collect();
            nnz += later.len();
            for (x, &a) in later.iter().enumerate() {
                for &b in &later[x + 1..] {
                    adj[a].insert(b);
                    adj[b].insert(a);
                }
            }
        }
        nnz
    }

    #[test]
    fn separators_come_last() {
        // On a 2-D grid the fill of nested dissection stays near George's O(n log n), far
        // below the natural (banded) order's n * w; the inverse permutation (the
        // convention mixed up: separators first) fills in.
        let (w, h) = (40, 40);
        let edges = grid_edges(w, h);
        let (cp, rows) = lower_pattern(w * h, &edges);
        let (fwd, inv) = nested_dissection(w * h, &cp, &rows).unwrap();
        let natural: Vec<u32> = (0..(w * h) as u32).collect();
        let nd = fill_count(w * h, &edges, &inv);
        let banded = fill_count(w * h, &edges, &natural);
        let mixed_up = fill_count(w * h, &edges, &fwd);
        assert!(
            nd * 2 < banded,
            "nested dissection fill {nd}, natural order {banded}"
        );
        assert!(
            nd * 2 < mixed_up,
            "nested dissection fill {nd}, inverse order {mixed_up}"
        );
    }

    #[test]
    fn rejects_inconsistent_patterns() {
        assert!(nested_dissection(3, &[0, 1, 2], &[0, 1]).is_err());
        // row index above the diagonal
        assert!(nested_dissection(2, &[0, 1, 2], &[1, 0]).is_err());
        // out of range
        assert!(nested_dissection(2, &[0, 2, 3], &[0, 5, 1]).is_err());
    }
}
