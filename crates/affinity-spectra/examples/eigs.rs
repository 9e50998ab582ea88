//! Builds the SMCMR affinity matrix of an OFF mesh, optionally writes it as Matrix Market,
//! and times `smallest_eigenpairs`.
//!
//! Usage: `eigs MESH.off [--mtx OUT.mtx] [--k K] [--reps R] [--block B] [--basis M]`
//! Prints one `key value` per line: n, nnz, build_s, eigs_s (median wall time over R
//! runs), eigs_cpu_s (median process CPU time), n_solves, warnings, then the eigenvalues.

use affinity_spectra::{
    affinity_matrix, smallest_eigenpairs_with, LanczosOptions, DEFAULT_K, DEFAULT_SIGMA,
};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    if let Err(e) = run() {
        eprintln!("eigs: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mut mesh_path: Option<PathBuf> = None;
    let mut mtx: Option<PathBuf> = None;
    let (mut k, mut reps) = (DEFAULT_K, 1usize);
    let mut opts = LanczosOptions::default();
    while let Some(a) = args.next() {
        let mut val = |name: &str| args.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--mtx" => mtx = Some(PathBuf::from(val("--mtx")?)),
            "--k" => k = val("--k")?.parse().map_err(|e| format!("--k: {e}"))?,
            "--reps" => reps = val("--reps")?.parse().map_err(|e| format!("--reps: {e}"))?,
            "--block" => {
                opts.block_size = val("--block")?
                    .parse()
                    .map_err(|e| format!("--block: {e}"))?
            }
            "--basis" => {
                opts.basis_size = val("--basis")?
                    .parse()
                    .map_err(|e| format!("--basis: {e}"))?
            }
            "--tol" => opts.tol = val("--tol")?.parse().map_err(|e| format!("--tol: {e}"))?,
            _ if mesh_path.is_none() => mesh_path = Some(PathBuf::from(a)),
            _ => return Err(format!("unexpected argument {a}")),
        }
    }
    let mesh_path = mesh_path.ok_or("usage: eigs MESH.off [--mtx OUT.mtx] [--k K] [--reps R]")?;
    let mesh = mesh_io::read(&mesh_path).map_err(|e| e.to_string())?;
    let t0 = Instant::now();
    let h = curvature::mean_curvature(&mesh);
    let l = affinity_matrix(&mesh, &h, DEFAULT_SIGMA).map_err(|e| e.to_string())?;
    let build = t0.elapsed().as_secs_f64();
    if let Some(p) = &mtx {
        std::fs::write(p, l.to_matrix_market()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    let mut times = Vec::new();
    let mut cpu = Vec::new();
    let mut last = None;
    for _ in 0..reps.max(1) {
        let (t, c) = (Instant::now(), cpu_seconds());
        let e = smallest_eigenpairs_with(&l, k, &opts).map_err(|e| e.to_string())?;
        times.push(t.elapsed().as_secs_f64());
        cpu.push(cpu_seconds() - c);
        last = Some(e);
    }
    times.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    let e = last.ok_or("no run")?;
    println!("n {}", l.n);
    println!("nnz {}", l.nnz());
    println!("build_s {build:.4}");
    println!("eigs_s {:.4}", times[times.len() / 2]);
    println!("eigs_cpu_s {:.4}", cpu[cpu.len() / 2]);
    println!("n_solves {}", e.n_solves);
    println!("n_trivial {}", e.n_trivial);
    println!("warnings {}", e.warnings.len());
    for w in &e.warnings {
        println!("warning {w}");
    }
    let vals: Vec<String> = e.values.iter().map(|v| format!("{v:.10e}")).collect();
    println!("values {}", vals.join(" "));
    Ok(())
}

/// User + system CPU seconds of this process from `/proc/self/stat` (Linux; 0 elsewhere),
/// at the kernel's clock-tick resolution (usually 10 ms).
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // fields after the parenthesised command name; utime and stime are fields 14 and 15
    let rest = s.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}
