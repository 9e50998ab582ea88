//! Atomic file writes: one file ([`write_atomic`], [`write_atomic_with`]) or a set of files
//! ([`write_all_atomic`], [`write_all_atomic_with`]).
//!
//! A write goes to a temporary file `.NAME.tmpPID-N` in the target's folder, is flushed to
//! disk (`fsync`), then renamed over the target. A crash therefore never leaves a
//! half-written target; every failure path (create, write, fsync, rename) removes the
//! temporary before returning, so a full disk does not leave `.NAME.tmp*` behind either.
//! (A process killed between create and rename cannot clean up: its temporary stays until
//! something removes it; the target is still intact.)

use crate::MeshError;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `contents` to `path` atomically: a temporary file in the same folder, fsync, then
/// a rename, so a crash never leaves a half-written file.
///
/// # Errors
/// [`MeshError::Io`] naming `path` when the temporary cannot be created, written, synced
/// or renamed over `path` (e.g. the folder is missing, the disk is full, `path` is a
/// directory). The temporary is removed on every failure and an existing `path` is left
/// unchanged.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), MeshError> {
    write_atomic_with(path, |w| w.write_all(contents))
}

/// Like [`write_atomic`], but the contents come from `fill`, which writes them into the
/// temporary file (buffering is the caller's: `fill` gets the file itself).
///
/// # Errors
/// As [`write_atomic`]; an error returned by `fill` is reported as [`MeshError::Io`]
/// naming `path`, after the temporary has been removed.
pub fn write_atomic_with<F>(path: &Path, fill: F) -> Result<(), MeshError>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    write_one(path, fill, sync)
}

/// One file: the temporary filled and `sync`ed, then renamed over `path`; the temporary
/// removed on every failure.
fn write_one<F, S>(path: &Path, fill: F, sync: S) -> Result<(), MeshError>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
    S: Fn(&File) -> std::io::Result<()>,
{
    let name = path.display().to_string();
    let tmp = temp_path(path);
    write_temp(&tmp, fill, sync).map_err(|e| MeshError::io(&name, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        MeshError::io(&name, e)
    })
}

/// [`write_atomic`] without the fsync: a temporary file in the same folder, then a
/// rename. Readers never see a half-written target while the system stays up (a process
/// killed mid-write leaves only its temporary), but after a power failure or an operating
/// system crash the target may come back empty or partly written. Only for files whose
/// readers verify them and can rebuild them: the pipeline's artifact cache, whose entries
/// carry a digest and are recomputed when it fails. There the fsync bought nothing and
/// cost a blocked worker per entry (five to nine entries per mesh).
///
/// # Errors
/// As [`write_atomic`] (but for the fsync): [`MeshError::Io`] naming `path`; the
/// temporary is removed on every failure and an existing `path` is left unchanged.
pub fn write_atomic_unsynced(path: &Path, contents: &[u8]) -> Result<(), MeshError> {
    write_one(path, |w| w.write_all(contents), |_| Ok(()))
}

/// Writes a set of files atomically as a set, as far as a file system allows: every
/// temporary is written and synced first, and only when all of them are complete are they
/// renamed over their targets, in the order given.
///
/// `files`: (target path, contents) pairs; the paths must be distinct.
///
/// # Errors
/// - A failure while writing the temporaries (create, write, fsync): every temporary is
///   removed, no target is touched, and the [`MeshError::Io`] names the file that failed
///   and lists the files that were not written.
/// - A failure during the rename phase (rare: the temporaries are already complete, in the
///   targets' own folders): the remaining temporaries are removed, and the error names the
///   file whose rename failed and lists which targets were already replaced and which were
///   not (those keep their previous contents).
/// - [`MeshError::Invalid`] when a path is listed twice (nothing is written).
pub fn write_all_atomic<P, B>(files: &[(P, B)]) -> Result<(), MeshError>
where
    P: AsRef<Path>,
    B: AsRef<[u8]>,
{
    let paths: Vec<&Path> = files.iter().map(|(p, _)| p.as_ref()).collect();
    write_all_atomic_with(&paths, |i, w| w.write_all(files[i].1.as_ref()))
}

