//! The one error type of `evaluate`.

/// An evaluation failure; `Display` is one line naming the counts involved.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// A label array does not have one label per input face.
    #[error("{what} has {got} labels, but the mesh has {expected} faces")]
    LengthMismatch {
        /// Which labels ("segmentation", "human segmentation 3", ...).
        what: String,
        /// Number of labels given.
        got: usize,
        /// Number of input faces of the mesh.
        expected: usize,
    },
    /// The mesh has input polygons that were split into several triangles.
    #[error("the mesh has {input_faces} input faces but {triangles} triangles; the benchmark metrics need an all-triangle mesh")]
    NotTriangleMesh {
        /// Number of input faces.
        input_faces: usize,
        /// Number of triangles.
        triangles: usize,
    },
    /// The mesh has no faces.
    #[error("the mesh has no faces")]
    EmptyMesh,
    /// `evaluate` was given no human segmentation.
    #[error("no human segmentation to compare against")]
    NoHumans,
}
