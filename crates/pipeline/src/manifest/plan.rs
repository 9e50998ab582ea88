//! A manifest resolved against its folder: the meshes (globs, benchmark index), the sweep's
//! variants, K per mesh, and shards of the work items.

use super::schema::{KSource, Manifest};
use crate::error::{Error, Result};
use crate::params::{KChoice, Params};
use crate::psb;
use crate::stages::{self, Stage};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One parameter variant of a sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Variant {
    /// Folder name (`base` without a sweep, else `p0.7_k4`-style).
    pub name: String,
    /// Its parameters.
    pub params: Params,
    /// A K that overrides the manifest's K source, when swept.
    pub k: Option<usize>,
}

/// One mesh of a manifest.
#[derive(Clone, Debug, Serialize)]
pub struct MeshItem {
    /// Display name (file stem; benchmark id).
    pub name: String,
    /// File.
    pub path: PathBuf,
    /// Category (benchmark) or "-".
    pub category: String,
    /// Benchmark k_mode, when known.
    pub k_mode: Option<usize>,
    /// Benchmark id, when a benchmark mesh.
    pub psb_id: Option<u32>,
}

/// A manifest resolved against its folder: variants and meshes.
pub struct Plan {
    /// The manifest, with every default filled.
    pub manifest: Manifest,
    /// Variants (one without a sweep).
    pub variants: Vec<Variant>,
    /// Meshes, in a fixed order.
    pub meshes: Vec<MeshItem>,
    /// Benchmark folder, when the meshes come from one.
    pub psb: Option<PathBuf>,
    /// Results folder.
    pub out: PathBuf,
    /// Cache folder.
    pub cache: Option<PathBuf>,
    /// Parameters the manifest sets that no variant reads (one line each).
    pub warnings: Vec<String>,
}

fn sweep_variants(m: &Manifest) -> Result<Vec<Variant>> {
    sweep(m).map_err(Error::Manifest)
}

fn sweep(m: &Manifest) -> std::result::Result<Vec<Variant>, String> {
    let mut variants = vec![Variant {
        name: "base".into(),
        params: m.params.clone(),
        k: None,
    }];
    if m.sweep.is_empty() {
        return Ok(variants);
    }
    variants[0].name.clear();
    for (key, values) in &m.sweep {
        if values.is_empty() {
            return Err(format!("[sweep] {key}: empty list"));
        }
        let mut next = Vec::new();
        for v in &variants {
            for val in values {
                let mut nv = v.clone();
                let tag = match val {
                    toml::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                if key == "k" && val.as_str() == Some("auto") {
                    nv.params.k = Some(KChoice::Auto);
                    nv.params
                        .validate()
                        .map_err(|e| format!("[sweep] k = \"auto\": {e}"))?;
                    nv.k = None;
                } else if key == "k" {
                    let k = val.as_integer().filter(|k| *k > 0).ok_or_else(|| {
                        format!("[sweep] k: {val} is not a positive integer or \"auto\"")
                    })?;
                    nv.k = Some(k as usize);
                } else {
                    let name = if key == "sigma" {
                        "boundary_sigma"
                    } else {
                        key.as_str()
                    };
                    if !crate::params::NAMES.contains(&name) {
                        return Err(format!("[sweep] {key}: not a parameter"));
                    }
                    let mut table = toml::Value::try_from(&nv.params).map_err(|e| e.to_string())?;
                    let t = table.as_table_mut().ok_or("internal: params table")?;
                    t.insert(name.to_string(), val.clone());
                    nv.params = table.try_into().map_err(|e: toml::de::Error| {
                        format!(
                            "[sweep] {key} = {val}: {}",
                            e.to_string().replace('\n', " ")
                        )
                    })?;
                    nv.params
                        .validate()
                        .map_err(|e| format!("[sweep] {key} = {val}: {e}"))?;
                }
                nv.name = if nv.name.is_empty() {
                    format!("{key}{tag}")
                } else {
                    format!("{}_{key}{tag}", nv.name)
                };
                next.push(nv);
            }
        }
        variants = next;
    }
    for v in &mut variants {
        v.name = v
            .name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' || c == '_' || c == '-' {
                    c
                } else {
                    '-'
                }
            })
            .collect();
    }
    Ok(variants)
}