/// Like [`write_all_atomic`], but the contents of `paths[i]` come from `fill(i, writer)`.
///
/// # Errors
/// As [`write_all_atomic`]; an error returned by `fill` for file i is a write failure of
/// `paths[i]`.
pub fn write_all_atomic_with<F>(paths: &[&Path], fill: F) -> Result<(), MeshError>
where
    F: FnMut(usize, &mut dyn Write) -> std::io::Result<()>,
{
    write_all_core(paths, fill, sync, |from, to| std::fs::rename(from, to))
}

/// The set write with injectable fsync and rename (for tests of the failure paths).
fn write_all_core<F, S, R>(
    paths: &[&Path],
    mut fill: F,
    sync: S,
    mut rename: R,
) -> Result<(), MeshError>
where
    F: FnMut(usize, &mut dyn Write) -> std::io::Result<()>,
    S: Fn(&File) -> std::io::Result<()>,
    R: FnMut(&Path, &Path) -> std::io::Result<()>,
{
    for (i, p) in paths.iter().enumerate() {
        if paths[..i].contains(p) {
            return Err(MeshError::invalid(
                &p.display().to_string(),
                "listed twice in one atomic set write; nothing was written",
            ));
        }
    }
    let names = |r: &[&Path]| {
        r.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut temps: Vec<PathBuf> = Vec::with_capacity(paths.len());
    for (i, p) in paths.iter().enumerate() {
        let tmp = temp_path(p);
        if let Err(e) = write_temp(&tmp, |w| fill(i, w), &sync) {
            for t in &temps {
                let _ = std::fs::remove_file(t);
            }
            let what = format!("{e}; none of the files were written: {}", names(paths));
            return Err(MeshError::io(
                &p.display().to_string(),
                std::io::Error::new(e.kind(), what),
            ));
        }
        temps.push(tmp);
    }
    for (i, (tmp, p)) in temps.iter().zip(paths).enumerate() {
        if let Err(e) = rename(tmp, p) {
            for t in &temps[i..] {
                let _ = std::fs::remove_file(t);
            }
            let done = if i == 0 {
                "none".to_string()
            } else {
                names(&paths[..i])
            };
            let what = format!(
                "rename failed: {e}; replaced: {done}; not replaced (previous contents kept): {}",
                names(&paths[i..])
            );
            return Err(MeshError::io(
                &p.display().to_string(),
                std::io::Error::new(e.kind(), what),
            ));
        }
    }
    Ok(())
}

/// A fresh temporary path beside `path`: `.NAME.tmpPID-N` (N counts up per process).
fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let file_name = path.file_name().and_then(|f| f.to_str()).unwrap_or("out");
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!(".{file_name}.tmp{}-{k}", std::process::id()))
}

fn sync(f: &File) -> std::io::Result<()> {
    f.sync_all()
}

