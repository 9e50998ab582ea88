//! PLY reading (ascii, binary little and big endian, through `ply-rs-bw`) and writing with
//! per-vertex and per-face colours (opens in MeshLab) or with integer part labels.
//!
//! Reads the `vertex` element's `x y z` (any numeric type) and the `face` element's
//! `vertex_indices` (or `vertex_index`) list. Other elements and properties (colours,
//! the `label` written by [`to_bytes_labelled`]) are ignored.

use crate::error::MeshError;
use crate::Mesh;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{DefaultElement, Encoding as PlyRsEncoding, Property};

fn num(p: &Property) -> Option<f64> {
    Some(match p {
        Property::Char(v) => *v as f64,
        Property::UChar(v) => *v as f64,
        Property::Short(v) => *v as f64,
        Property::UShort(v) => *v as f64,
        Property::Int(v) => *v as f64,
        Property::UInt(v) => *v as f64,
        Property::Float(v) => *v as f64,
        Property::Double(v) => *v,
        _ => return None,
    })
}

fn list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

/// Parses PLY `bytes`; `file` names the source in errors.
///
/// # Errors
/// [`MeshError::Invalid`] for a bad header or payload (with ply-rs-bw's line number where it
/// gives one), element counts larger than the file could hold, a missing `vertex`/`face`
/// element or `x y z` / index list, non-finite coordinates and out-of-range indices.
pub fn parse(file: &str, bytes: &[u8]) -> Result<Mesh, MeshError> {
    if bytes.is_empty() {
        return Err(MeshError::invalid(file, "file is empty"));
    }
    if !bytes.starts_with(b"ply") {
        return Err(MeshError::parse(
            file,
            crate::error::Location::Line(1),
            "expected 'ply' magic",
        ));
    }
    let parser = Parser::<DefaultElement>::new();
    let mut reader = Reader::new(std::io::BufReader::new(bytes));
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| MeshError::invalid(file, format!("bad PLY header: {e}")))?;
    // Never trust counts: every element takes at least one byte (two in ascii).
    let per = if header.encoding == PlyRsEncoding::Ascii {
        2
    } else {
        1
    };
    let total: usize = header
        .elements
        .values()
        .map(|e| e.count)
        .fold(0usize, |a, b| a.saturating_add(b));
    if total.saturating_mul(per) > bytes.len() {
        return Err(MeshError::invalid(file, format!("truncated: header declares {total} elements, more than the file's {} bytes can hold", bytes.len())));
    }
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    let mut source_face = Vec::new();
    let mut n_faces = 0usize;
    let mut saw_v = false;
    let mut saw_f = false;
    for (name, def) in &header.elements {
        let elems = parser
            .read_payload_for_element(&mut reader, def, &header)
            .map_err(|e| {
                MeshError::invalid(file, format!("bad PLY payload in element '{name}': {e}"))
            })?;
        if name == "vertex" {
            saw_v = true;
            vertices.reserve(elems.len());
            for (k, e) in elems.iter().enumerate() {
                let mut p = [0.0; 3];
                for (c, key) in ["x", "y", "z"].iter().enumerate() {
                    let v = e.get(*key).and_then(num).ok_or_else(|| {
                        MeshError::invalid(file, format!("vertex {k} has no numeric '{key}'"))
                    })?;
                    if !v.is_finite() {
                        return Err(MeshError::invalid(
                            file,
                            format!("vertex {k}: coordinate '{key}' is not finite"),
                        ));
                    }
                    p[c] = v;
                }
                vertices.push(p);
            }
        } else if name == "face" {
            saw_f = true;
            let mut poly = Vec::new();
            for (k, e) in elems.iter().enumerate() {
                let idx = e
                    .get("vertex_indices")
                    .or_else(|| e.get("vertex_index"))
                    .and_then(list)
                    .ok_or_else(|| {
                        MeshError::invalid(file, format!("face {k} has no 'vertex_indices' list"))
                    })?;
                if idx.len() < 3 {
                    return Err(MeshError::invalid(
                        file,
                        format!("face {k} has {} vertices, at least 3 needed", idx.len()),
                    ));
                }
                poly.clear();
                for &i in &idx {
                    if i < 0
                        || i as usize >= header.elements.get("vertex").map(|v| v.count).unwrap_or(0)
                    {
                        return Err(MeshError::invalid(
                            file,
                            format!("face {k}: vertex index {i} out of range"),
                        ));
                    }
                    poly.push(i as u32);
                }
                crate::off::fan(&poly, k as u32, &mut triangles, &mut source_face);
            }
            n_faces = elems.len();
        }
    }
    if !saw_v || !saw_f {
        return Err(MeshError::invalid(
            file,
            "PLY file needs a 'vertex' and a 'face' element",
        ));
    }
    Ok(Mesh {
        vertices,
        triangles,
        source_face,
        n_input_faces: n_faces,
    })
}

