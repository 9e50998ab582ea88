//! Legacy VTK (`.vtk`, ASCII POLYDATA) writer with named point and cell arrays, for
//! ParaView (the paper's viewer).

use crate::Mesh;
use std::fmt::Write;

/// A named array attached to points (vertices) or cells (triangles).
pub struct VtkArray<'a> {
    /// Array name shown in ParaView (spaces replaced by `_`).
    pub name: &'a str,
    /// Number of components per tuple (1 for scalars).
    pub components: usize,
    /// Values, tuple-major, length = count * components.
    pub values: &'a [f64],
}

/// Serialises `mesh` with point arrays `point_data` (length #vertices * components) and cell
/// arrays `cell_data` (length #triangles * components). Arrays of the wrong length are
/// skipped (a programming error, not user input); non-finite values are written as 0.
pub fn to_string(mesh: &Mesh, point_data: &[VtkArray], cell_data: &[VtkArray]) -> String {
    let mut s = String::with_capacity(mesh.n_vertices() * 60 + mesh.n_triangles() * 30);
    let _ = write!(
        s,
        "# vtk DataFile Version 3.0\nsmcmr\nASCII\nDATASET POLYDATA\nPOINTS {} double\n",
        mesh.n_vertices()
    );
    for v in &mesh.vertices {
        let _ = writeln!(s, "{} {} {}", v[0], v[1], v[2]);
    }
    let _ = writeln!(
        s,
        "POLYGONS {} {}",
        mesh.n_triangles(),
        mesh.n_triangles() * 4
    );
    for t in &mesh.triangles {
        let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
    }
    let section = |s: &mut String, head: &str, n: usize, arrays: &[VtkArray]| {
        let arrays: Vec<&VtkArray> = arrays
            .iter()
            .filter(|a| a.components > 0 && a.values.len() == n * a.components)
            .collect();
        if arrays.is_empty() {
            return;
        }
        let _ = writeln!(s, "{head} {n}\nFIELD FieldData {}", arrays.len());
        for a in arrays {
            let _ = writeln!(
                s,
                "{} {} {} double",
                a.name.replace(' ', "_"),
                a.components,
                n
            );
            for tuple in a.values.chunks(a.components) {
                let line: Vec<String> = tuple
                    .iter()
                    .map(|x| {
                        if x.is_finite() {
                            x.to_string()
                        } else {
                            "0".into()
                        }
                    })
                    .collect();
                let _ = writeln!(s, "{}", line.join(" "));
            }
        }
    };
    section(&mut s, "POINT_DATA", mesh.n_vertices(), point_data);
    section(&mut s, "CELL_DATA", mesh.n_triangles(), cell_data);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_named_arrays() {
        let m = Mesh::from_triangles(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let s = to_string(
            &m,
            &[VtkArray {
                name: "u star",
                components: 2,
                values: &[1.0, 2.0, 3.0, 4.0, 5.0, f64::NAN],
            }],
            &[VtkArray {
                name: "label",
                components: 1,
                values: &[7.0],
            }],
        );
        assert!(s.contains("POINTS 3 double"));
        assert!(s.contains("POLYGONS 1 4\n3 0 1 2\n"));
        assert!(s.contains("POINT_DATA 3\nFIELD FieldData 1\nu_star 2 3 double\n1 2\n3 4\n5 0\n"));
        assert!(s.contains("CELL_DATA 1\nFIELD FieldData 1\nlabel 1 1 double\n7\n"));
    }
}
