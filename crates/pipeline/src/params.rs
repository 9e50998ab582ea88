//! Every parameter of a segmentation run, with the defaults the benchmark chose.
//! Serialised into manifests, JSON records and (stage by stage) cache keys.
//!
//! [`Params::default`] is the only place a default is written, and [`Params::validate`]
//! the only place a value is checked: the command line's flags are `Option`s laid over
//! `Params::default()`, and `--help` prints the defaults read from here
//! ([`Params::default_text`]). Which stage reads which parameter is the stage graph's
//! business ([`crate::stages::Stage::reads`]).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// How step 1 couples the channels of one feature: `separate` (the paper, default) or
/// `joint` (one functional on the joint gradient magnitude; see [`smcmr_solve::Coupling`]).
pub use smcmr_solve::Coupling;

/// The error of `--ray-backend embree` in a build without Embree.
pub const EMBREE_MISSING: &str = "--ray-backend embree: this smcmr was built without Embree; \
     rebuild with `cargo build --release --features embree` (needs Debian's libembree-dev)";

/// The shape function f.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Feature {
    /// The d lowest non-trivial eigenvectors of the curvature-weighted affinity matrix.
    Spectral,
    /// The shape diameter function (one channel).
    Sdf,
    /// Both: the spectral channels and the SDF channel, each group minimised with its own
    /// functionals (its own alpha and boundary weights, as in its own mode; the channels of
    /// both share the CG blocks, `smcmr_solve::solve_groups`), then
    /// clustered together with each group scaled to unit total variance and the SDF group
    /// weighted by `sdf_weight` (see [`crate::stages::cluster_channels`]).
    /// The default: on the tuning quarter of the benchmark it scored 1-RI 0.141 / HD 0.150
    /// against 0.192 / 0.187 (spectral) and 0.178 / 0.170 (sdf).
    #[default]
    #[serde(rename = "spectral+sdf")]
    SpectralSdf,
}

impl Feature {
    /// The single features this one is made of.
    pub fn parts(self) -> &'static [Feature] {
        match self {
            Feature::Spectral => &[Feature::Spectral],
            Feature::Sdf => &[Feature::Sdf],
            Feature::SpectralSdf => &[Feature::Spectral, Feature::Sdf],
        }
    }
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

/// Refinement of the face labels before the clean-up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Refine {
    /// The labels of step 2 as they are (the paper's; every result before 2026-12-20).
    None,
    /// A Potts graph cut over the faces that moves part boundaries onto concave creases
    /// (`cluster::crease_refine`): data = squared distance of each face's u* to each
    /// centroid, boundary cost = `refine_lambda` x length x exp(-angle / `crease_angle`).
    /// The default: on the tuning quarter it took spectral+sdf from 1-RI 0.141 / HD 0.149
    /// to 0.120 / 0.121 (and spectral, sdf by 0.02-0.03 each).
    #[default]
    Crease,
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

/// K: a number of parts, or `auto` (chosen in step 2 from u*: see [`Params::k_penalty`]).
/// Spelled as a number or the string `"auto"` in manifests and records, `-k 5` / `-k auto`
/// on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KChoice {
    /// This many parts.
    Fixed(usize),
    /// The K in 2..=`k_max` that minimises the penalised k-means cost
    /// ([`cluster::choose_k`]).
    Auto,
}

impl KChoice {
    /// The number, when fixed.
    pub fn fixed(self) -> Option<usize> {
        match self {
            KChoice::Fixed(k) => Some(k),
            KChoice::Auto => None,
        }
    }
}

impl std::fmt::Display for KChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KChoice::Fixed(k) => write!(f, "{k}"),
            KChoice::Auto => f.write_str("auto"),
        }
    }
}

impl std::str::FromStr for KChoice {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s == "auto" {
            return Ok(KChoice::Auto);
        }
        s.parse::<usize>()
            .map(KChoice::Fixed)
            .map_err(|_| format!("expected a number of parts or 'auto', got '{s}'"))
    }
}

