//! Fuzzes manifest parsing and parameter validation: `toml::from_str::<Manifest>` then
//! `params.validate()`. Only these two public calls of `pipeline`, so the target survives
//! refactors of the runner.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(m) = toml::from_str::<pipeline::manifest::Manifest>(text) {
        let _ = m.params.validate();
    }
});
