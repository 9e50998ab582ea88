//! The smcmr stage graph and its runner: the only crate that knows which stage feeds
//! which ([`stages`]), the content-addressed cache ([`cache`]), one-mesh segmentation with
//! outputs ([`segment`]), the parameters and their defaults ([`params`]), typed stage
//! metadata ([`meta`]), the embedded default mesh ([`embedded`]), the benchmark index
//! ([`psb`]) and experiment manifests ([`manifest`]). Every fallible function returns
//! [`Error`], whose `Display` is one line.

pub mod cache;
pub mod embedded;
pub mod error;
pub mod manifest;
pub mod meta;
pub mod params;
pub mod psb;
pub mod segment;
pub mod stages;

pub use cache::Cache;
pub use error::{Error, Result};
pub use params::Params;
