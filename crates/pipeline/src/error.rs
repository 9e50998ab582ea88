//! The pipeline's error type: every failure of a stage, a parameter, a file or the cache,
//! each printed as one line (the binary prefixes `smcmr: error: `).

use std::path::{Path, PathBuf};

/// A pipeline failure. `Display` is one line naming what failed (the file as the user gave
/// it, the mesh, the stage, the parameter).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A mesh file could not be read (the reader's message names the file and line).
    #[error("{0}")]
    Mesh(#[from] mesh_io::MeshError),
    /// An artifact could not be read or written (the message names the file).
    #[error("{0}")]
    Artifact(#[from] artifact::ArtifactError),
    /// An absurd parameter value, or a combination that cannot run (names the flag).
    #[error("{0}")]
    Param(String),
    /// A parameter was given that the requested run never reads (names the flag and why).
    #[error("{0}")]
    Inapplicable(String),
    /// A file or folder that could not be read, written or created.
    #[error("{}: {msg}", path.display())]
    File {
        /// The path as given.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// A stage failed on a mesh.
    #[error("{mesh}: {stage}: {msg}")]
    Stage {
        /// The mesh, as its file was given.
        mesh: String,
        /// The stage's name.
        stage: &'static str,
        /// The stage's own message.
        msg: String,
    },
    /// A given upstream artifact does not fit the request (wrong stage, other mesh).
    #[error("{}: {msg}", path.display())]
    Upstream {
        /// The artifact file as given.
        path: PathBuf,
        /// Why it does not fit.
        msg: String,
    },
    /// A dry cache (used by `status`) was asked for an entry it does not hold.
    #[error("not in cache: {stage}")]
    NotCached {
        /// The first stage whose entry is missing.
        stage: &'static str,
    },
    /// A manifest (or benchmark index) that cannot be used.
    #[error("{0}")]
    Manifest(String),
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// A [`Error::File`] from an I/O error.
    pub fn file(path: &Path, e: impl std::fmt::Display) -> Error {
        Error::File {
            path: path.to_path_buf(),
            msg: e.to_string(),
        }
    }

    /// A [`Error::Stage`].
    pub fn stage(mesh: &str, stage: &'static str, e: impl std::fmt::Display) -> Error {
        Error::Stage {
            mesh: mesh.to_string(),
            stage,
            msg: e.to_string(),
        }
    }
}