/// Serialises a mesh as binary little-endian PLY with optional per-vertex and per-triangle
/// RGB colours (`uchar red green blue`).
///
/// Note: trimesh (and other viewers) prefer vertex colours when both are present and
/// average them over each face, so faces on a part boundary get blended colours; for one
/// colour per part use [`to_bytes_labelled`], which writes face colours only.
///
/// # Errors
/// [`MeshError::Invalid`] if a colour array's length does not match.
pub fn to_bytes(
    mesh: &Mesh,
    vertex_rgb: Option<&[[u8; 3]]>,
    face_rgb: Option<&[[u8; 3]]>,
) -> Result<Vec<u8>, MeshError> {
    if vertex_rgb.is_some_and(|c| c.len() != mesh.n_vertices())
        || face_rgb.is_some_and(|c| c.len() != mesh.n_triangles())
    {
        return Err(MeshError::invalid(
            "<ply writer>",
            "colour array length does not match the mesh",
        ));
    }
    Ok(write(
        mesh,
        &Extras {
            vertex_rgb,
            face_rgb,
            ..Extras::default()
        },
    ))
}

/// How [`to_bytes_labelled`] encodes the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Encoding {
    /// `format ascii 1.0`: read by every PLY reader, face properties included (meshio
    /// 5.3.5's binary reader cannot read a face element with any property but the
    /// vertex list, its ASCII reader can). Coordinates are printed as the shortest decimal
    /// that reads back to the same `float`, so both encodings hold the same values.
    #[default]
    Ascii,
    /// `format binary_little_endian 1.0`: about half the size.
    BinaryLittleEndian,
}

/// Serialises a segmented mesh as PLY (`encoding`): `property int label` on the
/// `face` element (`face_labels[t]` for triangle `t`) and, when given, on the `vertex`
/// element, plus face colours `part_rgb[face_labels[t]]` (`uchar red green blue`).
///
/// No vertex colours are written: a vertex on a part boundary belongs to two parts, and
/// viewers that prefer vertex colours (trimesh, MeshLab) would blend them across boundary
/// faces. With face colours only, trimesh's `visual.face_colors` has exactly one colour
/// per part. Coordinates are written as `float` (as [`to_bytes`] does).
///
/// # Errors
/// [`MeshError::Invalid`] (file `<ply writer>`) when `face_labels` does not have one entry
/// per triangle, `vertex_labels` one per vertex, a face label is `>= part_rgb.len()`, or a
/// label does not fit PLY's `int` (`> i32::MAX`).
pub fn to_bytes_labelled(
    mesh: &Mesh,
    vertex_labels: Option<&[u32]>,
    face_labels: &[u32],
    part_rgb: &[[u8; 3]],
    encoding: Encoding,
) -> Result<Vec<u8>, MeshError> {
    let bad = |what: String| Err(MeshError::invalid("<ply writer>", what));
    if face_labels.len() != mesh.n_triangles() {
        return bad(format!(
            "{} face labels for {} triangles",
            face_labels.len(),
            mesh.n_triangles()
        ));
    }
    if let Some(v) = vertex_labels.filter(|v| v.len() != mesh.n_vertices()) {
        return bad(format!(
            "{} vertex labels for {} vertices",
            v.len(),
            mesh.n_vertices()
        ));
    }
    let too_big = face_labels
        .iter()
        .chain(vertex_labels.unwrap_or(&[]))
        .find(|&&l| l > i32::MAX as u32);
    if let Some(l) = too_big {
        return bad(format!("label {l} does not fit a PLY int"));
    }
    let mut face_rgb = Vec::with_capacity(face_labels.len());
    for &l in face_labels {
        match part_rgb.get(l as usize) {
            Some(c) => face_rgb.push(*c),
            None => {
                return bad(format!(
                    "face label {l} has no colour ({} colours given)",
                    part_rgb.len()
                ))
            }
        }
    }
    let x = Extras {
        face_rgb: Some(&face_rgb),
        vertex_label: vertex_labels,
        face_label: Some(face_labels),
        ..Extras::default()
    };
    Ok(match encoding {
        Encoding::BinaryLittleEndian => write(mesh, &x),
        Encoding::Ascii => write_ascii(mesh, &x),
    })
}

