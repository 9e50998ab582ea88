//! The `k` smallest non-trivial eigenpairs of a weighted graph Laplacian by shift-invert
//! thick-restart block Lanczos.
//!
//! Operator: `OP = (L + s I)^{-1}` applied through a sparse Cholesky factorisation
//! `L + s I = P^T G G^T P` (faer, simplicial or supernodal as faer chooses; faer's
//! approximate minimum degree ordering, from 200k rows METIS's nested dissection, which
//! halves the factor of a large mesh Laplacian), `s = shift * ||L||_inf`. The eigenvalues `theta` of `OP`
//! are `1 / (lambda + s)`, so the smallest `lambda` become the largest, best separated
//! `theta` (Ericsson & Ruhe 1980).
//!
//! Trivial pairs: a graph Laplacian with `c` connected components (of the graph of its
//! non-zero off-diagonal entries) has the `c` component indicator vectors as null space.
//! They are projected out of every Krylov vector, so the iteration works in their
//! orthogonal complement and returns only non-trivial pairs, whatever `c` is.
//!
//! Iteration: block Lanczos (Golub & Underwood 1977) with full re-orthogonalisation
//! (two classical Gram-Schmidt passes, "twice is enough", Giraud et al. 2005, as dense
//! matrix products) and thick restart (Wu & Simon 2000; for blocks, Zhou & Saad 2008):
//! the projected matrix `T = V^T OP V` is kept dense, its top Ritz vectors are kept at each
//! restart together with the pending residual block. A Ritz pair `(theta, y)` has residual
//! `||OP V y - theta V y|| = ||C y||` with `C` the coupling of the residual block; it is
//! converged when `||C y|| <= tol * theta`. Blocks handle repeated eigenvalues (up to the
//! block size) and make each Cholesky solve work on several right-hand sides at once.
//!
//! Solves: for 2 to 8 right-hand sides, own kernels sweep the factor with the right-hand
//! sides interleaved (`[f64; b]` per row, AVX2 when available): for supernodal factors
//! each supernode column once, with its off-diagonal rows gathered once per supernode
//! (about twice as fast as faer's multi-right-hand-side solve on mesh 317), and from 200k
//! rows the independent subtrees of the elimination tree on several threads; for
//! simplicial factors (many benchmark meshes) faer's column sweep, same operations, same
//! bits. Otherwise faer's solve.
//!
//! Small problems (n <= 400, or fewer non-trivial dimensions than the Lanczos basis
//! needs) use a dense eigendecomposition of `L + alpha P_c` where `P_c` projects onto the
//! component indicators and `alpha > ||L||` moves the trivial eigenvalues above the
//! spectrum.

use crate::error::Error;
use crate::nested_dissection::{order_pattern, FillOrdering, NESTED_DISSECTION_FROM_ROWS};
use crate::symcsr::SymCsr;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::perm::PermRef;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Accum, Mat, MatMut, MatRef, Side};
use faer::{Conj, Par};
use std::ops::Range;

/// Default number of non-trivial eigenpairs.
pub const DEFAULT_K: usize = 15;

/// Matrices up to this dimension are solved densely.
const DENSE_MAX: usize = 400;

/// Tuning of [`smallest_eigenpairs_with`].
#[derive(Clone, Debug, PartialEq)]
pub struct LanczosOptions {
    /// Block size `b` (number of vectors per Krylov step, >= 1; default 4).
    pub block_size: usize,
    /// Maximum number of basis vectors before a restart (0 = automatic:
    /// `max(2k + 2b, k + 4b)`, rounded up to a multiple of `b`).
    pub basis_size: usize,
    /// Relative residual tolerance in the shift-inverted problem,
    /// `||OP v - theta v|| <= tol * theta` (default 1e-10).
    pub tol: f64,
    /// Maximum number of restarts before giving up with a warning (default 300).
    pub max_restarts: usize,
    /// Shift relative to `||L||_inf` (default 1e-8).
    pub shift: f64,
    /// Seed of the deterministic random start block.
    pub seed: u64,
}

impl Default for LanczosOptions {
    fn default() -> Self {
        LanczosOptions {
            block_size: 4,
            basis_size: 0,
            tol: 1e-10,
            max_restarts: 300,
            shift: 1e-8,
            seed: 0x5eed,
        }
    }
}

/// Smallest non-trivial eigenpairs, in increasing eigenvalue order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Eigenpairs {
    /// Eigenvalues (Rayleigh quotients `v^T L v` of the unit vectors), increasing, in the
    /// units of the matrix entries.
    pub values: Vec<f64>,
    /// Eigenvectors scaled to `[-1, 1]` (divided by their largest absolute entry, as the
    /// paper does), each of length n, sign fixed so that the first entry of largest
    /// magnitude is `+1`.
    pub vectors: Vec<Vec<f64>>,
    /// The same eigenvectors with unit Euclidean norm (mutually orthogonal, same signs),
    /// for residual checks.
    pub unit_vectors: Vec<Vec<f64>>,
    /// Non-fatal problems: fewer pairs than requested, no convergence, large residuals.
    pub warnings: Vec<String>,
    /// Number of trivial (zero, per-component constant) eigenpairs skipped.
    pub n_trivial: usize,
    /// Number of single right-hand-side Cholesky solves performed (0 for the dense path).
    pub n_solves: usize,
}

impl LanczosOptions {
    /// The defaults for an `n`-row matrix: [`LanczosOptions::default`], with block size 2
    /// from 200k rows. There the nested-dissection factor is large and the smaller basis
    /// (22 instead of 28 vectors for 8 pairs) pays: 1.77M rows, 8 pairs, the spectra
    /// command 34.0-36.4 s with 2.12 GB at block size 4, 31.2-31.9 s with 1.94 GB at block
    /// size 2 (alternating runs, 2026-12-21). On the benchmark's meshes block size 2 gained
    /// nothing (spectra stage 24.4 against 23.9 s summed over the 304 meshes, within
    /// noise), so they keep 4 and their bits.
    pub fn for_rows(n: usize) -> Self {
        LanczosOptions {
            block_size: if n >= ND_FROM_ROWS { 2 } else { 4 },
            ..LanczosOptions::default()
        }
    }
}

/// The `k` smallest non-trivial eigenpairs of the graph Laplacian `l` with the default
/// options for its size ([`LanczosOptions::for_rows`]); see [`smallest_eigenpairs_with`].
///
/// # Errors
/// As [`smallest_eigenpairs_with`].
pub fn smallest_eigenpairs(l: &SymCsr, k: usize) -> Result<Eigenpairs, Error> {
    smallest_eigenpairs_with(l, k, &LanczosOptions::for_rows(l.n))
}

/// The `k` smallest non-trivial eigenpairs of `l`, which must be a weighted graph
/// Laplacian: symmetric (guaranteed by [`SymCsr`]), off-diagonal entries `<= 0`, every
/// row summing to zero (up to `1e-10 ||L||_inf`); such a matrix is positive
/// semi-definite with one zero eigenvalue per connected component.
///
/// The trivial pairs (per-component constants) are skipped whatever their number. When
/// fewer than `k` non-trivial pairs exist (`n - components < k`) all of them are returned
/// with a warning; `k == 0` returns nothing. Results are deterministic for fixed options
/// and thread count. See the module documentation for the method.
///
/// Output: [`Eigenpairs`] with `min(k, n - components)` pairs; eigenvalues in the units of
/// `l`, vectors of length `n`.
///
/// # Errors
/// [`Error::Invalid`] for an empty matrix, a positive off-diagonal entry, a non-zero row
/// sum, or bad options (`block_size == 0`, `tol` not in `(0, 1)`, `shift` not in
/// `(0, 1)`); [`Error::Numerical`] when the Cholesky factorisation fails even after
/// raising the shift 10^4-fold, or the dense eigensolver fails.
pub fn smallest_eigenpairs_with(
    l: &SymCsr,
    k: usize,
    opts: &LanczosOptions,
) -> Result<Eigenpairs, Error> {
    eigenpairs(Held::Borrowed(l), k, opts, None)
}

/// [`smallest_eigenpairs`] with the fill-reducing ordering computed ahead by
/// [`crate::fill_reducing_ordering`] from the matrix's vertex graph (for instance beside
/// the stages that build the matrix, since it needs only the mesh): the same eigenpairs,
/// bit for bit, without the ordering's time (about 11.5 s at 1.77M rows). `ordering` is
/// used only from [`crate::NESTED_DISSECTION_FROM_ROWS`] rows and only when it was
/// computed for `l`'s off-diagonal pattern; an ordering for another pattern is replaced
/// by the matrix's own, with a warning in [`Eigenpairs::warnings`]. Taken by value: it is
/// dropped once the matrix is factorised.
///
/// # Errors
/// As [`smallest_eigenpairs_with`].
pub fn smallest_eigenpairs_ordered(
    l: &SymCsr,
    k: usize,
    ordering: Option<FillOrdering>,
) -> Result<Eigenpairs, Error> {
    eigenpairs(
        Held::Borrowed(l),
        k,
        &LanczosOptions::for_rows(l.n),
        ordering,
    )
}

/// [`smallest_eigenpairs_ordered`] holding the matrix only while it is used: `l` is taken
/// by value and dropped as soon as the lower triangle of `L + sI` that the factorisation
/// reads is built (before the factorisation), and `again` is called once the
/// iteration has ended (and the factor is freed) to give the same matrix back for the
/// final Rayleigh quotients and residuals. Why: during the iteration the matrix is idle,
/// and at 1.77M rows it is 163 MB beside the factor (863 MB) and the basis (312 MB). The eigenpairs are those of [`smallest_eigenpairs_ordered`]
/// bit for bit when `again` gives the same matrix (tested); `again` is not called on the
/// dense path (small matrices), which keeps `l` throughout.
///
/// # Errors
/// As [`smallest_eigenpairs_with`]; [`Error::Invalid`] when `again` fails (with its
/// message) or gives a matrix of another dimension or pattern size.
pub fn smallest_eigenpairs_releasing<E: std::fmt::Display>(
    l: SymCsr,
    k: usize,
    ordering: Option<FillOrdering>,
    again: impl FnOnce() -> Result<SymCsr, E>,
) -> Result<Eigenpairs, Error> {
    let opts = LanczosOptions::for_rows(l.n);
    let again: Box<dyn FnOnce() -> Result<SymCsr, String> + '_> =
        Box::new(move || again().map_err(|e| e.to_string()));
    eigenpairs(Held::Released { l: Some(l), again }, k, &opts, ordering)
}

