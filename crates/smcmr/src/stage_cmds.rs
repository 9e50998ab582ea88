//! Subcommands on one mesh: `segment`, `info`, each stage alone, `export`. Every stage
//! subcommand runs from the mesh alone (computing its upstream stages, through `--cache`
//! when given) or from upstream artifacts given as files; the graph is resolved by
//! `pipeline::stages`.

use crate::args::{
    AffinityArgs, ClusterArgs, ExportArgs, InfoArgs, SdfArgs, SegmentArgs, SolveArgs, SpectraArgs,
    StageIo,
};
use crate::cli::{out, Log};
use artifact::{export, Artifact, Domain, Payload};
use pipeline::meta::{ChannelLog, SolveMeta, StageMeta};
use pipeline::params::{Feature, Params};
use pipeline::segment::{self, Outputs};
use pipeline::stages::{self, SdfValue, Stage, StageRequest};
use pipeline::{Cache, Error, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Prints the solver's per-channel logs (`-vv`).
fn log_solver(log: &Log, mesh: &str, logs: &[ChannelLog]) {
    if log.verbose < 2 {
        return;
    }
    let join = |v: &[f64], fmt: fn(f64) -> String, sep: &str| {
        v.iter().map(|x| fmt(*x)).collect::<Vec<_>>().join(sep)
    };
    for (c, l) in logs.iter().enumerate() {
        log.vv(&format!(
            "{mesh}: solve channel {c}: {} iterations, J {}; rel. change {}; inner steps {:?}; CG rel. residual {}; stationarity residual {:.3e}",
            l.iterations,
            join(&l.energy, |x| format!("{x:.6e}"), " -> "),
            join(&l.rel_change, |x| format!("{x:.2e}"), " "),
            l.inner,
            join(&l.inner_residual, |x| format!("{x:.2e}"), " "),
            l.residual
        ));
    }
}

/// The `-v` line of `-k auto`: the chosen K and the criterion's scores.
pub fn log_k_auto(log: &Log, mesh: &str, a: &stages::KAuto) {
    let scores: Vec<String> = a
        .score
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, s)| format!("{}:{s:.4}", i + 1))
        .collect();
    log.v(&format!(
        "{mesh}: K auto = {} (min over K = 2..{} of W(K)/W(1) + {} K: {})",
        a.k,
        a.k_max,
        a.penalty,
        scores.join(" ")
    ));
}

fn write_art(a: &Artifact, out: &Path, log: &Log) -> Result<()> {
    a.write(out)?;
    log.v(&format!(
        "wrote {} ({} artifact, digest {})",
        out.display(),
        a.header.kind,
        &a.header.digest[..16]
    ));
    Ok(())
}

/// One stage request through the graph: loads the mesh, runs, prints warnings, writes.
fn stage_request(io: &StageIo, req: StageRequest, params: &Params, log: &Log) -> Result<Artifact> {
    let m = stages::load_mesh(&io.mesh)?;
    // one run at a time over this cache: stages may run side by side (Cache::exclusive)
    let mut cache = Cache::new(io.cache.as_deref())?;
    cache.exclusive = true;
    let t = Instant::now();
    let (art, warnings, _, k_auto) = req.run(&cache, &m, params, log.on_stage())?;
    for w in warnings {
        log.info(&format!("warning: {w}"));
    }
    if let Some(a) = &k_auto {
        log_k_auto(log, &m.source, a);
    }
    log.v(&format!(
        "{}: {} in {:.3}s",
        m.source,
        req.target.name(),
        t.elapsed().as_secs_f64()
    ));
    log.cache_report(&cache);
    write_art(&art, &io.out, log)?;
    Ok(art)
}

fn given(pairs: &[(Stage, &Option<PathBuf>)]) -> Vec<(Stage, PathBuf)> {
    pairs
        .iter()
        .filter_map(|(s, p)| p.as_ref().map(|p| (*s, p.clone())))
        .collect()
}

