//! Every reader's error, through `mesh_io::read`, is one line that starts with the path
//! exactly as the caller gave it (not canonicalised, not the stem) and says what is wrong.

use std::path::PathBuf;

/// Writes `bytes` to `NAME` in a scratch folder and returns the path as a user might type
/// it: with a `sub/..` detour and a space, so any normalisation or stem would show.
fn file(name: &str, bytes: &[u8]) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("reader messages");
    std::fs::create_dir_all(d.join("sub")).unwrap();
    std::fs::write(d.join(name), bytes).unwrap();
    d.join("sub").join("..").join(name)
}

/// Reads `name` with `bytes` and asserts a one-line error `PATH: ...needle...`.
fn fails_with(name: &str, bytes: &[u8], needle: &str) {
    let p = file(name, bytes);
    let e = mesh_io::read(&p).unwrap_err().to_string();
    let prefix = format!("{}: ", p.display());
    assert!(
        e.starts_with(&prefix),
        "'{e}' does not start with '{prefix}'"
    );
    assert!(e.contains(needle), "'{e}' does not mention '{needle}'");
    assert!(!e.contains('\n'), "not one line: {e}");
}

const PLY_HEADER: &[u8] = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

#[test]
fn off_with_counts_and_nothing_else() {
    fails_with(
        "one line.off",
        b"OFF 3 1 0",
        "line 1: truncated: the counts on line 1 promise 3 vertices and 1 face, expected 3 \
         vertices but the file ends before the first vertex",
    );
}

#[test]
fn off_with_only_the_magic() {
    fails_with(
        "magic.off",
        b"OFF\n",
        "line 1: truncated: file ends after the 'OFF' header, before the vertex/face counts",
    );
}

#[test]
fn off_with_zero_faces() {
    fails_with("empty.off", b"OFF\n0 0 0\n", "mesh has no faces");
}

#[test]
fn obj_with_vertices_only() {
    fails_with("points.obj", b"v 0 0 0\nv 1 0 0\n", "mesh has no faces");
}

#[test]
fn obj_with_a_face_before_its_vertices() {
    fails_with("face.obj", b"f 1 2 3\n", "index out of bounds");
}

#[test]
fn ply_with_only_the_magic() {
    fails_with("magic.ply", b"ply\n", "missing 'end_header'");
}

#[test]
fn ply_header_without_data() {
    fails_with(
        "header.ply",
        PLY_HEADER,
        "bad PLY payload in element 'vertex': Line 10: Unexpected end of file while reading \
         element 'vertex' (expected 3, got 0)",
    );
}

#[test]
fn ply_without_elements() {
    fails_with(
        "bare.ply",
        b"ply\nformat ascii 1.0\nend_header\n",
        "needs a 'vertex' and a 'face' element",
    );
}

#[test]
fn unknown_extension_and_directory() {
    fails_with("mesh.stlx", b"solid", "unknown mesh extension 'stlx'");
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("reader messages/sub/../dir.off");
    std::fs::create_dir_all(&d).unwrap();
    let e = mesh_io::read(&d).unwrap_err().to_string();
    assert_eq!(
        e,
        format!("{}: is a directory, not a mesh file", d.display())
    );
}