/// Resolves a manifest against `base` (the manifest's folder): expands globs, the benchmark
/// index and the sweep.
///
/// # Errors
/// No meshes, a glob that matches nothing, a missing benchmark, a bad sweep.
pub fn plan(mut manifest: Manifest, base: &Path) -> Result<Plan> {
    let mut meshes = Vec::new();
    let mut psb_dir = None;
    if let Some(spec) = &manifest.meshes.psb {
        let dir = psb::locate(Some(spec), base)?;
        let index = psb::read_index(&dir)?;
        let subset = match &manifest.meshes.subset {
            Some(s) => Some(psb::parse_subset(s).ok_or_else(|| {
                Error::Manifest(format!(
                    "meshes.subset must be \"R/M\" with 0 <= R < M, got '{s}'"
                ))
            })?),
            None => None,
        };
        for id in &manifest.meshes.ids {
            if !index.iter().any(|e| e.id == *id) {
                return Err(Error::Manifest(format!(
                    "mesh id {id} is not in {}",
                    dir.join("meshes.tsv").display()
                )));
            }
        }
        for e in &index {
            if (!manifest.meshes.ids.is_empty() && !manifest.meshes.ids.contains(&e.id))
                || subset.is_some_and(|(r, m)| e.id % m != r)
            {
                continue;
            }
            meshes.push(MeshItem {
                name: e.id.to_string(),
                path: dir.join("off").join(format!("{}.off", e.id)),
                category: e.category.clone(),
                k_mode: Some(e.k_mode),
                psb_id: Some(e.id),
            });
        }
        psb_dir = Some(dir);
    }
    for pat in &manifest.meshes.paths {
        let full = base.join(pat);
        let pattern = full.to_string_lossy().to_string();
        let mut found: Vec<PathBuf> = glob::glob(&pattern)
            .map_err(|e| Error::Manifest(format!("meshes.paths: bad pattern '{pat}': {e}")))?
            .filter_map(std::result::Result::ok)
            .collect();
        if found.is_empty() {
            return Err(Error::Manifest(format!(
                "meshes.paths: '{pat}' matches no file (relative to {})",
                base.display()
            )));
        }
        found.sort();
        for p in found {
            let name = stages::output_name(&p).to_string();
            meshes.push(MeshItem {
                name,
                path: p,
                category: "-".into(),
                k_mode: None,
                psb_id: None,
            });
        }
    }
    if meshes.is_empty() {
        return Err(Error::Manifest(
            "the manifest names no meshes (meshes.paths or meshes.psb)".into(),
        ));
    }
    // each mesh's outputs, table rows and finished-row records are named by it: two of one
    // name would overwrite each other (and, run side by side, interleave)
    if let Some((name, first, second)) =
        stages::name_clash(meshes.iter().map(|m| (m.name.as_str(), m.path.as_path())))
    {
        let what = if first == second {
            format!("{} is listed twice", second.display())
        } else {
            format!(
                "{} and {} have the same name '{}' (outputs and table rows are named by the file stem)",
                first.display(),
                second.display(),
                name
            )
        };
        return Err(Error::Manifest(format!("meshes: {what}")));
    }
    if let KSource::Named(s) = &manifest.k {
        match s.as_str() {
            "k_mode" if psb_dir.is_none() => {
                return Err(Error::Manifest(
                    "k = \"k_mode\" needs benchmark meshes (meshes.psb)".into(),
                ))
            }
            "k_mode" if manifest.params.k == Some(KChoice::Auto) => {
                return Err(Error::Manifest(
                    "k = \"k_mode\" contradicts [params] k = \"auto\": keep one".into(),
                ))
            }
            "k_mode" | "params" => {}
            "auto" => {
                manifest.params.k = Some(KChoice::Auto);
                manifest
                    .params
                    .validate()
                    .map_err(|e| Error::Manifest(format!("k = \"auto\": {e}")))?;
            }
            other => {
                return Err(Error::Manifest(format!(
                    "k must be an integer, \"auto\", \"k_mode\" or \"params\", got \"{other}\""
                )))
            }
        }
    }
    let variants = sweep_variants(&manifest)?;
    let out = base.join(&manifest.output.dir);
    let cache = (!manifest.output.cache.is_empty()).then(|| base.join(&manifest.output.cache));
    let warnings = unread_params(&manifest, &variants);
    Ok(Plan {
        manifest,
        variants,
        meshes,
        psb: psb_dir,
        out,
        cache,
        warnings,
    })
}

