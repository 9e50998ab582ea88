//! The smcmr stage graph and its runner: the only crate that knows which stage feeds
//! which ([`stages`]), the content-addressed cache ([`cache`]), one-mesh segmentation with
//! outputs ([`segment`]), the embedded default mesh ([`embedded`]), the benchmark protocol
//! ([`psb`]) and experiment manifests ([`manifest`]).

pub mod cache;
pub mod embedded;
pub mod manifest;
pub mod params;
pub mod psb;
pub mod segment;
pub mod stages;

pub use cache::Cache;
pub use params::Params;
