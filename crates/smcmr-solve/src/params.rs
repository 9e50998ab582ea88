//! Parameters of the step-1 minimisation (paper eq. 4.1 and Algorithm 1).

use crate::Error;

/// Which minimisation scheme [`crate::solve()`] runs for every channel.
///
/// All three iterate the lagged-diffusivity linearisation of `grad J(u) = 0`
/// (paper eq. 4.12-4.13): with `b_l = (|grad_w u_l|^2 + eps^2)^((p-2)/2)` frozen at the
/// previous iterate, `grad J(u) = (I + L_a) u - f` where `L_a` is the graph Laplacian with
/// edge coefficients `a_lj = w_lj (alpha (b_l + b_j) + beta (c_l + c_j))` (see the crate docs).
/// They differ in how far each linear system is solved.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Scheme {
    /// The paper's proximal forward-backward iteration: the explicit per-vertex update
    /// (4.14) (one Jacobi sweep of the lagged system) with step `lambda_k = lambda0 *
    /// lambda_decay^k`, until the relative change is below `tol` or `max_iter` iterations.
    /// Because the step shrinks geometrically this stalls long before a minimiser.
    Pfb,
    /// Iteratively reweighted least squares (plain lagged diffusivity): `outer` times,
    /// freeze `b` and solve `(I + L_a) u = f` by Jacobi-preconditioned conjugate gradients
    /// warm-started from the current `u`, at most `cg_max` CG steps (or relative residual
    /// `cg_tol`). Stops early when the relative change is below `tol`. With the default
    /// `outer = 3, cg_max = 100` this is an early-stopped minimisation, not a minimiser:
    /// it was the best setting for segmentation in an earlier prototype.
    Irls {
        /// Number of outer (reweighting) iterations, >= 1.
        outer: usize,
        /// Cap on conjugate-gradient steps per outer iteration, >= 1.
        cg_max: usize,
    },
    /// Lagged diffusivity with every linear system solved by a sparse Cholesky
    /// factorisation (faer), until the relative change is below `tol` or `max_iter`
    /// iterations: converges to a stationary point of `J`.
    Exact,
}

impl Default for Scheme {
    fn default() -> Self {
        Scheme::Irls {
            outer: 3,
            cg_max: 100,
        }
    }
}

/// How the sparsity term treats the `d` channels of `f`.
///
/// `Separate` (the paper's model, default): every channel has its own functional (4.1) and
/// its own regularisation `eps`, minimised independently. `Joint` (beyond the paper): one
/// functional for all channels whose sparsity term acts on the joint gradient magnitude,
/// `(alpha/p) sum_l (sum_c |grad_w u_c|_l^2 + eps^2)^(p/2)`, so that channels share their
/// part boundaries (as colour total variation does); derivation and update in
/// [`crate::joint_energy`] and [`crate::joint_solve`]. With one channel the two coincide.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Coupling {
    /// One functional per channel (paper eq. 4.1 channel by channel).
    #[default]
    Separate,
    /// One functional over all channels with the joint gradient magnitude.
    Joint,
}

impl Coupling {
    /// Whether this is the default, [`Coupling::Separate`] (it is then left out of the
    /// serialised parameters, so cache keys made before the field existed stay valid).
    pub fn is_separate(&self) -> bool {
        *self == Coupling::Separate
    }
}

/// The arithmetic of the separate mode's IRLS conjugate gradients.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CgPrecision {
    /// Vectors, coefficients and preconditioner in `f32`, inner products in `f64`
    /// (default): the early-stopped CG's iterates to its rounding sensitivity, at about
    /// half the bytes per step. Its recurrence residual cannot fall much below 1e-6, so a
    /// `cg_tol` under that runs to `cg_max`.
    #[default]
    Single,
    /// Every CG quantity in `f64` (below 200k vertices; from there the multi-channel
    /// coefficient block is stored in `f32`, see `irls::run_batch`): for runs to
    /// convergence (`cg_tol` of 1e-10 and below, many outer iterations).
    Double,
}

impl CgPrecision {
    /// Whether this is the default, [`CgPrecision::Single`] (left out of the serialised
    /// parameters).
    pub fn is_single(&self) -> bool {
        *self == CgPrecision::Single
    }
}

