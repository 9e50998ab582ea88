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
//! serialised by a process-wide lock: two threads ordering at once would otherwise draw from
//! each other's stream and the orderings would depend on timing.

use crate::error::Error;
use mesh_io::VertexGraph;
use metis_sys as m;
use std::sync::Mutex;

/// Serialises METIS calls (its random number state is shared by the process).
static METIS_LOCK: Mutex<()> = Mutex::new(());

/// From this many rows on, the eigensolver orders its factorisation by nested dissection
/// ([`fill_reducing_ordering`]) instead of faer's approximate minimum degree: on
/// planar-like graphs its fill grows as `n log n`. Measured on 317 subdivided to 1.77M
/// rows (both cores, same session): 112M factor values against AMD's 224M (0.9 against
/// 1.8 GB), the spectra command's peak 2.39 against 3.22 GB; ordering 14-16 s against
/// AMD's 3.4 s (METIS runs on one thread) but the numeric factorisation 7.4 against 18 s
/// and the 100 solves 12.3 against 17.4 s, so the time is about even: the spectra
/// command took 49.2 against 57.5 s in one pair of runs, 37.3 against 37.2 s and 44.3
/// against 43.1 s in two alternating pairs later. At 443.6k rows: 24.3M against 43.7M
/// values. On the benchmark's meshes (n <= 28k) the two orderings are about even (mesh
/// 1: 98k against AMD's 92k values), so they keep AMD and their bits.
pub const NESTED_DISSECTION_FROM_ROWS: usize = 200_000;

/// A fill-reducing permutation of a symmetric sparsity pattern, and a fingerprint of the
/// pattern it was computed for.
///
/// `fwd[k]` is the original index of the `k`-th row in elimination order and
/// `inv[fwd[k]] = k` (faer's [`PermRef`](faer::perm::PermRef) convention, and METIS's
/// `perm` / `iperm`).
#[derive(Clone, Debug, PartialEq)]
pub struct FillOrdering {
    pub(crate) fwd: Vec<u32>,
    pub(crate) inv: Vec<u32>,
    pattern: u64,
}

impl FillOrdering {
    /// Number of rows.
    pub fn n(&self) -> usize {
        self.fwd.len()
    }

    /// Whether this ordering was computed for the off-diagonal pattern of `n` rows with
    /// offsets `offsets` into the sorted column lists `cols` (a [`crate::SymCsr`]'s).
    pub(crate) fn is_for(&self, n: usize, offsets: &[usize], cols: &[u32]) -> bool {
        self.n() == n && self.pattern == fingerprint(n, offsets, cols)
    }
}

/// The ordering the eigensolver uses for an `n`-row matrix on the pattern of `graph`
/// (the affinity matrix's off-diagonal pattern is its mesh's vertex graph): METIS's nested
/// dissection from [`NESTED_DISSECTION_FROM_ROWS`] rows, `None` below (the factorisation
/// then uses faer's approximate minimum degree). Computing it ahead, beside the stages
/// that build the matrix, and handing it to
/// [`smallest_eigenpairs_ordered`](crate::lanczos::smallest_eigenpairs_ordered) gives the
/// same eigenpairs bit for bit as letting the eigensolver order the matrix itself: the
/// same graph reaches METIS in the same form. Takes about 11.5 s on one thread at 1.77M
/// vertices.
///
/// # Errors
/// [`Error::Invalid`] for a graph too large for METIS's 32-bit indices,
/// [`Error::Numerical`] when METIS fails (out of memory) or returns no permutation.
pub fn fill_reducing_ordering(graph: &VertexGraph) -> Result<Option<FillOrdering>, Error> {
    let n = graph.n_vertices();
    if n < NESTED_DISSECTION_FROM_ROWS {
        return Ok(None);
    }
    order_pattern(n, &graph.offsets, &graph.neighbors).map(Some)
}

/// A 64-bit fingerprint of the off-diagonal pattern of `n` rows (`cols[offsets[i]..
/// offsets[i+1]]`, diagonal entries skipped): row lengths and column indices, mixed
/// word by word (FxHash's multiply-rotate step). It tells the vertex graph an ordering
/// was computed from apart from another graph; it is no protection against a crafted
/// collision, and needs none (any permutation gives a correct factorisation).
fn fingerprint(n: usize, offsets: &[usize], cols: &[u32]) -> u64 {
    const K: u64 = 0x51_7c_c1_b7_27_22_0a_95;
    let mix = |h: u64, w: u64| (h.rotate_left(5) ^ w).wrapping_mul(K);
    let mut h = mix(0, n as u64);
    for i in 0..n {
        let row = &cols[offsets[i]..offsets[i + 1]];
        let mut len = 0u64;
        for &j in row {
            if j as usize != i {
                h = mix(h, j as u64);
                len += 1;
            }
        }
        h = mix(h, len | 1 << 63);
    }
    h
}

