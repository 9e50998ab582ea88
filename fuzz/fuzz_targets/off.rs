//! Fuzzes `mesh_io::off::parse` (bytes in, `Mesh` or one-line error out).
#![no_main]

use libfuzzer_sys::fuzz_target;

include!("mesh_reader.rs");

fuzz_target!(|data: &[u8]| check(mesh_io::off::parse, data));
