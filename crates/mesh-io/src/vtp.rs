//! VTK XML PolyData (`.vtp`) writer: binary, appended raw data, for ParaView and VTK.
//!
//! Layout: the shared appended-raw layout of `vtk_xml` (`header_type="UInt64"`, one
//! `<AppendedData encoding="raw">` block, no `compressor`) with `type="PolyData"`: one
//! `<Piece>` holding the caller's `PointData` and `CellData`, `Points` as `Float64` x 3 and
//! the triangles as `Polys` (`connectivity` and `offsets`, both `Int64`).
//!
//! VTK, ParaView and pyvista read this layout and show it as a surface. meshio 5.3.5 does
//! not read `.vtp` at all, whatever the encoding: it maps no format to the `.vtp`
//! extension, and its VTU reader, when asked, rejects any `type` other than
//! `UnstructuredGrid`. [`crate::vtu`] writes the same arrays as an `UnstructuredGrid` that
//! meshio does read.

use crate::error::MeshError;
use crate::vtk_xml::{self, Block, Writer};
use crate::Mesh;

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
    vtk_xml::check("<vtp writer>", point_data, nv, cell_data, nt)?;
    let mut w = Writer::new(
        "PolyData",
        &format!(
            "NumberOfPoints=\"{nv}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
             NumberOfStrips=\"0\" NumberOfPolys=\"{nt}\""
        ),
    );
    w.arrays("PointData", point_data);
    w.arrays("CellData", cell_data);
    w.section("Points", true);
    w.array("Points", 3, Block::Points(&mesh.vertices));
    w.section("Points", false);
    w.section("Polys", true);
    w.array("connectivity", 1, Block::Connectivity(&mesh.triangles));
    w.array("offsets", 1, Block::Offsets(nt));
    w.section("Polys", false);
    Ok(w.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vtk_xml::test_reader::{decode, f64s, i32s, i64s, quad};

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
        let pts = &arrays["Points/Points"];
        assert_eq!((pts.ty.as_str(), pts.components), ("Float64", 3));
        let flat: Vec<f64> = m.vertices.iter().flatten().copied().collect();
        assert_eq!(f64s(&pts.bytes), flat);
        assert_eq!(arrays["Polys/connectivity"].ty, "Int64");
        assert_eq!(
            i64s(&arrays["Polys/connectivity"].bytes),
            vec![0, 1, 2, 0, 2, 3]
        );
        assert_eq!(i64s(&arrays["Polys/offsets"].bytes), vec![3, 6]);
        let l = &arrays["CellData/label"];
        assert_eq!((l.ty.as_str(), l.components), ("Int32", 1));
        assert_eq!(i32s(&l.bytes), fl);
        assert_eq!(i32s(&arrays["PointData/vertex_label"].bytes), vl);
        let fa = &arrays["PointData/f &lt;a&amp;b&gt;"];
        assert_eq!((fa.ty.as_str(), fa.components), ("Float64", 2));
        assert_eq!(f64s(&fa.bytes), f);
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
        assert!(arrays.values().all(|a| a.bytes.is_empty()));
    }
}