/// `smcmr curvature`.
pub fn curvature(a: StageIo, log: &Log) -> Result<()> {
    let req = StageRequest {
        target: Stage::Curvature,
        given: vec![],
        set: vec![],
    };
    stage_request(&a, req, &Params::default(), log).map(|_| ())
}

/// `smcmr affinity`.
pub fn affinity(a: AffinityArgs, log: &Log) -> Result<()> {
    let (mut p, mut set) = (Params::default(), vec![]);
    a.apply(&mut p, &mut set);
    let req = StageRequest {
        target: Stage::Affinity,
        given: given(&[(Stage::Curvature, &a.curvature)]),
        set,
    };
    stage_request(&a.io, req, &p, log).map(|_| ())
}

/// `smcmr spectra`.
pub fn spectra(a: SpectraArgs, log: &Log) -> Result<()> {
    let (mut p, mut set) = (Params::default(), vec![]);
    a.apply(&mut p, &mut set);
    let req = StageRequest {
        target: Stage::Spectra,
        given: given(&[
            (Stage::Curvature, &a.curvature),
            (Stage::Affinity, &a.affinity),
        ]),
        set,
    };
    stage_request(&a.io, req, &p, log).map(|_| ())
}

/// `smcmr sdf`.
pub fn sdf(a: SdfArgs, log: &Log) -> Result<()> {
    let mut p = Params {
        feature: Feature::Sdf,
        ..Params::default()
    };
    let mut set = vec![];
    a.apply(&mut p, &mut set);
    let req = StageRequest {
        target: if a.faces { Stage::SdfFaces } else { Stage::Sdf },
        given: vec![],
        set,
    };
    stage_request(&a.io, req, &p, log).map(|_| ())
}

/// `smcmr solve`: f from `--spectra`/`--sdf`, or computed from the mesh per `--feature`.
pub fn solve(a: SolveArgs, log: &Log) -> Result<()> {
    let mut p = Params::default();
    let mut set = vec![];
    a.feature.apply(&mut p, &mut set);
    a.solve.apply(&mut p, &mut set);
    let implied = match (&a.spectra, &a.sdf) {
        (Some(_), _) => Some(Feature::Spectral),
        (None, Some(_)) => Some(Feature::Sdf),
        _ => None,
    };
    if let Some(f) = implied {
        if a.feature.feature.is_some_and(|g| g != f) {
            return Err(Error::Inapplicable(format!(
                "--feature {} contradicts the given {} artifact",
                if f == Feature::Sdf { "spectral" } else { "sdf" },
                if f == Feature::Sdf {
                    "--sdf"
                } else {
                    "--spectra"
                },
            )));
        }
        p.feature = f;
        set.retain(|n| *n != "feature");
    }
    let req = StageRequest {
        target: Stage::Solve,
        given: given(&[(Stage::Spectra, &a.spectra), (Stage::Sdf, &a.sdf)]),
        set,
    };
    let u = stage_request(&a.io, req, &p, log)?;
    let logs = SolveMeta::of(&u)?.log;
    log_solver(log, &a.io.mesh.display().to_string(), &logs);
    Ok(())
}

/// `smcmr cluster`: u* from `--u`, or computed from the mesh; writes the face labels
/// after the clean-up (and `--seg`).
pub fn cluster(a: ClusterArgs, log: &Log) -> Result<()> {
    let (p, set) = a.params.apply();
    let req = StageRequest {
        target: Stage::Labels,
        given: given(&[(Stage::Solve, &a.u)]),
        set,
    };
    let lab = stage_request(&a.io, req, &p, log)?;
    if let (Some(path), Payload::Labels(l)) = (&a.seg, &lab.payload) {
        mesh_io::seg::write(path, &l.labels)?;
    }
    Ok(())
}