/// The `[params]` keys that no variant of the sweep reads, one warning each: a manifest
/// that sweeps `feature` over spectral and sdf may set `rays` for the sdf variants, so a
/// manifest's inapplicable parameter is a warning, where a flag is an error.
fn unread_params(m: &Manifest, variants: &[Variant]) -> Vec<String> {
    let set: Vec<&str> = m
        .set
        .iter()
        .map(String::as_str)
        .filter(|k| *k != "k")
        .collect();
    let mut out = Vec::new();
    for n in &set {
        let mut why = None;
        for v in variants {
            let stages = stages::needed(Stage::Labels, &v.params, &[]);
            match stages::check_applicable(&[n], &stages, &v.params, |s| format!("[params] {s}")) {
                Ok(()) => {
                    why = None;
                    break;
                }
                Err(e) => why = Some(e.to_string()),
            }
        }
        out.extend(why);
    }
    out
}

/// A shard `I/N` (0 <= I < N).
#[derive(Clone, Copy, Debug)]
pub struct Shard {
    /// This shard's index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `I/N`.
    ///
    /// # Errors
    /// Anything but two integers with 0 <= I < N.
    pub fn parse(s: &str) -> Result<Shard> {
        s.split_once('/')
            .and_then(|(i, n)| {
                Some(Shard {
                    index: i.trim().parse().ok()?,
                    count: n.trim().parse().ok()?,
                })
            })
            .filter(|s| s.count > 0 && s.index < s.count)
            .ok_or_else(|| Error::Param(format!("--shard must be I/N with 0 <= I < N, got '{s}'")))
    }
}

impl Plan {
    /// Work items `(variant, mesh)` in the fixed order, restricted to a shard.
    pub fn items(&self, shard: Option<Shard>) -> Vec<(usize, usize)> {
        let all =
            (0..self.variants.len()).flat_map(|v| (0..self.meshes.len()).map(move |m| (v, m)));
        all.enumerate()
            .filter(|(i, _)| shard.is_none_or(|s| i % s.count == s.index))
            .map(|(_, x)| x)
            .collect()
    }

    /// K for a mesh under a variant: the swept K, else none when the variant's
    /// parameters say `k = "auto"` (step 2 chooses), else the manifest's K source.
    pub fn k_for(&self, v: &Variant, m: &MeshItem) -> Option<usize> {
        if v.k.is_none() && v.params.k == Some(KChoice::Auto) {
            return None;
        }
        v.k.or(match &self.manifest.k {
            KSource::Fixed(k) => Some(*k),
            KSource::Named(s) if s == "k_mode" => m.k_mode,
            _ => None,
        })
    }

