//! Vertex labels to face labels by majority vote.

use crate::points::{check_centroids, check_channels, dist2};
use crate::Error;
use mesh_io::Mesh;

/// Per-triangle labels from per-vertex labels: each triangle takes the label held by at
/// least two of its three vertices; when all three differ, the label `l` (among the three)
/// whose centroid `centroids[l]` is nearest to the triangle's mean `(u*(a) + u*(b) + u*(c))/3`
/// (ties to the smallest label). Length = #triangles.
///
/// `vertex_labels`: length n = #vertices; `channels`: d channels of n values (u*);
/// `centroids`: one row of length d per label.
///
/// # Errors
/// [`Error::LengthMismatch`] when `vertex_labels` or a channel is not of length n, or a
/// centroid not of length d; [`Error::OutOfRange`] for a label `>= centroids.len()` at a
/// tie; [`Error::Empty`] for no channels; [`Error::NonFinite`] for a NaN or infinity in a
/// channel.
pub fn triangle_labels(
    mesh: &Mesh,
    vertex_labels: &[u32],
    channels: &[Vec<f64>],
    centroids: &[Vec<f64>],
) -> Result<Vec<u32>, Error> {
    let n = mesh.n_vertices();
    if vertex_labels.len() != n {
        return Err(Error::LengthMismatch {
            what: "vertex labels".into(),
            got: vertex_labels.len(),
            expected: n,
        });
    }
    check_channels(channels, n)?;
    let d = channels.len();
    check_centroids(centroids, d)?;
    let mut out = Vec::with_capacity(mesh.n_triangles());
    let mut mean = vec![0.0; d];
    for tri in &mesh.triangles {
        let [a, b, c] = tri.map(|v| vertex_labels[v as usize]);
        if a == b || a == c {
            out.push(a);
            continue;
        }
        if b == c {
            out.push(b);
            continue;
        }
        for (m, ch) in mean.iter_mut().zip(channels) {
            *m = tri.iter().map(|&v| ch[v as usize]).sum::<f64>() / 3.0;
        }
        let mut cands = [a, b, c];
        cands.sort_unstable();
        let mut best = (f64::INFINITY, cands[0]);
        for l in cands {
            let cen = centroids.get(l as usize).ok_or(Error::OutOfRange {
                what: "label".into(),
                index: l as usize,
                bound: centroids.len(),
            })?;
            let e = dist2(&mean, cen);
            if e < best.0 {
                best = (e, l);
            }
        }
        out.push(best.1);
    }
    Ok(out)
}

/// [`triangle_labels`] mapped to the mesh's input faces (`Mesh::per_input_face`: each
/// input polygon takes the label of its first triangle). Length = `mesh.n_input_faces`.
///
/// # Errors
/// As [`triangle_labels`].
pub fn face_labels(
    mesh: &Mesh,
    vertex_labels: &[u32],
    channels: &[Vec<f64>],
    centroids: &[Vec<f64>],
) -> Result<Vec<u32>, Error> {
    Ok(mesh.per_input_face(&triangle_labels(mesh, vertex_labels, channels, centroids)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn majority_and_tie_by_nearest_centroid_among_the_three() {
        let m = Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [0, 2, 3], [1, 2, 3]],
        )
        .unwrap();
        let u = vec![vec![0.0, 0.0, 5.0, 9.0]];
        // label 3's centroid (4.6) is nearest to triangle 1's mean 14/3 overall, but it is
        // not a label of that triangle's vertices: among {0, 1, 2} the nearest is 1 (5).
        let cen = vec![vec![0.0], vec![5.0], vec![9.0], vec![4.6]];
        let t = triangle_labels(&m, &[0, 0, 1, 2], &u, &cen).unwrap();
        // triangle 2 (labels 0, 1, 2): mean 14/3 -> 1 as well
        assert_eq!(t, vec![0, 1, 1]);
        // with u*(3) = 30 both tied triangles have mean 35/3, nearest to 9 -> label 2
        let t = triangle_labels(&m, &[0, 0, 1, 2], &[vec![0.0, 0.0, 5.0, 30.0]], &cen).unwrap();
        assert_eq!(t, vec![0, 2, 2]);
    }

    #[test]
    fn per_input_face_and_errors() {
        // a quad (two triangles, one input face) and a triangle
        let off = b"OFF\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n4 0 1 2 3\n3 1 4 2\n";
        let m = mesh_io::off::parse("q.off", off).unwrap();
        assert_eq!((m.n_triangles(), m.n_input_faces), (3, 2));
        let cen = vec![vec![0.0], vec![1.0]];
        let f = face_labels(&m, &[1, 1, 1, 1, 0], &[vec![0.0; 5]], &cen).unwrap();
        assert_eq!(f, vec![1, 1]);
        let e = face_labels(&m, &[1, 1, 1], &[vec![0.0; 5]], &cen)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "vertex labels has length 3, expected 5");
        let e = face_labels(&m, &[0, 1, 2, 1, 0], &[vec![0.0; 5]], &cen).unwrap_err();
        assert!(matches!(e, Error::OutOfRange { index: 2, .. }));
    }
}
