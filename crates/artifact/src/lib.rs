//! Artifacts: the files every stage reads and writes.
//!
//! Layout of an artifact file:
//! ```text
//! b"SMCMRART"            8 bytes magic
//! format version         u32 little endian (FORMAT_VERSION)
//! header length          u32 little endian
//! header                 JSON (Header): kind, stage, stage version, canonical params,
//!                        input digests, payload length and blake3 digest, metadata
//! payload                postcard encoding of the Payload
//! ```
//! Loading checks the magic, the version, the payload length and its digest: a truncated
//! or altered file is an [`ArtifactError`] that says so, never garbage. Writes are atomic
//! (temporary file in the same folder, then rename).
//!
//! The artifact's *digest* ([`Header::digest`]) is the blake3 of the payload; downstream
//! artifacts record it in `inputs`, and the pipeline's cache keys are built from it.

pub mod export;

use mesh_io::Mesh;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// File magic.
pub const MAGIC: &[u8; 8] = b"SMCMRART";
/// Version of the container layout; bumped on any incompatible change.
pub const FORMAT_VERSION: u32 = 1;

/// What an artifact failed at. `Display` is one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ArtifactError {
    /// I/O failure.
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    /// The file is not an artifact, is truncated, altered or of another version.
    #[error("{0}: {1}")]
    Corrupt(String, String),
    /// The artifact is fine but of the wrong kind for this use.
    #[error("{0}: expected a {1} artifact, found {2}")]
    WrongKind(String, &'static str, String),
}

/// Whether a field lives on vertices or on faces (triangles).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Domain {
    /// One value per vertex.
    Vertex,
    /// One value per triangle.
    Face,
}

/// A dense field: `n` rows (vertices or faces) by `d` channels, stored channel-major
/// (channel `c` is `data[c*n .. (c+1)*n]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Field {
    /// Where the values live.
    pub domain: Domain,
    /// Rows.
    pub n: usize,
    /// Channel names, length d.
    pub names: Vec<String>,
    /// Values, channel-major, length n * d.
    pub data: Vec<f64>,
}

impl Field {
    /// Builds a field from channels (each of length n).
    pub fn from_channels(domain: Domain, names: Vec<String>, channels: &[Vec<f64>]) -> Self {
        let n = channels.first().map_or(0, |c| c.len());
        Field {
            domain,
            n,
            names,
            data: channels.concat(),
        }
    }
    /// Number of channels.
    pub fn d(&self) -> usize {
        self.names.len()
    }
    /// Channel `c`.
    pub fn channel(&self, c: usize) -> &[f64] {
        &self.data[c * self.n..(c + 1) * self.n]
    }
    /// All channels as owned vectors.
    pub fn channels(&self) -> Vec<Vec<f64>> {
        (0..self.d()).map(|c| self.channel(c).to_vec()).collect()
    }
}

/// A sparse matrix in CSR form (square, n x n).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sparse {
    /// Dimension.
    pub n: usize,
    /// Row offsets, length n + 1.
    pub offsets: Vec<usize>,
    /// Column indices.
    pub cols: Vec<u32>,
    /// Values.
    pub vals: Vec<f64>,
}

/// Eigenpairs: `values[k]` with eigenvector `vectors[k]` (length n each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Eigen {
    /// Eigenvalues, increasing.
    pub values: Vec<f64>,
    /// Eigenvectors, one per value.
    pub vectors: Vec<Vec<f64>>,
}

/// Labels on vertices or faces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Labels {
    /// Where the labels live.
    pub domain: Domain,
    /// One label per vertex or face.
    pub labels: Vec<u32>,
}

/// The payload of an artifact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Payload {
    /// A mesh.
    Mesh(Mesh),
    /// A dense per-vertex or per-face field (n x d).
    Field(Field),
    /// A sparse matrix.
    Sparse(Sparse),
    /// Eigenpairs.
    Eigen(Eigen),
    /// Labels.
    Labels(Labels),
    /// Several named fields produced together (e.g. raw and normalised SDF).
    Fields(Vec<Field>),
}

impl Payload {
    /// The kind's name, as stored in the header.
    pub fn kind(&self) -> &'static str {
        match self {
            Payload::Mesh(_) => "mesh",
            Payload::Field(_) => "field",
            Payload::Sparse(_) => "sparse",
            Payload::Eigen(_) => "eigen",
            Payload::Labels(_) => "labels",
            Payload::Fields(_) => "fields",
        }
    }
}

