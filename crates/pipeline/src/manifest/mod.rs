//! Experiment manifests (TOML) and the runner behind `smcmr run`, `status`, `clean`,
//! `report` and `psb`.
//!
//! A manifest names the meshes (paths/globs, or a benchmark folder), every stage parameter
//! (`[params]`, the fields of [`crate::Params`]), an optional grid sweep (`[sweep]`, lists
//! of values per parameter), where K comes from, and what to write. Work items are
//! (variant, mesh) pairs in a fixed order; `--shard I/N` runs the items whose index is
//! `I mod N`, so a job array over a shared cache directory covers everything exactly once,
//! and `report` merges the per-mesh rows the shards wrote.
//!
//! - [`schema`]: the manifest's TOML shape, reading and checking it;
//! - [`plan`]: resolving it against its folder (meshes, sweep variants, shards);
//! - [`runner`]: running a plan's work items, `status`, provenance;
//! - [`report`]: the per-mesh rows and the tables and `report.md` made from them.

pub mod plan;
pub mod report;
pub mod runner;
pub mod schema;

pub use plan::{plan, MeshItem, Plan, Shard, Variant};
pub use report::{read_rows, report, write_tables};
pub use runner::{run, status, Freshness, Row, RunSummary, StatusRow};
pub use schema::{parse, read, KSource, Manifest, Meshes, Output};
