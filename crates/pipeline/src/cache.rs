//! The content-addressed artifact cache.
//!
//! A stage's key is `blake3(stage name, stage version, canonical parameters, input
//! digests)`. With a cache directory, an artifact is stored as `DIR/<key>.art` with the key
//! in its header; a stage runs only when its key is missing. An entry is used only when it
//! passes its digest check (the file is intact) **and** its header holds the key that was
//! asked for (the file is the right one: a stale, copied or misplaced entry on a shared file
//! system fails this); otherwise it is reported, recomputed and replaced. Entries are
//! written atomically, so concurrent processes sharing one directory never see half-written
//! files: both compute the same bytes and the last rename wins. They are not fsynced
//! ([`artifact::Artifact::write_unsynced`]): an entry a power failure left empty or
//! truncated fails its digest check and is rebuilt like any damaged one, so the sync
//! bought nothing, while it blocked a worker for every entry written. A failure to write an entry
//! (full disk, read-only folder) is a warning: the run carries on uncached. Without a
//! directory every stage simply runs.

use crate::error::{Error, Result};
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

/// The cache: an optional directory plus counters.
#[derive(Default, Debug)]
pub struct Cache {
    dir: Option<PathBuf>,
    /// A dry cache never computes: a missing entry is [`Error::NotCached`].
    pub dry: bool,
    /// The caller runs one [`crate::stages::Run`] at a time over this cache (the
    /// one-mesh commands), so no two work items ever wait on each other's key locks; a
    /// run may then compute independent stages side by side on rayon's pool
    /// (`Run::ensure_beside_sdf`). Leave it `false` (the default) when work items run
    /// concurrently: a pool worker holding a key could steal a job that needs it.
    pub exclusive: bool,
    /// Every key looked up (for `smcmr clean`).
    pub touched: Mutex<std::collections::BTreeSet<String>>,
    /// One lock per key being computed, so parallel work items needing the same stage
    /// (e.g. two K values of one mesh) compute it once and the second reads the entry.
    in_flight: Mutex<std::collections::HashMap<String, std::sync::Arc<Mutex<()>>>>,
    /// Execution counts.
    pub stats: Stats,
    /// Warnings about damaged or mismatched entries and failed writes (printed by the
    /// caller).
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
    pub fn new(dir: Option<&Path>) -> Result<Self> {
        if let Some(d) = dir {
            std::fs::create_dir_all(d)
                .map_err(|e| Error::file(d, format!("cannot create cache directory: {e}")))?;
            // temporaries of writers killed mid-write (their process is gone)
            mesh_io::remove_stale_temporaries(d);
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
    ) -> Result<(usize, usize)> {
        let Some(dir) = &self.dir else {
            return Ok((0, 0));
        };
        let (mut removed, mut kept) = (0, 0);
        for e in std::fs::read_dir(dir).map_err(|e| Error::file(dir, e))? {
            let p = e.map_err(|e| Error::file(dir, e))?.path();
            let name = p
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or_default()
                .to_string();
            let key = name.strip_suffix(".art");
            let temp = name.starts_with('.') && name.contains(".tmp");
            if temp || key.is_some_and(|k| keep.is_none_or(|s| !s.contains(k))) {
                std::fs::remove_file(&p).map_err(|e| Error::file(&p, e))?;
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

    fn warn(&self, w: String) {
        if let Ok(mut ws) = self.warnings.lock() {
            ws.push(w);
        }
    }

    /// Returns the cached artifact for `key` and whether it came from the cache, or runs
    /// `compute` (which returns the payload and the stage's metadata) and stores its
    /// result. An entry that fails its digest check or holds another key is reported in
    /// [`Cache::warnings`], counted in [`Stats::rebuilt`], recomputed and replaced.
    ///
    /// # Errors
    /// Whatever `compute` returns; [`Error::NotCached`] from a dry cache. A failure to
    /// *write* the entry is not an error: it is a warning, and the artifact is returned.
    pub fn get_or_compute<M: serde::Serialize>(
        &self,
        key: StageKey,
        compute: impl FnOnce() -> Result<(Payload, M)>,
    ) -> Result<(Artifact, bool)> {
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
                let problem = match Artifact::read(&p) {
                    Ok(a) if a.header.key == k => {
                        self.stats.note(key.stage, false);
                        return Ok((a, true));
                    }
                    Ok(a) => format!(
                        "{}: holds another entry (stage '{}' v{}, key {}) than the {} stage \
                         asked for; recomputed",
                        p.display(),
                        a.header.stage,
                        a.header.stage_version,
                        if a.header.key.is_empty() {
                            "none"
                        } else {
                            &a.header.key[..a.header.key.len().min(16)]
                        },
                        key.stage
                    ),
                    Err(e) => format!("damaged cache entry rebuilt: {e}"),
                };
                self.stats.rebuilt.fetch_add(1, Ordering::Relaxed);
                self.warn(problem);
            }
        }
        if self.dry {
            return Err(Error::NotCached { stage: key.stage });
        }
        let (payload, meta) = compute()?;
        let meta = serde_json::to_value(meta)
            .map_err(|e| Error::stage("cache", key.stage, format!("metadata: {e}")))?;
        let art = Artifact::new(
            Provenance {
                stage: key.stage.to_string(),
                stage_version: key.version,
                params: key.params,
                inputs: key.inputs,
                meta,
                key: k.clone(),
            },
            payload,
        )?;
        if let Some(p) = self.entry_path(&k) {
            // no fsync: an entry a power failure damaged fails its digest check and is
            // rebuilt (module docs)
            if let Err(e) = art.write_unsynced(&p) {
                self.warn(format!(
                    "{e}; carrying on without caching this {} result",
                    key.stage
                ));
            }
        }
        self.stats.note(key.stage, true);
        Ok((art, false))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meta::NoMeta;
    use artifact::{Domain, Labels};

    fn key(stage: &'static str, k: usize) -> StageKey {
        StageKey {
            stage,
            version: 1,
            params: serde_json::json!({ "k": k }),
            inputs: vec!["00".into()],
        }
    }

    fn labels(n: u32) -> Payload {
        Payload::Labels(Labels {
            domain: Domain::Vertex,
            labels: (0..n).collect(),
        })
    }

    #[test]
    fn every_swap_of_two_entries_is_detected_and_recomputed() {
        let dir = std::env::temp_dir().join(format!("smcmr-cache-swap-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let keys: Vec<StageKey> = vec![
            key("cluster", 3),
            key("cluster", 4),
            key("labels", 3),
            key("labels", 4),
            key("solve", 3),
        ];
        let payload = |i: usize| labels(10 + i as u32);
        let fill = |c: &Cache| {
            for (i, k) in keys.iter().enumerate() {
                let (_, cached) = c
                    .get_or_compute(k.clone(), || Ok((payload(i), NoMeta {})))
                    .unwrap();
                assert!(!cached);
            }
        };
        for a in 0..keys.len() {
            for b in a + 1..keys.len() {
                let _ = std::fs::remove_dir_all(&dir);
                let c = Cache::new(Some(&dir)).unwrap();
                fill(&c);
                let (pa, pb) = (
                    c.entry_path(&keys[a].key()).unwrap(),
                    c.entry_path(&keys[b].key()).unwrap(),
                );
                let tmp = dir.join("swap");
                std::fs::rename(&pa, &tmp).unwrap();
                std::fs::rename(&pb, &pa).unwrap();
                std::fs::rename(&tmp, &pb).unwrap();
                let c = Cache::new(Some(&dir)).unwrap();
                for (i, k) in keys.iter().enumerate() {
                    let (art, cached) = c
                        .get_or_compute(k.clone(), || Ok((payload(i), NoMeta {})))
                        .unwrap();
                    assert_eq!(art.payload, payload(i), "swap {a}<->{b}, entry {i}");
                    assert_eq!(cached, i != a && i != b, "swap {a}<->{b}, entry {i}");
                }
                assert_eq!(c.stats.rebuilt.load(Ordering::Relaxed), 2);
                let w = c.warnings.lock().unwrap().join("\n");
                assert!(w.contains("holds another entry"), "{w}");
                // the replaced entries are right now
                let c = Cache::new(Some(&dir)).unwrap();
                for (i, k) in keys.iter().enumerate() {
                    let (_, cached) = c
                        .get_or_compute(k.clone(), || Ok((payload(i), NoMeta {})))
                        .unwrap();
                    assert!(cached);
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// What a power failure can leave of an unsynced entry (empty, cut short, its blocks
    /// zeroed) is found damaged and rebuilt, and the rebuilt entry is whole.
    #[test]
    fn an_entry_a_power_failure_damaged_is_rebuilt() {
        let dir = std::env::temp_dir().join(format!("smcmr-cache-cut-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let k = key("solve", 7);
        let c = Cache::new(Some(&dir)).unwrap();
        c.get_or_compute(k.clone(), || Ok((labels(50), NoMeta {})))
            .unwrap();
        let path = c.entry_path(&k.key()).unwrap();
        let whole = std::fs::read(&path).unwrap();
        let damaged: Vec<Vec<u8>> = vec![
            Vec::new(),
            whole[..whole.len() / 2].to_vec(),
            whole[..whole.len() - 1].to_vec(),
            vec![0u8; whole.len()],
        ];
        for (i, bytes) in damaged.iter().enumerate() {
            std::fs::write(&path, bytes).unwrap();
            let c = Cache::new(Some(&dir)).unwrap();
            let (art, cached) = c
                .get_or_compute(k.clone(), || Ok((labels(50), NoMeta {})))
                .unwrap();
            assert!(!cached, "damage {i}");
            assert_eq!(art.payload, labels(50));
            assert_eq!(c.stats.rebuilt.load(Ordering::Relaxed), 1, "damage {i}");
            assert!(
                c.warnings
                    .lock()
                    .unwrap()
                    .join("\n")
                    .contains("damaged cache entry"),
                "damage {i}"
            );
            assert_eq!(std::fs::read(&path).unwrap(), whole, "damage {i}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_unwritable_cache_warns_and_carries_on() {
        let dir = std::env::temp_dir().join(format!("smcmr-cache-ro-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let c = Cache::new(Some(&dir)).unwrap();
        // a directory where the entry file would go makes the rename fail
        std::fs::create_dir_all(c.entry_path(&key("solve", 1).key()).unwrap()).unwrap();
        let (art, cached) = c
            .get_or_compute(key("solve", 1), || Ok((labels(3), NoMeta {})))
            .unwrap();
        assert!(!cached);
        assert_eq!(art.payload, labels(3));
        let w = c.warnings.lock().unwrap().join("\n");
        assert!(w.contains("carrying on without caching"), "{w}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_dry_cache_names_the_missing_stage() {
        let c = Cache {
            dry: true,
            ..Default::default()
        };
        let e = c
            .get_or_compute(key("spectra", 1), || Ok((labels(1), NoMeta {})))
            .unwrap_err();
        assert!(matches!(e, Error::NotCached { stage: "spectra" }));
    }
}