/// The matrix as the eigensolver holds it: borrowed for the whole computation, or owned
/// and let go of once factorised ([`smallest_eigenpairs_releasing`]).
enum Held<'a> {
    Borrowed(&'a SymCsr),
    Released {
        /// `None` once let go of.
        l: Option<SymCsr>,
        again: Box<dyn FnOnce() -> Result<SymCsr, String> + 'a>,
    },
}

impl<'a> Held<'a> {
    fn matrix(&self) -> Result<&SymCsr, Error> {
        match self {
            Held::Borrowed(l) => Ok(l),
            Held::Released { l: Some(l), .. } => Ok(l),
            Held::Released { l: None, .. } => Err(Error::numerical(
                "internal: the matrix was let go of too early",
            )),
        }
    }

    /// Drops an owned matrix (a borrowed one stays with its owner).
    fn let_go(&mut self) {
        if let Held::Released { l, .. } = self {
            *l = None;
        }
    }

    /// The matrix for the final Rayleigh quotients: the one held, or the one `again`
    /// gives back, checked against the dimension `n` and entry count `nnz` of the first.
    fn back(self, n: usize, nnz: usize) -> Result<std::borrow::Cow<'a, SymCsr>, Error> {
        use std::borrow::Cow;
        match self {
            Held::Borrowed(l) => Ok(Cow::Borrowed(l)),
            Held::Released { l: Some(l), .. } => Ok(Cow::Owned(l)),
            Held::Released { l: None, again } => {
                let l = again().map_err(|e| {
                    Error::invalid(format!(
                        "the matrix could not be got back for the Rayleigh quotients: {e}"
                    ))
                })?;
                if l.n != n || l.nnz() != nnz {
                    return Err(Error::invalid(format!(
                        "the matrix given back is {} x {} with {} entries, not the {n} x {n} \
                         with {nnz} entries factorised",
                        l.n,
                        l.n,
                        l.nnz()
                    )));
                }
                Ok(Cow::Owned(l))
            }
        }
    }
}

fn eigenpairs(
    mut held: Held<'_>,
    k: usize,
    opts: &LanczosOptions,
    ordering: Option<FillOrdering>,
) -> Result<Eigenpairs, Error> {
    let l = held.matrix()?;
    let n = l.n;
    let nnz = l.nnz();
    if n == 0 {
        return Err(Error::invalid("empty matrix"));
    }
    if opts.block_size == 0 {
        return Err(Error::invalid("block_size must be >= 1"));
    }
    if !(opts.tol > 0.0 && opts.tol < 1.0) {
        return Err(Error::invalid(format!(
            "tol must be in (0, 1), got {}",
            opts.tol
        )));
    }
    if !(opts.shift > 0.0 && opts.shift < 1.0) {
        return Err(Error::invalid(format!(
            "shift must be in (0, 1), got {}",
            opts.shift
        )));
    }
    let norm = l.norm_inf();
    for i in 0..n {
        let (s, e) = (l.offsets[i], l.offsets[i + 1]);
        let mut sum = 0.0;
        for p in s..e {
            if l.cols[p] as usize != i && l.vals[p] > 0.0 {
                return Err(Error::invalid(format!(
                    "positive off-diagonal entry ({i}, {}): not a graph Laplacian",
                    l.cols[p]
                )));
            }
            sum += l.vals[p];
        }
        if sum.abs() > 1e-10 * norm {
            return Err(Error::invalid(format!(
                "row {i} sums to {sum:e}, not 0: not a graph Laplacian"
            )));
        }
    }
    let consts = Constants::new(l);
    let n_eff = n - consts.count;
    let mut out = Eigenpairs {
        n_trivial: consts.count,
        ..Default::default()
    };
    let nev = k.min(n_eff);
    if nev < k {
        out.warnings.push(format!(
            "only {n_eff} non-trivial eigenpairs exist ({n} vertices, {} components); returning {nev} of the {k} requested",
            consts.count
        ));
    }
    if nev == 0 {
        return Ok(out);
    }
    let b = opts.block_size.min(nev);
    let auto = (2 * nev + 2 * b).max(nev + 4 * b);
    let m = if opts.basis_size == 0 {
        auto
    } else {
        opts.basis_size.max(nev + 2 * b)
    };
    let m = m.div_ceil(b) * b;
    let (vecs, n_solves) = if n <= DENSE_MAX || m + 2 * b > n_eff {
        (dense_smallest(l, &consts, nev, norm)?, 0)
    } else {
        let restart_rows = (n >= PAR_FROM_ROWS).then_some(RESTART_ROWS);
        block_lanczos(
            &mut held,
            &consts,
            nev,
            b,
            m,
            norm,
            opts,
            restart_rows,
            match ordering {
                _ if n < ND_FROM_ROWS => Ordering::Amd,
                Some(o) => Ordering::Given(o),
                None => Ordering::Nested,
            },
            &mut out.warnings,
        )?
    };
    out.n_solves = n_solves;
    let l = held.back(n, nnz)?;
    finish(&l, vecs, norm, &mut out);
    Ok(out)
}

/// Per-component constant vectors (the null space of a graph Laplacian).
struct Constants {
    comp: Vec<u32>,
    inv_size: Vec<f64>,
    count: usize,
}

impl Constants {
    fn new(l: &SymCsr) -> Self {
        // graph of the non-zero off-diagonal entries
        let n = l.n;
        let mut offsets = Vec::with_capacity(n + 1);
        let mut nb = Vec::with_capacity(l.nnz());
        offsets.push(0);
        for i in 0..n {
            for p in l.offsets[i]..l.offsets[i + 1] {
                if l.cols[p] as usize != i && l.vals[p] != 0.0 {
                    nb.push(l.cols[p]);
                }
            }
            offsets.push(nb.len());
        }
        let (comp, count) = mesh_io::topology::csr_components(&offsets, &nb);
        let mut size = vec![0usize; count];
        for &c in &comp {
            size[c as usize] += 1;
        }
        Constants {
            comp,
            inv_size: size.iter().map(|&s| 1.0 / s as f64).collect(),
            count,
        }
    }

    /// Removes the per-component mean of `x` (orthogonal projection onto the complement
    /// of the component indicators).
    fn project(&self, x: &mut [f64]) {
        if self.count == 1 {
            let mean = x.iter().sum::<f64>() * self.inv_size[0];
            x.iter_mut().for_each(|v| *v -= mean);
            return;
        }
        let mut sum = vec![0.0; self.count];
        for (v, &c) in x.iter().zip(&self.comp) {
            sum[c as usize] += v;
        }
        for (s, w) in sum.iter_mut().zip(&self.inv_size) {
            *s *= w;
        }
        for (v, &c) in x.iter_mut().zip(&self.comp) {
            *v -= sum[c as usize];
        }
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a deterministic source of start vectors.
struct SplitMix(u64);

impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm2(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Dense path: eigenvectors of `L + alpha sum_c u_c u_c^T` for the `nev` smallest
/// eigenvalues, `alpha = 2 ||L||_inf + 1` (above every eigenvalue of `L`), formed only
/// on the vertices of components with at least two vertices (a single-vertex component
/// has a zero row and only its trivial pair), so its size is at most `2 (n - c)`.
fn dense_smallest(
    l: &SymCsr,
    consts: &Constants,
    nev: usize,
    norm: f64,
) -> Result<Vec<Vec<f64>>, Error> {
    let n = l.n;
    let alpha = 2.0 * norm + 1.0;
    let keep: Vec<usize> = (0..n)
        .filter(|&i| consts.inv_size[consts.comp[i] as usize] < 1.0)
        .collect();
    let mut pos = vec![usize::MAX; n];
    for (p, &i) in keep.iter().enumerate() {
        pos[i] = p;
    }
    let m = keep.len();
    let mut a = Mat::<f64>::zeros(m, m);
    for (r, &i) in keep.iter().enumerate() {
        for p in l.offsets[i]..l.offsets[i + 1] {
            let c = pos[l.cols[p] as usize];
            if c != usize::MAX {
                a[(r, c)] = l.vals[p];
            }
        }
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); consts.count];
    for (r, &i) in keep.iter().enumerate() {
        members[consts.comp[i] as usize].push(r);
    }
    for (c, mem) in members.iter().enumerate() {
        let w = alpha * consts.inv_size[c];
        for &i in mem {
            for &j in mem {
                a[(i, j)] += w;
            }
        }
    }
    let evd = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::numerical(format!("dense eigensolver: {e:?}")))?;
    let u = evd.U();
    Ok((0..nev.min(m))
        .map(|j| {
            let mut v = vec![0.0; n];
            for (r, &i) in keep.iter().enumerate() {
                v[i] = u[(r, j)];
            }
            v
        })
        .collect())
}

/// Lower triangle of `L + s I` in compressed sparse column form (32-bit indices).
fn shifted_lower(l: &SymCsr, s: f64) -> Result<SparseColMat<u32, f64>, Error> {
    let n = l.n;
    let too_big = || Error::invalid("matrix has too many entries for 32-bit indices");
    let mut col_ptr: Vec<u32> = Vec::with_capacity(n + 1);
    let mut rows: Vec<u32> = Vec::with_capacity(l.nnz() / 2 + n);
    let mut vals: Vec<f64> = Vec::with_capacity(l.nnz() / 2 + n);
    col_ptr.push(0);
    for j in 0..n {
        let (a, e) = (l.offsets[j], l.offsets[j + 1]);
        let mut p = a + l.cols[a..e].partition_point(|&c| (c as usize) < j);
        let mut d = s;
        if p < e && l.cols[p] as usize == j {
            d += l.vals[p];
            p += 1;
        }
        rows.push(j as u32);
        vals.push(d);
        rows.extend_from_slice(&l.cols[p..e]);
        vals.extend_from_slice(&l.vals[p..e]);
        col_ptr.push(u32::try_from(rows.len()).map_err(|_| too_big())?);
    }
    let sym = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows);
    Ok(SparseColMat::new(sym, vals))
}