impl Serialize for KChoice {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            KChoice::Fixed(k) => s.serialize_u64(*k as u64),
            KChoice::Auto => s.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for KChoice {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = KChoice;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number of parts or \"auto\"")
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<KChoice, E> {
                usize::try_from(v)
                    .map(KChoice::Fixed)
                    .map_err(|_| E::custom(format!("k = {v} is too large")))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<KChoice, E> {
                u64::try_from(v)
                    .map_err(|_| E::custom(format!("k must be positive, got {v}")))
                    .and_then(|v| self.visit_u64(v))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<KChoice, E> {
                match v {
                    "auto" => Ok(KChoice::Auto),
                    _ => Err(E::custom(format!(
                        "k must be a number or \"auto\", got \"{v}\""
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// All parameters of one segmentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Shape function.
    pub feature: Feature,
    /// Number of parts K (default: 4, or the embedded mesh's 3), or `auto`.
    pub k: Option<KChoice>,
    /// `k = "auto"`: the largest K tried (K = 2..=k_max), default 12.
    pub k_max: usize,
    /// `k = "auto"`: lambda of the criterion `W(K)/W(1) + lambda K` (the share of u*'s
    /// total variance a part must explain to be worth adding), default 0.02 (chosen on
    /// the tuning quarter; see docs/results/README.md).
    pub k_penalty: f64,
    /// Spectral channels d (default: 8 for spectral, 6 for spectral+sdf; at most `eigs`;
    /// see [`Params::spectral_d`]).
    pub d: Option<usize>,
    /// Eigenpairs computed (k of the paper; the paper computes 15), default: d, the
    /// channels step 1 reads ([`Params::eigs`]). Set it to share one spectra artifact
    /// across a sweep over d (pairs beyond d are computed but unused).
    pub eigs: Option<usize>,
    /// sigma of the affinity weights (2.2), in (0, 1], default 0.5.
    pub affinity_sigma: f64,
    /// SDF rays per cone (default: 24 for sdf, 12 for spectral+sdf; see [`Params::rays`]).
    pub rays: Option<usize>,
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
    /// difference of f, default 10 (`--boundary-sigma`; manifests also accept the old key
    /// `sigma`).
    #[serde(alias = "sigma")]
    pub boundary_sigma: f64,
    /// Relative-change tolerance, default 1e-4.
    pub tol: f64,
    /// Iteration cap of the PFB scheme, default 200.
    pub max_iter: usize,
    /// Minimisation scheme, default irls.
    pub scheme: SchemeName,
    /// IRLS outer iterations (default: 3 for spectral and sdf, 2 for spectral+sdf; see
    /// [`Params::outer`]).
    pub outer: Option<usize>,
    /// IRLS conjugate-gradient cap per outer iteration, default 100.
    pub cg_max: usize,
    /// Channel coupling of step 1, default separate. `joint` minimises one functional whose
    /// sparsity term acts on `sqrt(sum_c |grad_w u_c|^2)`, so the channels of one feature
    /// share their boundaries; with `spectral+sdf` it couples the spectral channels only
    /// (the SDF part is one channel, solved as before; see docs/results/README.md).
    pub coupling: Coupling,
    /// Clustering method (default: kmeans for spectral, dp for sdf).
    pub method: Option<Method>,
    /// k-means restarts, default 4 (10 scored 0.1892 against 0.1896 on the tuning quarter, at 2.5x the clustering time).
    pub restarts: usize,
    /// RNG seed, default 1.
    pub seed: u64,
    /// Seed vertices for `method = seeded`, one per part (K is their count).
    pub seeds: Vec<usize>,
    /// Clean-up, default area.
    /// (default: area for spectral, k for sdf: the 1-D clusters of the SDF fall apart
    /// into many pieces, and merging down to K keeps the count honest).
    pub cleanup: Option<Cleanup>,
    /// Minimum piece area as a fraction of the surface, default 0.01.
    pub min_area: f64,
    /// `feature = "spectral+sdf"`: weight of the SDF group against the spectral group in
    /// step 2 (each group first scaled to unit total variance), default 0.7.
    pub sdf_weight: f64,
    /// Label refinement before the clean-up, default crease.
    pub refine: Refine,
    /// `refine = "crease"`: weight lambda of the boundary term (a boundary one
    /// sqrt(surface area) long on flat ground costs lambda; the data term sums to about 1),
    /// default 4.
    pub refine_lambda: f64,
    /// `refine = "crease"`: the concave dihedral angle, degrees, at which a boundary costs
    /// 1/e of one on flat ground, default 7.
    pub crease_angle: f64,
}

impl Default for Params {
    fn default() -> Self {
        let sdf = sdf::SdfParams::default();
        Params {
            feature: Feature::SpectralSdf,
            k: None,
            k_max: 12,
            // chosen on the tuning quarter (ids = 1 mod 4), see docs/results/README.md
            k_penalty: 0.02,
            d: None,
            eigs: None,
            affinity_sigma: 0.5,
            // the sdf crate's cone (120 degrees; why: `sdf::SdfParams`); the ray count
            // depends on the mode (`Params::rays`)
            rays: None,
            cone: sdf.cone_angle_deg,
            ray_backend: RayBackend::Bvh,
            p: 0.8,
            alpha: None,
            beta: 0.0,
            boundary_sigma: 10.0,
            tol: 1e-4,
            max_iter: 200,
            scheme: SchemeName::Irls,
            outer: None,
            cg_max: 100,
            coupling: Coupling::Separate,
            method: None,
            restarts: 4,
            seed: 1,
            seeds: Vec::new(),
            cleanup: None,
            min_area: 0.01,
            // chosen on the tuning quarter (ids = 1 mod 4): 0.25..2 all beat either mode
            // alone; 0.6..0.8 scored best (see docs/results/README.md)
            sdf_weight: 0.7,
            // chosen on the tuning quarter (ids = 1 mod 4): lambda 1..6 x angle 5..60
            // degrees; 3..6 x 5..10 all within 0.003 (see docs/results/README.md)
            refine: Refine::Crease,
            refine_lambda: 4.0,
            crease_angle: 7.0,
        }
    }
}

/// Default K for a mesh file when none is given.
pub const DEFAULT_K: usize = 4;
/// Default spectral channel count of the spectral mode.
pub const DEFAULT_D: usize = 8;
/// Default spectral channel count of the spectral+sdf mode (see [`Params::spectral_d`]).
pub const DEFAULT_D_COMBINED: usize = 6;
/// Default IRLS outer iterations of the spectral and sdf modes.
pub const DEFAULT_OUTER: usize = 3;
/// Default IRLS outer iterations of the spectral+sdf mode (see [`Params::outer`]).
pub const DEFAULT_OUTER_COMBINED: usize = 2;
/// Default SDF rays per cone of the spectral+sdf mode (see [`Params::rays`]); the sdf
/// mode's is the sdf crate's ([`sdf::SdfParams`], 24).
pub const DEFAULT_RAYS_COMBINED: usize = 10;

/// Every parameter's name, as in manifests (`snake_case`); the command line spells them
/// with dashes ([`flag`]).
pub const NAMES: &[&str] = &[
    "feature",
    "k",
    "k_max",
    "k_penalty",
    "d",
    "eigs",
    "affinity_sigma",
    "rays",
    "cone",
    "ray_backend",
    "p",
    "alpha",
    "beta",
    "boundary_sigma",
    "tol",
    "max_iter",
    "scheme",
    "outer",
    "cg_max",
    "coupling",
    "method",
    "restarts",
    "seed",
    "seeds",
    "cleanup",
    "min_area",
    "sdf_weight",
    "refine",
    "refine_lambda",
    "crease_angle",
];

/// The command-line spelling of a parameter: `-k`, `-d`, `--affinity-sigma`, ...
pub fn flag(name: &str) -> String {
    match name {
        "k" | "d" => format!("-{name}"),
        n => format!("--{}", n.replace('_', "-")),
    }
}

impl Params {
    /// The clustering method in force.
    pub fn method(&self) -> Method {
        self.method.unwrap_or(match self.feature {
            Feature::Spectral | Feature::SpectralSdf => Method::Kmeans,
            Feature::Sdf => Method::Dp,
        })
    }

    /// The length regulariser in force.
    pub fn alpha(&self) -> f64 {
        self.alpha.unwrap_or(match self.feature {
            Feature::Spectral | Feature::SpectralSdf => 10.0,
            Feature::Sdf => 1.0,
        })
    }

    /// The clean-up in force.
    pub fn cleanup(&self) -> Cleanup {
        self.cleanup.unwrap_or(match self.feature {
            Feature::Spectral | Feature::SpectralSdf => Cleanup::Area,
            Feature::Sdf => Cleanup::K,
        })
    }

    /// The number of channels of f: d (default 8, at most `eigs`) for spectral, 1 for sdf,
    /// both for spectral+sdf.
    pub fn d(&self) -> usize {
        self.feature
            .parts()
            .iter()
            .map(|f| match f {
                Feature::Spectral => self.spectral_d(),
                _ => 1,
            })
            .sum()
    }

    /// The spectral channel count in force: `d` (default [`DEFAULT_D`], 8, in the
    /// spectral mode and [`DEFAULT_D_COMBINED`], 6, in spectral+sdf), at most `eigs` when
    /// that is given.
    ///
    /// Why 6 in spectral+sdf: on the 304 benchmark meshes (24 rays) it scored 1-RI / HD
    /// 0.1281 / 0.1220 against 0.1280 / 0.1214 with 8 channels, at a third less of the
    /// spectra stage; and with the SDF channel its u* block is 7 channels, one eight-lane
    /// CG block (`smcmr_solve::solve_groups`). A speed choice: on the tuning quarter it
    /// was 0.002 worse in 1-RI (12 rays). The spectral mode keeps 8: at 6 it scored
    /// 0.1992 / 0.1940 against 0.1968 / 0.1907 (docs/results/README.md, "The default
    /// mode toward 20x").
    pub fn spectral_d(&self) -> usize {
        let d = self.d.unwrap_or(match self.feature {
            Feature::SpectralSdf => DEFAULT_D_COMBINED,
            _ => DEFAULT_D,
        });
        self.eigs.map_or(d, |e| d.min(e))
    }

    /// The number of eigenpairs the spectra stage computes: `eigs`, else the spectral
    /// channel count [`Params::spectral_d`]. Computing only the pairs step 1 reads (8
    /// instead of the paper's 15 by default) took the benchmark's spectra stage from 29.7
    /// to 23.0 s summed over the 304 meshes with the same scores within 0.0002
    /// (docs/results/README.md).
    pub fn eigs(&self) -> usize {
        self.eigs.unwrap_or_else(|| self.spectral_d())
    }

    /// The alpha in force for each part of the feature (`{"spectral": 10, "sdf": 1}` for
    /// spectral+sdf without `--alpha`): what records show beside `alpha`, which stays
    /// `null` when the parts differ.
    pub fn alpha_by_part(&self) -> std::collections::BTreeMap<String, f64> {
        self.feature
            .parts()
            .iter()
            .map(|f| (show(f), self.part(*f).alpha()))
            .collect()
    }

    /// SDF rays per cone in force: `rays`, else 24 (the sdf crate's default) in the sdf
    /// mode and [`DEFAULT_RAYS_COMBINED`], 12, in spectral+sdf.
    ///
    /// Why 10 in spectral+sdf: there the SDF is one channel of seven beside the spectral
    /// ones. On the tuning quarter (ids = 1 mod 4; d = 6, one CG block, 3 outer iterations)
    /// 10 rays scored 1-RI / HD 0.1192 / 0.1204 against 0.1216 / 0.1228 with 8 and 0.1217
    /// / 0.1227 with 12; on all 304 meshes 0.1282 / 0.1217 (24 rays, d = 8: 0.1280 /
    /// 0.1214), at about half the sdf stage (docs/results/README.md, "The default mode
    /// toward 20x"). The sdf mode keeps 24 (section "SDF ray count").
    pub fn rays(&self) -> usize {
        self.rays.unwrap_or(match self.feature {
            Feature::SpectralSdf => DEFAULT_RAYS_COMBINED,
            _ => sdf::SdfParams::default().rays,
        })
    }

    /// IRLS outer iterations in force: `outer`, else [`DEFAULT_OUTER`] (3) in the single
    /// modes and [`DEFAULT_OUTER_COMBINED`] (2) in spectral+sdf.
    ///
    /// Why 2 in spectral+sdf: on the 304 benchmark meshes (d = 6, 10 rays) it scored 1-RI /
    /// HD 0.1282 / 0.1204 against 0.1282 / 0.1217 with 3, at two thirds of the solve
    /// stage; on the tuning quarter (ids = 1 mod 4) 0.1214 / 0.1199 against 0.1192 / 0.1204
    /// (1: 0.1364 / 0.1248). The single modes keep 3 (their tables were made with it).
    pub fn outer(&self) -> usize {
        self.outer.unwrap_or(match self.feature {
            Feature::SpectralSdf => DEFAULT_OUTER_COMBINED,
            _ => DEFAULT_OUTER,
        })
    }

    /// The parameters of one single feature `f` of a combination: `feature = f`, alpha the
    /// one given, else `f`'s own default, and the combination's `d`, `rays` and `outer` in force
    /// (its defaults differ from the single modes'). For a single feature, `self` itself.
    pub fn part(&self, f: Feature) -> Params {
        if f == self.feature {
            return self.clone();
        }
        Params {
            feature: f,
            d: Some(self.spectral_d()),
            rays: Some(self.rays()),
            outer: Some(self.outer()),
            ..self.clone()
        }
    }

    /// K in force for a mesh: seeded clustering takes it from the seeds; otherwise
    /// `k_override` (e.g. the benchmark's k_mode), then a fixed `self.k`, then `fallback`
    /// ([`DEFAULT_K`], or the embedded mesh's own). With `k = "auto"` and no override this
    /// is only the fallback: step 2 chooses K ([`Params::k_auto`]).
    ///
    /// # Errors
    /// [`Error::Param`] when seeded clustering is asked for another K than it has seeds.
    pub fn k_for(&self, k_override: Option<usize>, fallback: usize) -> Result<usize> {
        let asked = k_override.or(self.k.and_then(KChoice::fixed));
        if self.method() == Method::Seeded {
            let n = self.seeds.len();
            return match asked {
                Some(k) if k != n => Err(Error::Param(format!(
                    "--method seeded makes one part per seed: {n} seeds given, but K = {k}"
                ))),
                _ => Ok(n),
            };
        }
        Ok(asked.unwrap_or(fallback))
    }

    /// Whether step 2 chooses K: `k = "auto"` and no `k_override`.
    pub fn k_auto(&self, k_override: Option<usize>) -> bool {
        k_override.is_none() && self.k == Some(KChoice::Auto)
    }

    /// These parameters with every mode-dependent default filled in (alpha, d, method,
    /// clean-up) and K set to `k` (`k = "auto"` stays `auto` when `k` is `None`; the chosen
    /// K is recorded beside the parameters): what JSON records and provenance files hold.
    ///
    /// `d` is the spectral channel count in force (whether or not the mode reads it), and
    /// for `spectral+sdf` an alpha that was not given stays `None`: each part then uses its
    /// own mode's default.
    pub fn effective(&self, k: Option<usize>) -> Params {
        Params {
            k: k.map(KChoice::Fixed).or(self.k),
            d: Some(self.spectral_d()),
            eigs: Some(self.eigs()),
            rays: Some(self.rays()),
            outer: Some(self.outer()),
            alpha: match self.feature {
                Feature::SpectralSdf => self.alpha,
                _ => Some(self.alpha()),
            },
            method: Some(self.method()),
            cleanup: Some(self.cleanup()),
            ..self.clone()
        }
    }

    /// The default of parameter `name` as `--help` shows it, read from
    /// [`Params::default`] (mode-dependent defaults name each mode's value); `None` for an
    /// unknown name or one without a default (`seeds`).
    pub fn default_text(name: &str) -> Option<String> {
        let modes = [Feature::SpectralSdf, Feature::Spectral, Feature::Sdf];
        // the value in each mode, grouped: "kmeans (dp for sdf)"
        let per_mode = |v: &dyn Fn(&Params) -> String| {
            let vals: Vec<(Feature, String)> = modes
                .iter()
                .map(|f| {
                    (
                        *f,
                        v(&Params {
                            feature: *f,
                            ..Params::default()
                        }),
                    )
                })
                .collect();
            let first = &vals[0].1;
            let others: Vec<String> = vals
                .iter()
                .filter(|(_, x)| x != first)
                .map(|(f, x)| format!("{x} for {}", show(f)))
                .collect();
            Some(if others.is_empty() {
                first.clone()
            } else {
                format!("{first} ({})", others.join(", "))
            })
        };
        match name {
            "k" => Some(format!("{DEFAULT_K}; 3 for the embedded mesh")),
            "d" => Some(format!(
                "{DEFAULT_D_COMBINED} for spectral+sdf, {DEFAULT_D} for spectral (at most --eigs)"
            )),
            "outer" => Some(format!(
                "{DEFAULT_OUTER_COMBINED} for spectral+sdf, {DEFAULT_OUTER} for spectral and sdf"
            )),
            "rays" => Some(format!(
                "{DEFAULT_RAYS_COMBINED} for spectral+sdf, {} for sdf",
                sdf::SdfParams::default().rays
            )),
            "eigs" => Some("d, the spectral channels used".into()),
            "alpha" => Some("10 for spectral channels, 1 for the sdf channel".into()),
            "method" => per_mode(&|p| show(&p.method())),
            "cleanup" => per_mode(&|p| show(&p.cleanup())),
            "seeds" => None,
            n => match serde_json::to_value(Params::default()).ok()?.get(n)? {
                serde_json::Value::String(s) => Some(s.clone()),
                serde_json::Value::Number(x) if x.is_f64() => x.as_f64().map(|f| f.to_string()),
                v @ serde_json::Value::Number(_) => Some(v.to_string()),
                _ => None,
            },
        }
    }

    /// Checks every parameter; the message is one line naming the flag.
    ///
    /// # Errors
    /// [`Error::Param`] for the first absurd value or impossible combination.
    pub fn validate(&self) -> Result<()> {
        let bad = |s: String| Err(Error::Param(s));
        for (n, v) in [
            ("affinity_sigma", self.affinity_sigma),
            ("cone", self.cone),
            ("p", self.p),
            ("alpha", self.alpha()),
            ("beta", self.beta),
            ("boundary_sigma", self.boundary_sigma),
            ("tol", self.tol),
            ("min_area", self.min_area),
            ("sdf_weight", self.sdf_weight),
            ("refine_lambda", self.refine_lambda),
            ("crease_angle", self.crease_angle),
        ] {
            if !v.is_finite() {
                return bad(format!("{} must be a finite number, got {v}", flag(n)));
            }
        }
        if let Some(KChoice::Fixed(k)) = self.k {
            if k == 0 || k > 1000 {
                return bad(format!("-k must be between 1 and 1000, got {k}"));
            }
        }
        if !(2..=1000).contains(&self.k_max) {
            return bad(format!(
                "--k-max must be between 2 and 1000, got {}",
                self.k_max
            ));
        }
        if !(self.k_penalty.is_finite() && self.k_penalty > 0.0 && self.k_penalty < 1.0) {
            return bad(format!(
                "--k-penalty must be in (0, 1), got {}",
                self.k_penalty
            ));
        }
        if self.k == Some(KChoice::Auto) && self.method() == Method::Seeded {
            return bad(
                "-k auto chooses K by clustering; --method seeded makes one part per seed \
                 (drop -k, or use --method kmeans/dp)"
                    .into(),
            );
        }
        if let Some(e) = self.eigs {
            if e == 0 || e > 200 {
                return bad(format!("--eigs must be between 1 and 200, got {e}"));
            }
        }
        if let Some(d) = self.d {
            if d == 0 || d > 200 {
                return bad(format!("-d must be between 1 and 200, got {d}"));
            }
            if let Some(e) = self.eigs.filter(|&e| d > e) {
                return bad(format!("-d must be between 1 and --eigs ({e}), got {d}"));
            }
        }
        if !(self.affinity_sigma > 0.0 && self.affinity_sigma <= 1.0) {
            return bad(format!(
                "--affinity-sigma must be in (0, 1], got {}",
                self.affinity_sigma
            ));
        }
        if self.rays() == 0 || self.rays() > 10_000 {
            return bad(format!(
                "--rays must be between 1 and 10000, got {}",
                self.rays()
            ));
        }
        if !(self.cone > 0.0 && self.cone < 180.0) {
            return bad(format!(
                "--cone must be in (0, 180) degrees, got {}",
                self.cone
            ));
        }
        if !self.ray_backend.available() {
            return bad(EMBREE_MISSING.into());
        }
        if !(self.p > 0.0 && self.p <= 2.0) {
            return bad(format!("--p must be in (0, 2], got {}", self.p));
        }
        if self.alpha() < 0.0 {
            return bad(format!("--alpha must be >= 0, got {}", self.alpha()));
        }
        if self.beta < 0.0 {
            return bad(format!("--beta must be >= 0, got {}", self.beta));
        }
        if self.boundary_sigma <= 0.0 {
            return bad(format!(
                "--boundary-sigma must be > 0, got {}",
                self.boundary_sigma
            ));
        }
        if self.tol < 0.0 {
            return bad(format!("--tol must be >= 0, got {}", self.tol));
        }
        for (n, v) in [
            ("max_iter", self.max_iter),
            ("outer", self.outer()),
            ("cg_max", self.cg_max),
            ("restarts", self.restarts),
        ] {
            if v == 0 || v > 1_000_000 {
                return bad(format!(
                    "{} must be between 1 and 1000000, got {v}",
                    flag(n)
                ));
            }
        }
        if !(self.sdf_weight > 0.0 && self.sdf_weight <= 100.0) {
            return bad(format!(
                "--sdf-weight must be in (0, 100], got {}",
                self.sdf_weight
            ));
        }
        if !(0.0..=1000.0).contains(&self.refine_lambda) {
            return bad(format!(
                "--refine-lambda must be in [0, 1000], got {}",
                self.refine_lambda
            ));
        }
        if !(self.crease_angle > 0.0 && self.crease_angle <= 180.0) {
            return bad(format!(
                "--crease-angle must be in (0, 180] degrees, got {}",
                self.crease_angle
            ));
        }
        if !(0.0..0.5).contains(&self.min_area) {
            return bad(format!(
                "--min-area must be in [0, 0.5), got {}",
                self.min_area
            ));
        }
        if self.method() == Method::Dp && self.d() != 1 {
            return bad(
                "--method dp clusters one channel: use it with --feature sdf or -d 1".into(),
            );
        }
        if self.method() == Method::Seeded {
            if self.seeds.is_empty() {
                return bad("--method seeded needs --seeds V1,V2,... (one vertex per part)".into());
            }
            if self.seeds.len() > 1000 {
                return bad(format!(
                    "--seeds: at most 1000 seeds, got {}",
                    self.seeds.len()
                ));
            }
        }
        Ok(())
    }

    /// The solver's parameters.
    pub fn solve_params(&self) -> smcmr_solve::SolveParams {
        let scheme = match self.scheme {
            SchemeName::Irls => smcmr_solve::Scheme::Irls {
                outer: self.outer(),
                cg_max: self.cg_max,
            },
            SchemeName::Pfb => smcmr_solve::Scheme::Pfb,
            SchemeName::Exact => smcmr_solve::Scheme::Exact,
        };
        smcmr_solve::SolveParams {
            p: self.p,
            alpha: self.alpha(),
            beta: self.beta,
            sigma: self.boundary_sigma,
            tol: self.tol,
            max_iter: self.max_iter,
            scheme,
            coupling: self.coupling,
            ..Default::default()
        }
    }
}

/// A value as manifests and flags spell it (`kmeans`, `0.8`).
pub(crate) fn show<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(v) => v.to_string(),
        Err(_) => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spectra stage computes the channels step 1 reads unless `eigs` is given, and an
    /// explicit `eigs` caps the default d; records carry both resolved.
    #[test]
    fn eigs_follows_d_unless_given() {
        let with = |d: Option<usize>, eigs: Option<usize>| Params {
            feature: Feature::Spectral,
            d,
            eigs,
            ..Params::default()
        };
        let p = with(None, None);
        assert_eq!((p.d(), p.eigs()), (DEFAULT_D, DEFAULT_D));
        assert_eq!(with(Some(12), None).eigs(), 12);
        assert_eq!(
            (with(None, Some(6)).d(), with(None, Some(6)).eigs()),
            (6, 6)
        );
        assert_eq!(
            (with(Some(4), Some(15)).d(), with(Some(4), Some(15)).eigs()),
            (4, 15)
        );
        let e = with(Some(8), Some(6)).validate().unwrap_err().to_string();
        assert!(
            e.contains("-d must be between 1 and --eigs (6), got 8"),
            "{e}"
        );
        let e = with(None, Some(0)).validate().unwrap_err().to_string();
        assert!(e.contains("--eigs must be between 1 and 200, got 0"), "{e}");
        let r = with(Some(5), None).effective(None);
        assert_eq!((r.d, r.eigs), (Some(5), Some(5)));
        // spectral+sdf: the spectral part's channels
        let both = Params {
            d: Some(3),
            ..Params::default()
        };
        assert_eq!((both.d(), both.eigs()), (4, 3));
    }

    /// d, rays and outer default per mode (spectral+sdf 6 / 10 / 2, the single modes 8 /
    /// 24 / 3); a given value wins in every mode; the parts of spectral+sdf carry the
    /// combination's values (not their own modes'), and records carry them resolved.
    #[test]
    fn mode_dependent_defaults_and_the_parts_carry_the_combination_s() {
        let of = |feature| Params {
            feature,
            ..Params::default()
        };
        let both = Params::default();
        assert_eq!(both.feature, Feature::SpectralSdf);
        let f = |p: &Params| (p.spectral_d(), p.rays(), p.outer());
        assert_eq!(f(&both), (6, 10, 2));
        assert_eq!(both.d(), 7);
        assert_eq!(f(&of(Feature::Spectral)), (8, 24, 3));
        assert_eq!((of(Feature::Sdf).rays(), of(Feature::Sdf).outer()), (24, 3));
        for part in [Feature::Spectral, Feature::Sdf] {
            let pp = both.part(part);
            assert_eq!(pp.feature, part);
            assert_eq!(f(&pp), (6, 10, 2), "{part:?}");
        }
        assert_eq!(both.part(Feature::Spectral).d(), 6);
        assert_eq!(both.part(Feature::Sdf).d(), 1);
        let given = Params {
            d: Some(5),
            rays: Some(30),
            outer: Some(4),
            ..Params::default()
        };
        assert_eq!(f(&given), (5, 30, 4));
        assert_eq!(f(&given.part(Feature::Sdf)), (5, 30, 4));
        let spectral = Params {
            outer: Some(4),
            ..of(Feature::Spectral)
        };
        assert_eq!(
            spectral.solve_params().scheme,
            smcmr_solve::Scheme::Irls {
                outer: 4,
                cg_max: 100
            }
        );
        let r = both.effective(None);
        assert_eq!((r.d, r.rays, r.outer), (Some(6), Some(10), Some(2)));
        assert_eq!(
            Params::default_text("rays").unwrap(),
            "10 for spectral+sdf, 24 for sdf"
        );
        assert_eq!(
            Params::default_text("outer").unwrap(),
            "2 for spectral+sdf, 3 for spectral and sdf"
        );
        assert!(Params::default_text("d")
            .unwrap()
            .starts_with("6 for spectral+sdf, 8 for spectral"));
        let e = Params {
            rays: Some(0),
            ..Params::default()
        };
        assert!(e
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--rays must be between 1 and 10000, got 0"));
    }

    #[test]
    fn every_name_is_a_field_and_every_field_a_name() {
        let v = serde_json::to_value(Params::default()).unwrap();
        let fields: Vec<&String> = v.as_object().unwrap().keys().collect();
        assert_eq!(fields.len(), NAMES.len());
        for n in NAMES {
            assert!(v.get(*n).is_some(), "{n} is not a Params field");
        }
    }

    #[test]
    fn default_text_reads_the_defaults() {
        assert_eq!(Params::default_text("p").as_deref(), Some("0.8"));
        assert_eq!(
            Params::default_text("eigs").as_deref(),
            Some("d, the spectral channels used")
        );
        assert_eq!(Params::default_text("scheme").as_deref(), Some("irls"));
        assert_eq!(
            Params::default_text("feature").as_deref(),
            Some("spectral+sdf")
        );
        assert_eq!(
            Params::default_text("method").as_deref(),
            Some("kmeans (dp for sdf)")
        );
        assert_eq!(
            Params::default_text("cleanup").as_deref(),
            Some("area (k for sdf)")
        );
    }

    #[test]
    fn seeded_takes_k_from_the_seeds_and_refuses_another() {
        let p = Params {
            method: Some(Method::Seeded),
            seeds: vec![1, 2, 3],
            ..Params::default()
        };
        assert_eq!(p.k_for(None, 4).unwrap(), 3);
        assert_eq!(p.k_for(Some(3), 4).unwrap(), 3);
        let e = p.k_for(Some(4), 4).unwrap_err().to_string();
        assert!(e.contains("3 seeds given, but K = 4"), "{e}");
    }

    #[test]
    fn effective_fills_every_mode_default() {
        let e = Params {
            feature: Feature::Sdf,
            ..Params::default()
        }
        .effective(Some(5));
        assert_eq!(
            (e.k, e.d, e.alpha, e.method, e.cleanup),
            (
                Some(KChoice::Fixed(5)),
                Some(8),
                Some(1.0),
                Some(Method::Dp),
                Some(Cleanup::K)
            )
        );
        let v = serde_json::to_value(&e).unwrap();
        for n in NAMES {
            assert!(!v[*n].is_null(), "{n} is null in the effective record");
        }
    }

    #[test]
    fn k_reads_a_number_or_auto_and_refuses_the_rest() {
        let p: Params = toml::from_str("k = \"auto\"\nk_max = 8").unwrap();
        assert_eq!((p.k, p.k_max), (Some(KChoice::Auto), 8));
        assert!(p.k_auto(None) && !p.k_auto(Some(3)));
        assert_eq!(p.k_for(Some(3), 4).unwrap(), 3);
        let p: Params = toml::from_str("k = 5").unwrap();
        assert_eq!(p.k, Some(KChoice::Fixed(5)));
        assert!(toml::from_str::<Params>("k = \"many\"").is_err());
        assert!(toml::from_str::<Params>("k = -2").is_err());
        assert_eq!("auto".parse::<KChoice>(), Ok(KChoice::Auto));
        assert_eq!("7".parse::<KChoice>(), Ok(KChoice::Fixed(7)));
        assert!("x".parse::<KChoice>().is_err());
        // records spell it as manifests do
        let v = serde_json::to_value(Params {
            k: Some(KChoice::Auto),
            ..Params::default()
        })
        .unwrap();
        assert_eq!(v["k"], "auto");
        assert_eq!(
            Params::default().effective(Some(4)).k,
            Some(KChoice::Fixed(4))
        );
        let auto = Params {
            k: Some(KChoice::Auto),
            ..Params::default()
        };
        assert_eq!(auto.effective(None).k, Some(KChoice::Auto));
    }

    #[test]
    fn auto_k_settings_are_checked() {
        let bad = |p: Params| p.validate().unwrap_err().to_string();
        let auto = Params {
            k: Some(KChoice::Auto),
            ..Params::default()
        };
        let e = bad(Params {
            k_max: 1,
            ..auto.clone()
        });
        assert!(
            e.contains("--k-max must be between 2 and 1000, got 1"),
            "{e}"
        );
        let e = bad(Params {
            k_penalty: 0.0,
            ..auto.clone()
        });
        assert!(e.contains("--k-penalty must be in (0, 1)"), "{e}");
        let e = bad(Params {
            method: Some(Method::Seeded),
            seeds: vec![1, 2],
            ..auto
        });
        assert!(e.contains("-k auto chooses K by clustering"), "{e}");
    }

    #[test]
    fn coupling_enters_the_solver_params_only_when_joint() {
        // separate (the default) serialises as before the field existed, so the solve
        // stage's cache keys, made from these params, are unchanged
        let sep = serde_json::to_value(Params::default().solve_params()).unwrap();
        assert!(sep.get("coupling").is_none(), "{sep}");
        let joint = Params {
            coupling: Coupling::Joint,
            ..Params::default()
        };
        let v = serde_json::to_value(joint.solve_params()).unwrap();
        assert_eq!(v["coupling"], "joint");
        let p: Params = toml::from_str("coupling = \"joint\"").unwrap();
        assert_eq!(p.coupling, Coupling::Joint);
        assert!(toml::from_str::<Params>("coupling = \"both\"").is_err());
        assert_eq!(
            Params::default_text("coupling").as_deref(),
            Some("separate")
        );
    }

    #[test]
    fn old_manifest_key_sigma_still_reads() {
        let p: Params = toml::from_str("sigma = 7.0").unwrap();
        assert_eq!(p.boundary_sigma, 7.0);
    }
}
