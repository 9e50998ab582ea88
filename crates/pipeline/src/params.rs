//! Every parameter of a segmentation run, with the defaults the benchmark chose.
//! Serialised into manifests, JSON records and (stage by stage) cache keys.

use serde::{Deserialize, Serialize};

/// The error of `--ray-backend embree` in a build without Embree.
pub const EMBREE_MISSING: &str = "--ray-backend embree: this smcmr was built without Embree; \
     rebuild with `cargo build --release --features embree` (needs Debian's libembree-dev)";

/// The shape function f.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Feature {
    /// The d lowest non-trivial eigenvectors of the curvature-weighted affinity matrix.
    #[default]
    Spectral,
    /// The shape diameter function (one channel).
    Sdf,
}

/// Step-2 clustering method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// k-means++ with restarts (any d).
    Kmeans,
    /// Exact optimal 1-D thresholds by dynamic programming (d = 1 only).
    Dp,
    /// The paper's (5.1): one named seed vertex per part, one assignment pass.
    Seeded,
}

/// Post-clustering clean-up of the face labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Cleanup {
    /// Raw clusters, as the paper reports them.
    None,
    /// Split labels into connected pieces; merge pieces under `min_area` of the area.
    Area,
    /// As `area`, then keep merging the smallest piece until at most K remain.
    K,
}

/// The minimisation scheme of step 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SchemeName {
    /// Lagged diffusivity with warm-started CG solves (default).
    Irls,
    /// The paper's proximal forward-backward update (4.14).
    Pfb,
    /// Lagged diffusivity with exact sparse Cholesky solves, to convergence.
    Exact,
}

/// The ray caster of the SDF stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RayBackend {
    /// The `sdf` crate's own SAH BVH (default; always built).
    #[default]
    Bvh,
    /// Embree 3 (only in builds with the cargo feature `embree`, which needs
    /// Debian's `libembree-dev`).
    Embree,
}

impl RayBackend {
    /// Whether this build can cast rays with this backend.
    pub fn available(self) -> bool {
        match self {
            RayBackend::Bvh => true,
            RayBackend::Embree => cfg!(feature = "embree"),
        }
    }
}

/// All parameters of one segmentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Shape function.
    pub feature: Feature,
    /// Number of parts K (default: 4, or the embedded mesh's 3).
    pub k: Option<usize>,
    /// Spectral channels d (default 8; at most `eigs`).
    pub d: Option<usize>,
    /// Eigenpairs computed (k of the paper), default 15.
    pub eigs: usize,
    /// sigma of the affinity weights (2.2), in (0, 1], default 0.5.
    pub affinity_sigma: f64,
    /// SDF rays per cone, default 30.
    pub rays: usize,
    /// SDF cone angle, degrees, default 120.
    pub cone: f64,
    /// SDF ray caster, default bvh.
    pub ray_backend: RayBackend,
    /// Exponent p of phi(t) = t^p, in (0, 2], default 0.8.
    pub p: f64,
    /// Length regulariser alpha (default: 10 spectral, 1 sdf; J is not scale-free, and the
    /// SDF channel lives in [0, 1] where the eigenvectors live in [-1, 1] with tiny steps).
    pub alpha: Option<f64>,
    /// Smooth regulariser beta (0: piecewise constant), default 0.
    pub beta: f64,
    /// sigma of the boundary weights (4.15), in units of the mean squared neighbour
    /// difference of f, default 10.
    pub sigma: f64,
    /// Relative-change tolerance, default 1e-4.
    pub tol: f64,
    /// Iteration cap of the PFB scheme, default 200.
    pub max_iter: usize,
    /// Minimisation scheme, default irls.
    pub scheme: SchemeName,
    /// IRLS outer iterations, default 3.
    pub outer: usize,
    /// IRLS conjugate-gradient cap per outer iteration, default 100.
    pub cg_max: usize,
    /// Clustering method (default: kmeans for spectral, dp for sdf).
    pub method: Option<Method>,
    /// k-means restarts, default 4 (10 scored 0.1892 against 0.1896 on the tuning quarter, at 2.5x the clustering time).
    pub restarts: usize,
    /// RNG seed, default 1.
    pub seed: u64,
    /// Seed vertices for `method = seeded`, one per part.
    pub seeds: Vec<usize>,
    /// Clean-up, default area.
    /// (default: area for spectral, k for sdf: the 1-D clusters of the SDF fall apart
    /// into many pieces, and merging down to K keeps the count honest).
    pub cleanup: Option<Cleanup>,
    /// Minimum piece area as a fraction of the surface, default 0.01.
    pub min_area: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            feature: Feature::Spectral,
            k: None,
            d: None,
            eigs: 15,
            affinity_sigma: 0.5,
            rays: 30,
            cone: 120.0,
            ray_backend: RayBackend::Bvh,
            p: 0.8,
            alpha: None,
            beta: 0.0,
            sigma: 10.0,
            tol: 1e-4,
            max_iter: 200,
            scheme: SchemeName::Irls,
            outer: 3,
            cg_max: 100,
            method: None,
            restarts: 4,
            seed: 1,
            seeds: Vec::new(),
            cleanup: None,
            min_area: 0.01,
        }
    }
}

