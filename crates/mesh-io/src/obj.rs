//! Wavefront OBJ reading (through `tobj`) and writing.
//!
//! All objects/groups of the file are concatenated into one mesh; polygons are
//! fan-triangulated here (not by tobj) so each triangle keeps its input face index.
//! Texture coordinates, normals and materials are ignored.

use crate::error::MeshError;
use crate::Mesh;

/// Parses OBJ `bytes`; `file` names the source in errors.
///
/// # Errors
/// [`MeshError::Invalid`] for anything tobj rejects (tobj reports no line numbers), for
/// non-finite coordinates and out-of-range indices.
pub fn parse(file: &str, bytes: &[u8]) -> Result<Mesh, MeshError> {
    if bytes.is_empty() {
        return Err(MeshError::invalid(file, "file is empty"));
    }
    let opts = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ..Default::default()
    };
    let mut cur = std::io::Cursor::new(bytes);
    let (models, _) = tobj::load_obj_buf(&mut cur, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
        .map_err(|e| MeshError::invalid(file, format!("not a valid OBJ file: {e}")))?;
    let mut m = Mesh::default();
    let mut face = 0u32;
    for model in &models {
        let mm = &model.mesh;
        if mm.positions.len() % 3 != 0 {
            return Err(MeshError::invalid(file, "OBJ positions are not triples"));
        }
        let base = m.vertices.len() as u64;
        let nv = (mm.positions.len() / 3) as u64;
        for (k, p) in mm.positions.chunks_exact(3).enumerate() {
            if !p.iter().all(|x| x.is_finite()) {
                return Err(MeshError::invalid(
                    file,
                    format!("vertex {} has a non-finite coordinate", base + k as u64),
                ));
            }
            m.vertices.push([p[0], p[1], p[2]]);
        }
        let arities: Vec<u32> = if mm.face_arities.is_empty() {
            vec![3; mm.indices.len() / 3]
        } else {
            mm.face_arities.clone()
        };
        let mut at = 0usize;
        let mut poly = Vec::new();
        for &a in &arities {
            let a = a as usize;
            if at + a > mm.indices.len() {
                return Err(MeshError::invalid(file, "OBJ face list is truncated"));
            }
            if a < 3 {
                return Err(MeshError::invalid(
                    file,
                    format!("face {face} has {a} vertices, at least 3 needed"),
                ));
            }
            poly.clear();
            for &i in &mm.indices[at..at + a] {
                if i as u64 >= nv {
                    return Err(MeshError::invalid(
                        file,
                        format!("face {face}: vertex index {} out of range", i as u64 + 1),
                    ));
                }
                poly.push((base + i as u64) as u32);
            }
            crate::off::fan(&poly, face, &mut m.triangles, &mut m.source_face);
            face += 1;
            at += a;
        }
    }
    m.n_input_faces = face as usize;
    Ok(m)
}

/// Serialises a mesh as OBJ text (1-based indices).
pub fn to_string(mesh: &Mesh) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(mesh.n_vertices() * 40 + mesh.n_triangles() * 24);
    for v in &mesh.vertices {
        let _ = writeln!(s, "v {} {} {}", v[0], v[1], v[2]);
    }
    for t in &mesh.triangles {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quads_are_fanned_and_round_trip() {
        let s = "# quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
        let m = parse("q.obj", s.as_bytes()).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.source_face, vec![0, 0]);
        let back = parse("q.obj", to_string(&m).as_bytes()).unwrap();
        assert_eq!(back.vertices, m.vertices);
        assert_eq!(back.triangles, m.triangles);
    }

    #[test]
    fn bad_obj_is_an_error() {
        assert!(parse("e.obj", b"")
            .unwrap_err()
            .to_string()
            .contains("e.obj: file is empty"));
        let e = parse("b.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("b.obj:"), "{e}");
        let e = parse("n.obj", b"v 0 nan 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("n.obj:"), "{e}");
    }
}
