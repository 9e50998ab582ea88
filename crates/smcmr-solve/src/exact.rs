//! Scheme 3, lagged diffusivity with exact inner solves: each linear system
//! `(I + L_a) u = f` is solved by a sparse Cholesky factorisation (faer).

use crate::diffusivity::Scratch;
use crate::energy::energy_of;
use crate::model::Model;
use crate::solve::{rel_change, ChannelLog};
use crate::{Error, SolveParams};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{MatMut, Side};
use mesh_io::VertexGraph;

/// Sparsity pattern of `I + L` for a vertex graph (column `l` holds rows `N(l) U {l}`,
/// ascending) with its symbolic Cholesky factorisation, shared by all channels.
pub(crate) struct Pattern {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Value slot of the diagonal entry of every column.
    diag: Vec<usize>,
    /// Value slot of every adjacency entry `(l, j)` (row `j`, column `l`).
    slot: Vec<usize>,
    symbolic: SymbolicLlt<usize>,
}

impl Pattern {
    /// Builds the pattern and its symbolic factorisation (fill-reducing ordering by faer).
    ///
    /// # Errors
    /// [`Error::Numerical`] if faer's symbolic analysis fails (out of memory).
    pub fn new(graph: &VertexGraph) -> Result<Self, Error> {
        let n = graph.n_vertices();
        let off = &graph.offsets;
        let nb = &graph.neighbors;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(nb.len() + n);
        let mut diag = vec![0usize; n];
        let mut slot = vec![0usize; nb.len()];
        col_ptr.push(0);
        for l in 0..n {
            let mut placed = false;
            for e in off[l]..off[l + 1] {
                let j = nb[e] as usize;
                if !placed && j > l {
                    diag[l] = row_idx.len();
                    row_idx.push(l);
                    placed = true;
                }
                slot[e] = row_idx.len();
                row_idx.push(j);
            }
            if !placed {
                diag[l] = row_idx.len();
                row_idx.push(l);
            }
            col_ptr.push(row_idx.len());
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = SymbolicLlt::try_new(sym, Side::Lower)
            .map_err(|e| Error::numerical(format!("symbolic Cholesky failed: {e:?}")))?;
        Ok(Pattern {
            col_ptr,
            row_idx,
            diag,
            slot,
            symbolic,
        })
    }

    /// Solves `(I + L_a) x = rhs` exactly (to rounding) into `x`.
    fn solve(
        &self,
        m: &Model<'_>,
        a: &[f64],
        rhs: &[f64],
        values: &mut [f64],
        x: &mut [f64],
    ) -> Result<(), Error> {
        let llt = self.factor(m.graph, a, values)?;
        x.copy_from_slice(rhs);
        llt.solve_in_place(MatMut::from_column_major_slice_mut(x, m.n(), 1));
        Ok(())
    }

    /// Solves `(I + L_a) X = B` for the `d` columns of the column-major `x` (holding `B`
    /// on entry) with one factorisation.
    pub(crate) fn solve_columns(
        &self,
        graph: &VertexGraph,
        a: &[f64],
        values: &mut [f64],
        x: &mut [f64],
        d: usize,
    ) -> Result<(), Error> {
        let llt = self.factor(graph, a, values)?;
        llt.solve_in_place(MatMut::from_column_major_slice_mut(
            x,
            graph.n_vertices(),
            d,
        ));
        Ok(())
    }

    /// The numeric Cholesky factorisation of `I + L_a` (`values` is scratch of the
    /// pattern's length).
    fn factor(
        &self,
        graph: &VertexGraph,
        a: &[f64],
        values: &mut [f64],
    ) -> Result<Llt<usize, f64>, Error> {
        let n = graph.n_vertices();
        let off = &graph.offsets;
        for l in 0..n {
            let mut d = 1.0;
            for e in off[l]..off[l + 1] {
                d += a[e];
                values[self.slot[e]] = -a[e];
            }
            values[self.diag[l]] = d;
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let mat = SparseColMatRef::new(sym, values);
        Llt::try_new_with_symbolic(self.symbolic.clone(), mat, Side::Lower)
            .map_err(|e| Error::numerical(format!("sparse Cholesky failed: {e:?}")))
    }

    /// Number of stored entries (length of the `values` scratch).
    pub(crate) fn len(&self) -> usize {
        self.row_idx.len()
    }
}

/// From `u^0 = f`: freeze `a = a(u^{k-1})`, solve `(I + L_a) u^k = f` by sparse Cholesky,
/// until `|u^k - u^{k-1}| / |u^{k-1}| < tol` or `max_iter` iterations. Its limit is a
/// stationary point of `J` (for `1 <= p <= 2` the global minimiser); every iteration
/// decreases `J` (majorise-minimise, see the IRLS scheme).
///
/// # Errors
/// [`Error::Numerical`] if the factorisation fails or an iterate becomes non-finite.
pub(crate) fn run(
    m: &Model<'_>,
    params: &SolveParams,
    pattern: &Pattern,
) -> Result<(Vec<f64>, ChannelLog), Error> {
    let mut s = Scratch::new(m);
    let mut u = m.f.to_vec();
    let mut next = vec![0.0; m.n()];
    let mut values = vec![0.0; pattern.row_idx.len()];
    let mut log = ChannelLog::start(m.eps, energy_of(m, &u, &mut s.g));
    for k in 0..params.max_iter {
        s.coefficients_at(m, &u);
        pattern.solve(m, &s.a, m.f, &mut values, &mut next)?;
        let rc = rel_change(&next, &u);
        std::mem::swap(&mut u, &mut next);
        let j = energy_of(m, &u, &mut s.g);
        if !(j.is_finite() && rc.is_finite()) {
            return Err(Error::numerical(format!(
                "exact iterate became non-finite at iteration {}",
                k + 1
            )));
        }
        log.push(j, rc, 1);
        if rc < params.tol {
            break;
        }
    }
    log.residual = crate::gradient::residual_of(m, &u, &mut s);
    Ok((u, log))
}
