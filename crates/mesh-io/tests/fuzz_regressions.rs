//! Inputs the fuzz targets (`fuzz/`) found, kept so plain `cargo test` keeps them fixed.
//! Each must give a one-line error naming the file, never a panic.

fn fails_with(name: &str, bytes: &[u8], needle: &str) {
    let e = mesh_io::obj::parse(name, bytes).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{name}: ")), "{e}");
    assert!(e.contains(needle), "'{e}' does not mention '{needle}'");
}

#[test]
fn obj_relative_texcoord_before_the_first_one() {
    // fuzz target `obj`: `f 1/-3` after one `vt`; tobj 4.0.5 overflowed resolving it
    let crash = include_bytes!("fuzz/obj-relative-texcoord-before-first.obj");
    fails_with(
        "crash.obj",
        crash,
        "line 8: texture coordinate index -3 is out of range (1 defined so far",
    );
}

#[test]
fn obj_zero_negative_and_huge_vertex_indices() {
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    fails_with(
        "z.obj",
        format!("{tri}f 0 1 2\n").as_bytes(),
        "line 4: vertex index 0 is out of range",
    );
    fails_with(
        "n.obj",
        format!("{tri}f -4 1 2\n").as_bytes(),
        "line 4: vertex index -4 is out of range (3 defined so far",
    );
    fails_with(
        "h.obj",
        format!("{tri}f 1 2 9223372036854775807\n").as_bytes(),
        "vertex index 9223372036854775807 is out of range",
    );
    fails_with(
        "vn.obj",
        format!("{tri}vn 0 0 1\nf 1//-2 2//1 3//1\n").as_bytes(),
        "line 5: normal index -2 is out of range (1 defined so far",
    );
    // the valid relative form still reads
    let m = mesh_io::obj::parse("ok.obj", format!("{tri}f -3 -2 -1\n").as_bytes()).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
}
