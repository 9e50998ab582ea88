//! The content-addressed artifact cache.
//!
//! A stage's key is `blake3(stage name, stage version, canonical parameters, input
//! digests)`. With a cache directory, an artifact is stored as `DIR/<key>.art`; a stage runs
//! only when its key is missing (or the stored file fails its digest check, which is
//! reported and rebuilt). Entries are written atomically, so concurrent processes sharing
//! one directory never see half-written files: both compute the same bytes and the last
//! rename wins. Without a directory every stage simply runs.

use artifact::{Artifact, Payload, Provenance};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Counts of stage executions, for `-v` and for tests that prove what re-runs.
#[derive(Default, Debug)]
pub struct Stats {
    /// Stages computed.
    pub computed: AtomicUsize,
    /// Stages answered from the cache.
    pub reused: AtomicUsize,
    /// Cache entries found damaged and rebuilt.
    pub rebuilt: AtomicUsize,
    /// Per stage name: (computed, reused).
    pub per_stage: Mutex<std::collections::BTreeMap<String, (usize, usize)>>,
}

impl Stats {
    fn note(&self, stage: &str, computed: bool) {
        if computed {
            self.computed.fetch_add(1, Ordering::Relaxed);
        } else {
            self.reused.fetch_add(1, Ordering::Relaxed);
        }
        if let Ok(mut m) = self.per_stage.lock() {
            let e = m.entry(stage.to_string()).or_default();
            if computed {
                e.0 += 1
            } else {
                e.1 += 1
            }
        }
    }
    /// `(computed, reused)` for one stage.
    pub fn stage(&self, stage: &str) -> (usize, usize) {
        self.per_stage
            .lock()
            .ok()
            .and_then(|m| m.get(stage).copied())
            .unwrap_or_default()
    }
    /// One line: `N computed, M reused`.
    pub fn summary(&self) -> String {
        let m = self
            .per_stage
            .lock()
            .map(|m| {
                m.iter()
                    .map(|(k, (c, r))| format!("{k} {c}/{r}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        format!(
            "cache: {} computed, {} reused ({m}; computed/reused)",
            self.computed.load(Ordering::Relaxed),
            self.reused.load(Ordering::Relaxed)
        )
    }
}

/// Prefix of the error a dry cache returns for a missing entry (followed by the stage).
pub const MISSING: &str = "not in cache: ";

/// The cache: an optional directory plus counters.
#[derive(Default, Debug)]
pub struct Cache {
    dir: Option<PathBuf>,
    /// A dry cache never computes: a missing entry is an error starting with [`MISSING`].
    pub dry: bool,
    /// Every key looked up (for `smcmr clean`).
    pub touched: Mutex<std::collections::BTreeSet<String>>,
    /// One lock per key being computed, so parallel work items needing the same stage
    /// (e.g. two K values of one mesh) compute it once and the second reads the entry.
    in_flight: Mutex<std::collections::HashMap<String, std::sync::Arc<Mutex<()>>>>,
    /// Execution counts.
    pub stats: Stats,
    /// Warnings about damaged entries (printed by the caller).
    pub warnings: Mutex<Vec<String>>,
}

/// What identifies a stage run.
#[derive(Clone, Debug)]
pub struct StageKey {
    /// Stage name.
    pub stage: &'static str,
    /// Stage version: bump when the stage's output for the same inputs changes.
    pub version: u32,
    /// Canonical parameters.
    pub params: serde_json::Value,
    /// Digests of the inputs.
    pub inputs: Vec<String>,
}

impl StageKey {
    /// The hex blake3 key.
    pub fn key(&self) -> String {
        let mut h = blake3::Hasher::new();
        h.update(self.stage.as_bytes());
        h.update(&[0]);
        h.update(&self.version.to_le_bytes());
        h.update(
            serde_json::to_string(&self.params)
                .unwrap_or_default()
                .as_bytes(),
        );
        for i in &self.inputs {
            h.update(&[0]);
            h.update(i.as_bytes());
        }
        h.finalize().to_hex().to_string()
    }
}

impl Cache {
    /// A cache in `dir` (created if missing), or no cache for `None`.
    ///
    /// # Errors
    /// The directory cannot be created.
    pub fn new(dir: Option<&Path>) -> Result<Self, String> {
        if let Some(d) = dir {
            std::fs::create_dir_all(d)
                .map_err(|e| format!("{}: cannot create cache directory: {e}", d.display()))?;
        }
        Ok(Cache {
            dir: dir.map(Path::to_path_buf),
            ..Default::default()
        })
    }

    /// Removes the entries of the cache directory whose key is not in `keep` (every entry
    /// when `keep` is `None`), and stale temporary files; returns (removed, kept).
    ///
    /// # Errors
    /// An unreadable directory.
    pub fn clean(
        &self,
        keep: Option<&std::collections::BTreeSet<String>>,
    ) -> Result<(usize, usize), String> {
        let Some(dir) = &self.dir else {
            return Ok((0, 0));
        };
        let (mut removed, mut kept) = (0, 0);
        for e in std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))? {
            let p = e.map_err(|e| e.to_string())?.path();
            let name = p
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or_default()
                .to_string();
            let key = name.strip_suffix(".art");
            let temp = name.starts_with('.') && name.contains(".tmp");
            if temp || key.is_some_and(|k| keep.is_none_or(|s| !s.contains(k))) {
                std::fs::remove_file(&p).map_err(|e| format!("{}: {e}", p.display()))?;
                removed += 1;
            } else if key.is_some() {
                kept += 1;
            }
        }
        Ok((removed, kept))
    }

    /// The cache directory, if any.
    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }

    /// Path of the entry for `key`.
    pub fn entry_path(&self, key: &str) -> Option<PathBuf> {
        self.dir.as_ref().map(|d| d.join(format!("{key}.art")))
    }

    /// Whether an entry exists for `key` (not verified).
    pub fn contains(&self, key: &StageKey) -> bool {
        self.entry_path(&key.key()).is_some_and(|p| p.is_file())
    }

    /// Returns the cached artifact for `key`, or runs `compute` and stores its result.
    /// `compute` returns the payload and metadata.
    ///
    /// # Errors
    /// Whatever `compute` returns, or a failure to write the entry.
    pub fn get_or_compute(
        &self,
        key: StageKey,
        compute: impl FnOnce() -> Result<(Payload, serde_json::Value), String>,
    ) -> Result<Artifact, String> {
        let k = key.key();
        if let Ok(mut t) = self.touched.lock() {
            t.insert(k.clone());
        }
        let key_lock = self
            .in_flight
            .lock()
            .map(|mut m| m.entry(k.clone()).or_default().clone())
            .ok();
        let _guard = match &key_lock {
            Some(l) if self.dir.is_some() => l.lock().ok(),
            _ => None,
        };
        if let Some(p) = self.entry_path(&k) {
            if p.is_file() {
                match Artifact::read(&p) {
                    Ok(a) => {
                        self.stats.note(key.stage, false);
                        return Ok(a);
                    }
                    Err(e) => {
                        self.stats.rebuilt.fetch_add(1, Ordering::Relaxed);
                        if let Ok(mut w) = self.warnings.lock() {
                            w.push(format!("damaged cache entry rebuilt: {e}"));
                        }
                    }
                }
            }
        }
        if self.dry {
            return Err(format!("{MISSING}{}", key.stage));
        }
        let (payload, meta) = compute()?;
        let art = Artifact::new(
            Provenance {
                stage: key.stage.to_string(),
                stage_version: key.version,
                params: key.params,
                inputs: key.inputs,
                meta,
            },
            payload,
        )
        .map_err(|e| e.to_string())?;
        if let Some(p) = self.entry_path(&k) {
            art.write(&p).map_err(|e| e.to_string())?;
        }
        self.stats.note(key.stage, true);
        Ok(art)
    }
}