/// `smcmr segment`.
pub fn segment(a: SegmentArgs, log: &Log) -> Result<()> {
    let (p, set) = a.params.apply();
    stages::check_segmentation_flags(&p, &set)?;
    // meshes one after the other, one run at a time: stages may run side by side
    let mut cache = Cache::new(a.cache.as_deref())?;
    cache.exclusive = true;
    let ply = if a.ply_binary {
        mesh_io::ply::Encoding::BinaryLittleEndian
    } else {
        mesh_io::ply::Encoding::Ascii
    };
    let outputs = if a.seg_only {
        Outputs {
            seg: true,
            meshes: false,
            png: false,
            json: false,
            ply,
        }
    } else {
        Outputs {
            ply,
            ..Outputs::default()
        }
    };
    let inputs: Vec<Option<&PathBuf>> = if a.meshes.is_empty() {
        vec![None]
    } else {
        a.meshes.iter().map(Some).collect()
    };
    let total = inputs.len();
    // outputs are named by the file stem: two meshes of one stem would overwrite each
    // other's files, refused before anything runs
    if let Some((name, first, second)) = stages::name_clash(
        a.meshes
            .iter()
            .map(|m| (stages::output_name(m), m.as_path())),
    ) {
        let both = if first == second {
            format!("{} is given twice: both runs", second.display())
        } else {
            format!("{} and {}", first.display(), second.display())
        };
        return Err(Error::Param(format!(
            "{both} would write {}/{}.* (outputs are named by the file stem): give them distinct names or separate --out folders",
            a.out.display(),
            name
        )));
    }
    // temporaries an earlier run left when it was killed mid-write (once per folder here;
    // `run` and `psb` do the same for theirs)
    mesh_io::remove_stale_temporaries(&a.out);
    let mut failed = 0;
    for (i, path) in inputs.into_iter().enumerate() {
        let t = Instant::now();
        let loaded = match path {
            Some(path) => stages::load_mesh(path).map(|m| (m, None)),
            None => {
                let (m, k) = stages::embedded_mesh();
                Ok((m, Some(k)))
            }
        };
        let r = loaded.and_then(|(input, fallback)| {
            log.info(&format!(
                "[{}/{total}] {}: {} vertices, {} faces",
                i + 1,
                input.source,
                input.mesh.n_vertices(),
                input.mesh.n_input_faces
            ));
            let segs = match &a.k_range {
                Some(ks) => segment::segment_ks(input, &p, &ks.0, &cache, log.on_stage())?,
                None => vec![segment::segment(
                    input,
                    &p,
                    None,
                    fallback,
                    &cache,
                    log.on_stage(),
                )?],
            };
            for (j, s) in segs.iter().enumerate() {
                for w in &s.warnings {
                    log.info(&format!("warning: {w}"));
                }
                if j == 0 {
                    log_solver(log, &s.input.source, &s.solver_log());
                }
                if let Some(ka) = &s.k_auto {
                    log_k_auto(log, &s.input.source, ka);
                }
                segment::write_outputs(&a.out, s, outputs, serde_json::json!({}))?;
            }
            Ok(segs)
        });
        match r {
            Ok(segs) => {
                for s in segs {
                    log.info(&format!(
                        "[{}/{total}] {}: {} parts (K = {}{}) in {:.2}s -> {}",
                        i + 1,
                        s.input.source,
                        evaluate::segment_count(&s.face_labels),
                        s.k,
                        if s.k_auto.is_some() { ", auto" } else { "" },
                        t.elapsed().as_secs_f64(),
                        a.out.join(format!("{}.seg", s.input.name)).display()
                    ))
                }
            }
            Err(e) if total == 1 => return Err(e),
            Err(e) => {
                failed += 1;
                eprintln!("smcmr: error: {e}");
            }
        }
    }
    log.cache_report(&cache);
    if failed > 0 {
        return Err(Error::Param(format!("{failed} of {total} meshes failed")));
    }
    Ok(())
}

