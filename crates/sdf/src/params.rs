//! Parameters of the SDF computation.

use crate::Error;

/// Parameters of [`crate::face_sdf()`] and [`crate::vertex_sdf()`].
///
/// Defaults: 24 rays and a 120 degree cone (Shapira et al. 2008 cast 30 rays, CGAL 25 in
/// the same cone; on the 304 benchmark meshes 24 rays score within 0.002 of 30 in every
/// mode at 0.88x the SDF mode's time, see the workspace's `docs/results/README.md`,
/// "SDF ray count"), outliers beyond 1.5 median absolute deviations (CGAL's
/// `CGAL_NUMBER_OF_MAD`), log normalisation with `alpha = 4` (Shapira et al.).
#[derive(Clone, Debug, PartialEq)]
pub struct SdfParams {
    /// Rays per cone, `>= 1`.
    pub rays: usize,
    /// Full opening angle of the cone, degrees, in `(0, 180)`.
    pub cone_angle_deg: f64,
    /// Rays whose length differs from the median by more than `outlier_mads` median
    /// absolute deviations are dropped; finite, `>= 0`.
    pub outlier_mads: f64,
    /// `alpha` of [`crate::normalize_log()`] for the `normalized` output; finite, `> 0`.
    pub alpha: f64,
}

impl Default for SdfParams {
    fn default() -> Self {
        SdfParams {
            rays: 24,
            cone_angle_deg: 120.0,
            outlier_mads: 1.5,
            alpha: 4.0,
        }
    }
}

impl SdfParams {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`Error::InvalidParam`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        if self.rays == 0 {
            return Err(Error::InvalidParam("rays must be >= 1".into()));
        }
        if !(self.cone_angle_deg > 0.0 && self.cone_angle_deg < 180.0) {
            return Err(Error::InvalidParam(format!(
                "cone_angle_deg must be in (0, 180), got {}",
                self.cone_angle_deg
            )));
        }
        if !(self.outlier_mads.is_finite() && self.outlier_mads >= 0.0) {
            return Err(Error::InvalidParam(format!(
                "outlier_mads must be finite and >= 0, got {}",
                self.outlier_mads
            )));
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(Error::InvalidParam(format!(
                "alpha must be finite and > 0, got {}",
                self.alpha
            )));
        }
        Ok(())
    }
}