/// The diagonal of `l` (0 where no diagonal entry is stored).
fn diagonal(l: &SymCsr) -> Vec<f64> {
    (0..l.n)
        .map(|j| {
            let (a, e) = (l.offsets[j], l.offsets[j + 1]);
            let p = a + l.cols[a..e].partition_point(|&c| (c as usize) < j);
            if p < e && l.cols[p] as usize == j {
                l.vals[p]
            } else {
                0.0
            }
        })
        .collect()
}

/// Sets the diagonal of [`shifted_lower`]'s triangle `a` (the first entry of each column)
/// to `s + diag[j]`: the triangle `shifted_lower(l, s)` gives, bit for bit, with `diag` =
/// [`diagonal`]`(l)`.
fn reshift(a: &mut SparseColMat<u32, f64>, diag: &[f64], s: f64) {
    let starts: Vec<usize> = a.symbolic().col_ptr()[..diag.len()]
        .iter()
        .map(|&p| p as usize)
        .collect();
    let vals = a.val_mut();
    for (p, d) in starts.into_iter().zip(diag) {
        vals[p] = s + d;
    }
}

/// A sparse Cholesky factorisation `L + sI = P^T G G^T P` (AMD or a given ordering) with a
/// reusable solve workspace for `b` right-hand sides.
struct Factor {
    values: Vec<f64>,
    /// faer's symbolic factorisation and solve workspace, kept only when [`Factor::solve`]
    /// goes through faer's solve (block sizes outside `2..=8`, or no own layout): the own
    /// kernels below hold copies of what they read, and at 1.77M rows faer's structure
    /// and workspace were 0.13 GB of the heap at the eigensolver's peak (heaptrack).
    faer: Option<(SymbolicCholesky<u32>, MemBuffer)>,
    /// Supernodal layout copied out of the symbolic factorisation for [`Factor::solve`]'s
    /// own kernel, `None` when faer chose the simplicial factorisation.
    supernodes: Option<Supernodes>,
    /// The same for a simplicial factorisation.
    simplicial: Option<Simplicial>,
}

/// Supernode `s` covers factor columns `begin[s]..begin[s+1]`, its off-diagonal row
/// pattern is `rows[row_ptr[s]..row_ptr[s+1]]` and its values are the column-major dense
/// block `values[val_ptr[s]..val_ptr[s+1]]` of `width + pattern` rows (diagonal block
/// first, lower triangle used), as faer stores them.
struct Supernodes {
    begin: Vec<usize>,
    row_ptr: Vec<usize>,
    val_ptr: Vec<usize>,
    rows: Vec<u32>,
    /// Longest off-diagonal pattern of a supernode (the sweep's gather buffer).
    max_pattern: usize,
    /// `fwd[i]`: original index of permuted row `i`.
    fwd: Vec<usize>,
    /// Subtrees swept on several threads (large factors only).
    split: Option<TreeSplit>,
}

#[cfg(test)]
impl Supernodes {
    /// The structure without the split (test helper).
    fn clone_structure(&self) -> Supernodes {
        Supernodes {
            begin: self.begin.clone(),
            row_ptr: self.row_ptr.clone(),
            val_ptr: self.val_ptr.clone(),
            rows: self.rows.clone(),
            max_pattern: self.max_pattern,
            fwd: self.fwd.clone(),
            split: None,
        }
    }
}

/// From this many rows on (with a parallel [`Par`]), the supernodal sweeps run the
/// independent subtrees of the elimination tree on rayon's threads ([`TreeSplit`]).
/// The largest subtree task holds at most `1 / SPLIT_PIECES` of the factor.
const SPLIT_PIECES: usize = 16;

/// One task of a [`TreeSplit`]: the supernodes `sns` (whole subtrees, consecutive in
/// postorder), whose columns are the factor rows `lo..hi`.
struct SplitTask {
    sns: Range<usize>,
    lo: usize,
    hi: usize,
    /// Rows outside `lo..hi` (all in top supernodes) that the task's patterns reach,
    /// increasing; they follow the own rows in the task's buffer.
    touched: Vec<usize>,
}

/// A partition of the supernodal elimination tree into subtree tasks, which touch
/// disjoint rows except for the rows of the remaining `top` supernodes (their common
/// ancestors), for [`Supernodes::sweep_split`]. It depends on the factor's structure only,
/// never on the number of threads.
struct TreeSplit {
    tasks: Vec<SplitTask>,
    /// Supernodes in no task, increasing (postorder: children before their parent).
    top: Vec<usize>,
    /// For each pattern entry `p` of a task's supernode, the index of row `rows[p]` in the
    /// task's buffer (`row - lo` for own rows, `hi - lo + k` for `touched[k]`).
    slots: Vec<u32>,
}

impl TreeSplit {
    /// The split of the supernodes (`begin`, `row_ptr`, `val_ptr`, `rows` as in
    /// [`Supernodes`]) into subtree tasks of at most `1 / pieces` of the values each.
    /// `None` when the tree gives fewer than two tasks or is not in postorder.
    fn new(
        begin: &[usize],
        row_ptr: &[usize],
        val_ptr: &[usize],
        rows: &[u32],
        pieces: usize,
    ) -> Option<TreeSplit> {
        const NONE: usize = usize::MAX;
        let ns = begin.len() - 1;
        let n = begin[ns];
        let mut col_sn = vec![0u32; n];
        for s in 0..ns {
            col_sn[begin[s]..begin[s + 1]].fill(s as u32);
        }
        let mut parent = vec![NONE; ns];
        let mut work: Vec<usize> = (0..ns).map(|s| val_ptr[s + 1] - val_ptr[s]).collect();
        let mut first: Vec<usize> = (0..ns).collect();
        let mut size = vec![1usize; ns];
        for s in 0..ns {
            if row_ptr[s + 1] > row_ptr[s] {
                let p = col_sn[rows[row_ptr[s]] as usize] as usize;
                if p <= s {
                    return None;
                }
                parent[s] = p;
                work[p] += work[s];
                first[p] = first[p].min(first[s]);
                size[p] += size[s];
            }
        }
        // a subtree must be the contiguous range first..=s (postorder)
        if (0..ns).any(|s| size[s] != s + 1 - first[s]) {
            return None;
        }
        let total: usize = (0..ns)
            .filter(|&s| parent[s] == NONE)
            .map(|s| work[s])
            .sum();
        let limit = total.div_ceil(pieces.max(1));
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); ns];
        let mut stack = Vec::new();
        for (s, &p) in parent.iter().enumerate() {
            match p {
                NONE => stack.push(s),
                p => children[p].push(s),
            }
        }
        let mut top = Vec::new();
        let mut ranges: Vec<(Range<usize>, usize)> = Vec::new();
        while let Some(s) = stack.pop() {
            if work[s] <= limit {
                ranges.push((first[s]..s + 1, work[s]));
            } else {
                top.push(s);
                stack.extend_from_slice(&children[s]);
            }
        }
        ranges.sort_by_key(|r| r.0.start);
        // merge neighbouring subtrees (adjacent in postorder) up to the limit
        let mut merged: Vec<(Range<usize>, usize)> = Vec::new();
        for (r, w) in ranges {
            match merged.last_mut() {
                Some((m, mw)) if m.end == r.start && *mw + w <= limit => {
                    m.end = r.end;
                    *mw += w;
                }
                _ => merged.push((r, w)),
            }
        }
        if merged.len() < 2 {
            return None;
        }
        top.sort_unstable();
        let mut slots = vec![0u32; rows.len()];
        let tasks: Vec<SplitTask> = merged
            .into_iter()
            .map(|(sns, _)| {
                let (lo, hi) = (begin[sns.start], begin[sns.end]);
                let mut touched: Vec<usize> = rows[row_ptr[sns.start]..row_ptr[sns.end]]
                    .iter()
                    .map(|&r| r as usize)
                    .filter(|r| !(lo..hi).contains(r))
                    .collect();
                touched.sort_unstable();
                touched.dedup();
                for p in row_ptr[sns.start]..row_ptr[sns.end] {
                    let r = rows[p] as usize;
                    slots[p] = if (lo..hi).contains(&r) {
                        (r - lo) as u32
                    } else {
                        // present: `touched` holds every outside row of these patterns
                        (hi - lo + touched.partition_point(|&t| t < r)) as u32
                    };
                }
                SplitTask {
                    sns,
                    lo,
                    hi,
                    touched,
                }
            })
            .collect();
        Some(TreeSplit { tasks, top, slots })
    }
}

impl Supernodes {
    /// The supernodal structure of `symbolic` (`None` for a simplicial factor), with the
    /// subtrees split into tasks of at most `1 / pieces` of the factor when `split_pieces`
    /// is given.
    fn new(symbolic: &SymbolicCholesky<u32>, split_pieces: Option<usize>) -> Option<Self> {
        let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() else {
            return None;
        };
        let ns = sn.n_supernodes();
        let n = symbolic.nrows();
        if ns == 0 {
            return None;
        }
        let mut begin: Vec<usize> = sn.supernode_begin()[..ns]
            .iter()
            .map(|&x| x as usize)
            .collect();
        begin.push(sn.supernode_end()[ns - 1] as usize);
        let row_ptr: Vec<usize> = sn.col_ptr_for_row_idx()[..=ns]
            .iter()
            .map(|&x| x as usize)
            .collect();
        let val_ptr: Vec<usize> = sn.col_ptr_for_val()[..=ns]
            .iter()
            .map(|&x| x as usize)
            .collect();
        let rows: Vec<u32> = sn.row_idx().to_vec();
        let fwd: Vec<usize> = match symbolic.perm() {
            Some(p) => p.arrays().0.iter().map(|&x| x as usize).collect(),
            None => (0..n).collect(),
        };
        let max_pattern = row_ptr.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
        let split = split_pieces.and_then(|p| TreeSplit::new(&begin, &row_ptr, &val_ptr, &rows, p));
        Some(Supernodes {
            begin,
            row_ptr,
            val_ptr,
            rows,
            max_pattern,
            fwd,
            split,
        })
    }

