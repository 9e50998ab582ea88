//! `view`: step 1 of each mesh (through the cache), then the loopback server of the
//! `viewer` crate until Ctrl-C. The address, token included, goes to stdout.

use crate::args::ViewArgs;
use crate::cli::Log;
use pipeline::params::{Feature, Params};
use pipeline::stages;
use pipeline::{Cache, Error, Result};
use std::path::PathBuf;

/// The per-user cache folder: `$XDG_CACHE_HOME/smcmr`, else `~/.cache/smcmr`.
fn default_cache() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|s| !s.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    Some(base.join("smcmr"))
}

/// `smcmr view MESH...`.
///
/// # Errors
/// A mesh that cannot be read, a bad parameter, a failing step 1, a taken port.
pub fn view(a: ViewArgs, log: &Log) -> Result<()> {
    let (p, set) = a.params.apply();
    // the page switches features, so a flag must apply under one of them
    if let Err(e) = stages::check_segmentation_flags(&p, &set) {
        let applies = [Feature::SpectralSdf, Feature::Spectral, Feature::Sdf]
            .into_iter()
            .any(|f| {
                let other = Params {
                    feature: f,
                    ..p.clone()
                };
                stages::check_segmentation_flags(&other, &set).is_ok()
            });
        if !applies {
            return Err(e);
        }
    }
    let dir = a.cache.or_else(default_cache);
    let cache = Cache::new(dir.as_deref())?;
    if let Some(d) = &dir {
        log.v(&format!("cache: {}", d.display()));
    }
    let meshes = a
        .meshes
        .iter()
        .map(|m| stages::load_mesh(m))
        .collect::<Result<Vec<_>>>()?;
    let token = viewer::new_token().map_err(Error::Param)?;
    let app = viewer::App::new(viewer::Config {
        meshes,
        params: p.clone(),
        kmax: a.kmax.unwrap_or(viewer::app::DEFAULT_KMAX),
        cache,
        token,
    })?;
    let total = app.meshes().len();
    for i in 0..total {
        let m = &app.meshes()[i];
        log.info(&format!(
            "[{}/{total}] {}: {} vertices, {} faces: step 1 ({})",
            i + 1,
            m.source,
            m.mesh.n_vertices(),
            m.mesh.n_input_faces,
            match p.feature {
                Feature::Spectral => "spectral",
                Feature::Sdf => "sdf",
                Feature::SpectralSdf => "spectral+sdf",
            }
        ));
        let (s, computed) = app.step1(i, p.feature)?;
        log.v(&format!(
            "  {s:.2}s{}",
            if computed { "" } else { " (in memory)" }
        ));
    }
    let port = a.port.unwrap_or(0);
    let server = viewer::Server::bind(app, port)
        .map_err(|e| Error::Param(format!("--port {port}: cannot listen on 127.0.0.1: {e}")))?;
    let url = server
        .url()
        .map_err(|e| Error::Param(format!("listening socket: {e}")))?;
    println!("{url}");
    log.info("smcmr view: serving on 127.0.0.1 only; Ctrl-C stops");
    if !a.no_open && !viewer::open_browser(&url) {
        log.info("no xdg-open here: open the address above in a browser");
    }
    let app = server.app().clone();
    viewer::run_until_interrupted(server).map_err(Error::Param)?;
    log.cache_report(app.cache());
    Ok(())
}
