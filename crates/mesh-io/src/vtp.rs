//! VTK XML PolyData (`.vtp`) writer: binary, appended raw data, for ParaView and VTK.
//!
//! Layout: `<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian"
//! header_type="UInt64">`, one `<Piece>` with the triangles as `Polys` (`connectivity` and
//! `offsets`, both `Int64`), `Points` as `Float64` x 3, the caller's point and cell arrays,
//! and every array's bytes in one `<AppendedData encoding="raw">` block after a `_`. Each
//! array there is a little-endian `u64` byte count followed by its values, little-endian;
//! a `DataArray`'s `offset` is the byte position of its count, counted from just after the
//! `_`. There is no `compressor` attribute (the data are not compressed). Nothing is
//! formatted as text except the XML header, so writing costs one copy of the data.
//!
//! VTK and ParaView read this layout. meshio 5.3.5 does not read `.vtp` at all (its VTU
//! reader rejects any `type` other than `UnstructuredGrid`), whatever the encoding.

use crate::error::MeshError;
use crate::Mesh;
use std::fmt::Write;

/// The values of one [`VtpArray`].
#[derive(Clone, Copy, Debug)]
pub enum VtpValues<'a> {
    /// Real values, tuple-major: `values.len() == count * components`, `components >= 1`.
    /// Written as `Float64`; non-finite values are written as they are.
    Float64 {
        /// Components per tuple (1 for a scalar, 3 for a vector).
        components: usize,
        /// The values.
        values: &'a [f64],
    },
    /// One integer per point or cell, written as `Int32` (use this for labels, so that
    /// ParaView's colour legend shows 0, 1, 2 rather than interpolated reals).
    Int32(&'a [i32]),
}

/// A named array attached to the points (vertices) or cells (triangles) of a `.vtp`.
#[derive(Clone, Copy, Debug)]
pub struct VtpArray<'a> {
    /// Name shown in ParaView (XML-escaped when written; must not be empty).
    pub name: &'a str,
    /// The values: one tuple per point (point data) or per triangle (cell data).
    pub values: VtpValues<'a>,
}

impl VtpValues<'_> {
    fn components(&self) -> usize {
        match self {
            VtpValues::Float64 { components, .. } => *components,
            VtpValues::Int32(_) => 1,
        }
    }
    fn len(&self) -> usize {
        match self {
            VtpValues::Float64 { values, .. } => values.len(),
            VtpValues::Int32(v) => v.len(),
        }
    }
    fn type_name(&self) -> &'static str {
        match self {
            VtpValues::Float64 { .. } => "Float64",
            VtpValues::Int32(_) => "Int32",
        }
    }
    fn byte_len(&self) -> usize {
        match self {
            VtpValues::Float64 { values, .. } => values.len() * 8,
            VtpValues::Int32(v) => v.len() * 4,
        }
    }
    fn append(&self, out: &mut Vec<u8>) {
        match self {
            VtpValues::Float64 { values, .. } => {
                for x in *values {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
            VtpValues::Int32(v) => {
                for x in *v {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
        }
    }
}

fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if c.is_control() => o.push('_'),
            c => o.push(c),
        }
    }
    o
}

