//! VTK XML UnstructuredGrid (`.vtu`) writer: the arrays of a [`crate::vtp`] file as an
//! unstructured grid of triangles, for meshio (which has no `.vtp` reader) as well as VTK.
//!
//! Layout: the appended-raw layout the `.vtp` writer uses (`header_type="UInt64"`, one
//! `<AppendedData encoding="raw">` block, no `compressor`) with `type="UnstructuredGrid"`:
//! one `<Piece NumberOfPoints NumberOfCells>` holding the caller's `PointData` and
//! `CellData`, `Points` as `Float64` x 3, and `Cells` as `connectivity` (`Int64`),
//! `offsets` (`Int64`, the end of each cell: 3, 6, ..) and `types` (`UInt8`, all
//! `VTK_TRIANGLE` = 5).
//!
//! meshio 5.3.5 reads this (`meshio.read("x.vtu")`): its raw-appended path reads the
//! header type from `header_type`, walks the blocks in order finding each by its exact
//! `offset`, and needs the newline before `</AppendedData>`; it returns an `Int32` cell
//! array as `cell_data[name][0]` (int32, one block since every cell is a triangle) and a
//! point array as `point_data[name]`, 1-D for one component. VTK's
//! `vtkXMLUnstructuredGridReader` reads it too. ParaView shows a `.vtu` as a grid, not a
//! surface (no `vtkPolyData` filters without *Extract Surface*), hence the `.vtp` stays the
//! file to open there.

use crate::error::MeshError;
use crate::vtk_xml::{self, Block, Writer};
use crate::Mesh;

pub use crate::vtp::{VtpArray, VtpValues};

/// VTK's cell type number of a linear triangle.
pub const VTK_TRIANGLE: u8 = 5;