/// Optional per-element properties of [`write`]; lengths are checked by the callers.
#[derive(Default)]
struct Extras<'a> {
    vertex_rgb: Option<&'a [[u8; 3]]>,
    face_rgb: Option<&'a [[u8; 3]]>,
    vertex_label: Option<&'a [u32]>,
    face_label: Option<&'a [u32]>,
}

/// The header of [`write`] and [`write_ascii`]: vertex `x y z [label] [red green blue]`,
/// face `vertex_indices [label] [red green blue]`.
fn header(mesh: &Mesh, x: &Extras, format: &str) -> String {
    const RGB: &str = "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    let mut h = format!("ply\nformat {format} 1.0\ncomment written by smcmr\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n", mesh.n_vertices());
    if x.vertex_label.is_some() {
        h.push_str("property int label\n");
    }
    if x.vertex_rgb.is_some() {
        h.push_str(RGB);
    }
    h.push_str(&format!(
        "element face {}\nproperty list uchar int vertex_indices\n",
        mesh.n_triangles()
    ));
    if x.face_label.is_some() {
        h.push_str("property int label\n");
    }
    if x.face_rgb.is_some() {
        h.push_str(RGB);
    }
    h.push_str("end_header\n");
    h
}

/// ASCII PLY with [`header`]'s properties, one element per line.
fn write_ascii(mesh: &Mesh, x: &Extras) -> Vec<u8> {
    use std::fmt::Write;
    let mut out = header(mesh, x, "ascii");
    out.reserve(mesh.n_vertices() * 40 + mesh.n_triangles() * 30);
    // writing to a String cannot fail
    for (i, v) in mesh.vertices.iter().enumerate() {
        let _ = write!(out, "{} {} {}", v[0] as f32, v[1] as f32, v[2] as f32);
        if let Some(l) = x.vertex_label {
            let _ = write!(out, " {}", l[i]);
        }
        if let Some(c) = x.vertex_rgb {
            let _ = write!(out, " {} {} {}", c[i][0], c[i][1], c[i][2]);
        }
        out.push('\n');
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let _ = write!(out, "3 {} {} {}", tri[0], tri[1], tri[2]);
        if let Some(l) = x.face_label {
            let _ = write!(out, " {}", l[t]);
        }
        if let Some(c) = x.face_rgb {
            let _ = write!(out, " {} {} {}", c[t][0], c[t][1], c[t][2]);
        }
        out.push('\n');
    }
    out.into_bytes()
}

