//! Wavefront OBJ reading (through `tobj`) and writing, plain or one group per part.
//!
//! All objects/groups of the file are concatenated into one mesh; polygons are
//! fan-triangulated here (not by tobj) so each triangle keeps its input face index.
//! Texture coordinates, normals and materials are ignored. tobj gives every group its own
//! copy of the vertices it uses, so reading a file with several groups (such as
//! [`to_parts`] writes) duplicates the vertices shared by two groups.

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

/// A grouped OBJ and, when colours were given, its material library.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjFiles {
    /// The `.obj` text.
    pub obj: String,
    /// The `.mtl` text, to be written next to the `.obj` under the file name it names.
    pub mtl: Option<String>,
}

/// Serialises a segmented mesh as OBJ with one group per part: all vertices once (as
/// [`to_string`] writes them, full `f64` round-trip precision), then for each label `N`
/// present, in increasing order, `g part_N` and the triangles with that label in mesh
/// order (1-based indices into the shared vertex list).
///
/// With `mtl = Some((file_name, part_rgb))` the OBJ starts with `mtllib file_name`, each
/// group also has `usemtl part_N`, and [`ObjFiles::mtl`] holds one `newmtl part_N` with
/// diffuse colour `Kd = part_rgb[N] / 255` per label present; `file_name` is a bare file
/// name (no folder), resolved by viewers relative to the `.obj`.
///
/// # Errors
/// [`MeshError::Invalid`] (file `<obj writer>`) when `face_labels` does not have one entry
/// per triangle, a label present has no colour in `part_rgb`, or `file_name` is empty,
/// contains a path separator or whitespace.
pub fn to_parts(
    mesh: &Mesh,
    face_labels: &[u32],
    mtl: Option<(&str, &[[u8; 3]])>,
) -> Result<ObjFiles, MeshError> {
    use std::collections::BTreeMap;
    use std::fmt::Write;
    let bad = |what: String| Err(MeshError::invalid("<obj writer>", what));
    if face_labels.len() != mesh.n_triangles() {
        return bad(format!(
            "{} face labels for {} triangles",
            face_labels.len(),
            mesh.n_triangles()
        ));
    }
    let mut parts: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (t, &l) in face_labels.iter().enumerate() {
        parts.entry(l).or_default().push(t);
    }
    let mut s = String::with_capacity(mesh.n_vertices() * 40 + mesh.n_triangles() * 24 + 64);
    let mut lib = None;
    if let Some((file_name, rgb)) = mtl {
        if file_name.is_empty()
            || file_name.contains(['/', '\\'])
            || file_name.chars().any(char::is_whitespace)
        {
            return bad(format!("'{file_name}' is not a bare material file name"));
        }
        let mut m = String::from("# written by smcmr: one material per part\n");
        for &l in parts.keys() {
            let Some(c) = rgb.get(l as usize) else {
                return bad(format!(
                    "label {l} has no colour ({} colours given)",
                    rgb.len()
                ));
            };
            let _ = writeln!(
                m,
                "newmtl part_{l}\nKd {} {} {}",
                c[0] as f64 / 255.0,
                c[1] as f64 / 255.0,
                c[2] as f64 / 255.0
            );
        }
        let _ = writeln!(s, "mtllib {file_name}");
        lib = Some(m);
    }
    for v in &mesh.vertices {
        let _ = writeln!(s, "v {} {} {}", v[0], v[1], v[2]);
    }
    for (l, tris) in &parts {
        let _ = writeln!(s, "g part_{l}");
        if lib.is_some() {
            let _ = writeln!(s, "usemtl part_{l}");
        }
        for &t in tris {
            let t = mesh.triangles[t];
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
    }
    Ok(ObjFiles { obj: s, mtl: lib })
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

    /// Two tetrahedra glued at vertex 3 (7 vertices, 8 triangles), labels 4 and 1 with
    /// part 4 interleaved with part 1 in triangle order.
    fn two_parts() -> (Mesh, Vec<u32>) {
        let v = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.25, 0.25, 1.0 / 3.0],
            [0.1, 0.2, 2.0],
            [1.0, 0.3, 2.0],
            [0.0, 1.0, 2.5],
        ];
        let t = vec![
            [0, 2, 1],
            [3, 4, 5],
            [0, 1, 3],
            [3, 5, 6],
            [1, 2, 3],
            [3, 6, 4],
            [2, 0, 3],
            [4, 6, 5],
        ];
        (
            Mesh::from_triangles(v, t).unwrap(),
            vec![4, 1, 4, 1, 4, 1, 4, 1],
        )
    }

    #[test]
    fn parts_are_groups_with_their_faces_and_materials_in_tobj() {
        let (m, labels) = two_parts();
        let mut pal = vec![[0u8; 3]; 5];
        pal[1] = [255, 0, 51];
        pal[4] = [0, 255, 102];
        let files = to_parts(&m, &labels, Some(("parts.mtl", &pal))).unwrap();
        let mtl = files.mtl.clone().unwrap();
        assert!(files.obj.starts_with("mtllib parts.mtl\n"));
        let opts = tobj::LoadOptions {
            triangulate: false,
            single_index: false,
            ..Default::default()
        };
        let (models, mats) =
            tobj::load_obj_buf(&mut std::io::Cursor::new(&files.obj), &opts, |p| {
                assert_eq!(p, std::path::Path::new("parts.mtl"));
                tobj::load_mtl_buf(&mut std::io::Cursor::new(&mtl))
            })
            .unwrap();
        let mats = mats.unwrap();
        let names: Vec<&str> = models.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["part_1", "part_4"]);
        for model in &models {
            let l: u32 = model.name["part_".len()..].parse().unwrap();
            let want: Vec<[u32; 3]> = (0..m.n_triangles())
                .filter(|&t| labels[t] == l)
                .map(|t| m.triangles[t])
                .collect();
            let mm = &model.mesh;
            assert_eq!(mm.indices.len(), 3 * want.len());
            // Each corner's position is the original vertex's, exactly.
            for (k, tri) in want.iter().enumerate() {
                for (c, &v) in tri.iter().enumerate() {
                    let i = mm.indices[3 * k + c] as usize;
                    assert_eq!(&mm.positions[3 * i..3 * i + 3], &m.vertices[v as usize]);
                }
            }
            let mat = &mats[mm.material_id.unwrap()];
            assert_eq!(mat.name, model.name);
            let d = mat.diffuse.unwrap();
            let c = pal[l as usize];
            assert_eq!(
                d,
                [
                    c[0] as f64 / 255.0,
                    c[1] as f64 / 255.0,
                    c[2] as f64 / 255.0
                ]
            );
        }
        // Without colours: same groups, no material library.
        let plain = to_parts(&m, &labels, None).unwrap();
        assert!(plain.mtl.is_none());
        assert!(!plain.obj.contains("mtllib") && !plain.obj.contains("usemtl"));
        let back = parse("p.obj", plain.obj.as_bytes()).unwrap();
        assert_eq!(back.n_triangles(), 8);
        // The shared vertex 3 is duplicated, one copy per group (see the module doc).
        assert_eq!(back.n_vertices(), 8);
    }

    #[test]
    fn parts_writer_rejects_mismatches() {
        let (m, labels) = two_parts();
        let pal = [[0u8; 3]; 5];
        let e = |r: Result<ObjFiles, MeshError>| r.unwrap_err().to_string();
        assert!(e(to_parts(&m, &labels[1..], None)).contains("7 face labels for 8 triangles"));
        assert!(e(to_parts(&m, &labels, Some(("a.mtl", &pal[..4])))).contains("label 4"));
        assert!(e(to_parts(&m, &labels, Some(("d/a.mtl", &pal)))).contains("bare"));
        assert!(e(to_parts(&m, &labels, Some(("a b.mtl", &pal)))).contains("bare"));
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
