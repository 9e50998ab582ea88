//! Crash safety of `smcmr run`: a run killed with SIGKILL mid-stage and then re-run to
//! completion produces the same tables and labels, byte for byte, as a run that was never
//! interrupted (fresh output folder, fresh cache); every cache entry left behind loads and
//! verifies; no temporary file of a finished process is left anywhere.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("smcmr-crash-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A manifest over the three fixtures with a sweep (12 work items, step 1 twice per mesh),
/// writing to `dir/out` with the cache `dir/cache`.
fn manifest(dir: &Path) -> PathBuf {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let f = fixtures.display();
    let text = format!(
        "name = \"crash\"\nk = \"params\"\n[meshes]\npaths = [\"{f}/snowman.off\", \
         \"{f}/dumbbell.ply\", \"{f}/cube.obj\"]\n[params]\nd = 3\n[sweep]\nk = [2, 3]\n\
         p = [0.8, 1.0]\n[output]\ndir = \"{}\"\ncache = \"{}\"\nall_outputs = false\n",
        dir.join("out").display(),
        dir.join("cache").display()
    );
    let p = dir.join("crash.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn start(m: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_smcmr"))
        .args(["-q", "run", m.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Every file under `dir`, recursively.
fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd {
        let p = e.unwrap().path();
        if p.is_dir() {
            walk(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    walk(dir, &mut v);
    v.sort();
    v
}

fn count(dir: &Path, pred: impl Fn(&Path) -> bool) -> usize {
    files(dir).iter().filter(|p| pred(p)).count()
}

fn is_row(p: &Path) -> bool {
    p.parent().is_some_and(|d| d.ends_with("rows")) && p.extension().is_some_and(|e| e == "json")
}

fn is_art(p: &Path) -> bool {
    p.extension().is_some_and(|e| e == "art")
}

/// Starts a run and kills it (SIGKILL) as soon as `dir` holds more files matching `pred`
/// than it did at the start; asserts the run was still going when killed. Returns its pid.
fn kill_when(m: &Path, dir: &Path, pred: fn(&Path) -> bool) -> u32 {
    let before = count(dir, pred);
    let mut child = start(m);
    let pid = child.id();
    let t = Instant::now();
    while count(dir, pred) == before {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("run ended ({status}) before it could be interrupted");
        }
        assert!(
            t.elapsed() < Duration::from_secs(600),
            "run made no progress"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "run finished before the kill: the test did not interrupt anything"
    );
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "a killed run must not report success");
    pid
}

fn run_to_completion(m: &Path) {
    let o = start(m).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The outputs that must not depend on interruptions: every `.seg` and every table, with
/// the wall-time column (`seconds`) of `per_mesh.tsv` dropped. Keys relative to `out`.
fn results(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for p in files(out) {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let rel = p.strip_prefix(out).unwrap().display().to_string();
        if name.ends_with(".seg") || name == "per_category.tsv" {
            v.push((rel, std::fs::read(&p).unwrap()));
        } else if name == "per_mesh.tsv" {
            let text = std::fs::read_to_string(&p).unwrap();
            let cut: String = text
                .lines()
                .map(|l| format!("{}\n", l.rsplit_once('\t').map_or(l, |x| x.0)))
                .collect();
            v.push((rel, cut.into_bytes()));
        }
    }
    v
}

/// `.NAME.tmpPID-N` files under `dir`: (path, PID).
fn temporaries(dir: &Path) -> Vec<(PathBuf, Option<u32>)> {
    files(dir)
        .into_iter()
        .filter_map(|p| {
            let name = p.file_name()?.to_string_lossy().into_owned();
            let at = name.find(".tmp")?;
            let pid = name[at + 4..].split('-').next()?.parse().ok();
            Some((p, pid))
        })
        .collect()
}

#[test]
fn killed_and_resumed_run_matches_an_uninterrupted_one() {
    let d = tmp("resumed");
    let m = manifest(&d);
    // killed twice: once when the first cache entry lands (mid step 1 of the first mesh),
    // once when the first row lands (between meshes, later stages in flight)
    let k1 = kill_when(&m, &d.join("cache"), is_art);
    let k2 = kill_when(&m, &d.join("out"), is_row);
    run_to_completion(&m);

    let r = tmp("reference");
    let mr = manifest(&r);
    run_to_completion(&mr);

    let got = results(&d.join("out"));
    let want = results(&r.join("out"));
    assert_eq!(
        got.iter().filter(|(n, _)| n.ends_with(".seg")).count(),
        12,
        "{:?}",
        got.iter().map(|x| &x.0).collect::<Vec<_>>()
    );
    assert_eq!(got.len(), want.len());
    for ((gn, gb), (wn, wb)) in got.iter().zip(&want) {
        assert_eq!(gn, wn);
        assert!(gb == wb, "{gn} differs after an interrupted run");
    }
    // every cache entry is a complete, verified artifact
    for dir in [&d, &r] {
        for p in files(&dir.join("cache")).iter().filter(|p| is_art(p)) {
            artifact::Artifact::read(p).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    // no temporary is left: the resumed run removes those the killed runs (their
    // processes gone) left between creating and renaming a file
    for dir in [&d, &r] {
        for sub in ["out", "cache"] {
            let left = temporaries(&dir.join(sub));
            assert!(
                left.is_empty(),
                "temporaries left: {left:?} (killed: {k1}, {k2})"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::remove_dir_all(&r);
}
