//! Compares the three step-1 schemes on benchmark meshes: final J, stationarity residual
//! |grad J| and wall time per scheme.
//!
//! The spectral eigenvectors are not available to this crate, so the input field is a
//! stand-in: d channels built from the vertex coordinates (x, y, z, xy, yz, each scaled to
//! [-1, 1]); the first `--channels` of them are used (default 5). Weights, eps and J are the
//! solver's own.
//!
//! Usage: cargo run --release -p smcmr-solve --example schemes -- [--channels D] [--alpha A]
//!        [--psb DIR] [MESH_ID ...]   (default mesh 317; DIR defaults to $SMCMR_PSB or
//!        target/psb of the workspace)

use smcmr_solve::{scale_to_unit_range, solve, Scheme, SolveParams};
use std::path::PathBuf;
use std::time::Instant;

fn coordinate_field(mesh: &mesh_io::Mesh, d: usize) -> Result<Vec<Vec<f64>>, smcmr_solve::Error> {
    let v = &mesh.vertices;
    let raw: [Vec<f64>; 5] = [
        v.iter().map(|p| p[0]).collect(),
        v.iter().map(|p| p[1]).collect(),
        v.iter().map(|p| p[2]).collect(),
        v.iter().map(|p| p[0] * p[1]).collect(),
        v.iter().map(|p| p[1] * p[2]).collect(),
    ];
    raw.iter().take(d).map(|c| scale_to_unit_range(c)).collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut ids: Vec<String> = Vec::new();
    let mut d = 5usize;
    let mut alpha = SolveParams::default().alpha;
    let mut psb: Option<PathBuf> = std::env::var("SMCMR_PSB").ok().map(PathBuf::from);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--channels" => d = args.next().ok_or("--channels needs a value")?.parse()?,
            "--alpha" => alpha = args.next().ok_or("--alpha needs a value")?.parse()?,
            "--psb" => psb = Some(PathBuf::from(args.next().ok_or("--psb needs a value")?)),
            _ => ids.push(a),
        }
    }
    if ids.is_empty() {
        ids.push("317".into());
    }
    let d = d.clamp(1, 5);
    let psb = psb
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../target/psb")));
    let base = SolveParams {
        alpha,
        ..SolveParams::default()
    };
    let schemes: [(&str, SolveParams); 5] = [
        (
            "pfb(paper)",
            SolveParams {
                scheme: Scheme::Pfb,
                ..base
            },
        ),
        ("irls(3,100)", base),
        (
            "irls(20,100)",
            SolveParams {
                scheme: Scheme::Irls {
                    outer: 20,
                    cg_max: 100,
                },
                ..base
            },
        ),
        (
            "exact(tol1e-4)",
            SolveParams {
                scheme: Scheme::Exact,
                ..base
            },
        ),
        (
            "exact(tol1e-9)",
            SolveParams {
                scheme: Scheme::Exact,
                tol: 1e-9,
                max_iter: 500,
                ..base
            },
        ),
    ];
    println!(
        "# field: {d} channels from vertex coordinates (x, y, z, xy, yz) scaled to [-1,1]; \
         p = {}, alpha = {alpha}, sigma = {}, beta = 0; J and |grad J| summed over channels",
        base.p, base.sigma
    );
    println!(
        "{:<6} {:>7} {:<15} {:>12} {:>12} {:>9} {:>12} {:>6} {:>9}",
        "mesh", "n", "scheme", "J0", "J_final", "J/J0", "residual", "iters", "time_s"
    );
    for id in &ids {
        let mesh = mesh_io::read(&psb.join("off").join(format!("{id}.off")))?;
        let graph = mesh_io::VertexGraph::new(&mesh);
        let f = coordinate_field(&mesh, d)?;
        for (name, prm) in &schemes {
            let t = Instant::now();
            let sol = solve(&graph, &f, prm, None)?;
            let secs = t.elapsed().as_secs_f64();
            let j0: f64 = sol.log.iter().map(|l| l.energy[0]).sum();
            let j: f64 = sol
                .log
                .iter()
                .map(|l| l.energy.last().copied().unwrap_or(f64::NAN))
                .sum();
            let res = sol
                .log
                .iter()
                .map(|l| l.residual * l.residual)
                .sum::<f64>()
                .sqrt();
            let iters = sol.log.iter().map(|l| l.iterations).max().unwrap_or(0);
            println!(
                "{id:<6} {:>7} {name:<15} {j0:>12.5e} {j:>12.5e} {:>9.5} {res:>12.4e} {iters:>6} {secs:>9.3}",
                graph.n_vertices(),
                j / j0
            );
        }
    }
    Ok(())
}
