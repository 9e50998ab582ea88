//! The one error type of affinity-spectra; `Display` is one line.

/// A failure of this crate: bad input or a numerical breakdown, with a one-line message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The input (matrix, mesh, curvature or parameter) is not acceptable.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The computation could not be completed (factorisation or iteration failure).
    #[error("numerical failure: {0}")]
    Numerical(String),
}

impl Error {
    pub(crate) fn invalid(msg: impl Into<String>) -> Self {
        Error::Invalid(msg.into())
    }
    pub(crate) fn numerical(msg: impl Into<String>) -> Self {
        Error::Numerical(msg.into())
    }
}
