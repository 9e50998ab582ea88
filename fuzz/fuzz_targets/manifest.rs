//! Fuzzes `pipeline::manifest::parse` (TOML shape, `[params]` validation, the scan of
//! explicit keys), then `manifest::plan` with the meshes removed, which must fail with an
//! error rather than panic. (Sweep expansion runs after mesh discovery, so it is covered
//! by the unit tests in `pipeline::manifest::plan`, not here.)
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(mut m) = pipeline::manifest::parse(text, "fuzz.toml") {
        // resolve against an empty folder: no psb, no globs; errors are fine, panics not
        m.meshes.psb = None;
        m.meshes.paths = vec![];
        let _ = pipeline::manifest::plan(m, std::path::Path::new("/nonexistent"));
    }
});