    /// The forward (`G y = x`) step of supernodes `sns` in increasing order, on the buffer
    /// `x` whose row `r` holds factor row `r + off` for the supernodes' own columns;
    /// pattern entry `p` of a supernode updates `x[idx[p]]` (`idx` = `rows` and `off` = 0
    /// for the whole vector; a task's slot map for a subtree buffer, see [`TreeSplit`]).
    ///
    /// The rows of a supernode's off-diagonal pattern are gathered into `tmp` once per
    /// supernode and scattered back once, instead of being visited once per column of the
    /// supernode. Every entry of `x` still receives the same updates in the same order, so
    /// the result is bit for bit that of the per-column scatter (tested against it); on
    /// 317 subdivided (443k rows) the Lanczos phase took 5.3 -> 5.0 s.
    #[inline(always)]
    fn fwd_range<const B: usize>(
        &self,
        values: &[f64],
        sns: Range<usize>,
        idx: &[u32],
        off: usize,
        x: &mut [[f64; B]],
        tmp: &mut Vec<[f64; B]>,
    ) {
        for s in sns {
            let (c0, w) = (self.begin[s] - off, self.begin[s + 1] - self.begin[s]);
            let pat = &idx[self.row_ptr[s]..self.row_ptr[s + 1]];
            let ld = w + pat.len();
            let blk = &values[self.val_ptr[s]..self.val_ptr[s + 1]];
            tmp.clear();
            tmp.extend(pat.iter().map(|&i| x[i as usize]));
            for jj in 0..w {
                let col = &blk[jj * ld..(jj + 1) * ld];
                let d = 1.0 / col[jj];
                let mut xj = x[c0 + jj];
                for v in &mut xj {
                    *v *= d;
                }
                x[c0 + jj] = xj;
                let (diag_part, below) = col.split_at(w);
                for (t, &l) in x[c0 + jj + 1..c0 + w].iter_mut().zip(&diag_part[jj + 1..]) {
                    for r in 0..B {
                        t[r] -= l * xj[r];
                    }
                }
                for (t, &l) in tmp.iter_mut().zip(below) {
                    for r in 0..B {
                        t[r] -= l * xj[r];
                    }
                }
            }
            for (&i, t) in pat.iter().zip(tmp.iter()) {
                x[i as usize] = *t;
            }
        }
    }

    /// The backward (`G^T y = x`) step of supernodes `sns` in decreasing order; buffer and
    /// indices as in [`Self::fwd_range`]. Reads the pattern rows (already final), writes
    /// only the supernodes' own columns.
    #[inline(always)]
    fn bwd_range<const B: usize>(
        &self,
        values: &[f64],
        sns: Range<usize>,
        idx: &[u32],
        off: usize,
        x: &mut [[f64; B]],
        tmp: &mut Vec<[f64; B]>,
    ) {
        for s in sns.rev() {
            let (c0, w) = (self.begin[s] - off, self.begin[s + 1] - self.begin[s]);
            let pat = &idx[self.row_ptr[s]..self.row_ptr[s + 1]];
            let ld = w + pat.len();
            let blk = &values[self.val_ptr[s]..self.val_ptr[s + 1]];
            tmp.clear();
            tmp.extend(pat.iter().map(|&i| x[i as usize]));
            for jj in (0..w).rev() {
                let col = &blk[jj * ld..(jj + 1) * ld];
                let (diag_part, below) = col.split_at(w);
                let mut acc = x[c0 + jj];
                for (t, &l) in tmp.iter().zip(below) {
                    for r in 0..B {
                        acc[r] -= l * t[r];
                    }
                }
                for (t, &l) in x[c0 + jj + 1..c0 + w].iter().zip(&diag_part[jj + 1..]) {
                    for r in 0..B {
                        acc[r] -= l * t[r];
                    }
                }
                let d = 1.0 / diag_part[jj];
                for v in &mut acc {
                    *v *= d;
                }
                x[c0 + jj] = acc;
            }
        }
    }

    /// [`Self::fwd_range`] (`forward`) or [`Self::bwd_range`] compiled with AVX2 (4-wide
    /// vectors for the `B` right-hand sides).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn range_avx2<const B: usize>(
        &self,
        forward: bool,
        values: &[f64],
        sns: Range<usize>,
        idx: &[u32],
        off: usize,
        x: &mut [[f64; B]],
        tmp: &mut Vec<[f64; B]>,
    ) {
        self.range::<B>(forward, values, sns, idx, off, x, tmp)
    }

    /// [`Self::fwd_range`] (`forward`) or [`Self::bwd_range`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn range<const B: usize>(
        &self,
        forward: bool,
        values: &[f64],
        sns: Range<usize>,
        idx: &[u32],
        off: usize,
        x: &mut [[f64; B]],
        tmp: &mut Vec<[f64; B]>,
    ) {
        if forward {
            self.fwd_range::<B>(values, sns, idx, off, x, tmp)
        } else {
            self.bwd_range::<B>(values, sns, idx, off, x, tmp)
        }
    }

    /// [`Self::fwd_range`] / [`Self::bwd_range`] with AVX2 when the CPU has it (same
    /// operations in the same order, no FMA, hence bit-identical results), the baseline
    /// instruction set otherwise.
    #[allow(clippy::too_many_arguments)]
    fn range_dispatch<const B: usize>(
        &self,
        forward: bool,
        values: &[f64],
        sns: Range<usize>,
        idx: &[u32],
        off: usize,
        x: &mut [[f64; B]],
        tmp: &mut Vec<[f64; B]>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 support was just checked.
            unsafe { self.range_avx2::<B>(forward, values, sns, idx, off, x, tmp) };
            return;
        }
        self.range::<B>(forward, values, sns, idx, off, x, tmp)
    }

    /// Solves `G G^T y = x` in place for the `B` interleaved right-hand sides `x` (one
    /// `[f64; B]` per row), on one thread: a column-oriented forward sweep over the
    /// supernodes, then the transposed sweep backwards, one pass over the factor each,
    /// with the `B` right-hand sides updated together.
    fn sweep_dispatch<const B: usize>(&self, values: &[f64], x: &mut [[f64; B]]) {
        let mut tmp = Vec::with_capacity(self.max_pattern);
        let ns = self.begin.len() - 1;
        self.range_dispatch::<B>(true, values, 0..ns, &self.rows, 0, x, &mut tmp);
        self.range_dispatch::<B>(false, values, 0..ns, &self.rows, 0, x, &mut tmp);
    }

    /// [`Self::sweep_dispatch`] with the subtrees of [`TreeSplit`] on rayon's threads.
    ///
    /// Forward: each task sweeps its subtrees on a private buffer (its own rows, then
    /// zeros for the top rows it updates); the buffers are then merged in task order (own
    /// rows copied, top-row updates added), and the top supernodes swept in order. So the
    /// updates a top row receives from one task are summed before they are added to it:
    /// the result differs from the one-thread sweep by rounding (relative `1e-16` per
    /// update) but does not depend on the number of threads, because the split depends on
    /// the factor only. Backward: the top supernodes first, then every task on its own
    /// rows with the (final) top rows it reads copied in, which is the one-thread sweep's
    /// arithmetic exactly.
    fn sweep_split<const B: usize>(&self, split: &TreeSplit, values: &[f64], x: &mut [[f64; B]]) {
        use rayon::prelude::*;
        let bufs: Vec<Vec<[f64; B]>> = split
            .tasks
            .par_iter()
            .map(|t| {
                let mut buf = Vec::with_capacity(t.hi - t.lo + t.touched.len());
                buf.extend_from_slice(&x[t.lo..t.hi]);
                buf.resize(t.hi - t.lo + t.touched.len(), [0.0; B]);
                let mut tmp = Vec::with_capacity(self.max_pattern);
                self.range_dispatch::<B>(
                    true,
                    values,
                    t.sns.clone(),
                    &split.slots,
                    t.lo,
                    &mut buf,
                    &mut tmp,
                );
                buf
            })
            .collect();
        for (t, buf) in split.tasks.iter().zip(&bufs) {
            let len = t.hi - t.lo;
            x[t.lo..t.hi].copy_from_slice(&buf[..len]);
            for (&row, d) in t.touched.iter().zip(&buf[len..]) {
                for r in 0..B {
                    x[row][r] += d[r];
                }
            }
        }
        drop(bufs);
        let mut tmp = Vec::with_capacity(self.max_pattern);
        for &s in &split.top {
            self.range_dispatch::<B>(true, values, s..s + 1, &self.rows, 0, x, &mut tmp);
        }
        for &s in split.top.iter().rev() {
            self.range_dispatch::<B>(false, values, s..s + 1, &self.rows, 0, x, &mut tmp);
        }
        let done: Vec<Vec<[f64; B]>> = split
            .tasks
            .par_iter()
            .map(|t| {
                let mut buf = Vec::with_capacity(t.hi - t.lo + t.touched.len());
                buf.extend_from_slice(&x[t.lo..t.hi]);
                buf.extend(t.touched.iter().map(|&row| x[row]));
                let mut tmp = Vec::with_capacity(self.max_pattern);
                self.range_dispatch::<B>(
                    false,
                    values,
                    t.sns.clone(),
                    &split.slots,
                    t.lo,
                    &mut buf,
                    &mut tmp,
                );
                buf.truncate(t.hi - t.lo);
                buf
            })
            .collect();
        for (t, buf) in split.tasks.iter().zip(done) {
            x[t.lo..t.hi].copy_from_slice(&buf);
        }
    }

    /// [`Self::sweep`] as it was before the pattern gather: every column scatters into
    /// the rows of `x` directly (the test reference for the gathered sweep).
    #[cfg(test)]
    fn sweep_scatter<const B: usize>(&self, values: &[f64], x: &mut [[f64; B]]) {
        let ns = self.begin.len() - 1;
        for s in 0..ns {
            let (c0, w) = (self.begin[s], self.begin[s + 1] - self.begin[s]);
            let pat = &self.rows[self.row_ptr[s]..self.row_ptr[s + 1]];
            let ld = w + pat.len();
            let blk = &values[self.val_ptr[s]..self.val_ptr[s + 1]];
            for jj in 0..w {
                let col = &blk[jj * ld..(jj + 1) * ld];
                let d = 1.0 / col[jj];
                let mut xj = x[c0 + jj];
                for v in &mut xj {
                    *v *= d;
                }
                x[c0 + jj] = xj;
                let (diag_part, below) = col.split_at(w);
                for (t, &l) in x[c0 + jj + 1..c0 + w].iter_mut().zip(&diag_part[jj + 1..]) {
                    for r in 0..B {
                        t[r] -= l * xj[r];
                    }
                }
                for (&i, &l) in pat.iter().zip(below) {
                    let t = &mut x[i as usize];
                    for r in 0..B {
                        t[r] -= l * xj[r];
                    }
                }
            }
        }
        for s in (0..ns).rev() {
            let (c0, w) = (self.begin[s], self.begin[s + 1] - self.begin[s]);
            let pat = &self.rows[self.row_ptr[s]..self.row_ptr[s + 1]];
            let ld = w + pat.len();
            let blk = &values[self.val_ptr[s]..self.val_ptr[s + 1]];
            for jj in (0..w).rev() {
                let col = &blk[jj * ld..(jj + 1) * ld];
                let (diag_part, below) = col.split_at(w);
                let mut acc = x[c0 + jj];
                for (&i, &l) in pat.iter().zip(below) {
                    let t = &x[i as usize];
                    for r in 0..B {
                        acc[r] -= l * t[r];
                    }
                }
                for (t, &l) in x[c0 + jj + 1..c0 + w].iter().zip(&diag_part[jj + 1..]) {
                    for r in 0..B {
                        acc[r] -= l * t[r];
                    }
                }
                let d = 1.0 / diag_part[jj];
                for v in &mut acc {
                    *v *= d;
                }
                x[c0 + jj] = acc;
            }
        }
    }

    /// `rhs <- (L + sI)^{-1} rhs` for the `B` columns of the column-major `rhs`.
    fn solve<const B: usize>(&self, values: &[f64], rhs: &mut [f64]) {
        interleaved_solve::<B>(&self.fwd, rhs, |x| match &self.split {
            Some(split) => self.sweep_split::<B>(split, values, x),
            None => self.sweep_dispatch::<B>(values, x),
        })
    }
}