/// The header of an artifact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Payload kind ([`Payload::kind`]).
    pub kind: String,
    /// Producing stage.
    pub stage: String,
    /// Producing stage's version.
    pub stage_version: u32,
    /// The stage's parameters, canonical JSON (sorted keys).
    pub params: serde_json::Value,
    /// Digests (hex blake3) of the input artifacts or files.
    pub inputs: Vec<String>,
    /// Payload length in bytes.
    pub payload_len: u64,
    /// Hex blake3 of the payload bytes.
    pub digest: String,
    /// Free metadata (logs, timings, warnings).
    pub meta: serde_json::Value,
    /// The cache key this artifact was computed for (hex blake3 of stage, version,
    /// parameters and inputs; empty outside a cache). A cache trusts an entry only when
    /// this equals the key it asked for: the payload digest proves the file intact, the key
    /// proves it is the right one.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub key: String,
}

/// Who made an artifact and from what: everything in a [`Header`] but the payload facts.
#[derive(Clone, Debug)]
pub struct Provenance {
    /// Producing stage.
    pub stage: String,
    /// Its version.
    pub stage_version: u32,
    /// Its parameters (any serialisable value; stored canonically).
    pub params: serde_json::Value,
    /// Input digests.
    pub inputs: Vec<String>,
    /// Metadata.
    pub meta: serde_json::Value,
    /// The cache key ([`Header::key`]; empty outside a cache).
    pub key: String,
}

/// An artifact in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Artifact {
    /// Its header.
    pub header: Header,
    /// Its payload.
    pub payload: Payload,
}

