//! STEP 2 on a real benchmark mesh: k-means of the vertex positions, face labels, clean-up;
//! checks the clean-up's guarantees. Skips (passes with a message) without ../shared.

use std::path::{Path, PathBuf};
use std::process::Command;

/// `$SMCMR_PSB`, `../../target/psb`, or what `shared/psb/unpack` prints; `None` without
/// the shared folder.
fn psb() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("SMCMR_PSB") {
        return Some(PathBuf::from(p));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shared = root.join("../../../shared");
    if !shared.is_dir() {
        return None;
    }
    let local = root.join("../../target/psb");
    if local.join("meshes.tsv").is_file() {
        return Some(local);
    }
    let out = Command::new(shared.join("psb/unpack")).output().ok()?;
    let dir = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!dir.is_empty()).then(|| PathBuf::from(dir))
}

#[test]
fn cleanup_guarantees_on_mesh_1() {
    let Some(psb) = psb() else {
        println!("SKIP: ../shared (the Princeton benchmark) is not available");
        return;
    };
    let mesh = mesh_io::read(&psb.join("off/1.off")).unwrap();
    let ch: Vec<Vec<f64>> = (0..3)
        .map(|c| mesh.vertices.iter().map(|v| v[c]).collect())
        .collect();
    let km = cluster::kmeans(&ch, 15, 3, 1).unwrap();
    let faces = cluster::face_labels(&mesh, &km.labels, &ch, &km.centroids).unwrap();
    let areas = mesh_io::face_areas(&mesh);
    let total: f64 = areas.iter().sum();
    let (off, nb) = mesh_io::topology::triangle_adjacency(&mesh);
    for max_parts in [None, Some(6)] {
        let out = cluster::cleanup(&mesh, &faces, 0.01, max_parts).unwrap();
        let m = 1 + *out.iter().max().unwrap() as usize;
        // numbered by first occurrence
        let mut next = 0;
        for &l in &out {
            assert!(l <= next);
            if l == next {
                next += 1;
            }
        }
        // every part is connected, and has at least 1 % of the area (mesh 1 is connected)
        let mut seen = vec![false; out.len()];
        let mut area = vec![0.0; m];
        for s in 0..out.len() {
            if seen[s] {
                continue;
            }
            assert!(
                area[out[s] as usize] == 0.0,
                "label {} has two pieces",
                out[s]
            );
            let mut stack = vec![s];
            seen[s] = true;
            while let Some(t) = stack.pop() {
                area[out[t] as usize] += areas[t];
                for &u in &nb[off[t]..off[t + 1]] {
                    let u = u as usize;
                    if !seen[u] && out[u] == out[t] {
                        seen[u] = true;
                        stack.push(u);
                    }
                }
            }
        }
        assert!(area.iter().all(|&a| a >= 0.01 * total), "{area:?}");
        if let Some(k) = max_parts {
            assert!(m <= k);
        }
        println!("max_parts {max_parts:?}: {m} parts from 15 clusters");
    }
}
