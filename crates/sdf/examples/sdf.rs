//! Per-face (or per-vertex) SDF of one mesh: `cargo run --release -p sdf --example sdf --
//! MESH.off OUT.txt [--rays N] [--cone DEGREES] [--threads N] [--vertex] [--backend
//! bvh|embree]` (`embree` needs `--features embree`).
//!
//! Writes one raw SDF value per face (per vertex with `--vertex`; mesh units, shortest
//! round-trip decimal), `-1` for elements none of whose rays counted (CGAL's marker, so the
//! face file compares directly with CGAL's `ID.sdf_raw.txt`). Prints one tab-separated
//! line to stdout: `elements rays wall_s cpu_s mrays_per_s missed`, timing only
//! `face_sdf` / `vertex_sdf` (BVH or Embree scene build included, file reading excluded); `cpu_s` is
//! process CPU time (`CLOCK_PROCESS_CPUTIME_ID`, all threads) and
//! `mrays_per_s = elements * rays / wall_s / 1e6`.

use std::io::Write;
use std::process::ExitCode;

fn cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we pass and reads nothing else.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut pos = Vec::new();
    let mut params = sdf::SdfParams::default();
    let mut threads = 0usize;
    let mut per_vertex = false;
    let mut embree = false;
    let mut i = 0;
    while i < args.len() {
        let val = |i: usize| args.get(i + 1).ok_or(format!("{} needs a value", args[i]));
        match args[i].as_str() {
            "--rays" => params.rays = val(i)?.parse().map_err(|e| format!("--rays: {e}"))?,
            "--cone" => {
                params.cone_angle_deg = val(i)?.parse().map_err(|e| format!("--cone: {e}"))?
            }
            "--threads" => threads = val(i)?.parse().map_err(|e| format!("--threads: {e}"))?,
            "--backend" => match val(i)?.as_str() {
                "bvh" => embree = false,
                "embree" if cfg!(feature = "embree") => embree = true,
                "embree" => return Err("--backend embree needs --features embree".into()),
                b => return Err(format!("--backend must be bvh or embree, got {b}")),
            },
            "--vertex" => {
                per_vertex = true;
                i += 1;
                continue;
            }
            a => {
                pos.push(a.to_string());
                i += 1;
                continue;
            }
        }
        i += 2;
    }
    if pos.len() != 2 {
        return Err("usage: sdf MESH OUT.txt [--rays N] [--cone DEGREES] [--threads N]".into());
    }
    if threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .map_err(|e| e.to_string())?;
    }
    let mesh = mesh_io::read(std::path::Path::new(&pos[0])).map_err(|e| e.to_string())?;
    let (w0, c0) = (std::time::Instant::now(), cpu_seconds());
    let (raw, missed) = if embree {
        embree_sdf(&mesh, &params, per_vertex)?
    } else {
        sdf_with(&mesh, &sdf::Bvh::new(&mesh), &params, per_vertex)?
    };
    let (wall, cpu) = (w0.elapsed().as_secs_f64(), cpu_seconds() - c0);
    let mut out = String::with_capacity(raw.len() * 20);
    for (x, m) in raw.iter().zip(&missed) {
        if *m {
            out.push_str("-1\n");
        } else {
            out.push_str(&format!("{x}\n"));
        }
    }
    std::fs::File::create(&pos[1])
        .and_then(|mut f| f.write_all(out.as_bytes()))
        .map_err(|e| format!("{}: {e}", pos[1]))?;
    let n_missed = missed.iter().filter(|m| **m).count();
    let rays = raw.len() * params.rays;
    println!(
        "{}\t{}\t{wall:.6}\t{cpu:.6}\t{:.3}\t{}",
        raw.len(),
        params.rays,
        rays as f64 / wall / 1e6,
        n_missed
    );
    Ok(())
}

fn sdf_with<T: sdf::Tracer>(
    mesh: &mesh_io::Mesh,
    tracer: &T,
    params: &sdf::SdfParams,
    per_vertex: bool,
) -> Result<(Vec<f64>, Vec<bool>), String> {
    if per_vertex {
        let s = sdf::vertex_sdf_with(mesh, tracer, params).map_err(|e| e.to_string())?;
        Ok((s.raw, s.missed))
    } else {
        let s = sdf::face_sdf_with(mesh, tracer, params).map_err(|e| e.to_string())?;
        Ok((s.raw, s.missed))
    }
}

#[cfg(feature = "embree")]
fn embree_sdf(
    mesh: &mesh_io::Mesh,
    params: &sdf::SdfParams,
    per_vertex: bool,
) -> Result<(Vec<f64>, Vec<bool>), String> {
    let scene = sdf::EmbreeScene::new(mesh).map_err(|e| e.to_string())?;
    sdf_with(mesh, &scene, params, per_vertex)
}

#[cfg(not(feature = "embree"))]
fn embree_sdf(
    _: &mesh_io::Mesh,
    _: &sdf::SdfParams,
    _: bool,
) -> Result<(Vec<f64>, Vec<bool>), String> {
    Err("--backend embree needs --features embree".into())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sdf: {e}");
            ExitCode::FAILURE
        }
    }
}
