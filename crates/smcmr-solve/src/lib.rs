//! smcmr-solve
