//! Validation of a caller-supplied [`VertexGraph`] before it is indexed.

use crate::Error;
use mesh_io::VertexGraph;

/// Checks that `graph` is a well-formed symmetric CSR adjacency as built by
/// [`VertexGraph::new`]: `offsets[0] == 0`, non-decreasing, `offsets[n] == neighbors.len()`,
/// every row strictly ascending, without self loops, indices `< n`, and `j in N(l)` iff
/// `l in N(j)`. Cost O(#entries log max-degree).
///
/// # Errors
/// [`Error::Input`] naming the first offending vertex.
pub fn check_graph(graph: &VertexGraph) -> Result<(), Error> {
    let off = &graph.offsets;
    let nb = &graph.neighbors;
    if off.is_empty() || off[0] != 0 {
        return Err(Error::input("graph offsets must start with 0"));
    }
    let n = off.len() - 1;
    if off[n] != nb.len() {
        return Err(Error::input("graph offsets must end at neighbors.len()"));
    }
    for l in 0..n {
        if off[l + 1] < off[l] {
            return Err(Error::input(format!(
                "graph offsets decrease at vertex {l}"
            )));
        }
    }
    for l in 0..n {
        let row = &nb[off[l]..off[l + 1]];
        for (k, &j) in row.iter().enumerate() {
            let j = j as usize;
            if j >= n {
                return Err(Error::input(format!("vertex {l} has neighbour {j} >= {n}")));
            }
            if j == l {
                return Err(Error::input(format!("vertex {l} is its own neighbour")));
            }
            if k > 0 && row[k - 1] as usize >= j {
                return Err(Error::input(format!(
                    "neighbours of vertex {l} are not strictly ascending"
                )));
            }
        }
    }
    for l in 0..n {
        for &j in &nb[off[l]..off[l + 1]] {
            let j = j as usize;
            if nb[off[j]..off[j + 1]].binary_search(&(l as u32)).is_err() {
                return Err(Error::input(format!(
                    "graph is not symmetric: {j} in N({l}) but not {l} in N({j})"
                )));
            }
        }
    }
    Ok(())
}

/// A graph whose neighbour indices were all checked to be `< n` (once per solve), so that
/// the CG matrix passes ([`crate::cg`], [`crate::block_cg`]) gather without bounds checks.
pub(crate) struct InRange<'g> {
    pub graph: &'g VertexGraph,
    pub n: usize,
}

impl<'g> InRange<'g> {
    /// # Panics
    /// If a neighbour index is `>= graph.n_vertices()` (callers pass graphs that passed
    /// [`check_graph`]).
    pub fn new(graph: &'g VertexGraph) -> Self {
        let n = graph.n_vertices();
        assert!(
            graph.neighbors.iter().all(|&j| (j as usize) < n),
            "CG: neighbour index out of range"
        );
        InRange { graph, n }
    }
}

/// For every CSR entry `(l, j)` the index of its mirror entry `(j, l)`. Requires a graph
/// that passed [`check_graph`] (entries not found map to themselves).
pub(crate) fn mirror_index(graph: &VertexGraph) -> Vec<usize> {
    let off = &graph.offsets;
    let nb = &graph.neighbors;
    let n = graph.n_vertices();
    let mut out = vec![0usize; nb.len()];
    for l in 0..n {
        for e in off[l]..off[l + 1] {
            let j = nb[e] as usize;
            out[e] = match nb[off[j]..off[j + 1]].binary_search(&(l as u32)) {
                Ok(k) => off[j] + k,
                Err(_) => e,
            };
        }
    }
    out
}
