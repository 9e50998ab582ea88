//! STEP 2 of SMCMR (Huska, Lanza, Morigi, Sgallari, Sec. 5): the minimiser `u*` (n vertices
//! x d channels) becomes a partition of the mesh into K parts.
//!
//! - [`kmeans()`]: k-means with k-means++ seeding and seeded restarts;
//! - [`seeded()`]: the paper's one-pass assignment (5.1) to centroids at seed vertices;
//! - [`optimal_1d()`]: exact optimal k-means of one channel (dynamic programming);
//! - [`face_labels()`]: vertex labels to face labels by majority;
//! - [`crease_refine()`]: boundaries moved onto concave creases by a Potts graph cut
//!   ([`alpha_expansion`] over [`maxflow`]);
//! - [`cleanup()`]: connected pieces, small ones merged into their neighbours;
//! - [`choose_k()`]: K from the k-means costs of K = 1..Kmax (penalised cost, for `-k auto`).
//!
//! Channel data is given as `&[Vec<f64>]`: one `Vec` per channel, each of length n.

pub mod alpha_expansion;
pub mod auto_k;
pub mod cleanup;
pub mod crease_refine;
pub mod error;
pub mod face_labels;
pub mod kmeans;
pub mod maxflow;
pub mod optimal_1d;
pub mod points;
pub mod seeded;

pub use auto_k::{choose_k, total_inertia, AutoK};
pub use cleanup::{cleanup, DEFAULT_MIN_AREA_FRACTION};
pub use crease_refine::{crease_refine, Refined};
pub use error::Error;
pub use face_labels::{face_labels, triangle_labels};
pub use kmeans::{kmeans, DEFAULT_RESTARTS};
pub use optimal_1d::optimal_1d;
pub use seeded::seeded;

/// A partition of n points into clusters.
#[derive(Clone, Debug, PartialEq)]
pub struct Clustering {
    /// Cluster of each point (vertex), length n, values `0..centroids.len()`.
    pub labels: Vec<u32>,
    /// One centroid per cluster, each of length d (channel units).
    pub centroids: Vec<Vec<f64>>,
    /// `sum_i || u*(X_i) - centroids[labels[i]] ||^2`, squared channel units.
    pub inertia: f64,
}