    /// Folder of a variant's results.
    pub fn variant_dir(&self, v: &Variant) -> PathBuf {
        self.out.join(&v.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifest::schema::parse;

    fn fixtures() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
    }

    fn plan_of(text: &str) -> Result<Plan> {
        plan(parse(text, "t.toml")?, &fixtures())
    }

    const BASE: &str = "[meshes]\npaths = [\"snowman.off\", \"*.ply\"]\n";

    #[test]
    fn a_sweep_is_the_grid_of_its_lists_in_a_fixed_order() {
        let p = plan_of(&format!(
            "{BASE}[sweep]\nk = [2, 3]\np = [0.8, 1.0]\nsigma = [5.0]\n"
        ))
        .unwrap();
        let names: Vec<&str> = p.variants.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "k2_p0.8_sigma5.0",
                "k2_p1.0_sigma5.0",
                "k3_p0.8_sigma5.0",
                "k3_p1.0_sigma5.0"
            ]
        );
        assert_eq!(p.variants[3].k, Some(3));
        assert_eq!(p.variants[3].params.p, 1.0);
        assert_eq!(p.variants[3].params.boundary_sigma, 5.0);
        assert_eq!(p.meshes.len(), 2);
        assert_eq!(p.meshes[1].name, "dumbbell");
    }

    #[test]
    fn bad_sweeps_and_meshes_are_one_line_errors() {
        let e = |t: &str| plan_of(t).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e(&format!("{BASE}[sweep]\nq = [1]\n")).contains("[sweep] q: not a parameter"));
        assert!(e(&format!("{BASE}[sweep]\np = []\n")).contains("empty list"));
        assert!(e(&format!("{BASE}[sweep]\np = [3.0]\n")).contains("--p must be in (0, 2]"));
        assert!(e(&format!("{BASE}[sweep]\nk = [0]\n")).contains("not a positive integer"));
        assert!(e("[meshes]\npaths = [\"nope*.off\"]\n").contains("matches no file"));
        assert!(e("[meshes]\npaths = []\n").contains("names no meshes"));
        assert!(e(&format!("k = \"k_mode\"\n{BASE}")).contains("needs benchmark meshes"));
        assert!(e(&format!("k = \"many\"\n{BASE}")).contains("\"auto\", \"k_mode\""));
        assert!(e(&format!("{BASE}[sweep]\nk = [\"x\"]\n")).contains("or \"auto\""));
        assert!(e(&format!(
            "k = \"auto\"\n{BASE}[params]\nmethod = \"seeded\"\nseeds = [1, 2]\n"
        ))
        .contains("-k auto chooses K by clustering"));
        assert!(e(&format!("{BASE}[params]\nzeta = 1\n")).contains("unknown field"));
    }

    #[test]
    fn shards_cover_every_item_exactly_once() {
        let p = plan_of(&format!("{BASE}[sweep]\nk = [2, 3, 4]\n")).unwrap();
        let all = p.items(None);
        assert_eq!(all.len(), 6);
        for n in 1..=7 {
            let mut got: Vec<(usize, usize)> = (0..n)
                .flat_map(|i| p.items(Some(Shard { index: i, count: n })))
                .collect();
            got.sort();
            let mut want = all.clone();
            want.sort();
            assert_eq!(got, want, "{n} shards");
        }
        assert!(Shard::parse("2/2").is_err());
        assert!(Shard::parse("1/3").is_ok());
    }

    #[test]
    fn unread_parameters_warn_unless_some_variant_reads_them() {
        let p = plan_of(&format!(
            "{BASE}[params]\nfeature = \"spectral\"\nrays = 10\nd = 3\n"
        ))
        .unwrap();
        assert_eq!(p.warnings.len(), 1, "{:?}", p.warnings);
        assert!(p.warnings[0].contains("[params] rays has no effect here"));
        // a sweep over the feature makes rays apply to one variant: no warning
        let p = plan_of(&format!(
            "{BASE}[params]\nrays = 10\n[sweep]\nfeature = [\"spectral\", \"sdf\"]\n"
        ))
        .unwrap();
        assert!(p.warnings.is_empty(), "{:?}", p.warnings);
    }

    #[test]
    fn k_comes_from_the_sweep_then_the_manifest() {
        let p = plan_of(&format!("k = 5\n{BASE}")).unwrap();
        assert_eq!(p.k_for(&p.variants[0], &p.meshes[0]), Some(5));
        let p = plan_of(&format!("k = 5\n{BASE}[sweep]\nk = [2]\n")).unwrap();
        assert_eq!(p.k_for(&p.variants[0], &p.meshes[0]), Some(2));
        // auto: top level, in [params], or swept beside fixed Ks
        let p = plan_of(&format!("k = \"auto\"\n{BASE}")).unwrap();
        assert_eq!(p.variants[0].params.k, Some(KChoice::Auto));
        assert_eq!(p.k_for(&p.variants[0], &p.meshes[0]), None);
        let p = plan_of(&format!("k = 5\n{BASE}[sweep]\nk = [3, \"auto\"]\n")).unwrap();
        assert_eq!(p.k_for(&p.variants[0], &p.meshes[0]), Some(3));
        assert_eq!(p.variants[1].name, "kauto");
        assert_eq!(p.k_for(&p.variants[1], &p.meshes[0]), None);
    }
}
