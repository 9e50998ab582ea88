//! Errors of the SDF computation.

/// Why an SDF could not be computed. Every variant carries a one-line message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The mesh has no triangles (or, for [`crate::vertex_sdf()`], no vertices).
    #[error("empty mesh: {0}")]
    EmptyMesh(String),
    /// The mesh breaks the [`mesh_io::Mesh`] invariants (index out of range, NaN vertex).
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// A parameter of [`crate::SdfParams`] is out of its documented range.
    #[error("invalid parameter: {0}")]
    InvalidParam(String),
    /// Embree could not build its device, geometry or scene (feature `embree`).
    #[cfg(feature = "embree")]
    #[error("embree: {0}")]
    Embree(String),
}
