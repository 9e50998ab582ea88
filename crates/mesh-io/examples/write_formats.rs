//! Writes a small segmented mesh as `.vtp`, `.vtu`, `.ply` and `.obj` (+ `.mtl`) into
//! `DIR`, for the Python cross-checks in `crates/mesh-io/tests/python/test_formats.py`
//! (which holds the same constants and compares what meshio, VTK and trimesh load against
//! them).
//!
//! Usage: `cargo run -p mesh-io --example write_formats -- DIR`

use mesh_io::vtp::{VtpArray, VtpValues};
use mesh_io::Mesh;
use std::path::Path;

/// An octahedron with coordinates exact in `f32` (PLY stores `float`).
const VERTICES: [[f64; 3]; 6] = [
    [1.5, 0.0, 0.0],
    [-1.5, 0.0, 0.0],
    [0.0, 1.25, 0.0],
    [0.0, -1.25, 0.0],
    [0.0, 0.0, 2.0],
    [0.0, 0.0, -0.5],
];
/// Outward-facing: four around +z, then four around -z.
const TRIANGLES: [[u32; 3]; 8] = [
    [0, 2, 4],
    [2, 1, 4],
    [1, 3, 4],
    [3, 0, 4],
    [2, 0, 5],
    [1, 2, 5],
    [3, 1, 5],
    [0, 3, 5],
];
/// Three parts; label 2 is the whole lower half.
const FACE_LABELS: [u32; 8] = [0, 0, 1, 1, 2, 2, 2, 2];
const VERTEX_LABELS: [u32; 6] = [0, 1, 0, 1, 0, 2];
const PART_RGB: [[u8; 3]; 3] = [[31, 119, 180], [255, 127, 14], [44, 160, 44]];

fn main() {
    let Some(dir) = std::env::args().nth(1) else {
        eprintln!("usage: write_formats DIR");
        std::process::exit(2);
    };
    if let Err(e) = run(Path::new(&dir)) {
        eprintln!("write_formats: {e}");
        std::process::exit(1);
    }
}

fn run(dir: &Path) -> Result<(), mesh_io::MeshError> {
    let mesh = Mesh::from_triangles(VERTICES.to_vec(), TRIANGLES.to_vec())?;
    let fl: Vec<i32> = FACE_LABELS.iter().map(|&l| l as i32).collect();
    let vl: Vec<i32> = VERTEX_LABELS.iter().map(|&l| l as i32).collect();
    let height: Vec<f64> = VERTICES.iter().map(|v| v[2]).collect();
    let xy: Vec<f64> = VERTICES.iter().flat_map(|v| [v[0], v[1]]).collect();
    // Named like the pipeline's arrays: `label` on the points and on the cells.
    let point_data = [
        VtpArray {
            name: "label",
            values: VtpValues::Int32(&vl),
        },
        VtpArray {
            name: "height",
            values: VtpValues::Float64 {
                components: 1,
                values: &height,
            },
        },
        VtpArray {
            name: "xy",
            values: VtpValues::Float64 {
                components: 2,
                values: &xy,
            },
        },
    ];
    let cell_data = [VtpArray {
        name: "label",
        values: VtpValues::Int32(&fl),
    }];
    let vtp = mesh_io::vtp::to_bytes(&mesh, &point_data, &cell_data)?;
    mesh_io::write_atomic(&dir.join("octa.vtp"), &vtp)?;
    // The same arrays as an UnstructuredGrid, which meshio reads (it has no .vtp reader).
    let vtu = mesh_io::vtu::to_bytes(&mesh, &point_data, &cell_data)?;
    mesh_io::write_atomic(&dir.join("octa.vtu"), &vtu)?;
    for (name, enc) in [
        ("octa.ply", mesh_io::ply::Encoding::Ascii),
        ("octa.bin.ply", mesh_io::ply::Encoding::BinaryLittleEndian),
    ] {
        let ply = mesh_io::ply::to_bytes_labelled(
            &mesh,
            Some(&VERTEX_LABELS),
            &FACE_LABELS,
            &PART_RGB,
            enc,
        )?;
        mesh_io::write_atomic(&dir.join(name), &ply)?;
    }
    let obj = mesh_io::obj::to_parts(&mesh, &FACE_LABELS, Some(("octa.mtl", &PART_RGB)))?;
    mesh_io::write_atomic(&dir.join("octa.obj"), obj.obj.as_bytes())?;
    if let Some(mtl) = obj.mtl {
        mesh_io::write_atomic(&dir.join("octa.mtl"), mtl.as_bytes())?;
    }
    Ok(())
}
