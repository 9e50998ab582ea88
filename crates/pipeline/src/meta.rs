//! Typed stage metadata: what each stage stores in its artifact's header besides the
//! payload (warnings, logs, centroids). Written and read only through these structs, so a
//! renamed field is a compile error, not a silent `null`.

use crate::error::{Error, Result};
use artifact::Artifact;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// One channel's solver log (iterations, J, relative changes, inner steps, residual).
pub use smcmr_solve::ChannelLog;

/// A stage's metadata type.
pub trait StageMeta: Serialize + DeserializeOwned {
    /// Reads this metadata from an artifact's header.
    ///
    /// # Errors
    /// [`Error::Stage`] naming the artifact's stage when its metadata has another shape.
    fn of(a: &Artifact) -> Result<Self> {
        serde_json::from_value(a.header.meta.clone()).map_err(|e| Error::Stage {
            mesh: "artifact".into(),
            stage: "metadata",
            msg: format!("{} metadata: {e}", a.header.stage),
        })
    }
}

/// Stages without metadata (curvature, affinity).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NoMeta {}
impl StageMeta for NoMeta {}

/// `spectra`: the eigensolver's non-fatal warnings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SpectraMeta {
    /// One line each.
    #[serde(default)]
    pub warnings: Vec<String>,
}
impl StageMeta for SpectraMeta {}

/// `sdf`: how many vertices and faces had no ray hit (their values were filled from
/// neighbours).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SdfMeta {
    /// Vertices without a hit.
    pub missed_vertices: usize,
    /// Faces without a hit.
    pub missed_faces: usize,
}
impl StageMeta for SdfMeta {}

/// `solve`: one log per channel of f.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveMeta {
    /// Per channel: iterations, J per iteration, relative changes, inner steps, residual.
    pub log: Vec<ChannelLog>,
}
impl StageMeta for SolveMeta {}

/// `cluster`: the centroids of the K clusters (K x d, units of u*) and the within-cluster
/// sum of squares.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ClusterMeta {
    /// Centroid per cluster.
    pub centroids: Vec<Vec<f64>>,
    /// Sum over vertices of the squared distance to their centroid.
    pub inertia: f64,
}
impl StageMeta for ClusterMeta {}

/// `labels`: the number of segments after the clean-up, and what the refinement did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LabelsMeta {
    /// Distinct labels.
    pub segments: usize,
    /// The crease refinement's energies and changes (`refine = "crease"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refined: Option<RefineStats>,
}

/// What `cluster::crease_refine` did to the face labels of one mesh.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefineStats {
    /// Graph-cut energy of the step-2 face labels (dimensionless).
    pub energy_before: f64,
    /// Its energy after the refinement (never higher).
    pub energy_after: f64,
    /// Faces whose part changed.
    pub changed: usize,
    /// Alpha-expansion cycles over the labels.
    pub cycles: usize,
}
impl StageMeta for LabelsMeta {}
