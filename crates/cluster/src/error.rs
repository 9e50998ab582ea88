//! The one error type of `cluster`.

/// A clustering failure; `Display` is one line naming the offending sizes or indices.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// No channels, or channels of length 0.
    #[error("no data: {0}")]
    Empty(String),
    /// Channels (or other per-vertex arrays) of different lengths.
    #[error("{what} has length {got}, expected {expected}")]
    LengthMismatch {
        /// Which array.
        what: String,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// A NaN or infinite value.
    #[error("channel {channel} has a non-finite value at vertex {vertex}")]
    NonFinite {
        /// Channel index.
        channel: usize,
        /// Vertex index.
        vertex: usize,
    },
    /// K is not achievable: more clusters requested than there are distinct points of u*
    /// (one value per vertex, d channels; equal points always share a cluster). Returned
    /// by [`crate::kmeans()`], [`crate::optimal_1d()`] and [`crate::seeded()`]; a caller
    /// can match it to explain why u* is so flat (e.g. a constant shape function).
    #[error(
        "u* has only {distinct} distinct {}, cannot make {k} parts",
        if *.distinct == 1 { "value" } else { "values" }
    )]
    TooManyClusters {
        /// Requested clusters.
        k: usize,
        /// Distinct points in the data.
        distinct: usize,
    },
    /// An invalid parameter (k = 0, restarts = 0, a negative area fraction, ...).
    #[error("invalid parameter: {0}")]
    Parameter(String),
    /// An index (seed vertex, label) out of range.
    #[error("{what} {index} is out of range (must be < {bound})")]
    OutOfRange {
        /// What the index names.
        what: String,
        /// The index.
        index: usize,
        /// The exclusive bound.
        bound: usize,
    },
}