/// `rhs <- (L + sI)^{-1} rhs` for the `B` columns of the column-major `rhs` through
/// `sweep`, which solves `G G^T y = x` in place for the rows `x` in the factor's order
/// (`x[i] = rhs[.., fwd[i]]`, the `B` right-hand sides interleaved per row).
fn interleaved_solve<const B: usize>(
    fwd: &[usize],
    rhs: &mut [f64],
    sweep: impl FnOnce(&mut [[f64; B]]),
) {
    let n = fwd.len();
    // gather in the factor's order without zero-filling first
    let mut x: Vec<[f64; B]> = fwd
        .iter()
        .map(|&f| std::array::from_fn(|r| rhs[r * n + f]))
        .collect();
    sweep(&mut x);
    for (xi, &f) in x.iter().zip(fwd) {
        for r in 0..B {
            rhs[r * n + f] = xi[r];
        }
    }
}

/// A simplicial factor's column structure (`col_ptr`, `rows`: column `j` holds
/// `rows[col_ptr[j]..col_ptr[j + 1]]`, diagonal first, as faer stores it) for the
/// interleaved multi-right-hand-side solve of [`Factor::solve`].
struct Simplicial {
    col_ptr: Vec<usize>,
    rows: Vec<u32>,
    /// `fwd[i]`: original index of permuted row `i`.
    fwd: Vec<usize>,
}

impl Simplicial {
    /// The column structure of `symbolic`; `None` for a supernodal factor, or when a
    /// column does not start with its diagonal or a row index is out of range.
    fn new(symbolic: &SymbolicCholesky<u32>) -> Option<Self> {
        let SymbolicCholeskyRaw::Simplicial(sm) = symbolic.raw() else {
            return None;
        };
        let n = symbolic.nrows();
        let col_ptr: Vec<usize> = sm.col_ptr().iter().map(|&x| x as usize).collect();
        let rows: Vec<u32> = sm.row_idx().to_vec();
        let well_formed = col_ptr.len() == n + 1
            && (0..n).all(|j| col_ptr[j] < col_ptr[j + 1] && rows[col_ptr[j]] as usize == j)
            && rows.iter().all(|&i| (i as usize) < n);
        if !well_formed {
            return None;
        }
        let fwd: Vec<usize> = match symbolic.perm() {
            Some(p) => p.arrays().0.iter().map(|&x| x as usize).collect(),
            None => (0..n).collect(),
        };
        Some(Simplicial { col_ptr, rows, fwd })
    }

    /// Solves `G G^T y = x` in place for the `B` interleaved right-hand sides: faer's
    /// simplicial forward and transposed sweeps (`solve_lower_triangular_in_place` and its
    /// transpose: the same operations in the same order, so the same bits; tested), with
    /// each row's `B` values in one place instead of `B` columns apart.
    #[inline(always)]
    fn sweep<const B: usize>(&self, values: &[f64], x: &mut [[f64; B]]) {
        let n = self.col_ptr.len() - 1;
        for j in 0..n {
            let (s, e) = (self.col_ptr[j], self.col_ptr[j + 1]);
            let d = 1.0 / values[s];
            let mut xj = x[j];
            for v in &mut xj {
                *v *= d;
            }
            x[j] = xj;
            for (&i, &l) in self.rows[s + 1..e].iter().zip(&values[s + 1..e]) {
                let t = &mut x[i as usize];
                for r in 0..B {
                    t[r] -= l * xj[r];
                }
            }
        }
        for j in (0..n).rev() {
            let (s, e) = (self.col_ptr[j], self.col_ptr[j + 1]);
            let mut acc = [0.0; B];
            for (&i, &l) in self.rows[s + 1..e].iter().zip(&values[s + 1..e]).rev() {
                let t = &x[i as usize];
                for r in 0..B {
                    acc[r] += l * t[r];
                }
            }
            let d = 1.0 / values[s];
            let mut xj = x[j];
            for r in 0..B {
                xj[r] = (xj[r] - acc[r]) * d;
            }
            x[j] = xj;
        }
    }

    /// [`Self::sweep`] compiled with AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn sweep_avx2<const B: usize>(&self, values: &[f64], x: &mut [[f64; B]]) {
        self.sweep::<B>(values, x)
    }

    /// `rhs <- (L + sI)^{-1} rhs` for the `B` columns of the column-major `rhs`.
    fn solve<const B: usize>(&self, values: &[f64], rhs: &mut [f64]) {
        interleaved_solve::<B>(&self.fwd, rhs, |x| {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 support was just checked.
                unsafe { self.sweep_avx2::<B>(values, x) };
                return;
            }
            self.sweep::<B>(values, x)
        })
    }
}

impl Factor {
    /// `nd`: a fill-reducing permutation `(fwd, inv)` to use instead of faer's AMD
    /// ([`crate::fill_reducing_ordering`]). `keep_faer`: keep faer's symbolic factorisation and solve
    /// workspace even when an own kernel serves `b` (tests compare the two solves).
    fn new(
        a: &SparseColMat<u32, f64>,
        b: usize,
        threshold: SupernodalThreshold,
        nd: Option<&FillOrdering>,
        par: Par,
        keep_faer: bool,
    ) -> Result<Self, Error> {
        let oom = |_| Error::numerical("out of memory in the Cholesky factorisation");
        // faer picks simplicial or supernodal by its flop-ratio heuristic; forcing either
        // changed the time on mesh 317 by less than the measurement noise
        // With the nested-dissection ordering the supernodes are not relaxed (merged
        // with explicit zeros): at 1.77M rows faer's default relaxation stored 112M values
        // against 108M fundamental ones (31 MB more) at the same speed (eigensolve 27.4 /
        // 27.8 s without, 27.6 / 28.0 s with, alternating runs, 2026-12-23). AMD-ordered
        // factors (the benchmark's meshes) keep faer's default and their bits.
        let mut params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: threshold,
            ..Default::default()
        };
        if nd.is_some() {
            params.supernodal_params.relax = None;
        }
        let ordering = match nd {
            Some(o) => SymmetricOrdering::Custom(PermRef::new_checked(&o.fwd, &o.inv, a.nrows())),
            None => SymmetricOrdering::Amd,
        };
        let symbolic = factorize_symbolic_cholesky(a.symbolic(), Side::Lower, ordering, params)
            .map_err(|e| Error::numerical(format!("symbolic Cholesky: {e:?}")))?;
        let mut values = vec![0.0f64; symbolic.len_val()];
        let mut fbuf = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(oom)?;
        symbolic
            .factorize_numeric_llt::<f64>(
                &mut values,
                a.as_ref(),
                Side::Lower,
                Default::default(),
                par,
                MemStack::new(&mut fbuf),
                Default::default(),
            )
            .map_err(|e| Error::numerical(format!("Cholesky factorisation: {e:?}")))?;
        drop(fbuf);
        let (supernodes, simplicial) = if (2..=8).contains(&b) {
            (
                Supernodes::new(
                    &symbolic,
                    (!matches!(par, Par::Seq)).then_some(SPLIT_PIECES),
                ),
                Simplicial::new(&symbolic),
            )
        } else {
            (None, None)
        };
        let faer = if keep_faer || (supernodes.is_none() && simplicial.is_none()) {
            let buf =
                MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(b, par)).map_err(oom)?;
            Some((symbolic, buf))
        } else {
            None
        };
        Ok(Factor {
            values,
            faer,
            supernodes,
            simplicial,
        })
    }

    /// `rhs <- (L + sI)^{-1} rhs` for the column-major `n x b` block `rhs`. With
    /// `2 <= b <= 8` a supernodal factor uses [`Supernodes`]' interleaved kernel and a
    /// simplicial one [`Simplicial`]'s (faer's operations, same bits, the right-hand sides
    /// of a row side by side instead of `n` apart); otherwise faer's solve. Measured on mesh 317 (one thread, shared machine): 4 right-hand sides in
    /// 4.5-7.5 ms with the interleaved kernel (before its AVX2 build, which cut another
    /// 32% of its instructions on mesh 21 under callgrind) against 7-11 ms with faer's
    /// solve; for one right-hand side faer's solve is as fast or faster.
    fn solve(&mut self, rhs: &mut [f64], b: usize, par: Par) {
        if let Some(sn) = &self.supernodes {
            let v = &self.values;
            match b {
                2 => return sn.solve::<2>(v, rhs),
                3 => return sn.solve::<3>(v, rhs),
                4 => return sn.solve::<4>(v, rhs),
                5 => return sn.solve::<5>(v, rhs),
                6 => return sn.solve::<6>(v, rhs),
                7 => return sn.solve::<7>(v, rhs),
                8 => return sn.solve::<8>(v, rhs),
                _ => {}
            }
        }
        if let Some(sm) = &self.simplicial {
            let v = &self.values;
            match b {
                2 => return sm.solve::<2>(v, rhs),
                3 => return sm.solve::<3>(v, rhs),
                4 => return sm.solve::<4>(v, rhs),
                5 => return sm.solve::<5>(v, rhs),
                6 => return sm.solve::<6>(v, rhs),
                7 => return sm.solve::<7>(v, rhs),
                8 => return sm.solve::<8>(v, rhs),
                _ => {}
            }
        }
        self.faer_solve(rhs, b, par);
    }

    /// `rhs <- (L + sI)^{-1} rhs` by faer's solve.
    ///
    /// # Panics
    /// When faer's structure was not kept ([`Factor::new`]'s `keep_faer`, or an own kernel
    /// for `b`): [`Factor::solve`] only calls it for a block size it was built for.
    fn faer_solve(&mut self, rhs: &mut [f64], b: usize, par: Par) {
        let (symbolic, buf) = self
            .faer
            .as_mut()
            .expect("faer's symbolic factorisation kept for this block size");
        let n = symbolic.nrows();
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, b);
        LltRef::new(symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            par,
            MemStack::new(buf),
        );
    }
}