/// Creates `tmp`, fills it and syncs it; on any failure after creation removes it again.
fn write_temp<F, S>(tmp: &Path, fill: F, sync: S) -> std::io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
    S: Fn(&File) -> std::io::Result<()>,
{
    let mut f = File::create(tmp)?;
    let r = fill(&mut f)
        .and_then(|()| f.flush())
        .and_then(|()| sync(&f));
    drop(f);
    if r.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io;

    /// A writer that accepts `left` bytes, then fails.
    struct FailAfter<'a> {
        inner: &'a mut dyn Write,
        left: usize,
    }

    impl Write for FailAfter<'_> {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.left == 0 {
                return Err(io::Error::other("injected: disk full"));
            }
            let n = buf.len().min(self.left);
            let n = self.inner.write(&buf[..n])?;
            self.left -= n;
            Ok(n)
        }
        fn flush(&mut self) -> io::Result<()> {
            self.inner.flush()
        }
    }

    fn tmp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mesh-io-atomic-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Sorted file names in `d`.
    fn listing(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    const NEW: &[u8] = b"new contents, several bytes long\n";

    #[test]
    fn failing_writer_leaves_no_temporary_and_keeps_the_target() {
        let d = tmp_dir("one");
        let target = d.join("labels.seg");
        for n in [0, 1, NEW.len() / 2, NEW.len() - 1] {
            std::fs::write(&target, b"old").unwrap();
            let e = write_atomic_with(&target, |w| FailAfter { inner: w, left: n }.write_all(NEW))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&target.display().to_string()), "{e}");
            assert!(e.contains("injected: disk full"), "{e}");
            assert_eq!(listing(&d), vec!["labels.seg"], "after {n} bytes");
            assert_eq!(std::fs::read(&target).unwrap(), b"old");
        }
        // the same writer with enough room succeeds and replaces the target
        write_atomic_with(&target, |w| {
            FailAfter {
                inner: w,
                left: NEW.len(),
            }
            .write_all(NEW)
        })
        .unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), NEW);
        assert_eq!(listing(&d), vec!["labels.seg"]);
    }

    #[test]
    fn create_sync_and_rename_failures_clean_up() {
        let d = tmp_dir("paths");
        // create fails: the folder does not exist
        let missing = d.join("no/such/dir/x.seg");
        let e = write_atomic(&missing, NEW).unwrap_err().to_string();
        assert!(e.starts_with(&missing.display().to_string()), "{e}");
        // rename fails: the target is a non-empty directory
        let target = d.join("is_a_dir");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("keep"), b"k").unwrap();
        let e = write_atomic(&target, NEW).unwrap_err().to_string();
        assert!(e.starts_with(&target.display().to_string()), "{e}");
        assert_eq!(listing(&d), vec!["is_a_dir"]);
        // fsync fails
        let file = d.join("f.seg");
        std::fs::write(&file, b"old").unwrap();
        let e = write_all_core(
            &[file.as_path()],
            |_, w| w.write_all(NEW),
            |_| Err(io::Error::other("injected: fsync failed")),
            |a, b| std::fs::rename(a, b),
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with(&file.display().to_string()), "{e}");
        assert!(e.contains("fsync failed"), "{e}");
        assert_eq!(listing(&d), vec!["f.seg", "is_a_dir"]);
        assert_eq!(std::fs::read(&file).unwrap(), b"old");
    }

    #[test]
    fn unsynced_write_replaces_the_target_and_cleans_up_on_failure() {
        let d = tmp_dir("unsynced");
        let target = d.join("entry.art");
        std::fs::write(&target, b"old").unwrap();
        write_atomic_unsynced(&target, NEW).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), NEW);
        assert_eq!(listing(&d), vec!["entry.art"]);
        // create fails: the folder does not exist
        let missing = d.join("no/such/dir/x.art");
        let e = write_atomic_unsynced(&missing, NEW)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&missing.display().to_string()), "{e}");
        // rename fails: the target is a non-empty directory; the temporary goes
        let dir = d.join("is_a_dir");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("keep"), b"k").unwrap();
        let e = write_atomic_unsynced(&dir, NEW).unwrap_err().to_string();
        assert!(e.starts_with(&dir.display().to_string()), "{e}");
        assert_eq!(listing(&d), vec!["entry.art", "is_a_dir"]);
        assert_eq!(std::fs::read(&target).unwrap(), NEW);
    }

    #[test]
    fn set_write_failure_removes_every_temporary_and_touches_no_target() {
        let d = tmp_dir("set");
        let paths: Vec<PathBuf> = ["a.tsv", "b.tsv", "c.tsv"]
            .iter()
            .map(|f| d.join(f))
            .collect();
        let refs: Vec<&Path> = paths.iter().map(|p| p.as_path()).collect();
        for p in &paths {
            std::fs::write(p, b"old").unwrap();
        }
        for failing in 0..3 {
            for n in [0, 5, NEW.len() - 1] {
                let e = write_all_atomic_with(&refs, |i, w| {
                    let left = if i == failing { n } else { usize::MAX };
                    FailAfter { inner: w, left }.write_all(NEW)
                })
                .unwrap_err()
                .to_string();
                let bad = paths[failing].display().to_string();
                assert!(e.starts_with(&format!("{bad}: ")), "{e}");
                assert!(e.contains("none of the files were written"), "{e}");
                for p in &paths {
                    assert!(e.contains(&p.display().to_string()), "{e}");
                }
                assert_eq!(listing(&d), vec!["a.tsv", "b.tsv", "c.tsv"]);
                for p in &paths {
                    assert_eq!(std::fs::read(p).unwrap(), b"old");
                }
            }
        }
        let contents: Vec<(PathBuf, Vec<u8>)> = paths
            .iter()
            .enumerate()
            .map(|(i, p)| (p.clone(), format!("file {i}\n").into_bytes()))
            .collect();
        write_all_atomic(&contents).unwrap();
        for (p, c) in &contents {
            assert_eq!(&std::fs::read(p).unwrap(), c);
        }
        assert_eq!(listing(&d), vec!["a.tsv", "b.tsv", "c.tsv"]);
        let twice = [(paths[0].clone(), b"x"), (paths[0].clone(), b"y")];
        assert!(write_all_atomic(&twice)
            .unwrap_err()
            .to_string()
            .contains("listed twice"));
        assert_eq!(std::fs::read(&paths[0]).unwrap(), b"file 0\n");
    }

    #[test]
    fn set_rename_failure_says_what_was_and_was_not_replaced() {
        let d = tmp_dir("rename");
        let paths: Vec<PathBuf> = ["a", "b", "c"].iter().map(|f| d.join(f)).collect();
        let refs: Vec<&Path> = paths.iter().map(|p| p.as_path()).collect();
        for p in &paths {
            std::fs::write(p, b"old").unwrap();
        }
        let mut k = 0;
        let e = write_all_core(
            &refs,
            |_, w| w.write_all(NEW),
            sync,
            |a, b| {
                k += 1;
                if k == 2 {
                    Err(io::Error::other("injected: rename failed"))
                } else {
                    std::fs::rename(a, b)
                }
            },
        )
        .unwrap_err()
        .to_string();
        let [a, b, c] = [0, 1, 2].map(|i| paths[i].display().to_string());
        assert!(e.starts_with(&format!("{b}: rename failed")), "{e}");
        assert!(e.contains(&format!("replaced: {a};")), "{e}");
        assert!(
            e.contains(&format!("not replaced (previous contents kept): {b}, {c}")),
            "{e}"
        );
        assert_eq!(std::fs::read(&paths[0]).unwrap(), NEW);
        assert_eq!(std::fs::read(&paths[1]).unwrap(), b"old");
        assert_eq!(std::fs::read(&paths[2]).unwrap(), b"old");
        assert_eq!(listing(&d), vec!["a", "b", "c"]);
    }
}