/// Binary little-endian PLY with [`header`]'s properties.
fn write(mesh: &Mesh, x: &Extras) -> Vec<u8> {
    let mut out = header(mesh, x, "binary_little_endian").into_bytes();
    out.reserve(mesh.n_vertices() * 19 + mesh.n_triangles() * 20);
    for (i, v) in mesh.vertices.iter().enumerate() {
        for c in v {
            out.extend_from_slice(&(*c as f32).to_le_bytes());
        }
        if let Some(l) = x.vertex_label {
            out.extend_from_slice(&(l[i] as i32).to_le_bytes());
        }
        if let Some(col) = x.vertex_rgb {
            out.extend_from_slice(&col[i]);
        }
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        out.push(3);
        for &i in tri {
            out.extend_from_slice(&(i as i32).to_le_bytes());
        }
        if let Some(l) = x.face_label {
            out.extend_from_slice(&(l[t] as i32).to_le_bytes());
        }
        if let Some(col) = x.face_rgb {
            out.extend_from_slice(&col[t]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Mesh {
        Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap()
    }

    #[test]
    fn binary_le_round_trip_with_colours() {
        let m = quad();
        let b = to_bytes(&m, Some(&[[1, 2, 3]; 4]), Some(&[[9, 9, 9]; 2])).unwrap();
        let back = parse("q.ply", &b).unwrap();
        assert_eq!(back.vertices, m.vertices);
        assert_eq!(back.triangles, m.triangles);
    }

    /// The `label` (int) property of every element named `element`, read with ply-rs-bw
    /// directly (the crate's reader keeps geometry only).
    fn labels(bytes: &[u8], element: &str) -> Vec<i32> {
        let parser = Parser::<DefaultElement>::new();
        let ply = parser.read_ply(&mut std::io::Cursor::new(bytes)).unwrap();
        ply.payload[element]
            .iter()
            .map(|e| match e["label"] {
                Property::Int(l) => l,
                ref p => panic!("label is {p:?}, not int"),
            })
            .collect()
    }

    #[test]
    fn labelled_round_trip_keeps_geometry_labels_and_one_colour_per_part() {
        for enc in [Encoding::Ascii, Encoding::BinaryLittleEndian] {
            labelled_round_trip(enc);
        }
    }

    #[test]
    fn ascii_and_binary_hold_the_same_values() {
        let m = Mesh::from_triangles(
            vec![
                [0.1, -1.0 / 3.0, 1e-7],
                [12345.678, 2.5e-3, -0.0],
                [f64::from(f32::MAX), 1.0, f64::from(f32::MIN_POSITIVE)],
            ],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let pal = [[1u8, 2, 3]];
        let a = to_bytes_labelled(&m, Some(&[0, 0, 0]), &[0], &pal, Encoding::Ascii).unwrap();
        let b = to_bytes_labelled(
            &m,
            Some(&[0, 0, 0]),
            &[0],
            &pal,
            Encoding::BinaryLittleEndian,
        )
        .unwrap();
        assert!(String::from_utf8(a.clone())
            .unwrap()
            .contains("format ascii 1.0"));
        let (ma, mb) = (parse("a.ply", &a).unwrap(), parse("b.ply", &b).unwrap());
        assert_eq!(ma, mb);
        assert_eq!(ma.vertices[0][0], 0.1f32 as f64);
    }

    fn labelled_round_trip(enc: Encoding) {
        let m = quad();
        let pal = [[10, 20, 30], [200, 100, 0], [1, 2, 3]];
        let b = to_bytes_labelled(&m, Some(&[0, 1, 1, 0]), &[2, 0], &pal, enc).unwrap();
        let head =
            String::from_utf8_lossy(&b[..b.windows(10).position(|w| w == b"end_header").unwrap()])
                .to_string();
        let face = &head[head.find("element face").unwrap()..];
        assert!(
            face.contains("property int label\nproperty uchar red"),
            "{head}"
        );
        assert!(
            !head[..head.find("element face").unwrap()].contains("red"),
            "{head}"
        );
        let back = parse("l.ply", &b).unwrap();
        assert_eq!(back.vertices, m.vertices);
        assert_eq!(back.triangles, m.triangles);
        assert_eq!(labels(&b, "face"), vec![2, 0]);
        assert_eq!(labels(&b, "vertex"), vec![0, 1, 1, 0]);
        let parser = Parser::<DefaultElement>::new();
        let ply = parser.read_ply(&mut std::io::Cursor::new(&b)).unwrap();
        let red: Vec<_> = ply.payload["face"]
            .iter()
            .map(|e| e["red"].clone())
            .collect();
        assert_eq!(red, vec![Property::UChar(1), Property::UChar(10)]);
        let without = to_bytes_labelled(&m, None, &[0, 0], &pal, enc).unwrap();
        assert!(!String::from_utf8_lossy(&without).contains(
            "element vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty int"
        ));
        assert_eq!(parse("w.ply", &without).unwrap().triangles, m.triangles);
    }

    #[test]
    fn labelled_writer_rejects_mismatches() {
        let m = quad();
        let pal = [[0u8; 3]; 2];
        for (v, f) in [
            (None, &[0u32][..]),
            (Some(&[0u32; 3][..]), &[0, 1][..]),
            (None, &[0, 2][..]),
            (Some(&[0, 0, 0, u32::MAX][..]), &[0, 1][..]),
        ] {
            let e = to_bytes_labelled(&m, v, f, &pal, Encoding::Ascii)
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("<ply writer>: "), "{e}");
        }
    }

    #[test]
    fn ascii_and_big_endian_read() {
        let a = "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
        let m = parse("a.ply", a.as_bytes()).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.n_input_faces, 1);
        let mut b = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        for v in [[0f32, 0., 0.], [2., 0., 0.], [0., 2., 0.]] {
            for c in v {
                b.extend_from_slice(&c.to_be_bytes());
            }
        }
        b.push(3);
        for i in [0i32, 1, 2] {
            b.extend_from_slice(&i.to_be_bytes());
        }
        let m = parse("b.ply", &b).unwrap();
        assert_eq!(m.vertices[1], [2.0, 0.0, 0.0]);
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn bad_ply_is_an_error() {
        assert!(parse("x.ply", b"")
            .unwrap_err()
            .to_string()
            .contains("x.ply: file is empty"));
        assert!(parse("x.ply", b"OFF\n")
            .unwrap_err()
            .to_string()
            .contains("'ply' magic"));
        let huge = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
        assert!(parse("h.ply", huge.as_bytes())
            .unwrap_err()
            .to_string()
            .contains("truncated"));
        let trunc = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
        assert!(parse("t.ply", trunc.as_bytes())
            .unwrap_err()
            .to_string()
            .contains("out of range"));
        let nan = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n";
        assert!(parse("n.ply", nan.as_bytes()).is_err());
    }
}
