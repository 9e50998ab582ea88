//! `mesh_io::read` dispatches `.stl` (any case) to the STL reader and names the file in
//! its errors.

use std::path::PathBuf;

fn temp(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mesh-io-stl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

const TETRA: &str = "solid t
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 0 1
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 1 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
endsolid t
";

#[test]
fn stl_is_read_by_extension_and_welded() {
    let (m, bytes) = mesh_io::read_with_bytes(&temp("tetra.STL", TETRA.as_bytes())).unwrap();
    assert_eq!(bytes, TETRA.as_bytes());
    assert_eq!(
        (m.n_vertices(), m.n_triangles(), m.n_input_faces),
        (4, 4, 4)
    );
    let report = mesh_io::report::report(&m);
    assert!(report.is_clean(), "{report}");
}

#[test]
fn bad_stl_error_names_the_file() {
    let p = temp(
        "cut.stl",
        &TETRA.as_bytes()[..TETRA.find("facet normal -1").unwrap()],
    );
    let e = mesh_io::read(&p).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: line ", p.display())), "{e}");
    assert!(
        e.ends_with("file ends where 'facet normal' or 'endsolid' was expected"),
        "{e}"
    );
}