/// Removes the temporaries `.NAME.tmpPID-N` in `dir` left by processes that are gone
/// (killed between creating and renaming a file): a temporary is stale when no process
/// `PID` runs (checked through `/proc/PID`; where `/proc` does not exist nothing is
/// removed). Returns how many were removed. Errors reading `dir` count as nothing found.
pub fn remove_stale_temporaries(dir: &Path) -> usize {
    if !Path::new("/proc/self").exists() {
        return 0;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(pid) = stale_pid(name) else { continue };
        if !Path::new(&format!("/proc/{pid}")).exists() && std::fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// The PID in a temporary's name `.NAME.tmpPID-N`, if `name` is one.
fn stale_pid(name: &str) -> Option<u32> {
    if !name.starts_with('.') {
        return None;
    }
    let (_, tail) = name.rsplit_once(".tmp")?;
    let (pid, k) = tail.split_once('-')?;
    k.parse::<u64>().ok()?;
    pid.parse().ok()
}

#[cfg(test)]
mod stale_tests {
    use super::*;

    #[test]
    fn only_temporaries_of_dead_processes_are_removed() {
        let dir = std::env::temp_dir().join(format!("smcmr-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        // a PID above the kernel's maximum (4194304) never runs
        let dead = dir.join(".a.seg.tmp4294967-3");
        let alive = dir.join(format!(".b.seg.tmp{}-0", std::process::id()));
        let other = dir.join(".c.tmpnotapid-1");
        let plain = dir.join("d.seg");
        for p in [&dead, &alive, &other, &plain] {
            std::fs::write(p, b"x").unwrap();
        }
        assert_eq!(remove_stale_temporaries(&dir), 1);
        assert!(!dead.exists());
        assert!(alive.exists() && other.exists() && plain.exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