/// `smcmr info`.
pub fn info(a: InfoArgs) -> Result<()> {
    let m = mesh_io::read(&a.mesh)?;
    let r = mesh_io::report::report(&m);
    if a.json {
        let text = serde_json::to_string_pretty(&r).map_err(|e| Error::file(&a.mesh, e))?;
        out!("{text}");
    } else {
        out!("{}\n{r}", a.mesh.display());
    }
    Ok(())
}

/// `smcmr export`.
pub fn export(a: ExportArgs, log: &Log) -> Result<()> {
    let art = Artifact::read(&a.artifact)?;
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let write =
        |bytes: &[u8], path: &Path| -> Result<()> { Ok(mesh_io::write_atomic(path, bytes)?) };
    let dense = |arr: &export::Array, names: Option<&[String]>| -> Result<()> {
        match ext.as_str() {
            "npy" => write(&export::to_npy(arr), &a.out),
            "csv" => write(export::to_csv(arr, names).as_bytes(), &a.out),
            _ => Err(Error::file(
                &a.out,
                format!("unknown export format '.{ext}' (use .npy or .csv)"),
            )),
        }
    };
    if a.field.is_some() && !matches!(art.payload, Payload::Fields(_)) {
        return Err(Error::Inapplicable(format!(
            "--field has no effect here: {} is a {} artifact, not an SDF artifact",
            a.artifact.display(),
            art.payload.kind()
        )));
    }
    match &art.payload {
        Payload::Sparse(s) => {
            if ext != "mtx" {
                return Err(Error::file(
                    &a.artifact,
                    "a matrix exports to .mtx (Matrix Market)",
                ));
            }
            write(export::to_matrix_market(s).as_bytes(), &a.out)?;
        }
        Payload::Eigen(e) => {
            let ch: Vec<&[f64]> = e.vectors.iter().map(|v| v.as_slice()).collect();
            dense(&export::rows_from_channels(&ch), None)?;
            let vals = a.out.with_extension(format!("eigenvalues.{ext}"));
            let va = export::Array::F64 {
                rows: e.values.len(),
                cols: 1,
                data: e.values.clone(),
            };
            match ext.as_str() {
                "npy" => write(&export::to_npy(&va), &vals)?,
                _ => write(export::to_csv(&va, None).as_bytes(), &vals)?,
            }
            log.info(&format!(
                "wrote {} ({} x {}) and {}",
                a.out.display(),
                e.vectors.first().map_or(0, |v| v.len()),
                e.vectors.len(),
                vals.display()
            ));
            return Ok(());
        }
        Payload::Field(f) => {
            let ch: Vec<&[f64]> = (0..f.d()).map(|c| f.channel(c)).collect();
            dense(&export::rows_from_channels(&ch), Some(&f.names))?;
        }
        Payload::Fields(fs) => {
            // the artifact's own domain: per vertex (`sdf`) or per face (`sdf_faces`)
            let domain = fs.first().map_or(Domain::Vertex, |f| f.domain);
            let value = match a.field.as_deref().unwrap_or("raw") {
                "raw" => SdfValue::Raw,
                "normalized" => SdfValue::Normalized,
                other => {
                    return Err(Error::Param(format!(
                        "--field must be raw or normalized, got '{other}'"
                    )))
                }
            };
            let pick =
                stages::sdf_field(&art, domain, value).map_err(|e| Error::file(&a.artifact, e))?;
            dense(
                &export::rows_from_channels(&[pick.channel(0)]),
                Some(&pick.names),
            )?;
        }
        Payload::Labels(l) => dense(
            &export::Array::U32 {
                rows: l.labels.len(),
                data: &l.labels,
            },
            None,
        )?,
        Payload::Mesh(_) => {
            return Err(Error::file(
                &a.artifact,
                "a mesh artifact has no array to export",
            ))
        }
    }
    log.info(&format!("wrote {}", a.out.display()));
    Ok(())
}