/// Parameters of eq. (4.1),
/// `J(u) = 1/2 |u - f|^2 + (alpha/p) sum_l (|grad_w u_l|^2 + eps^2)^(p/2) +
/// (beta/2) sum_l c_l |grad_w u_l|^2`, and of the iteration that minimises it.
///
/// All quantities are dimensionless except where noted; `f` and `u` share the field's units.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveParams {
    /// Exponent of `phi(t) = |t|^p`, in (0, 2]. p < 1 is sparsity-inducing (non-convex).
    /// Default 0.8.
    pub p: f64,
    /// Length regulariser `alpha >= 0`. `J` is not scale-free (scaling `f` by `s` scales the
    /// fidelity by `s^2` and the length term by `s^p`), so alpha is tied to the field's
    /// range: the default 10 was tuned for spectral channels scaled to [-1, 1]; for a
    /// field with unit jumps and noise 0.3 it merges all parts (0.3 works). Default 10.
    pub alpha: f64,
    /// Smoothness regulariser `beta >= 0`; 0 gives the piecewise-constant model (4.2).
    /// Multiplied per vertex by the optional factors passed to [`crate::solve()`]. Default 0.
    pub beta: f64,
    /// Similarity coefficient of the weights (4.15), `> 0`, in units of the mean squared
    /// neighbour difference of `f` (see [`crate::edge_weights`]). Default 10.
    pub sigma: f64,
    /// Regularisation of the singular power, `> 0`: `eps = eps_rel * RMS_l |grad_w f_l|` per
    /// channel (see [`crate::regularisation_eps`]). Default 0.01.
    pub eps_rel: f64,
    /// Stop when `|u_k - u_{k-1}| / |u_{k-1}| < tol`, `>= 0`. Default 1e-4.
    pub tol: f64,
    /// Iteration cap for [`Scheme::Pfb`] and [`Scheme::Exact`] (IRLS uses its `outer`).
    /// Default 200.
    pub max_iter: usize,
    /// The minimisation scheme. Default `Irls { outer: 3, cg_max: 100 }`.
    pub scheme: Scheme,
    /// Initial PFB step `lambda_0 > 0` (paper: 10). Default 10.
    pub lambda0: f64,
    /// PFB step decay per iteration, in (0, 1] (paper: 0.9). Default 0.9.
    pub lambda_decay: f64,
    /// Relative residual `|f - A u| / |f|` at which an IRLS inner CG stops early, `>= 0`.
    /// Default 1e-10.
    pub cg_tol: f64,
    /// How channels are coupled. Default [`Coupling::Separate`]; not serialised when
    /// separate (see [`Coupling::is_separate`]).
    #[serde(default, skip_serializing_if = "Coupling::is_separate")]
    pub coupling: Coupling,
    /// Arithmetic of the separate mode's IRLS CG. Default [`CgPrecision::Single`]; not
    /// serialised when single.
    #[serde(default, skip_serializing_if = "CgPrecision::is_single")]
    pub precision: CgPrecision,
}

impl Default for SolveParams {
    fn default() -> Self {
        SolveParams {
            p: 0.8,
            alpha: 10.0,
            beta: 0.0,
            sigma: 10.0,
            eps_rel: 0.01,
            tol: 1e-4,
            max_iter: 200,
            scheme: Scheme::default(),
            lambda0: 10.0,
            lambda_decay: 0.9,
            cg_tol: 1e-10,
            coupling: Coupling::Separate,
            precision: CgPrecision::Single,
        }
    }
}

impl SolveParams {
    /// Checks every parameter against its documented range.
    ///
    /// # Errors
    /// [`Error::Param`] naming the first parameter out of range (NaN is always out of range).
    pub fn validate(&self) -> Result<(), Error> {
        let p = self.p;
        if !(p > 0.0 && p <= 2.0) {
            return Err(Error::param(format!("p = {p} must be in (0, 2]")));
        }
        if !(self.alpha >= 0.0 && self.alpha.is_finite()) {
            return Err(Error::param(format!(
                "alpha = {} must be finite and >= 0",
                self.alpha
            )));
        }
        if !(self.beta >= 0.0 && self.beta.is_finite()) {
            return Err(Error::param(format!(
                "beta = {} must be finite and >= 0",
                self.beta
            )));
        }
        if !(self.sigma > 0.0 && self.sigma.is_finite()) {
            return Err(Error::param(format!(
                "sigma = {} must be finite and > 0",
                self.sigma
            )));
        }
        if !(self.eps_rel > 0.0 && self.eps_rel.is_finite()) {
            return Err(Error::param(format!(
                "eps_rel = {} must be finite and > 0",
                self.eps_rel
            )));
        }
        if self.tol.is_nan() || self.tol < 0.0 {
            return Err(Error::param(format!("tol = {} must be >= 0", self.tol)));
        }
        if !(self.lambda0 > 0.0 && self.lambda0.is_finite()) {
            return Err(Error::param(format!(
                "lambda0 = {} must be finite and > 0",
                self.lambda0
            )));
        }
        if !(self.lambda_decay > 0.0 && self.lambda_decay <= 1.0) {
            return Err(Error::param(format!(
                "lambda_decay = {} must be in (0, 1]",
                self.lambda_decay
            )));
        }
        if self.cg_tol.is_nan() || self.cg_tol < 0.0 {
            return Err(Error::param(format!(
                "cg_tol = {} must be >= 0",
                self.cg_tol
            )));
        }
        if let Scheme::Irls { outer, cg_max } = self.scheme {
            if outer == 0 || cg_max == 0 {
                return Err(Error::param(format!(
                    "Irls needs outer >= 1 and cg_max >= 1 (got outer = {outer}, cg_max = {cg_max})"
                )));
            }
        }
        Ok(())
    }
}
