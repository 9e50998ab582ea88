//! affinity-spectra
