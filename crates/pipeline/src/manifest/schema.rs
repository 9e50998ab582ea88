//! The manifest's TOML shape: meshes, K, `[params]`, `[sweep]`, `[output]`.

use crate::error::{Error, Result};
use crate::params::Params;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Where the meshes come from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Meshes {
    /// Mesh files or glob patterns, relative to the manifest's folder.
    pub paths: Vec<String>,
    /// A benchmark folder (`off/`, `seg/`, `meshes.tsv`), relative to the manifest, or
    /// `"auto"` for `$SMCMR_PSB` / `../shared/psb`.
    pub psb: Option<String>,
    /// Benchmark ids to use (default: all).
    pub ids: Vec<u32>,
    /// Only benchmark ids with `id % M == R`, written `"R/M"`.
    pub subset: Option<String>,
}

/// What to write.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Output {
    /// Results folder, relative to the manifest's folder.
    pub dir: String,
    /// Cache folder, relative to the manifest's folder ("" for none).
    pub cache: String,
    /// Per-mesh PLY, VTK, PNG and JSON besides the `.seg`.
    pub all_outputs: bool,
    /// Score benchmark meshes against their human segmentations (default true); off, a
    /// run times the segmentation alone.
    pub evaluate: bool,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            dir: "results/run".into(),
            cache: "target/smcmr-cache".into(),
            all_outputs: true,
            evaluate: true,
        }
    }
}

/// Source of K for each mesh.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum KSource {
    /// A fixed K.
    Fixed(usize),
    /// `"k_mode"`: the most frequent segment count of the human segmentations
    /// (benchmark meshes only), or `"params"`: use `params.k`.
    Named(String),
}

/// A manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Experiment name.
    #[serde(default)]
    pub name: String,
    /// Meshes.
    #[serde(default)]
    pub meshes: Meshes,
    /// K per mesh: an integer, `"k_mode"` or `"params"` (default).
    #[serde(default = "default_k")]
    pub k: KSource,
    /// Every parameter, defaults filled.
    #[serde(default)]
    pub params: Params,
    /// Grid sweep: parameter name -> list of values (any field of `params`, and `k`).
    #[serde(default)]
    pub sweep: std::collections::BTreeMap<String, Vec<toml::Value>>,
    /// Outputs.
    #[serde(default)]
    pub output: Output,
    /// The `[params]` keys the file sets explicitly (filled by [`parse`]; not part of the
    /// TOML shape).
    #[serde(skip)]
    pub set: Vec<String>,
}

impl Manifest {
    /// Sweeps `k` over `ks` (`[sweep] k = [...]`): one variant per K, named `kK`.
    pub fn sweep_ks(&mut self, ks: &[usize]) {
        self.sweep.insert(
            "k".to_string(),
            ks.iter()
                .map(|k| toml::Value::Integer(i64::try_from(*k).unwrap_or(i64::MAX)))
                .collect(),
        );
    }
}

fn default_k() -> KSource {
    KSource::Named("params".into())
}

/// Parses manifest text; `name` (the file as given) starts every error.
///
/// # Errors
/// [`Error::Manifest`], one line naming the file: bad TOML, unknown keys, absurd
/// parameters.
pub fn parse(text: &str, name: &str) -> Result<Manifest> {
    let mut m: Manifest = toml::from_str(text).map_err(|e| {
        Error::Manifest(format!(
            "{name}: {}",
            e.to_string().replace('\n', " ").trim()
        ))
    })?;
    m.params
        .validate()
        .map_err(|e| Error::Manifest(format!("{name}: [params]: {e}")))?;
    // which parameters the manifest sets explicitly (for the applicability warnings)
    if let Ok(toml::Value::Table(t)) = toml::from_str::<toml::Value>(text) {
        if let Some(toml::Value::Table(p)) = t.get("params") {
            m.set = p
                .keys()
                .map(|k| {
                    if k == "sigma" {
                        "boundary_sigma".to_string()
                    } else {
                        k.clone()
                    }
                })
                .collect();
        }
    }
    Ok(m)
}

/// Reads and parses a manifest file.
///
/// # Errors
/// One line naming the file: unreadable, bad TOML, unknown keys, absurd parameters.
pub fn read(path: &Path) -> Result<Manifest> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
    parse(&text, &path.display().to_string())
}