/// Serialises `mesh` as a binary `.vtp` with `point_data` (one tuple per vertex) and
/// `cell_data` (one tuple per triangle, in [`Mesh::triangles`] order).
///
/// Size: about `24 * #vertices + 32 * #triangles` bytes plus the arrays (8 bytes per
/// `Float64` value, 4 per `Int32`) and a header of a few hundred bytes.
///
/// # Errors
/// [`MeshError::Invalid`] (file `<vtp writer>`) naming the array when its name is empty,
/// it has 0 components, or its length is not `count * components` (a caller bug, not
/// user input).
pub fn to_bytes(
    mesh: &Mesh,
    point_data: &[VtpArray],
    cell_data: &[VtpArray],
) -> Result<Vec<u8>, MeshError> {
    let (nv, nt) = (mesh.n_vertices(), mesh.n_triangles());
    for (arrays, n, what) in [(point_data, nv, "point"), (cell_data, nt, "cell")] {
        for a in arrays {
            let c = a.values.components();
            if a.name.is_empty() || c == 0 || a.values.len() != n * c {
                return Err(MeshError::invalid(
                    "<vtp writer>",
                    format!(
                        "{what} array '{}' has {} values with {c} components; {n} tuples \
                         and a non-empty name are needed",
                        a.name,
                        a.values.len()
                    ),
                ));
            }
        }
    }
    let mut h = String::with_capacity(1024);
    let mut offset = 0usize;
    let mut tag = |h: &mut String, ty: &str, name: &str, comps: usize, bytes: usize| {
        let _ = writeln!(
            h,
            "        <DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{comps}\" \
             format=\"appended\" offset=\"{offset}\"/>",
            escape(name)
        );
        offset += 8 + bytes;
    };
    let _ = write!(
        h,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n    <Piece \
         NumberOfPoints=\"{nv}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{nt}\">\n"
    );
    // Appended blocks are written in the order the tags are, so offsets increase.
    for (arrays, section) in [(point_data, "PointData"), (cell_data, "CellData")] {
        let _ = writeln!(h, "      <{section}>");
        for a in arrays {
            let (ty, c, b) = (
                a.values.type_name(),
                a.values.components(),
                a.values.byte_len(),
            );
            tag(&mut h, ty, a.name, c, b);
        }
        let _ = writeln!(h, "      </{section}>");
    }
    h.push_str("      <Points>\n");
    tag(&mut h, "Float64", "Points", 3, nv * 24);
    h.push_str("      </Points>\n      <Polys>\n");
    tag(&mut h, "Int64", "connectivity", 1, nt * 24);
    tag(&mut h, "Int64", "offsets", 1, nt * 8);
    h.push_str(
        "      </Polys>\n    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _",
    );
    let total = offset;
    let mut out = h.into_bytes();
    out.reserve(total + 32);
    for a in point_data.iter().chain(cell_data) {
        out.extend_from_slice(&(a.values.byte_len() as u64).to_le_bytes());
        a.values.append(&mut out);
    }
    out.extend_from_slice(&((nv * 24) as u64).to_le_bytes());
    for v in &mesh.vertices {
        for x in v {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    out.extend_from_slice(&((nt * 24) as u64).to_le_bytes());
    for t in &mesh.triangles {
        for &i in t {
            out.extend_from_slice(&(i as i64).to_le_bytes());
        }
    }
    out.extend_from_slice(&((nt * 8) as u64).to_le_bytes());
    for k in 1..=nt {
        out.extend_from_slice(&(3 * k as i64).to_le_bytes());
    }
    out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// A decoded array of a `.vtp`: (type, components, raw little-endian bytes).
    type Decoded = (String, usize, Vec<u8>);

    fn attr<'a>(tag: &'a str, key: &str) -> &'a str {
        let k = format!(" {key}=\"");
        let s = tag.find(&k).unwrap() + k.len();
        &tag[s..s + tag[s..].find('"').unwrap()]
    }

    /// A reader of exactly the layout `to_bytes` writes, independent of its code: finds
    /// every `DataArray` tag, follows its offset into the appended block, and checks that
    /// the blocks tile the appended data exactly.
    fn decode(b: &[u8]) -> (String, HashMap<String, Decoded>) {
        let marker = b"<AppendedData encoding=\"raw\">\n   _";
        let start = b.windows(marker.len()).position(|w| w == marker).unwrap() + marker.len();
        let head = std::str::from_utf8(&b[..start]).unwrap().to_string();
        let tail = b"\n  </AppendedData>\n</VTKFile>\n";
        assert!(b.ends_with(tail));
        let data = &b[start..b.len() - tail.len()];
        let mut out = HashMap::new();
        let mut spans = Vec::new();
        for tag in head.split("<DataArray ").skip(1) {
            let tag = &format!(" {}", &tag[..tag.find("/>").unwrap()]);
            let off: usize = attr(tag, "offset").parse().unwrap();
            let n = u64::from_le_bytes(data[off..off + 8].try_into().unwrap()) as usize;
            spans.push((off, off + 8 + n));
            out.insert(
                attr(tag, "Name").to_string(),
                (
                    attr(tag, "type").to_string(),
                    attr(tag, "NumberOfComponents").parse().unwrap(),
                    data[off + 8..off + 8 + n].to_vec(),
                ),
            );
        }
        spans.sort();
        let mut at = 0;
        for (s, e) in spans {
            assert_eq!(s, at);
            at = e;
        }
        assert_eq!(at, data.len());
        (head, out)
    }

    fn f64s(b: &[u8]) -> Vec<f64> {
        b.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    fn i64s(b: &[u8]) -> Vec<i64> {
        b.chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    fn i32s(b: &[u8]) -> Vec<i32> {
        b.chunks_exact(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn quad() -> Mesh {
        Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.5, 0.0, 0.0],
                [1.5, 1.0, 0.1],
                [0.0, 1.0, -0.25],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap()
    }

    #[test]
    fn geometry_and_arrays_round_trip_exactly() {
        let m = quad();
        let vl = [0, 1, 1, i32::MAX];
        let fl = [-7, 2];
        let f = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, f64::MIN_POSITIVE, 1e300];
        let b = to_bytes(
            &m,
            &[
                VtpArray {
                    name: "vertex_label",
                    values: VtpValues::Int32(&vl),
                },
                VtpArray {
                    name: "f <a&b>",
                    values: VtpValues::Float64 {
                        components: 2,
                        values: &f,
                    },
                },
            ],
            &[VtpArray {
                name: "label",
                values: VtpValues::Int32(&fl),
            }],
        )
        .unwrap();
        let (head, arrays) = decode(&b);
        assert!(head.starts_with(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        ));
        assert!(head.contains("NumberOfPoints=\"4\""));
        assert!(head.contains("NumberOfPolys=\"2\""));
        assert!(!head.contains("compressor"));
        assert_eq!(arrays.len(), 6);
        let pts = &arrays["Points"];
        assert_eq!((pts.0.as_str(), pts.1), ("Float64", 3));
        let flat: Vec<f64> = m.vertices.iter().flatten().copied().collect();
        assert_eq!(f64s(&pts.2), flat);
        assert_eq!(arrays["connectivity"].0, "Int64");
        assert_eq!(i64s(&arrays["connectivity"].2), vec![0, 1, 2, 0, 2, 3]);
        assert_eq!(i64s(&arrays["offsets"].2), vec![3, 6]);
        let l = &arrays["label"];
        assert_eq!((l.0.as_str(), l.1), ("Int32", 1));
        assert_eq!(i32s(&l.2), fl);
        assert_eq!(i32s(&arrays["vertex_label"].2), vl);
        let fa = &arrays["f &lt;a&amp;b&gt;"];
        assert_eq!((fa.0.as_str(), fa.1), ("Float64", 2));
        assert_eq!(f64s(&fa.2), f);
        // The label array sits in CellData, the others in PointData.
        let cell = &head[head.find("<CellData>").unwrap()..head.find("</CellData>").unwrap()];
        assert!(cell.contains("Name=\"label\"") && !cell.contains("vertex_label"));
    }

    #[test]
    fn wrong_lengths_are_errors() {
        let m = quad();
        let e = to_bytes(
            &m,
            &[],
            &[VtpArray {
                name: "label",
                values: VtpValues::Int32(&[1]),
            }],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("cell array 'label' has 1 values"), "{e}");
        let bad = VtpValues::Float64 {
            components: 0,
            values: &[],
        };
        assert!(to_bytes(
            &m,
            &[VtpArray {
                name: "x",
                values: bad
            }],
            &[]
        )
        .is_err());
        let ok = VtpValues::Int32(&[0; 4]);
        assert!(to_bytes(
            &m,
            &[VtpArray {
                name: "",
                values: ok
            }],
            &[]
        )
        .is_err());
    }

    #[test]
    fn empty_mesh_is_well_formed() {
        let (head, arrays) = decode(&to_bytes(&Mesh::default(), &[], &[]).unwrap());
        assert!(head.contains("NumberOfPoints=\"0\""));
        assert!(arrays.values().all(|a| a.2.is_empty()));
    }
}
