//! Wavefront OBJ reading (through `tobj`) and writing.
//!
//! All objects/groups of the file are concatenated into one mesh; polygons are
//! fan-triangulated here (not by tobj) so each triangle keeps its input face index.
//! Texture coordinates, normals and materials are ignored.

use crate::error::MeshError;
use crate::Mesh;

/// Checks the indices of `f`/`l`/`p` lines before tobj sees them: tobj resolves them with
/// unchecked arithmetic and panics (overflow) on `0`, on a relative index before the
/// first element (`f 1/-3` after one `vt`) or on a huge one. An index is an error when it
/// is 0, when `count + i < 0` for a relative `i` (count = such elements so far), or when
/// it exceeds the file's size in bytes (no file that size has that many elements).
///
/// # Errors
/// [`MeshError::Parse`] with the line.
fn check_indices(file: &str, bytes: &[u8]) -> Result<(), MeshError> {
    let mut seen = [0i64; 3]; // v, vt, vn
    let bound = bytes.len() as i64;
    for (l, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let Ok(line) = std::str::from_utf8(raw) else {
            continue; // tobj rejects it
        };
        let mut toks = line.split_whitespace();
        match toks.next() {
            Some("v") => seen[0] += 1,
            Some("vt") => seen[1] += 1,
            Some("vn") => seen[2] += 1,
            Some("f" | "l" | "p") => {
                for tok in toks {
                    for (j, part) in tok.split('/').take(3).enumerate() {
                        let Ok(i) = part.parse::<i64>() else {
                            continue; // empty (v//vn) or not a number: tobj decides
                        };
                        let what = ["vertex", "texture coordinate", "normal"][j];
                        if i == 0 || i > bound || (i < 0 && seen[j] + i < 0) {
                            return Err(MeshError::parse(
                                file,
                                crate::error::Location::Line(l + 1),
                                format!(
                                    "{what} index {i} is out of range ({} defined so far; \
                                     OBJ indices start at 1, negative ones count back)",
                                    seen[j]
                                ),
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Parses OBJ `bytes`; `file` names the source in errors.
///
/// # Errors
/// [`MeshError::Parse`] with the line for an index of 0, before the first element or
/// beyond any possible count; [`MeshError::Invalid`] for anything tobj rejects (tobj
/// reports no line numbers), for non-finite coordinates and out-of-range indices.
pub fn parse(file: &str, bytes: &[u8]) -> Result<Mesh, MeshError> {
    if bytes.is_empty() {
        return Err(MeshError::invalid(file, "file is empty"));
    }
    check_indices(file, bytes)?;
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
