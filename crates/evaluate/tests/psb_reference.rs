//! Agreement with the reference implementation `tools/psb_eval.py` and its baseline tables
//! on a few Princeton benchmark meshes. Skips (passes with a message) when the shared
//! folder, the benchmark, or python3 with numpy and scipy are missing.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The shared folder (`../shared` from the repository root), if present.
fn shared() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared");
    p.is_dir().then_some(p)
}

/// The unpacked benchmark: `$SMCMR_PSB`, `../../target/psb`, or what `shared/psb/unpack`
/// prints. `None` (skip) when /work/shared is absent.
fn psb() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("SMCMR_PSB") {
        return Some(PathBuf::from(p));
    }
    let shared = shared()?;
    let local = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/psb");
    if local.join("meshes.tsv").is_file() {
        return Some(local);
    }
    let out = Command::new(shared.join("psb/unpack")).output().ok()?;
    let dir = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!dir.is_empty()).then(|| PathBuf::from(dir))
}

fn python_ok() -> bool {
    Command::new("python3")
        .args(["-c", "import numpy, scipy"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn humans(psb: &Path, id: u32) -> Vec<PathBuf> {
    let dir = psb.join(format!("seg/{id}"));
    let mut v: Vec<(u32, PathBuf)> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            let stem = p.file_stem()?.to_str()?.to_string();
            let k: u32 = stem.rsplit('_').next()?.parse().ok()?;
            Some((k, p))
        })
        .collect();
    v.sort();
    v.into_iter().map(|x| x.1).collect()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("evaluate-test-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `psb_eval.py mesh --json` and returns the parsed output.
fn reference(off: &Path, seg: &Path, hum: &[PathBuf]) -> serde_json::Value {
    let script = shared().unwrap().join("tools/psb_eval.py");
    let mut cmd = Command::new("python3");
    cmd.arg(script)
        .arg("mesh")
        .arg("--off")
        .arg(off)
        .arg("--seg")
        .arg(seg)
        .arg("--human");
    cmd.args(hum).arg("--json");
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "psb_eval.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn check(ours: &evaluate::Scores, theirs: &serde_json::Value, ctx: &str) {
    let pairs = [
        ("1-RI", ours.ri_error),
        ("HD", ours.hd),
        ("Rm", ours.rm),
        ("Rf", ours.rf),
        ("GCE", ours.gce),
        ("LCE", ours.lce),
        ("GCEf", ours.gce_f),
        ("LCEf", ours.lce_f),
    ];
    let mut worst = 0.0f64;
    for (k, v) in pairs {
        let r = theirs[k].as_f64().unwrap();
        assert!((v - r).abs() < 1e-9, "{ctx}: {k} ours {v} reference {r}");
        worst = worst.max((v - r).abs());
    }
    let cd_rel = theirs["CD"]
        .as_f64()
        .map_or(0.0, |r| (ours.cd / r - 1.0).abs());
    println!(
        "{ctx}: max |ours - psb_eval| over region metrics {worst:.1e}, CD |ratio - 1| {cd_rel:.1e}"
    );
    match theirs["CD"].as_f64() {
        None => assert!(
            ours.cd.is_nan(),
            "{ctx}: CD ours {} reference null",
            ours.cd
        ),
        Some(r) => assert!(
            (ours.cd - r).abs() <= 1e-12 * r.abs().max(1e-300),
            "{ctx}: CD ours {} reference {r}",
            ours.cd
        ),
    }
}

fn setup() -> Option<PathBuf> {
    let (Some(psb), Some(_)) = (psb(), shared()) else {
        println!("SKIP: ../shared (the Princeton benchmark) is not available");
        return None;
    };
    if !python_ok() {
        println!("SKIP: python3 with numpy and scipy is not available");
        return None;
    }
    Some(psb)
}

/// Labels by thresholds on each face's first-vertex x coordinate (4 slabs of equal width),
/// a segmentation with disconnected patches per label.
fn slabs(mesh: &mesh_io::Mesh) -> Vec<u32> {
    let xs: Vec<f64> = mesh.vertices.iter().map(|v| v[0]).collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    mesh.triangles
        .iter()
        .map(|t| (((xs[t[0] as usize] - lo) / (hi - lo) * 4.0) as u32).min(3) * 5 + 2)
        .collect()
}

#[test]
fn human_against_other_humans_matches_psb_eval() {
    let Some(psb) = setup() else { return };
    for id in [1u32, 84] {
        let off = psb.join(format!("off/{id}.off"));
        let mesh = mesh_io::read(&off).unwrap();
        let hs = humans(&psb, id);
        let seg = mesh_io::seg::read(&hs[0]).unwrap();
        let others: Vec<Vec<u32>> = hs[1..]
            .iter()
            .map(|p| mesh_io::seg::read(p).unwrap())
            .collect();
        let reference = reference(&off, &hs[0], &hs[1..]);
        let ours = evaluate::evaluate(&mesh, &seg, &others).unwrap();
        check(&ours, &reference["mean"], &format!("mesh {id} mean"));
        for (k, h) in others.iter().enumerate() {
            let one = evaluate::compare(&mesh, &seg, h).unwrap();
            check(
                &one,
                &reference["per_human"][k],
                &format!("mesh {id} human {}", k + 1),
            );
        }
        assert_eq!(ours.n_cd as u64, reference["n_cd"].as_u64().unwrap());
    }
}

#[test]
fn synthetic_slabs_match_psb_eval() {
    let Some(psb) = setup() else { return };
    let dir = temp_dir("slabs");
    for id in [21u32, 317] {
        let off = psb.join(format!("off/{id}.off"));
        let mesh = mesh_io::read(&off).unwrap();
        let seg = slabs(&mesh);
        let seg_path = dir.join(format!("{id}.seg"));
        mesh_io::seg::write(&seg_path, &seg).unwrap();
        let hs = humans(&psb, id);
        let hl: Vec<Vec<u32>> = hs.iter().map(|p| mesh_io::seg::read(p).unwrap()).collect();
        let reference = reference(&off, &seg_path, &hs);
        let ours = evaluate::evaluate(&mesh, &seg, &hl).unwrap();
        check(&ours, &reference["mean"], &format!("slabs mesh {id}"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reproduces rows of `tools/results/baseline_{none,every}_per_mesh.tsv` (printed with 6
/// decimals, so the tolerance is 5e-7 plus rounding slack).
#[test]
fn baselines_match_reference_tables() {
    let (Some(psb), Some(_)) = (psb(), shared()) else {
        println!("SKIP: ../shared (the Princeton benchmark) is not available");
        return;
    };
    let results = shared().unwrap().join("tools/results");
    for kind in ["none", "every"] {
        let table =
            std::fs::read_to_string(results.join(format!("baseline_{kind}_per_mesh.tsv"))).unwrap();
        let mut lines = table.lines();
        let header: Vec<&str> = lines.next().unwrap().split('\t').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        for id in [1u32, 101, 281] {
            let row: Vec<&str> = lines
                .clone()
                .map(|l| l.split('\t').collect::<Vec<_>>())
                .find(|r| r[0] == id.to_string())
                .unwrap();
            let mesh = mesh_io::read(&psb.join(format!("off/{id}.off"))).unwrap();
            let n = mesh.n_input_faces;
            let seg: Vec<u32> = if kind == "none" {
                vec![0; n]
            } else {
                (0..n as u32).collect()
            };
            let hl: Vec<Vec<u32>> = humans(&psb, id)
                .iter()
                .map(|p| mesh_io::seg::read(p).unwrap())
                .collect();
            let s = evaluate::evaluate(&mesh, &seg, &hl).unwrap();
            let vals = [
                ("CD", s.cd),
                ("HD", s.hd),
                ("Rm", s.rm),
                ("Rf", s.rf),
                ("1-RI", s.ri_error),
                ("GCE", s.gce),
                ("LCE", s.lce),
                ("GCEf", s.gce_f),
                ("LCEf", s.lce_f),
            ];
            for (name, v) in vals {
                let r = row[col(name)];
                if r == "nan" {
                    assert!(v.is_nan(), "{kind} {id} {name}: ours {v}, table nan");
                } else {
                    let r: f64 = r.parse().unwrap();
                    assert!(
                        (v - r).abs() <= 5.1e-7,
                        "{kind} {id} {name}: ours {v}, table {r}"
                    );
                }
            }
            assert_eq!(s.n_cd.to_string(), row[col("n_cd")], "{kind} {id} n_cd");
        }
    }
}