/// From this many rows on, faer's kernels (factorisation, Gram-Schmidt products) run on
/// rayon's pool, so one large mesh uses both cores there. Measured on 317 subdivided
/// (443k rows): the spectra command 8.69 s on one thread, 8.21 s on two, the artifact the
/// same bytes as the sequential one. From the same size on, the supernodal sweeps run the
/// independent subtrees of the elimination tree on the pool ([`TreeSplit`]; splitting the
/// four right-hand sides over two threads instead was slower, 10.3 s, since each thread
/// streamed the whole factor). 1.77M rows: the solves 15.3 -> 12.4 s of a 38.7 -> 36.7 s
/// spectra command; a third of the factor stays in the sequential top supernodes.
const PAR_FROM_ROWS: usize = 200_000;
/// From this many rows on the factorisation is ordered by nested dissection.
const ND_FROM_ROWS: usize = NESTED_DISSECTION_FROM_ROWS;
/// Rows per block of the in-place thick restart (from [`PAR_FROM_ROWS`] rows).
const RESTART_ROWS: usize = 1 << 16;

/// The fill-reducing ordering of [`block_lanczos`]'s factorisation.
enum Ordering {
    /// faer's approximate minimum degree.
    Amd,
    /// Nested dissection of the matrix's pattern ([`order_pattern`]).
    Nested,
    /// Nested dissection computed ahead ([`crate::fill_reducing_ordering`]); used when it
    /// is for the matrix's pattern, otherwise recomputed (with a warning).
    Given(FillOrdering),
}

/// Shift-invert thick-restart block Lanczos; returns the `nev` Ritz vectors of largest
/// `theta` (smallest `lambda`) and the number of single-vector solves. `restart_rows`:
/// form the restart's Ritz vectors in place, that many rows at a time (`None`: as one
/// `n x keep` product). `ordering`: the factorisation's fill-reducing ordering.
#[allow(clippy::too_many_arguments)]
fn block_lanczos(
    held: &mut Held<'_>,
    consts: &Constants,
    nev: usize,
    b: usize,
    m: usize,
    norm: f64,
    opts: &LanczosOptions,
    restart_rows: Option<usize>,
    ordering: Ordering,
    warnings: &mut Vec<String>,
) -> Result<(Vec<Vec<f64>>, usize), Error> {
    let l = held.matrix()?;
    let n = l.n;
    // Sequential faer kernels: on the benchmark's matrices (n <= 28k, nnz <= 200k) faer's
    // rayon parallelism costs more than it gains. Measured on this 2-core machine: mesh
    // 317 alone 0.23 s sequential vs 0.30 s parallel; the quarter of the benchmark with
    // two meshes at a time, spectra stage summed 11.5 s vs 17.4 s.
    let par = if n >= PAR_FROM_ROWS {
        Par::rayon(0)
    } else {
        Par::Seq
    };
    // factorise L + sI, raising the shift if rounding makes it indefinite
    let mut shift = opts.shift * norm;
    let mut llt = None;
    // the pattern of L + sI does not depend on s: one ordering for every attempt
    let nd = match ordering {
        Ordering::Amd => None,
        Ordering::Given(o) if o.is_for(n, &l.offsets, &l.cols) => Some(o),
        given => {
            if matches!(given, Ordering::Given(_)) {
                warnings.push(
                    "the fill-reducing ordering handed in was computed for another \
                     pattern; ordered this matrix instead"
                        .into(),
                );
            }
            Some(order_pattern(n, &l.offsets, &l.cols)?)
        }
    };
    let mut a = shifted_lower(l, shift)?;
    // from here on only the shifted lower triangle and then the factor are used: an owned
    // matrix is let go of (and given back for `finish`); a retry re-shifts the triangle's
    // diagonal in place from L's diagonal, kept aside (the bits of `shifted_lower`)
    let diag = diagonal(l);
    held.let_go();
    for attempt in 0..3 {
        if attempt > 0 {
            shift *= 100.0;
            reshift(&mut a, &diag, shift);
        }
        if let Ok(f) = Factor::new(&a, b, SupernodalThreshold::AUTO, nd.as_ref(), par, false) {
            llt = Some(f);
            break;
        }
    }
    drop((a, nd, diag));
    if n >= PAR_FROM_ROWS {
        // glibc kept the freed triangle, ordering and factorisation workspaces in its
        // arenas, beneath the basis that comes next
        mesh_io::heap::release_freed_memory();
    }
    let mut llt = llt.ok_or_else(|| {
        Error::numerical("Cholesky factorisation of L + sI failed (matrix not PSD?)")
    })?;

    let cap = m + b;
    let mut v = vec![0.0f64; n * cap]; // basis, column-major
    let mut t = Mat::<f64>::zeros(cap, cap); // T = V^T OP V
    let mut h = Mat::<f64>::zeros(cap, b);
    let mut h2 = Mat::<f64>::zeros(cap, b);
    let mut rng = SplitMix(opts.seed);
    let mut n_solves = 0usize;

    // start block: random, orthonormal, orthogonal to the constants
    {
        let w = &mut v[..n * b];
        for x in w.iter_mut() {
            *x = rng.next_f64();
        }
        for c in 0..b {
            consts.project(&mut w[c * n..(c + 1) * n]);
        }
        let mut r = vec![0.0; b * b];
        orthonormalize_block(&[], w, b, &mut r, consts, &mut rng);
    }
    let mut k = 0usize; // processed columns
    let mut restarts = 0usize;
    loop {
        // expand: process the pending block at columns k..k+b
        while k + 2 * b <= cap {
            // columns in the basis
            let j = k + b;
            // the new block is formed in place, in the basis's next b columns (free until
            // then): no separate work block (28 MB at 1.77M rows, 2 columns)
            let (vh, vt) = v.split_at_mut(j * n);
            let w = &mut vt[..b * n];
            w.copy_from_slice(&vh[k * n..]);
            llt.solve(w, b, par);
            n_solves += b;
            for c in 0..b {
                consts.project(&mut w[c * n..(c + 1) * n]);
            }
            // two passes of block classical Gram-Schmidt against V[:, 0..j]
            {
                let vj = MatRef::from_column_major_slice(vh, n, j);
                let mut hj = h.as_mut().subrows_mut(0, j);
                let mut h2j = h2.as_mut().subrows_mut(0, j);
                let mut wm = MatMut::from_column_major_slice_mut(&mut *w, n, b);
                matmul(
                    hj.rb_mut(),
                    Accum::Replace,
                    vj.transpose(),
                    wm.rb(),
                    1.0,
                    par,
                );
                matmul(wm.rb_mut(), Accum::Add, vj, hj.rb(), -1.0, par);
                matmul(
                    h2j.rb_mut(),
                    Accum::Replace,
                    vj.transpose(),
                    wm.rb(),
                    1.0,
                    par,
                );
                matmul(wm.rb_mut(), Accum::Add, vj, h2j.rb(), -1.0, par);
                for c in 0..b {
                    for i in 0..j {
                        let x = hj[(i, c)] + h2j[(i, c)];
                        hj[(i, c)] = x;
                    }
                }
            }
            for c in 0..b {
                for i in 0..j {
                    t[(i, k + c)] = h[(i, c)];
                    t[(k + c, i)] = h[(i, c)];
                }
            }
            // symmetrise the diagonal block
            for c in 0..b {
                for c2 in 0..c {
                    let x = 0.5 * (h[(k + c2, c)] + h[(k + c, c2)]);
                    t[(k + c2, k + c)] = x;
                    t[(k + c, k + c2)] = x;
                }
            }
            let mut r = vec![0.0; b * b];
            orthonormalize_block(vh, w, b, &mut r, consts, &mut rng);
            for c in 0..b {
                for c2 in 0..b {
                    // W = Q R: OP x_c has component r[c2, c] along q_c2
                    t[(j + c2, k + c)] = r[c2 + c * b];
                    t[(k + c, j + c2)] = r[c2 + c * b];
                }
            }
            k = j;
        }
        // Rayleigh-Ritz on T[0..k, 0..k]
        let tk = t.as_ref().submatrix(0, 0, k, k).to_owned();
        let evd = tk
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| Error::numerical(format!("projected eigensolver: {e:?}")))?;
        let theta: Vec<f64> = (0..k).rev().map(|i| evd.S().column_vector()[i]).collect();
        let yfull = evd.U();
        // Ritz vectors in decreasing theta: column i of y is yfull column k-1-i
        let y = Mat::<f64>::from_fn(k, k, |r, c| yfull[(r, k - 1 - c)]);
        // residual norms ||C y_i||, C = T[k..k+b, 0..k]
        let cpl = t.as_ref().submatrix(k, 0, b, k).to_owned();
        let cy = &cpl * &y;
        let res: Vec<f64> = (0..k)
            .map(|i| (0..b).map(|r| cy[(r, i)] * cy[(r, i)]).sum::<f64>().sqrt())
            .collect();
        let converged = (0..nev).all(|i| theta[i] > 0.0 && res[i] <= opts.tol * theta[i]);
        if converged || restarts >= opts.max_restarts {
            if !converged {
                let worst = (0..nev)
                    .map(|i| res[i] / theta[i].abs().max(f64::MIN_POSITIVE))
                    .fold(0.0, f64::max);
                warnings.push(format!(
                    "Lanczos did not converge in {restarts} restarts: worst relative residual {worst:e} > tol {:e}",
                    opts.tol
                ));
            }
            // the factor is done with: free it before the Ritz vectors are formed
            drop(llt);
            let vk = MatRef::from_column_major_slice(&v[..k * n], n, k);
            let x = vk * y.as_ref().subcols(0, nev);
            return Ok((
                (0..nev)
                    .map(|c| (0..n).map(|i| x[(i, c)]).collect())
                    .collect(),
                n_solves,
            ));
        }
        restarts += 1;
        // thick restart: keep the top `keep` Ritz vectors and the pending block
        let keep = (nev + (k - nev) / 2).min(k - b).max(nev);
        if let Some(block) = restart_rows {
            // in place, a block of rows at a time: row i of V Y needs only row i of V, so
            // the n x keep product never exists whole (1.77M rows: 380 MB less at the peak;
            // the same vectors, bit for bit, there)
            let mut tmp = Mat::<f64>::zeros(block, keep);
            for r0 in (0..n).step_by(block) {
                let rows = block.min(n - r0);
                let len = (k - 1) * n + rows;
                let vk = MatRef::from_column_major_slice_with_stride(&v[r0..r0 + len], rows, k, n);
                matmul(
                    tmp.as_mut().subrows_mut(0, rows),
                    Accum::Replace,
                    vk,
                    y.as_ref().subcols(0, keep),
                    1.0,
                    par,
                );
                for c in 0..keep {
                    v[c * n + r0..c * n + r0 + rows].copy_from_slice(&tmp.col_as_slice(c)[..rows]);
                }
            }
        } else {
            let u = {
                let vk = MatRef::from_column_major_slice(&v[..k * n], n, k);
                vk * y.as_ref().subcols(0, keep)
            };
            for c in 0..keep {
                v[c * n..(c + 1) * n].copy_from_slice(u.col_as_slice(c));
            }
        }
        v.copy_within(k * n..(k + b) * n, keep * n);
        t.fill(0.0);
        for i in 0..keep {
            t[(i, i)] = theta[i];
            for r in 0..b {
                t[(keep + r, i)] = cy[(r, i)];
                t[(i, keep + r)] = cy[(r, i)];
            }
        }
        k = keep;
    }
}