/// Hex blake3 of bytes.
pub fn digest_bytes(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

impl Artifact {
    /// Builds an artifact, computing the payload digest.
    ///
    /// # Errors
    /// [`ArtifactError::Corrupt`] only if serialisation fails (out of memory).
    pub fn new(prov: Provenance, payload: Payload) -> Result<Self, ArtifactError> {
        let bytes = postcard::to_stdvec(&payload)
            .map_err(|e| ArtifactError::Corrupt("<memory>".into(), e.to_string()))?;
        let header = Header {
            kind: payload.kind().to_string(),
            stage: prov.stage,
            stage_version: prov.stage_version,
            params: prov.params,
            inputs: prov.inputs,
            payload_len: bytes.len() as u64,
            digest: digest_bytes(&bytes),
            meta: prov.meta,
            key: prov.key,
        };
        Ok(Artifact { header, payload })
    }

    /// Serialises to the file layout.
    ///
    /// # Errors
    /// As [`Artifact::new`].
    pub fn to_bytes(&self) -> Result<Vec<u8>, ArtifactError> {
        let payload = postcard::to_stdvec(&self.payload)
            .map_err(|e| ArtifactError::Corrupt("<memory>".into(), e.to_string()))?;
        let header = serde_json::to_vec(&self.header)
            .map_err(|e| ArtifactError::Corrupt("<memory>".into(), e.to_string()))?;
        let mut out = Vec::with_capacity(16 + header.len() + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
        out.extend_from_slice(&header);
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// Writes atomically to `path` ([`mesh_io::write_atomic`]: temporary, fsync, rename).
    ///
    /// # Errors
    /// [`ArtifactError::Io`] naming the file.
    pub fn write(&self, path: &Path) -> Result<(), ArtifactError> {
        let bytes = self.to_bytes()?;
        mesh_io::write_atomic(path, &bytes).map_err(|e| Self::write_error(path, e))
    }

    /// [`Artifact::write`] without the fsync ([`mesh_io::write_atomic_unsynced`]): for a
    /// cache, whose reader verifies the digest and rebuilds an entry a power failure
    /// damaged. Never for a file a user asked for.
    ///
    /// # Errors
    /// [`ArtifactError::Io`] naming the file.
    pub fn write_unsynced(&self, path: &Path) -> Result<(), ArtifactError> {
        let bytes = self.to_bytes()?;
        mesh_io::write_atomic_unsynced(path, &bytes).map_err(|e| Self::write_error(path, e))
    }

    fn write_error(path: &Path, e: mesh_io::MeshError) -> ArtifactError {
        match e {
            mesh_io::MeshError::Io { source, .. } => {
                ArtifactError::Io(path.display().to_string(), source)
            }
            other => ArtifactError::Corrupt(path.display().to_string(), other.to_string()),
        }
    }

    /// Parses and verifies artifact bytes; `name` is used in errors.
    ///
    /// # Errors
    /// [`ArtifactError::Corrupt`] for a wrong magic, another format version, a truncated or
    /// altered header or payload (digest mismatch), a payload with bytes after its end or
    /// not in canonical encoding (each would re-serialise to other bytes than its header
    /// describes), or a kind that disagrees with the payload.
    pub fn from_bytes(name: &str, bytes: &[u8]) -> Result<Self, ArtifactError> {
        let bad = |w: &str| ArtifactError::Corrupt(name.to_string(), w.to_string());
        if bytes.len() < 16 || &bytes[..8] != MAGIC {
            return Err(bad("not an smcmr artifact (bad magic)"));
        }
        let ver = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if ver != FORMAT_VERSION {
            return Err(bad(&format!(
                "artifact format version {ver}, this build reads {FORMAT_VERSION}"
            )));
        }
        let hl = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
        if 16 + hl > bytes.len() {
            return Err(bad("truncated header"));
        }
        let header: Header = serde_json::from_slice(&bytes[16..16 + hl])
            .map_err(|e| bad(&format!("damaged header: {e}")))?;
        let payload = &bytes[16 + hl..];
        if payload.len() as u64 != header.payload_len {
            return Err(bad(&format!(
                "truncated or extended payload: {} bytes, header says {}",
                payload.len(),
                header.payload_len
            )));
        }
        if digest_bytes(payload) != header.digest {
            return Err(bad("payload digest mismatch (file altered or damaged)"));
        }
        let (decoded, rest): (Payload, &[u8]) = postcard::take_from_bytes(payload)
            .map_err(|e| bad(&format!("undecodable payload: {e}")))?;
        if !rest.is_empty() {
            return Err(bad(&format!(
                "payload has {} bytes after its end",
                rest.len()
            )));
        }
        // Only the canonical encoding is accepted (postcard also decodes over-long
        // varints), so that `to_bytes` writes back exactly the bytes the header describes.
        let canonical =
            postcard::to_stdvec(&decoded).map_err(|e| bad(&format!("undecodable payload: {e}")))?;
        if canonical.len() != payload.len() {
            return Err(bad("payload is not in canonical encoding"));
        }
        let payload = decoded;
        if payload.kind() != header.kind {
            return Err(bad("header kind disagrees with payload"));
        }
        Ok(Artifact { header, payload })
    }

    /// Reads and verifies an artifact file.
    ///
    /// # Errors
    /// [`ArtifactError::Io`] or as [`Artifact::from_bytes`].
    pub fn read(path: &Path) -> Result<Self, ArtifactError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| ArtifactError::Io(name.clone(), e))?;
        Self::from_bytes(&name, &bytes)
    }

    /// The payload as a field, or a [`ArtifactError::WrongKind`] naming `name`.
    ///
    /// # Errors
    /// When the payload is not a field.
    pub fn into_field(self, name: &str) -> Result<Field, ArtifactError> {
        match self.payload {
            Payload::Field(f) => Ok(f),
            Payload::Fields(mut v) if !v.is_empty() => Ok(v.swap_remove(0)),
            p => Err(ArtifactError::WrongKind(
                name.into(),
                "field",
                p.kind().into(),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Artifact {
        let f = Field::from_channels(
            Domain::Vertex,
            vec!["a".into(), "b".into()],
            &[vec![1.0, 2.0], vec![3.0, 4.0]],
        );
        Artifact::new(
            Provenance {
                stage: "test".into(),
                stage_version: 1,
                params: serde_json::json!({"z": 1, "a": 2}),
                inputs: vec!["00".into()],
                meta: serde_json::json!({}),
                key: String::new(),
            },
            Payload::Field(f),
        )
        .unwrap()
    }

    #[test]
    fn round_trip_and_canonical_params() {
        let a = sample();
        let b = a.to_bytes().unwrap();
        let back = Artifact::from_bytes("x.art", &b).unwrap();
        assert_eq!(back, a);
        assert_eq!(
            serde_json::to_string(&a.header.params).unwrap(),
            r#"{"a":2,"z":1}"#
        );
        let f = back.into_field("x.art").unwrap();
        assert_eq!(f.channel(1), &[3.0, 4.0]);
    }

    #[test]
    fn truncation_and_alteration_are_detected() {
        let b = sample().to_bytes().unwrap();
        let e = Artifact::from_bytes("x.art", &b[..b.len() - 1])
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.art: truncated"), "{e}");
        let mut c = b.clone();
        let last = c.len() - 1;
        c[last] ^= 1;
        assert!(Artifact::from_bytes("x.art", &c)
            .unwrap_err()
            .to_string()
            .contains("digest mismatch"));
        assert!(Artifact::from_bytes("x.art", b"OFF\n3 1 0 0 0 0 0 0")
            .unwrap_err()
            .to_string()
            .contains("bad magic"));
        let mut v = b.clone();
        v[8] = 9;
        assert!(Artifact::from_bytes("x.art", &v)
            .unwrap_err()
            .to_string()
            .contains("format version 9"));
        assert!(Artifact::from_bytes("x.art", &b[..20])
            .unwrap_err()
            .to_string()
            .contains("truncated header"));
    }

    #[test]
    fn atomic_write_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("art-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("f.art");
        sample().write(&p).unwrap();
        assert_eq!(Artifact::read(&p).unwrap(), sample());
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