/// Default K for a mesh file when none is given.
pub const DEFAULT_K: usize = 4;
/// Default spectral channel count.
pub const DEFAULT_D: usize = 8;

impl Params {
    /// The clustering method in force.
    pub fn method(&self) -> Method {
        self.method.unwrap_or(match self.feature {
            Feature::Spectral => Method::Kmeans,
            Feature::Sdf => Method::Dp,
        })
    }

    /// The length regulariser in force.
    pub fn alpha(&self) -> f64 {
        self.alpha.unwrap_or(match self.feature {
            Feature::Spectral => 10.0,
            Feature::Sdf => 1.0,
        })
    }

    /// The clean-up in force.
    pub fn cleanup(&self) -> Cleanup {
        self.cleanup.unwrap_or(match self.feature {
            Feature::Spectral => Cleanup::Area,
            Feature::Sdf => Cleanup::K,
        })
    }

    /// The spectral channel count in force.
    pub fn d(&self) -> usize {
        self.d.unwrap_or(DEFAULT_D).min(self.eigs)
    }

    /// Checks every parameter; the message is one line naming the parameter.
    ///
    /// # Errors
    /// The first absurd value.
    pub fn validate(&self) -> Result<(), String> {
        let fin = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("--{name} must be a finite number, got {v}"))
            }
        };
        for (n, v) in [
            ("affinity-sigma", self.affinity_sigma),
            ("cone", self.cone),
            ("p", self.p),
            ("alpha", self.alpha()),
            ("beta", self.beta),
            ("sigma", self.sigma),
            ("tol", self.tol),
            ("min-area", self.min_area),
        ] {
            fin(n, v)?;
        }
        if let Some(k) = self.k {
            if k == 0 || k > 1000 {
                return Err(format!("-k must be between 1 and 1000, got {k}"));
            }
        }
        if let Some(d) = self.d {
            if d == 0 || d > self.eigs {
                return Err(format!(
                    "-d must be between 1 and --eigs ({}), got {d}",
                    self.eigs
                ));
            }
        }
        if self.eigs == 0 || self.eigs > 200 {
            return Err(format!(
                "--eigs must be between 1 and 200, got {}",
                self.eigs
            ));
        }
        if !(self.affinity_sigma > 0.0 && self.affinity_sigma <= 1.0) {
            return Err(format!(
                "--affinity-sigma must be in (0, 1], got {}",
                self.affinity_sigma
            ));
        }
        if self.rays == 0 || self.rays > 10_000 {
            return Err(format!(
                "--rays must be between 1 and 10000, got {}",
                self.rays
            ));
        }
        if !(self.cone > 0.0 && self.cone < 180.0) {
            return Err(format!(
                "--cone must be in (0, 180) degrees, got {}",
                self.cone
            ));
        }
        if !self.ray_backend.available() {
            return Err(EMBREE_MISSING.into());
        }
        if !(self.p > 0.0 && self.p <= 2.0) {
            return Err(format!("--p must be in (0, 2], got {}", self.p));
        }
        if self.alpha() < 0.0 || self.beta < 0.0 {
            return Err("--alpha and --beta must be >= 0".into());
        }
        if self.sigma <= 0.0 {
            return Err(format!("--sigma must be > 0, got {}", self.sigma));
        }
        if self.tol < 0.0 || self.max_iter == 0 || self.outer == 0 || self.cg_max == 0 {
            return Err("--tol must be >= 0 and --max-iter, --outer, --cg-max >= 1".into());
        }
        if !(0.0..0.5).contains(&self.min_area) {
            return Err(format!(
                "--min-area must be in [0, 0.5), got {}",
                self.min_area
            ));
        }
        if self.method() == Method::Dp && self.feature == Feature::Spectral && self.d() != 1 {
            return Err(
                "--method dp clusters one channel: use it with --feature sdf or -d 1".into(),
            );
        }
        if self.method() == Method::Seeded && self.seeds.is_empty() {
            return Err("--method seeded needs --seeds V1,V2,... (one vertex per part)".into());
        }
        if self.restarts == 0 {
            return Err("--restarts must be >= 1".into());
        }
        Ok(())
    }

    /// The solver's parameters.
    pub fn solve_params(&self) -> smcmr_solve::SolveParams {
        let scheme = match self.scheme {
            SchemeName::Irls => smcmr_solve::Scheme::Irls {
                outer: self.outer,
                cg_max: self.cg_max,
            },
            SchemeName::Pfb => smcmr_solve::Scheme::Pfb,
            SchemeName::Exact => smcmr_solve::Scheme::Exact,
        };
        smcmr_solve::SolveParams {
            p: self.p,
            alpha: self.alpha(),
            beta: self.beta,
            sigma: self.sigma,
            tol: self.tol,
            max_iter: self.max_iter,
            scheme,
            ..Default::default()
        }
    }
}