/// Orthonormalises the `b` columns of `w` (column-major, length `n * b`) against the
/// first columns `prev` of the basis and each other: `W = Q R` with `r` (b x b,
/// column-major) the coefficients within the block; columns that are (numerically) in
/// the span of the previous ones are replaced by random orthonormal directions with a
/// zero `R` diagonal (deflation).
fn orthonormalize_block(
    prev: &[f64],
    w: &mut [f64],
    b: usize,
    r: &mut [f64],
    consts: &Constants,
    rng: &mut SplitMix,
) {
    let n = w.len() / b;
    let j = prev.len() / n.max(1);
    for c in 0..b {
        let (done, rest) = w.split_at_mut(c * n);
        let col = &mut rest[..n];
        let before = norm2(col);
        for _ in 0..2 {
            for c2 in 0..c {
                let q = &done[c2 * n..(c2 + 1) * n];
                let d = dot(q, col);
                col.iter_mut().zip(q).for_each(|(x, y)| *x -= d * y);
                r[c2 + c * b] += d;
            }
        }
        let nrm = norm2(col);
        if nrm > 1e-10 * before && nrm > 0.0 {
            col.iter_mut().for_each(|x| *x /= nrm);
            r[c + c * b] = nrm;
            continue;
        }
        // deflation: a fresh random direction orthogonal to everything so far
        r[c + c * b] = 0.0;
        for _attempt in 0..3 {
            col.iter_mut().for_each(|x| *x = rng.next_f64());
            consts.project(col);
            for _ in 0..2 {
                for c2 in 0..j {
                    let q = &prev[c2 * n..(c2 + 1) * n];
                    let d = dot(q, col);
                    col.iter_mut().zip(q).for_each(|(x, y)| *x -= d * y);
                }
                for c2 in 0..c {
                    let q = &done[c2 * n..(c2 + 1) * n];
                    let d = dot(q, col);
                    col.iter_mut().zip(q).for_each(|(x, y)| *x -= d * y);
                }
            }
            let nrm = norm2(col);
            if nrm > 1e-8 {
                col.iter_mut().for_each(|x| *x /= nrm);
                break;
            }
        }
    }
}

