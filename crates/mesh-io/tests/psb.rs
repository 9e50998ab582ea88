//! Reads every shipped Princeton benchmark mesh; skips when `../shared` is absent.

use std::path::PathBuf;

/// The unpacked benchmark folder, or `None` (with a message) when it cannot be had.
fn psb() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("SMCMR_PSB") {
        let p = PathBuf::from(p);
        if p.join("off").is_dir() {
            return Some(p);
        }
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let unpack = root.join("../shared/psb/unpack");
    if !unpack.exists() {
        eprintln!("skipping: ../shared/psb is absent");
        return None;
    }
    let out = std::process::Command::new(&unpack)
        .arg(root.join("target/psb"))
        .output()
        .ok()?;
    let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    p.join("off").is_dir().then_some(p)
}

#[test]
fn all_benchmark_meshes_read_without_error() {
    let Some(dir) = psb() else { return };
    let mut n = 0;
    for e in std::fs::read_dir(dir.join("off")).unwrap() {
        let p = e.unwrap().path();
        let m = mesh_io::read(&p).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.n_triangles(), m.n_input_faces, "{}", p.display());
        n += 1;
    }
    assert_eq!(n, 304);
    let m = mesh_io::read(&dir.join("off/317.off")).unwrap();
    assert_eq!((m.n_vertices(), m.n_triangles()), (27726, 55448));
}
