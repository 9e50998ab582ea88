//! The one error type of this crate.

/// Why a solve (or an energy / residual evaluation) was refused or failed.
///
/// Every message is one line and names the offending parameter, channel or vertex.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// A parameter of [`crate::SolveParams`] is out of its documented range.
    #[error("invalid parameter: {0}")]
    Param(String),
    /// The input field, weights, per-vertex factors or graph are malformed
    /// (length mismatch, NaN or infinity, asymmetric or out-of-range adjacency).
    #[error("invalid input: {0}")]
    Input(String),
    /// The iteration produced a non-finite value or the sparse Cholesky factorisation failed.
    #[error("numerical failure: {0}")]
    Numerical(String),
}

impl Error {
    pub(crate) fn param(msg: impl Into<String>) -> Self {
        Error::Param(msg.into())
    }
    pub(crate) fn input(msg: impl Into<String>) -> Self {
        Error::Input(msg.into())
    }
    pub(crate) fn numerical(msg: impl Into<String>) -> Self {
        Error::Numerical(msg.into())
    }
}
