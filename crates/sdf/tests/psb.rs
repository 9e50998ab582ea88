//! Reference values from CGAL 5.5.1 on a Princeton benchmark mesh.

mod common;

use sdf::{face_sdf, SdfParams};

/// `CGAL::sdf_values(mesh, map, 2/3 pi, 25, false)` on PSB mesh 1 (9,408 faces), from
/// `/work/shared/tools/results/cgal_sdf_values.tar.zst` (`1.sdf_raw.txt`, `%.6g`).
const CGAL_MESH1: [(usize, f64); 9] = [
    (0, 0.0954026),
    (1, 0.09985),
    (2, 0.0949593),
    (100, 0.0735875),
    (1000, 0.0840706),
    (2500, 0.108413),
    (5000, 0.0697227),
    (7777, 0.0992898),
    (9407, 0.0105535),
];

#[test]
fn psb_mesh1_matches_cgal() {
    let Some(dir) = common::psb() else { return };
    let mesh = mesh_io::read(&dir.join("off/1.off")).expect("PSB mesh 1");
    let s = face_sdf(
        &mesh,
        &SdfParams {
            rays: 25,
            ..SdfParams::default()
        },
    )
    .unwrap();
    assert_eq!(s.raw.len(), 9408);
    assert_eq!(s.n_missed(), 0);
    for (f, want) in CGAL_MESH1 {
        // f32 ray casting against CGAL's exact-predicate casting: ~1e-6 relative
        assert!(
            (s.raw[f] - want).abs() < 1e-4 * want,
            "face {f}: {} vs {want}",
            s.raw[f]
        );
    }
    let (lo, hi) = s
        .raw
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    // CGAL's raw_min / raw_max for this mesh (ID.timings.tsv)
    assert!((lo - 0.00136834).abs() < 1e-4 * 0.00136834, "{lo}");
    assert!((hi - 0.296322).abs() < 1e-4 * 0.296322, "{hi}");
}