/// The nested-dissection ordering of the symmetric pattern of `n` rows given in full
/// (both triangles, compressed rows: row `i` holds `cols[offsets[i]..offsets[i + 1]]`,
/// strictly increasing, the diagonal allowed and ignored), as a [`SymCsr`](crate::SymCsr)
/// or a [`VertexGraph`] stores it. The pattern must be symmetric; both types guarantee
/// it.
///
/// # Errors
/// More than `i32::MAX` off-diagonal entries (METIS's 32-bit indices), an index out of
/// range or inconsistent offsets, or METIS reporting an error (out of memory).
pub(crate) fn order_pattern(
    n: usize,
    offsets: &[usize],
    cols: &[u32],
) -> Result<FillOrdering, Error> {
    if offsets.len() != n + 1 || offsets[n] != cols.len() || offsets.windows(2).any(|w| w[0] > w[1])
    {
        return Err(Error::invalid("nested dissection: inconsistent pattern"));
    }
    let too_big =
        || Error::invalid("nested dissection: pattern too large for METIS's 32-bit indices");
    // adjacency without the diagonal (METIS rejects self-loops), in the rows' order
    let mut xadj: Vec<i32> = Vec::with_capacity(n + 1);
    let mut adjncy: Vec<i32> = Vec::with_capacity(cols.len());
    xadj.push(0);
    for i in 0..n {
        for &j in &cols[offsets[i]..offsets[i + 1]] {
            if j as usize >= n {
                return Err(Error::invalid(
                    "nested dissection: column index out of range",
                ));
            }
            if j as usize != i {
                adjncy.push(i32::try_from(j).map_err(|_| too_big())?);
            }
        }
        xadj.push(i32::try_from(adjncy.len()).map_err(|_| too_big())?);
    }
    let perm = if n == 0 {
        Vec::new()
    } else {
        metis_node_nd(&mut xadj, &mut adjncy)?
    };
    drop((xadj, adjncy));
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
    Ok(FillOrdering {
        fwd,
        inv,
        pattern: fingerprint(n, offsets, cols),
    })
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

    /// Full CSR pattern of the graph with the given edges, with the diagonal when `diag`.
    fn pattern(n: usize, edges: &[(usize, usize)], diag: bool) -> (Vec<usize>, Vec<u32>) {
        let mut rows: Vec<Vec<u32>> = (0..n)
            .map(|i| if diag { vec![i as u32] } else { vec![] })
            .collect();
        for &(a, b) in edges {
            rows[a].push(b as u32);
            rows[b].push(a as u32);
        }
        let mut offsets = vec![0usize];
        let mut cols = Vec::new();
        for mut r in rows {
            r.sort_unstable();
            cols.extend(r);
            offsets.push(cols.len());
        }
        (offsets, cols)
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
        let (off, cols) = pattern(n, &edges, true);
        let o = order_pattern(n, &off, &cols).unwrap();
        let (fwd, inv) = (o.fwd.clone(), o.inv.clone());
        let mut sorted = fwd.clone();
        sorted.sort_unstable();
        assert!(sorted.iter().enumerate().all(|(k, &p)| p as usize == k));
        for (k, &p) in fwd.iter().enumerate() {
            assert_eq!(inv[p as usize] as usize, k);
        }
        // deterministic: the same pattern gives the same ordering
        assert_eq!(order_pattern(n, &off, &cols).unwrap(), o);
        // the diagonal is ignored: the same ordering and the same fingerprint without it
        let (off2, cols2) = pattern(n, &edges, false);
        let o2 = order_pattern(n, &off2, &cols2).unwrap();
        assert_eq!(o2, o);
        assert!(o.is_for(n, &off2, &cols2) && o2.is_for(n, &off, &cols));
        // another graph (one edge fewer) has another fingerprint
        let (off3, cols3) = pattern(n, &edges[1..], true);
        assert!(!o.is_for(n, &off3, &cols3));
        let empty = order_pattern(0, &[0], &[]).unwrap();
        assert_eq!((empty.fwd, empty.inv), (vec![], vec![]));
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
        let (off, cols) = pattern(w * h, &edges, true);
        let FillOrdering { fwd, inv, .. } = order_pattern(w * h, &off, &cols).unwrap();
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
        // offsets of the wrong length, not ending at the column count, decreasing
        assert!(order_pattern(3, &[0, 1, 2], &[0, 1]).is_err());
        assert!(order_pattern(2, &[0, 1, 3], &[1, 0]).is_err());
        assert!(order_pattern(2, &[0, 2, 1], &[1, 0]).is_err());
        // a column out of range
        assert!(order_pattern(2, &[0, 2, 3], &[0, 5, 1]).is_err());
    }
}
