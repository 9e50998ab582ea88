// Shared body of the mesh reader targets (included with `include!`, not a target).
//
// A reader must never panic, and a mesh it accepts must satisfy `Mesh`'s invariants
// (finite coordinates, in-range indices, `source_face` complete), as `mesh_io::read`
// relies on; a mesh it accepts must also survive an OFF round trip unchanged.
fn check(parse: fn(&str, &[u8]) -> Result<mesh_io::Mesh, mesh_io::MeshError>, data: &[u8]) {
    let Ok(m) = parse("fuzz-input", data) else {
        return;
    };
    if let Err(e) = m.validate("fuzz-input") {
        panic!("reader accepted a mesh that breaks the invariants: {e}");
    }
    let text = mesh_io::off::to_string(&m);
    let back = mesh_io::off::parse("round-trip.off", text.as_bytes())
        .unwrap_or_else(|e| panic!("OFF writer output does not read back: {e}"));
    assert_eq!(
        back.vertices, m.vertices,
        "vertices changed in an OFF round trip"
    );
    assert_eq!(
        back.triangles, m.triangles,
        "triangles changed in an OFF round trip"
    );
}