/// Serialises `mesh` as a binary `.vtu` with `point_data` (one tuple per vertex) and
/// `cell_data` (one tuple per triangle, in [`Mesh::triangles`] order), the same arrays
/// [`crate::vtp::to_bytes`] takes.
///
/// Size: about `24 * #vertices + 33 * #triangles` bytes plus the arrays (8 bytes per
/// `Float64` value, 4 per `Int32`) and a header of a few hundred bytes.
///
/// # Errors
/// [`MeshError::Invalid`] (file `<vtu writer>`) naming the array when its name is empty,
/// it has 0 components, or its length is not `count * components` (a caller bug, not
/// user input).
pub fn to_bytes(
    mesh: &Mesh,
    point_data: &[VtpArray],
    cell_data: &[VtpArray],
) -> Result<Vec<u8>, MeshError> {
    let (nv, nt) = (mesh.n_vertices(), mesh.n_triangles());
    vtk_xml::check("<vtu writer>", point_data, nv, cell_data, nt)?;
    let mut w = Writer::new(
        "UnstructuredGrid",
        &format!("NumberOfPoints=\"{nv}\" NumberOfCells=\"{nt}\""),
    );
    w.arrays("PointData", point_data);
    w.arrays("CellData", cell_data);
    w.section("Points", true);
    w.array("Points", 3, Block::Points(&mesh.vertices));
    w.section("Points", false);
    w.section("Cells", true);
    w.array("connectivity", 1, Block::Connectivity(&mesh.triangles));
    w.array("offsets", 1, Block::Offsets(nt));
    w.array("types", 1, Block::Types(nt, VTK_TRIANGLE));
    w.section("Cells", false);
    Ok(w.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vtk_xml::test_reader::{attr, decode, f64s, i32s, i64s, quad};

    #[test]
    fn header_cells_and_labels_round_trip_exactly() {
        let m = quad();
        let vl = [0, 1, i32::MIN, i32::MAX];
        let fl = [-7, 2];
        let f = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, f64::MIN_POSITIVE, f64::NAN];
        let h = [1.0, -2.0, 3.5, 0.0];
        let b = to_bytes(
            &m,
            &[
                VtpArray {
                    name: "label",
                    values: VtpValues::Int32(&vl),
                },
                VtpArray {
                    name: "f'2\"",
                    values: VtpValues::Float64 {
                        components: 2,
                        values: &f,
                    },
                },
                VtpArray {
                    name: "H",
                    values: VtpValues::Float64 {
                        components: 1,
                        values: &h,
                    },
                },
            ],
            // The pipeline names its point and its cell labels alike.
            &[VtpArray {
                name: "label",
                values: VtpValues::Int32(&fl),
            }],
        )
        .unwrap();
        let (head, arrays) = decode(&b);
        assert!(head.starts_with(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <UnstructuredGrid>\n    \
             <Piece NumberOfPoints=\"4\" NumberOfCells=\"2\">\n      <PointData>\n"
        ));
        assert!(head.ends_with(
            "      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n  \
             <AppendedData encoding=\"raw\">\n   _"
        ));
        assert!(!head.contains("compressor") && !head.contains("Polys"));
        // Scalars leave NumberOfComponents to its default of 1, so meshio returns 1-D arrays.
        assert!(head.contains(
            "<DataArray type=\"Int32\" Name=\"label\" format=\"appended\" offset=\"0\"/>"
        ));
        assert_eq!(arrays.len(), 8);

        let pts = &arrays["Points/Points"];
        assert_eq!((pts.ty.as_str(), pts.components), ("Float64", 3));
        let flat: Vec<f64> = m.vertices.iter().flatten().copied().collect();
        assert_eq!(f64s(&pts.bytes), flat);
        for (name, ty) in [
            ("connectivity", "Int64"),
            ("offsets", "Int64"),
            ("types", "UInt8"),
        ] {
            let a = &arrays[&format!("Cells/{name}")];
            assert_eq!((a.ty.as_str(), a.components), (ty, 1), "{name}");
        }
        assert_eq!(
            i64s(&arrays["Cells/connectivity"].bytes),
            vec![0, 1, 2, 0, 2, 3]
        );
        assert_eq!(i64s(&arrays["Cells/offsets"].bytes), vec![3, 6]);
        assert_eq!(arrays["Cells/types"].bytes, vec![VTK_TRIANGLE; 2]);

        // Labels: Int32 and bit-exact, each in its own section.
        let pl = &arrays["PointData/label"];
        assert_eq!((pl.ty.as_str(), pl.components), ("Int32", 1));
        assert_eq!(i32s(&pl.bytes), vl);
        let cl = &arrays["CellData/label"];
        assert_eq!((cl.ty.as_str(), cl.components), ("Int32", 1));
        assert_eq!(i32s(&cl.bytes), fl);
        let fa = &arrays["PointData/f&apos;2&quot;"];
        assert_eq!((fa.ty.as_str(), fa.components), ("Float64", 2));
        let back = f64s(&fa.bytes);
        assert_eq!(back[..7], f[..7]);
        assert!(back[7].is_nan());
        assert_eq!(f64s(&arrays["PointData/H"].bytes), h);
    }

    #[test]
    fn blocks_are_counted_little_endian_u64_and_back_to_back() {
        let m = quad();
        let b = to_bytes(
            &m,
            &[],
            &[VtpArray {
                name: "label",
                values: VtpValues::Int32(&[5, 6]),
            }],
        )
        .unwrap();
        let marker = b"<AppendedData encoding=\"raw\">\n   _";
        let start = b.windows(marker.len()).position(|w| w == marker).unwrap() + marker.len();
        let head = std::str::from_utf8(&b[..start]).unwrap();
        let offsets: Vec<&str> = head.lines().filter_map(|l| attr(l, "offset")).collect();
        // label 8+8, points 8+96, connectivity 8+48, offsets 8+16, types 8+2
        assert_eq!(offsets, ["0", "16", "120", "176", "200"]);
        let data = &b[start..];
        assert_eq!(data[..16], [8, 0, 0, 0, 0, 0, 0, 0, 5, 0, 0, 0, 6, 0, 0, 0]);
        assert_eq!(
            data[200..218],
            [2, 0, 0, 0, 0, 0, 0, 0, 5, 5, b'\n', b' ', b' ', b'<', b'/', b'A', b'p', b'p']
        );
    }

    #[test]
    fn bad_lengths_are_errors() {
        let m = quad();
        let one = [1];
        let e = to_bytes(
            &m,
            &[],
            &[VtpArray {
                name: "label",
                values: VtpValues::Int32(&one),
            }],
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "<vtu writer>: cell array 'label' has 1 values with 1 components; 2 tuples and a \
             non-empty name are needed"
        );
        let e = to_bytes(
            &m,
            &[VtpArray {
                name: "label",
                values: VtpValues::Int32(&[0; 2]),
            }],
            &[],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("point array 'label' has 2 values"), "{e}");
        let seven = [0.0; 7];
        for (name, components, values) in [
            ("xy", 2, &seven[..]),
            ("z", 0, &[][..]),
            ("", 1, &seven[..4]),
        ] {
            let a = [VtpArray {
                name,
                values: VtpValues::Float64 { components, values },
            }];
            assert!(to_bytes(&m, &a, &[]).is_err(), "{name} {components}");
        }
    }

    #[test]
    fn empty_mesh_is_well_formed() {
        let (head, arrays) = decode(&to_bytes(&Mesh::default(), &[], &[]).unwrap());
        assert!(head.contains("NumberOfPoints=\"0\" NumberOfCells=\"0\""));
        assert_eq!(arrays.len(), 4);
        assert!(arrays.values().all(|a| a.bytes.is_empty()));
    }
}
