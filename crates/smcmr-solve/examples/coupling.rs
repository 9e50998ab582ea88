//! Times step 1 with separate and joint coupling on benchmark meshes (best of `--reps`
//! runs each), and prints the joint/separate ratio. Run it with `RAYON_NUM_THREADS=1` for
//! the CPU cost (the separate mode spreads channels over rayon; the joint block is one
//! thread).
//!
//! The spectral eigenvectors are not available to this crate, so the field is a stand-in:
//! 8 channels from the vertex coordinates (x, y, z, xy, yz, zx, x^2 - y^2, xyz), each
//! scaled to [-1, 1]. The cost per iteration does not depend on the values.
//!
//! Usage: cargo run --release -p smcmr-solve --example coupling -- [--reps R] [--psb DIR]
//!        [MESH_ID ...]   (default meshes 317 1 201; DIR defaults to $SMCMR_PSB or
//!        target/psb of the workspace)

use smcmr_solve::{scale_to_unit_range, solve, Coupling, SolveParams};
use std::path::PathBuf;
use std::time::Instant;

fn field(mesh: &mesh_io::Mesh) -> Result<Vec<Vec<f64>>, smcmr_solve::Error> {
    let ch: [fn(&[f64; 3]) -> f64; 8] = [
        |p| p[0],
        |p| p[1],
        |p| p[2],
        |p| p[0] * p[1],
        |p| p[1] * p[2],
        |p| p[2] * p[0],
        |p| p[0] * p[0] - p[1] * p[1],
        |p| p[0] * p[1] * p[2],
    ];
    ch.iter()
        .map(|f| scale_to_unit_range(&mesh.vertices.iter().map(f).collect::<Vec<_>>()))
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut ids: Vec<String> = Vec::new();
    let mut reps = 5usize;
    let mut psb: Option<PathBuf> = std::env::var("SMCMR_PSB").ok().map(PathBuf::from);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--reps" => reps = args.next().ok_or("--reps needs a value")?.parse()?,
            "--psb" => psb = Some(PathBuf::from(args.next().ok_or("--psb needs a value")?)),
            _ => ids.push(a),
        }
    }
    if ids.is_empty() {
        ids = vec!["317".into(), "1".into(), "201".into()];
    }
    let psb =
        psb.unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/psb"));
    println!("mesh\tvertices\tseparate_s\tjoint_s\tjoint/separate");
    for id in ids {
        let path = psb.join("off").join(format!("{id}.off"));
        let mesh = mesh_io::read(&path)?;
        let g = mesh_io::VertexGraph::new(&mesh);
        let f = field(&mesh)?;
        let mut best = [f64::INFINITY; 2];
        for _ in 0..reps.max(1) {
            for (i, coupling) in [Coupling::Separate, Coupling::Joint]
                .into_iter()
                .enumerate()
            {
                let p = SolveParams {
                    coupling,
                    ..SolveParams::default()
                };
                let t = Instant::now();
                let s = solve(&g, &f, &p, None)?;
                best[i] = best[i].min(t.elapsed().as_secs_f64());
                std::hint::black_box(s);
            }
        }
        println!(
            "{id}\t{}\t{:.4}\t{:.4}\t{:.2}",
            mesh.n_vertices(),
            best[0],
            best[1],
            best[1] / best[0]
        );
    }
    Ok(())
}
