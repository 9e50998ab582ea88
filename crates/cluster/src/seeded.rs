//! One-pass assignment to centroids taken at seed vertices, the paper's (5.1).

use crate::points::{nearest, Points};
use crate::{Clustering, Error};

/// The paper's (5.1) (Huska, Lanza, Morigi, Sgallari, Sec. 5): the centroids are
/// `c_j = u*(X_{s_j})` at the seed vertices `s_j = seed_vertices[j]`, and every vertex is
/// labelled `argmin_j || u*(X_i) - c_j ||_2` in one pass, with no centroid update.
///
/// `channels`: d channels of n values. Labels are `j` = the index of the seed in
/// `seed_vertices` (ties to the lowest j; two seeds with equal u* leave the later one
/// empty). Centroids are the seeds' u* in that order; inertia in squared channel units.
///
/// # Errors
/// As [`Points::from_channels`]; [`Error::Parameter`] for no seed;
/// [`Error::OutOfRange`] for a seed vertex `>= n`; [`Error::TooManyClusters`] when there
/// are more seeds than distinct points of u* (some part would always be empty).
pub fn seeded(channels: &[Vec<f64>], seed_vertices: &[usize]) -> Result<Clustering, Error> {
    let pts = Points::from_channels(channels)?;
    if seed_vertices.is_empty() {
        return Err(Error::Parameter(
            "at least one seed vertex is needed".into(),
        ));
    }
    let mut flat = Vec::with_capacity(seed_vertices.len() * pts.d);
    for &s in seed_vertices {
        if s >= pts.n {
            return Err(Error::OutOfRange {
                what: "seed vertex".into(),
                index: s,
                bound: pts.n,
            });
        }
        flat.extend_from_slice(pts.row(s));
    }
    let distinct = pts.distinct_count();
    if seed_vertices.len() > distinct {
        return Err(Error::TooManyClusters {
            k: seed_vertices.len(),
            distinct,
        });
    }
    let mut inertia = 0.0;
    let labels = (0..pts.n)
        .map(|i| {
            let (j, e) = nearest(pts.row(i), &flat, pts.d);
            inertia += e;
            j as u32
        })
        .collect();
    let centroids = flat.chunks_exact(pts.d).map(|c| c.to_vec()).collect();
    Ok(Clustering {
        labels,
        centroids,
        inertia,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_seed_without_update() {
        // 1-D values; seeds at vertices 0 (value 0) and 3 (value 10).
        let ch = vec![vec![0.0, 4.9, 5.1, 10.0, 2.0]];
        let c = seeded(&ch, &[0, 3]).unwrap();
        assert_eq!(c.labels, vec![0, 0, 1, 1, 0]);
        // centroids stay at the seeds' values (k-means would move them to the means)
        assert_eq!(c.centroids, vec![vec![0.0], vec![10.0]]);
        assert!((c.inertia - (4.9f64.powi(2) + 4.9f64.powi(2) + 4.0)).abs() < 1e-12);
        // the order of the seeds names the labels
        assert_eq!(seeded(&ch, &[3, 0]).unwrap().labels, vec![1, 1, 0, 0, 1]);
        assert_eq!(
            seeded(&ch, &[0, 5]).unwrap_err().to_string(),
            "seed vertex 5 is out of range (must be < 5)"
        );
        assert!(seeded(&ch, &[]).is_err());
    }
}