/// Rayleigh quotients, residual check, ordering, sign convention and scaling.
fn finish(l: &SymCsr, vecs: Vec<Vec<f64>>, norm: f64, out: &mut Eigenpairs) {
    let mut pairs: Vec<(f64, Vec<f64>)> = vecs
        .into_iter()
        .map(|mut x| {
            let nx = norm2(&x);
            if nx > 0.0 {
                x.iter_mut().for_each(|v| *v /= nx);
            }
            let lx = l.matvec_unchecked(&x);
            let lambda = dot(&x, &lx);
            let res = lx
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - lambda * b).powi(2))
                .sum::<f64>()
                .sqrt();
            if res > 1e-8 * norm {
                out.warnings.push(format!(
                    "eigenpair lambda = {lambda:e} has residual {res:e} > 1e-8 ||L||"
                ));
            }
            (lambda, x)
        })
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (lambda, mut x) in pairs {
        let mut best = 0usize;
        for (i, v) in x.iter().enumerate() {
            if v.abs() > x[best].abs() {
                best = i;
            }
        }
        let m = x.get(best).copied().unwrap_or(0.0);
        if m < 0.0 {
            x.iter_mut().for_each(|v| *v = -*v);
        }
        let scale = m.abs();
        let scaled: Vec<f64> = if scale > 0.0 {
            x.iter().map(|v| v / scale).collect()
        } else {
            x.clone()
        };
        out.values.push(lambda);
        out.vectors.push(scaled);
        out.unit_vectors.push(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 8-neighbour grid Laplacian (enough fill for faer's supernodal factorisation).
    fn grid8(m: usize) -> SymCsr {
        let n = m * m;
        let (mut offsets, mut cols, mut vals) = (vec![0], Vec::new(), Vec::new());
        for j in 0..m as i64 {
            for i in 0..m as i64 {
                let mut row = Vec::new();
                for dj in -1..=1i64 {
                    for di in -1..=1i64 {
                        let (a, b) = (i + di, j + dj);
                        if (di, dj) != (0, 0) && a >= 0 && b >= 0 && a < m as i64 && b < m as i64 {
                            // symmetric in (a, b) <-> (i, j)
                            let sym = 1.0 + 0.1 * ((a + i) * 7 % 5 + (b + j) * 3 % 5) as f64;
                            row.push(((b * m as i64 + a) as u32, -sym));
                        }
                    }
                }
                let d: f64 = -row.iter().map(|e| e.1).sum::<f64>();
                row.push(((j * m as i64 + i) as u32, d));
                row.sort_by_key(|e| e.0);
                for (c, v) in row {
                    cols.push(c);
                    vals.push(v);
                }
                offsets.push(cols.len());
            }
        }
        SymCsr::new(n, offsets, cols, vals).unwrap()
    }

    /// `|(L + s I) x - b|_2`.
    fn shifted_residual(l: &SymCsr, s: f64, x: &[f64], b: &[f64]) -> f64 {
        let ax = l.matvec_unchecked(x);
        (0..l.n)
            .map(|i| (ax[i] + s * x[i] - b[i]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// A forced-supernodal, sequential, AMD-ordered factor for `b` right-hand sides.
    fn supernodal_factor(a: &SparseColMat<u32, f64>, b: usize) -> Factor {
        Factor::new(
            a,
            b,
            SupernodalThreshold::FORCE_SUPERNODAL,
            None,
            Par::Seq,
            false,
        )
        .unwrap()
    }

    #[test]
    fn interleaved_supernodal_solve_matches_the_matrix() {
        let l = grid8(40);
        let n = l.n;
        let s = 1e-3;
        let a = shifted_lower(&l, s).unwrap();
        for b in [1, 2, 3, 4, 5, 8, 9] {
            let mut f = supernodal_factor(&a, b);
            assert_eq!(f.supernodes.is_some(), (2..=8).contains(&b));
            assert_eq!(f.faer.is_some(), !(2..=8).contains(&b));
            let mut rng = SplitMix(b as u64);
            let rhs: Vec<f64> = (0..n * b).map(|_| rng.next_f64()).collect();
            let mut x = rhs.clone();
            f.solve(&mut x, b, Par::Seq);
            if let (Some(sn), 4) = (&f.supernodes, b) {
                // the baseline and the dispatched (AVX2 when available) sweeps agree bitwise
                let x0: Vec<[f64; 4]> = (0..n)
                    .map(|i| [rhs[i], rhs[n + i], rhs[2 * n + i], rhs[3 * n + i]])
                    .collect();
                let (mut xa, mut xb, mut xc) = (x0.clone(), x0.clone(), x0);
                let ns = sn.begin.len() - 1;
                let mut tmp = Vec::new();
                sn.fwd_range::<4>(&f.values, 0..ns, &sn.rows, 0, &mut xa, &mut tmp);
                sn.bwd_range::<4>(&f.values, 0..ns, &sn.rows, 0, &mut xa, &mut tmp);
                sn.sweep_dispatch::<4>(&f.values, &mut xb);
                assert_eq!(xa, xb);
                // the gathered sweep performs the per-column scatter's operations exactly
                sn.sweep_scatter::<4>(&f.values, &mut xc);
                assert_eq!(xa, xc);
            }
            for c in 0..b {
                let (xc, bc) = (&x[c * n..(c + 1) * n], &rhs[c * n..(c + 1) * n]);
                let res = shifted_residual(&l, s, xc, bc);
                assert!(res < 1e-9 * norm2(bc), "b {b} column {c}: residual {res:e}");
            }
        }
    }

    /// The subtree-parallel sweep: a real split (several tasks and a top), the solution of
    /// the system (small residual), within rounding of the one-thread sweep, and the same
    /// bits on one thread and on two (the split does not depend on the thread count).
    #[test]
    fn split_sweep_solves_and_does_not_depend_on_the_thread_count() {
        let l = grid8(70);
        let n = l.n;
        let s = 1e-3;
        let a = shifted_lower(&l, s).unwrap();
        let f = supernodal_factor(&a, 4);
        let mut sn = f.supernodes.unwrap();
        assert!(sn.split.is_none(), "a sequential factor is not split");
        sn.split = TreeSplit::new(&sn.begin, &sn.row_ptr, &sn.val_ptr, &sn.rows, 8);
        let split = sn.split.as_ref().expect("the grid's tree splits");
        assert!(split.tasks.len() >= 2 && !split.top.is_empty());
        // tasks cover disjoint column ranges, and every supernode is in a task or the top
        let in_tasks: usize = split.tasks.iter().map(|t| t.sns.len()).sum();
        assert_eq!(in_tasks + split.top.len(), sn.begin.len() - 1);
        assert!(split.tasks.windows(2).all(|w| w[0].hi <= w[1].lo));
        let mut rng = SplitMix(7);
        let rhs: Vec<f64> = (0..n * 4).map(|_| rng.next_f64()).collect();
        let run = |threads: usize| {
            let mut x = rhs.clone();
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| sn.solve::<4>(&f.values, &mut x));
            x
        };
        let (x1, x2) = (run(1), run(2));
        assert_eq!(x1, x2);
        let mut x_seq = rhs.clone();
        let seq = sn.clone_structure();
        seq.solve::<4>(&f.values, &mut x_seq);
        let scale = x_seq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = x1
            .iter()
            .zip(&x_seq)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            diff <= 1e-12 * scale,
            "split vs one-thread sweep: {diff:e} of {scale:e}"
        );
        for c in 0..4 {
            let (xc, bc) = (&x1[c * n..(c + 1) * n], &rhs[c * n..(c + 1) * n]);
            let res = shifted_residual(&l, s, xc, bc);
            assert!(res < 1e-9 * norm2(bc), "column {c}: {res:e}");
        }
    }

    /// The interleaved simplicial kernel performs faer's simplicial solve exactly (same
    /// bits), for every block size it serves.
    #[test]
    fn interleaved_simplicial_solve_is_faers_bit_for_bit() {
        let l = grid8(30);
        let n = l.n;
        let a = shifted_lower(&l, 1e-3).unwrap();
        for b in [1, 2, 3, 4, 8] {
            let mut f = Factor::new(
                &a,
                b,
                SupernodalThreshold::FORCE_SIMPLICIAL,
                None,
                Par::Seq,
                true,
            )
            .unwrap();
            assert!(f.supernodes.is_none());
            assert_eq!(f.simplicial.is_some(), (2..=8).contains(&b));
            // without `keep_faer`, faer's structure is kept only where its solve is used
            let lean = Factor::new(
                &a,
                b,
                SupernodalThreshold::FORCE_SIMPLICIAL,
                None,
                Par::Seq,
                false,
            )
            .unwrap();
            assert_eq!(lean.faer.is_some(), !(2..=8).contains(&b));
            let mut rng = SplitMix(30 + b as u64);
            let rhs: Vec<f64> = (0..n * b).map(|_| rng.next_f64() - 0.5).collect();
            let mut own = rhs.clone();
            f.solve(&mut own, b, Par::Seq);
            let mut faer_x = rhs.clone();
            f.faer_solve(&mut faer_x, b, Par::Seq);
            assert_eq!(own, faer_x, "b = {b}");
            assert!(own.iter().all(|v| v.is_finite()) && own != rhs);
        }
    }

    /// The in-place thick restart (blocks of rows) gives the eigenvectors of the one-product
    /// restart, and both solve the problem (small residuals, several restarts taken).
    #[test]
    fn in_place_restart_matches_the_whole_product() {
        let l = grid8(30);
        let consts = Constants::new(&l);
        let norm = l.norm_inf();
        let opts = LanczosOptions {
            basis_size: 20,
            ..Default::default()
        };
        let run = |rows: Option<usize>| {
            let mut w = Vec::new();
            block_lanczos(
                &mut Held::Borrowed(&l),
                &consts,
                6,
                4,
                20,
                norm,
                &opts,
                rows,
                Ordering::Amd,
                &mut w,
            )
            .unwrap()
        };
        let (whole, solves) = run(None);
        assert!(solves > 20, "restarts were taken ({solves} solves)");
        for rows in [7, 64, 1000] {
            let (blocks, s2) = run(Some(rows));
            assert_eq!(solves, s2);
            for (a, b) in whole.iter().zip(&blocks) {
                let d = a
                    .iter()
                    .zip(b)
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(d <= 1e-12, "rows {rows}: {d:e}");
            }
        }
        let mut out = Eigenpairs::default();
        finish(&l, run(Some(7)).0, norm, &mut out);
        assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    }

    /// Nested-dissection ordering (the large-matrix path, forced here on a small grid)
    /// gives the same eigenpairs as AMD: eigenvalues to rounding, residual checks passed.
    #[test]
    fn nested_dissection_ordering_gives_the_same_pairs() {
        let l = grid8(40);
        let consts = Constants::new(&l);
        let norm = l.norm_inf();
        let opts = LanczosOptions::default();
        let run = |ordering: Ordering| {
            let mut w = Vec::new();
            let (vecs, _) = block_lanczos(
                &mut Held::Borrowed(&l),
                &consts,
                8,
                4,
                32,
                norm,
                &opts,
                None,
                ordering,
                &mut w,
            )
            .unwrap();
            let mut out = Eigenpairs::default();
            finish(&l, vecs, norm, &mut out);
            assert!(out.warnings.is_empty(), "{:?}", out.warnings);
            (out, w)
        };
        let ((amd, w1), (nd, w2)) = (run(Ordering::Amd), run(Ordering::Nested));
        assert!(w1.is_empty() && w2.is_empty(), "{w1:?} {w2:?}");
        assert_eq!(amd.values.len(), 8);
        for (a, b) in amd.values.iter().zip(&nd.values) {
            assert!((a - b).abs() <= 1e-9 * a.abs(), "{a} vs {b}");
        }
        // an ordering computed ahead from the vertex graph (the pattern without its
        // diagonal) gives the same pairs bit for bit
        let (mut offsets, mut nbrs) = (vec![0usize], Vec::new());
        for i in 0..l.n {
            let row = &l.cols[l.offsets[i]..l.offsets[i + 1]];
            nbrs.extend(row.iter().filter(|&&j| j as usize != i));
            offsets.push(nbrs.len());
        }
        let ahead = order_pattern(l.n, &offsets, &nbrs).unwrap();
        let (given, w3) = run(Ordering::Given(ahead));
        assert!(w3.is_empty(), "{w3:?}");
        assert_eq!(given, nd);
        // one for another pattern (a smaller grid's) is not used: the matrix's own
        // ordering, the same pairs, and a warning
        let other = grid8(39);
        let wrong = order_pattern(other.n, &other.offsets, &other.cols).unwrap();
        let (fallback, w4) = run(Ordering::Given(wrong));
        assert_eq!(fallback, nd);
        assert_eq!(w4.len(), 1, "{w4:?}");
    }

    /// The releasing variant gives the borrowing one's pairs bit for bit when the matrix
    /// comes back the same; it lets go of the matrix (`again` runs once, after the
    /// iteration) on the Lanczos path and never on the dense one; a failing or mismatched
    /// `again` is an error naming the problem, not a panic.
    #[test]
    fn releasing_the_matrix_gives_the_same_pairs() {
        let l = grid8(30); // 900 rows: the Lanczos path
        let kept = smallest_eigenpairs_ordered(&l, 6, None).unwrap();
        let calls = std::cell::Cell::new(0);
        let back = || {
            calls.set(calls.get() + 1);
            Ok::<_, String>(grid8(30))
        };
        let released = smallest_eigenpairs_releasing(l.clone(), 6, None, back).unwrap();
        assert_eq!(calls.get(), 1);
        assert_eq!(released, kept);
        assert!(released.n_solves > 0);
        // dense path (n <= 400): the matrix is kept, `again` never runs
        let small = grid8(10);
        let dense = smallest_eigenpairs_releasing(small.clone(), 4, None, || {
            Err::<SymCsr, _>("must not be called")
        })
        .unwrap();
        assert_eq!(dense, smallest_eigenpairs_ordered(&small, 4, None).unwrap());
        // failures of `again`
        let e = smallest_eigenpairs_releasing(l.clone(), 6, None, || {
            Err::<SymCsr, _>("cache entry gone")
        })
        .unwrap_err();
        assert!(e.to_string().contains("cache entry gone"), "{e}");
        let e = smallest_eigenpairs_releasing(l.clone(), 6, None, || Ok::<_, String>(grid8(29)))
            .unwrap_err();
        assert!(e.to_string().contains("not the 900 x 900"), "{e}");
    }

    /// Re-shifting the triangle in place gives the triangle built with that shift, bit
    /// for bit, also for a matrix with a row without a stored diagonal entry.
    #[test]
    fn reshift_is_shifted_lower_bit_for_bit() {
        let l = grid8(6);
        let mut a = shifted_lower(&l, 1e-8).unwrap();
        reshift(&mut a, &diagonal(&l), 1e-6);
        let b = shifted_lower(&l, 1e-6).unwrap();
        assert_eq!(a.val(), b.val());
        assert_eq!(a.symbolic().row_idx(), b.symbolic().row_idx());
        // row 0 of a 2 x 2 matrix with only off-diagonal entries
        let z = SymCsr::new(2, vec![0, 1, 3], vec![1, 0, 1], vec![0.5, 0.5, 2.0]).unwrap();
        let mut a = shifted_lower(&z, 0.25).unwrap();
        reshift(&mut a, &diagonal(&z), 3.0);
        assert_eq!(a.val(), shifted_lower(&z, 3.0).unwrap().val());
        assert_eq!(a.val()[0], 3.0);
    }
}
